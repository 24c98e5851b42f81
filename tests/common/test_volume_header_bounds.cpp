// Regressions from fuzzing the volume readers (tests/fuzz): headers whose sizes multiply or add up
// past 2^64 bytes, which wrapped around to match a small file and then asked for an impossible
// allocation, and an NRRD header naming a device as its data file, which hung on "line skip".
// Each is refused with a VolumeError naming the file and the field.
#include "volume_io.hpp"

#include "file_fixtures.hpp"

#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>
#include <string>

using namespace ertvr;
using ertvr::test::TempDir;
using ertvr::test::writeFile;
using Catch::Contains;

TEST_CASE("raw layout: dims whose byte count wraps past 2^64 are refused", "[volume_io][fuzz]") {
    // The fuzzer's input (fuzz_volume_raw): 2^25 x 2^24 x 3*2^24 uint8 is 3 * 2^73 bytes, 0 modulo 2^64,
    // so 8 header bytes plus "0" data bytes matched the 8-byte file.
    TempDir dir;
    writeFile(dir / "v.raw", std::string("\x07\x0e\x15\x00\x04\x00\x14\x00", 8));
    RawLayout layout;
    layout.dims = {1 << 25, 1 << 24, 3 << 24};
    layout.type = VoxelType::UInt8;
    layout.headerBytes = 8;
    CHECK_THROWS_WITH(readVolumeHeader(dir / "v.raw", VolumeFormat::Raw, layout),
                      Contains("v.raw") && Contains("raw layout") && Contains("more than 2^64 bytes"));
    CHECK_THROWS_AS(readVolume(dir / "v.raw", VolumeFormat::Raw, layout), VolumeError);
}

TEST_CASE("raw layout: header bytes that wrap past 2^64 with the data are refused", "[volume_io][fuzz]") {
    TempDir dir;
    writeFile(dir / "v.raw", "");
    RawLayout layout;
    layout.dims = {1, 1, 1};
    layout.type = VoxelType::UInt8;
    layout.headerBytes = std::numeric_limits<std::uint64_t>::max();  // + 1 data byte = 0
    CHECK_THROWS_WITH(readVolumeHeader(dir / "v.raw", VolumeFormat::Raw, layout),
                      Contains("raw layout") && Contains("more than 2^64 bytes"));
}

TEST_CASE("NRRD: sizes whose byte count wraps past 2^64 are refused", "[volume_io][fuzz]") {
    TempDir dir;
    writeFile(dir / "v.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 33554432 16777216 50331648\nencoding: raw\n\n");
    CHECK_THROWS_WITH(readVolumeHeader(dir / "v.nrrd"), Contains("v.nrrd") && Contains("sizes") && Contains("2^64"));
    CHECK_THROWS_AS(readVolume(dir / "v.nrrd"), VolumeError);
}

TEST_CASE("NRRD: a byte skip that wraps past 2^64 with the data is refused", "[volume_io][fuzz]") {
    // 2^21 x 2^21 x (2^21 + 1) uint8 is 2^63 + 2^42 bytes; with a byte skip of 2^63 - 1 that passes 2^64.
    TempDir dir;
    writeFile(dir / "v.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2097152 2097152 2097153\nencoding: raw\n"
                              "byte skip: 9223372036854775807\n\n");
    CHECK_THROWS_WITH(readVolumeHeader(dir / "v.nrrd"), Contains("byte skip") && Contains("2^64"));
}

TEST_CASE("NRRD: a data file that is a device is refused instead of read", "[volume_io][fuzz]") {
    TempDir dir;
    writeFile(dir / "v.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nline skip: 5\n"
                              "data file: /dev/zero\n");
    CHECK_THROWS_WITH(readVolumeHeader(dir / "v.nhdr"),
                      Contains("v.nhdr") && Contains("data file") && Contains("/dev/zero is not a regular file"));
}
