#include "volume_io.hpp"

#include "file_fixtures.hpp"

#include <catch2/catch.hpp>

#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

using namespace ertvr;
using ertvr::test::gzipString;
using ertvr::test::patch;
using ertvr::test::readFile;
using ertvr::test::TempDir;
using ertvr::test::writeFile;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {


// Small, non-cubic and anisotropic, with values every type can hold exactly.
Volume sampleVolume(VoxelType type) {
    Volume v({5, 3, 4}, {0.5, 1.0, 2.5});
    v.sourceType = type;
    for (std::size_t n = 0; n < v.values.size(); ++n) {
        const auto i = static_cast<float>(n);
        switch (type) {
            case VoxelType::UInt8: v.values[n] = i * 4.0f + 7.0f; break;       // up to 243
            case VoxelType::Int16: v.values[n] = i * 517.0f - 15000.0f; break;  // negative and positive
            case VoxelType::UInt16: v.values[n] = i * 1000.0f + 3.0f; break;    // above 32767
            case VoxelType::Float32: v.values[n] = i * 0.37f - 3.25f; break;
        }
    }
    return v;
}

void requireSame(const Volume& expected, const Volume& actual) {
    REQUIRE(actual.dims == expected.dims);
    CHECK(actual.spacing == expected.spacing);
    CHECK(actual.sourceType == expected.sourceType);
    REQUIRE(actual.values.size() == expected.values.size());
    CHECK(std::equal(actual.values.begin(), actual.values.end(), expected.values.begin()));
}

bool hasTempLeftovers(const fs::path& dir) {
    for (const auto& entry : fs::directory_iterator(dir))
        if (entry.path().filename().string().find(".tmp") != std::string::npos) return true;
    return false;
}

// Raw bytes of the sample volume in the given byte order, as a hand-made file would hold them.
std::string rawBytes(const Volume& v, VoxelType type, bool bigEndian) {
    std::string out;
    const bool swap = bigEndian != (std::endian::native == std::endian::big);
    for (const float f : v.values) {
        char b[4];
        std::size_t n = 0;
        switch (type) {
            case VoxelType::UInt8: { const auto x = static_cast<std::uint8_t>(f); std::memcpy(b, &x, n = 1); break; }
            case VoxelType::Int16: { const auto x = static_cast<std::int16_t>(f); std::memcpy(b, &x, n = 2); break; }
            case VoxelType::UInt16: { const auto x = static_cast<std::uint16_t>(f); std::memcpy(b, &x, n = 2); break; }
            case VoxelType::Float32: std::memcpy(b, &f, n = 4); break;
        }
        if (swap) std::reverse(b, b + n);
        out.append(b, n);
    }
    return out;
}



const VoxelType kAllTypes[] = {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32};

const std::string kInt16Header = "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 3 4\nendian: little\n";

}  // namespace

TEST_CASE("volume io: NRRD round trips for every type and layout", "[volume_io]") {
    TempDir dir;
    for (const VoxelType type : kAllTypes) {
        const Volume volume = sampleVolume(type);
        const std::string t(toString(type));
        for (const bool gzip : {false, true})
            for (const bool detached : {false, true}) {
                INFO(t << " gzip=" << gzip << " detached=" << detached);
                const std::string stem = t + (gzip ? "-gz" : "-raw") + (detached ? "-detached" : "-attached");
                writeNrrd(volume, dir / (stem + ".nrrd"), {type, gzip, detached});
                const fs::path written = dir / (stem + (detached ? ".nhdr" : ".nrrd"));
                REQUIRE(fs::exists(written));
                if (detached) CHECK(fs::exists(dir / (stem + (gzip ? ".raw.gz" : ".raw"))));
                CHECK(detectVolumeFormat(written) == VolumeFormat::Nrrd);
                requireSame(volume, readVolume(written));
            }
    }
    CHECK_FALSE(hasTempLeftovers(dir.path));
}

TEST_CASE("volume io: NIfTI round trips for every type, plain and gzip", "[volume_io]") {
    TempDir dir;
    for (const VoxelType type : kAllTypes) {
        const Volume volume = sampleVolume(type);
        for (const std::string ext : {".nii", ".nii.gz"}) {
            INFO(toString(type) << ext);
            const fs::path file = dir / (std::string(toString(type)) + ext);
            writeNifti(volume, file, type);
            CHECK(detectVolumeFormat(file) == VolumeFormat::Nifti);
            requireSame(volume, readVolume(file));
        }
    }
    // The plain file is exactly header, extension flag and data.
    CHECK(fs::file_size(dir / "int16.nii") == 352 + 60 * 2);
    CHECK(readFile(dir / "int16.nii.gz").substr(0, 2) == "\x1f\x8b");
    CHECK_FALSE(hasTempLeftovers(dir.path));
}

TEST_CASE("volume io: raw files in both byte orders with a header skip", "[volume_io]") {
    TempDir dir;
    for (const VoxelType type : kAllTypes)
        for (const bool bigEndian : {false, true})
            for (const std::uint64_t skip : {std::uint64_t{0}, std::uint64_t{17}}) {
                INFO(toString(type) << " big=" << bigEndian << " skip=" << skip);
                const Volume volume = sampleVolume(type);
                const fs::path file = dir / "volume.raw";
                writeFile(file, std::string(skip, 'h') + rawBytes(volume, type, bigEndian));
                const RawLayout layout{volume.dims, type, bigEndian, skip, volume.spacing};
                requireSame(volume, readVolume(file, VolumeFormat::Raw, layout));
                requireSame(volume, readVolume(file, VolumeFormat::Auto, layout));
            }
}

TEST_CASE("volume io: NRRD header variants", "[volume_io]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16);
    const std::string payload = rawBytes(volume, VoxelType::Int16, true);

    SECTION("type spellings, space directions, comments, key/values, big endian, skips") {
        const fs::path file = dir / "variant.nhdr";
        writeFile(dir / "variant.dat", "skip me\nand me\nxx" + payload);
        writeFile(file, "NRRD0005\n# a comment\ntype: signed short int\ndimension: 3\nsizes: 5 3 4\n"
                        "space: right-anterior-superior\nspace directions: (0.5,0,0) (0,-1,0) (0,0,2.5)\n"
                        "kinds: domain domain domain\nendian: big\nencoding: raw\nlineskip: 2\nbyte skip: 2\n"
                        "modality:=CT\ndata file: variant.dat\n");
        requireSame(volume, readVolume(file));
    }
    SECTION("spacings with an attached gzip stream and CRLF line ends") {
        const fs::path file = dir / "variant.nrrd";
        writeFile(file, "NRRD0001\r\ntype: short\r\ndimension: 3\r\nsizes: 5 3 4\r\nspacings: 0.5 1 2.5\r\n"
                        "endian: big\r\nencoding: gz\r\n\r\n" + gzipString(payload));
        requireSame(volume, readVolume(file));
    }
    SECTION("uint8 needs no endian field and missing spacing means 1") {
        const Volume bytes = sampleVolume(VoxelType::UInt8);
        const fs::path file = dir / "bytes.nrrd";
        writeFile(file, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 5 3 4\nencoding: raw\n\n" +
                            rawBytes(bytes, VoxelType::UInt8, false));
        const Volume read = readVolume(file);
        CHECK(read.spacing == std::array<double, 3>{1.0, 1.0, 1.0});
        CHECK(read.values == bytes.values);
    }
}

TEST_CASE("volume io: writers round and clamp to the target type", "[volume_io]") {
    TempDir dir;
    Volume volume({4, 1, 1}, {1, 1, 1});
    volume.values = {-5.0f, 2.5f, 254.4f, 300.6f};
    writeNrrd(volume, dir / "clamped.nrrd", {VoxelType::UInt8, false, false});
    CHECK(readVolume(dir / "clamped.nrrd").values == std::vector<float>{0.0f, 3.0f, 254.0f, 255.0f});
    volume.values = {-40000.0f, -1.5f, 1.4f, 40000.0f};
    writeNifti(volume, dir / "clamped.nii", VoxelType::Int16);
    CHECK(readVolume(dir / "clamped.nii").values == std::vector<float>{-32768.0f, -2.0f, 1.0f, 32767.0f});
}

TEST_CASE("volume io: NIfTI scaling and byte order", "[volume_io]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16);
    writeNifti(volume, dir / "plain.nii", VoxelType::Int16);
    std::string bytes = readFile(dir / "plain.nii");

    SECTION("scl_slope and scl_inter are applied") {
        patch(bytes, 112, 2.0f);
        patch(bytes, 116, -1024.0f);
        writeFile(dir / "scaled.nii", bytes);
        const Volume read = readVolume(dir / "scaled.nii");
        for (std::size_t n = 0; n < read.values.size(); ++n) CHECK(read.values[n] == volume.values[n] * 2.0f - 1024.0f);
    }
    SECTION("a header and data in the other byte order") {
        auto swapAt = [&](std::size_t offset, std::size_t size) {
            std::reverse(bytes.begin() + static_cast<std::ptrdiff_t>(offset),
                         bytes.begin() + static_cast<std::ptrdiff_t>(offset + size));
        };
        swapAt(0, 4);
        for (int d = 0; d < 8; ++d) swapAt(40 + 2 * d, 2);
        swapAt(70, 2);
        swapAt(72, 2);
        for (int d = 0; d < 8; ++d) swapAt(76 + 4 * d, 4);
        for (std::size_t offset : {108, 112, 116}) swapAt(offset, 4);
        for (std::size_t n = 0; n < volume.voxelCount(); ++n) swapAt(352 + 2 * n, 2);
        writeFile(dir / "swapped.nii", bytes);
        requireSame(volume, readVolume(dir / "swapped.nii"));
    }
}

TEST_CASE("volume io: format detection by extension and by magic", "[volume_io]") {
    TempDir dir;
    for (const std::string name : {"a.nrrd", "a.NHDR", "a.nii", "a.nii.gz", "a.raw", "a.dat", "a.bin"})
        writeFile(dir / name, "x");
    CHECK(detectVolumeFormat(dir / "a.nrrd") == VolumeFormat::Nrrd);
    CHECK(detectVolumeFormat(dir / "a.NHDR") == VolumeFormat::Nrrd);
    CHECK(detectVolumeFormat(dir / "a.nii") == VolumeFormat::Nifti);
    CHECK(detectVolumeFormat(dir / "a.nii.gz") == VolumeFormat::Nifti);
    CHECK(detectVolumeFormat(dir / "a.raw") == VolumeFormat::Raw);
    CHECK(detectVolumeFormat(dir / "a.dat") == VolumeFormat::Raw);
    CHECK(detectVolumeFormat(dir / "a.bin") == VolumeFormat::Raw);

    const Volume volume = sampleVolume(VoxelType::Float32);
    writeNrrd(volume, dir / "v.nrrd");
    writeNifti(volume, dir / "v.nii");
    writeNifti(volume, dir / "v.nii.gz");
    fs::rename(dir / "v.nrrd", dir / "nrrd-volume");
    fs::rename(dir / "v.nii", dir / "nifti-volume");
    fs::rename(dir / "v.nii.gz", dir / "nifti-gz-volume");
    CHECK(detectVolumeFormat(dir / "nrrd-volume") == VolumeFormat::Nrrd);
    CHECK(detectVolumeFormat(dir / "nifti-volume") == VolumeFormat::Nifti);
    CHECK(detectVolumeFormat(dir / "nifti-gz-volume") == VolumeFormat::Nifti);
    requireSame(volume, readVolume(dir / "nifti-gz-volume"));

    writeFile(dir / "mystery", "just some text, not a volume");
    CHECK_THROWS_WITH(detectVolumeFormat(dir / "mystery"), Contains("supported: NRRD") && Contains("mystery"));
}

TEST_CASE("volume io: malformed files name the field that is wrong", "[volume_io]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16);
    const std::string payload = rawBytes(volume, VoxelType::Int16, false);  // 120 bytes
    const RawLayout layout{volume.dims, VoxelType::Int16, false, 0, volume.spacing};
    auto nrrd = [&](const std::string& name, const std::string& text) {
        writeFile(dir / name, text);
        return dir / name;
    };

    SECTION("raw: truncated") {
        writeFile(dir / "short.raw", payload.substr(0, 100));
        CHECK_THROWS_WITH(readVolume(dir / "short.raw", VolumeFormat::Raw, layout),
                          Contains("short.raw") && Contains("size") && Contains("expected 120") && Contains("100"));
    }
    SECTION("raw: too long") {
        writeFile(dir / "long.raw", payload + "extra");
        CHECK_THROWS_WITH(readVolume(dir / "long.raw", VolumeFormat::Raw, layout), Contains("size") && Contains("125"));
    }
    SECTION("raw: no layout") {
        writeFile(dir / "v.raw", payload);
        CHECK_THROWS_WITH(readVolume(dir / "v.raw"), Contains("raw layout"));
    }
    SECTION("NRRD: dimension 2") {
        const auto f = nrrd("dim.nrrd", "NRRD0004\ntype: int16\ndimension: 2\nsizes: 5 3\nendian: little\nencoding: raw\n\n");
        CHECK_THROWS_WITH(readVolume(f), Contains("dim.nrrd: dimension: expected 3"));
    }
    SECTION("NRRD: unknown type") {
        const auto f = nrrd("type.nrrd", "NRRD0004\ntype: int64\ndimension: 3\nsizes: 5 3 4\nendian: little\nencoding: raw\n\n");
        CHECK_THROWS_WITH(readVolume(f), Contains("type: unsupported type \"int64\""));
    }
    SECTION("NRRD: missing sizes") {
        const auto f = nrrd("nosizes.nrrd", "NRRD0004\ntype: int16\ndimension: 3\nendian: little\nencoding: raw\n\n" + payload);
        CHECK_THROWS_WITH(readVolume(f), Contains("sizes: missing"));
    }
    SECTION("NRRD: zero and negative sizes") {
        const auto zero = nrrd("zero.nrrd", "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 0 4\nendian: little\nencoding: raw\n\n");
        CHECK_THROWS_WITH(readVolume(zero), Contains("sizes: expected 3 positive integers"));
        const auto negative = nrrd("neg.nrrd", "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 -3 4\nendian: little\nencoding: raw\n\n");
        CHECK_THROWS_WITH(readVolume(negative), Contains("sizes: expected 3 positive integers"));
    }
    SECTION("NRRD: missing endian for int16") {
        const auto f = nrrd("endian.nrrd", "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 3 4\nencoding: raw\n\n" + payload);
        CHECK_THROWS_WITH(readVolume(f), Contains("endian: missing") && Contains("int16"));
    }
    SECTION("NRRD: unsupported encoding") {
        const auto f = nrrd("enc.nrrd", kInt16Header + "encoding: bzip2\n\n" + payload);
        CHECK_THROWS_WITH(readVolume(f), Contains("encoding: unsupported encoding \"bzip2\""));
    }
    SECTION("NRRD: attached raw data of the wrong length") {
        const auto f = nrrd("len.nrrd", kInt16Header + "encoding: raw\n\n" + payload.substr(0, 119));
        CHECK_THROWS_WITH(readVolume(f), Contains("len.nrrd: data:") && Contains("119") && Contains("120"));
    }
    SECTION("NRRD: corrupted gzip stream") {
        writeNrrd(volume, dir / "gz.nrrd", {VoxelType::Int16, true, false});
        std::string bytes = readFile(dir / "gz.nrrd");
        const std::size_t data = bytes.find("\n\n") + 2;
        REQUIRE(bytes.size() > data + 30);
        for (std::size_t n = data + 12; n < data + 20; ++n) bytes[n] = static_cast<char>(~bytes[n]);
        writeFile(dir / "gz.nrrd", bytes);
        CHECK_THROWS_WITH(readVolume(dir / "gz.nrrd"), Contains("gzip stream corrupted"));
    }
    SECTION("NRRD: gzip stream of the wrong length") {
        const auto f = nrrd("gzlen.nrrd", kInt16Header + "encoding: gzip\n\n" + gzipString(payload.substr(0, 60)));
        CHECK_THROWS_WITH(readVolume(f), Contains("expected 120 bytes got 60"));
    }
    SECTION("NRRD: detached data file missing") {
        const auto f = nrrd("lost.nhdr", kInt16Header + "encoding: raw\ndata file: nowhere.raw\n");
        CHECK_THROWS_WITH(readVolume(f), Contains("lost.nhdr: data file: cannot open") && Contains("nowhere.raw"));
    }
    SECTION("NRRD: list of data files") {
        const auto f = nrrd("list.nhdr", kInt16Header + "encoding: raw\ndata file: LIST\nslice0.raw\n");
        CHECK_THROWS_WITH(readVolume(f), Contains("data file: a list of data files is unsupported"));
    }
    SECTION("NRRD: byte skip -1") {
        const auto f = nrrd("skip.nrrd", kInt16Header + "encoding: raw\nbyte skip: -1\n\n" + payload);
        CHECK_THROWS_WITH(readVolume(f), Contains("byte skip: -1") && Contains("unsupported"));
    }
    SECTION("NRRD: bad magic and no end of header") {
        const auto magic = nrrd("magic.nrrd", "NRRD0009\n");
        CHECK_THROWS_WITH(readVolume(magic), Contains("magic: expected NRRD0001..NRRD0005"));
        const auto open = nrrd("open.nrrd", kInt16Header + "encoding: raw\n");
        CHECK_THROWS_WITH(readVolume(open), Contains("open.nrrd: header: no empty line"));
    }

    writeNifti(volume, dir / "good.nii", VoxelType::Int16);
    const std::string nifti = readFile(dir / "good.nii");
    auto niftiWith = [&](const std::string& name, auto change) {
        std::string bytes = nifti;
        change(bytes);
        writeFile(dir / name, bytes);
        return dir / name;
    };

    SECTION("NIfTI: bad sizeof_hdr") {
        const auto f = niftiWith("size.nii", [](std::string& b) { patch(b, 0, std::int32_t{540}); });
        CHECK_THROWS_WITH(readVolume(f), Contains("size.nii: sizeof_hdr: expected 348") && Contains("540"));
    }
    SECTION("NIfTI: unsupported datatype") {
        const auto f = niftiWith("f64.nii", [](std::string& b) {
            patch(b, 70, std::int16_t{64});
            patch(b, 72, std::int16_t{64});
        });
        CHECK_THROWS_WITH(readVolume(f), Contains("datatype: unsupported datatype 64"));
    }
    SECTION("NIfTI: inconsistent bitpix") {
        const auto f = niftiWith("bitpix.nii", [](std::string& b) { patch(b, 72, std::int16_t{8}); });
        CHECK_THROWS_WITH(readVolume(f), Contains("bitpix: expected 16"));
    }
    SECTION("NIfTI: truncated data") {
        const auto f = niftiWith("short.nii", [](std::string& b) { b.resize(b.size() - 10); });
        CHECK_THROWS_WITH(readVolume(f), Contains("short.nii: data: expected 120 bytes") && Contains("got 110"));
    }
    SECTION("NIfTI: truncated gzip file") {
        writeNifti(volume, dir / "cut.nii.gz", VoxelType::Int16);
        const std::string gz = readFile(dir / "cut.nii.gz");
        writeFile(dir / "cut.nii.gz", gz.substr(0, gz.size() - 30));
        CHECK_THROWS_WITH(readVolume(dir / "cut.nii.gz"), Contains("cut.nii.gz: data: expected 120 bytes"));
    }
    SECTION("NIfTI: .hdr/.img pair") {
        const auto f = niftiWith("pair.hdr", [](std::string& b) { std::memcpy(b.data() + 344, "ni1\0", 4); });
        CHECK_THROWS_WITH(readVolume(f, VolumeFormat::Nifti), Contains("magic") && Contains(".hdr/.img pair"));
        CHECK(detectVolumeFormat(f) == VolumeFormat::Nifti);
    }
    SECTION("NIfTI: a time series and a zero pixdim") {
        const auto series = niftiWith("series.nii", [](std::string& b) {
            patch(b, 40, std::int16_t{4});
            patch(b, 48, std::int16_t{2});
        });
        CHECK_THROWS_WITH(readVolume(series), Contains("dim: dim[4] must be 1"));
        const auto flat = niftiWith("flat.nii", [](std::string& b) { patch(b, 84, 0.0f); });
        CHECK_THROWS_WITH(readVolume(flat), Contains("pixdim: pixdim[2]"));
    }
    SECTION("a file that does not exist") {
        CHECK_THROWS_WITH(readVolume(dir / "absent.nrrd"), Contains("absent.nrrd: cannot open: No such file"));
        CHECK_THROWS_WITH(detectVolumeFormat(dir / "absent"), Contains("cannot open"));
    }
    SECTION("an empty file") {
        writeFile(dir / "empty", "");
        CHECK_THROWS_WITH(readVolume(dir / "empty"), Contains("empty") && Contains("supported"));
        writeFile(dir / "empty.nrrd", "");
        CHECK_THROWS_WITH(readVolume(dir / "empty.nrrd"), Contains("empty.nrrd: magic: the file is empty"));
        writeFile(dir / "empty.nii", "");
        CHECK_THROWS_WITH(readVolume(dir / "empty.nii"), Contains("empty.nii: sizeof_hdr"));
    }
}

TEST_CASE("volume io: the summary gives range, mean and histogram", "[volume_io]") {
    Volume volume({4, 2, 1}, {1, 1, 1});
    volume.values = {0, 1, 2, 3, 4, 5, 6, 16};
    const VolumeSummary s = summarizeVolume(volume);
    CHECK(s.min == 0.0f);
    CHECK(s.max == 16.0f);
    CHECK(s.mean == Approx(37.0 / 8.0));
    CHECK(s.histogram[0] == 1);
    CHECK(s.histogram[6] == 1);
    CHECK(s.histogram[15] == 1);
    std::uint64_t total = 0;
    for (const auto count : s.histogram) total += count;
    CHECK(total == 8);

    std::fill(volume.values.begin(), volume.values.end(), 3.0f);
    const VolumeSummary flat = summarizeVolume(volume);
    CHECK(flat.min == 3.0f);
    CHECK(flat.max == 3.0f);
    CHECK(flat.histogram[15] == 8);
}

TEST_CASE("volume io: NaN and infinite voxels are refused, naming the voxel", "[volume_io]") {
    TempDir dir;
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
        Volume v({3, 2, 2}, {1, 1, 1});
        v.at(2, 1, 1) = bad;
        writeNrrd(v, dir / "bad.nrrd");
        CHECK_THROWS_WITH(readVolume(dir / "bad.nrrd"),
                          Contains("bad.nrrd") && Contains("voxel (2, 1, 1)") && Contains("finite"));
        CHECK_THROWS_WITH(readVolumeRegions(dir / "bad.nrrd", VolumeFormat::Auto, std::nullopt, {{{1, 0, 0}, {3, 2, 2}}}),
                          Contains("voxel (2, 1, 1)"));
    }
}
