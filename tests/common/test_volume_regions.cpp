#include "brick.hpp"
#include "volume_generators.hpp"
#include "volume_io.hpp"
#include "volume_source.hpp"

#include "file_fixtures.hpp"

#include <catch2/catch.hpp>

#include <zlib.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numeric>
#include <string>
#include <vector>

using namespace ertvr;
using ertvr::test::gzipString;
using ertvr::test::patch;
using ertvr::test::readFile;
using ertvr::test::TempDir;
using ertvr::test::writeFile;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {


// Non-cubic and anisotropic, with values int16 and float32 both hold exactly, different in every voxel.
Volume sampleVolume(VoxelType type, std::array<int, 3> dims = {13, 7, 9}) {
    Volume v(dims, {0.5, 1.25, 2.0});
    v.sourceType = type;
    for (std::size_t n = 0; n < v.values.size(); ++n) {
        const auto i = static_cast<float>(n);
        v.values[n] = type == VoxelType::Int16 ? std::fmod(i * 37.0f, 6001.0f) - 3000.0f : i * 0.37f - 3.25f;
    }
    return v;
}

template <class T>
void appendSample(std::string& out, T sample, bool swap) {
    std::array<char, sizeof(T)> b;
    std::memcpy(b.data(), &sample, sizeof(T));
    if (swap) std::reverse(b.begin(), b.end());
    out.append(b.data(), b.size());
}

// The samples as a hand-made raw file would hold them, int16 or float32, in either byte order.
std::string rawBytes(const Volume& v, VoxelType type, bool bigEndian) {
    std::string out;
    const bool swap = bigEndian != (std::endian::native == std::endian::big);
    for (const float f : v.values) {
        if (type == VoxelType::Int16)
            appendSample(out, static_cast<std::int16_t>(f), swap);
        else
            appendSample(out, f, swap);
    }
    return out;
}



// One way of storing the sample volume.
struct StoredVolume {
    std::string name;
    fs::path file;
    VolumeFormat format = VolumeFormat::Auto;
    std::optional<RawLayout> raw;
};

// The sample volume in every format and variant the readers know, written into `dir`.
std::vector<StoredVolume> writeEveryFormat(const TempDir& dir, const Volume& volume) {
    const VoxelType type = volume.sourceType;
    const std::string t(toString(type));
    std::vector<StoredVolume> stored;
    for (const bool bigEndian : {false, true}) {
        const std::uint64_t skip = bigEndian ? 5 : 17;
        const fs::path file = dir / (t + (bigEndian ? "-big.raw" : "-little.raw"));
        writeFile(file, std::string(skip, 'h') + rawBytes(volume, type, bigEndian));
        stored.push_back({file.filename().string(), file, VolumeFormat::Raw,
                          RawLayout{volume.dims, type, bigEndian, skip, volume.spacing}});
    }
    for (const bool gzip : {false, true})
        for (const bool detached : {false, true}) {
            const std::string stem = t + (gzip ? "-gz" : "-raw") + (detached ? "-detached" : "-attached");
            writeNrrd(volume, dir / (stem + ".nrrd"), {type, gzip, detached});
            const fs::path file = dir / (stem + (detached ? ".nhdr" : ".nrrd"));
            stored.push_back({file.filename().string(), file, VolumeFormat::Auto, std::nullopt});
        }
    for (const std::string ext : {".nii", ".nii.gz"}) {
        const fs::path file = dir / (t + ext);
        writeNifti(volume, file, type);
        stored.push_back({file.filename().string(), file, VolumeFormat::Auto, std::nullopt});
    }

    // The variants that move the first sample: NRRD line and byte skips (a gzip byte skip counts
    // decompressed bytes) and a NIfTI rescale.
    const std::string header = "NRRD0004\ntype: " + std::string(type == VoxelType::Int16 ? "short" : "float") +
                               "\ndimension: 3\nsizes: 13 7 9\nspacings: 0.5 1.25 2\nendian: big\n";
    writeFile(dir / (t + "-skips.dat"), "two\nlines\nxyz" + rawBytes(volume, type, true));
    writeFile(dir / (t + "-skips.nhdr"), header + "encoding: raw\nline skip: 2\nbyte skip: 3\ndata file: " + t + "-skips.dat\n");
    stored.push_back({t + "-skips.nhdr", dir / (t + "-skips.nhdr"), VolumeFormat::Auto, std::nullopt});
    writeFile(dir / (t + "-skip-gz.nrrd"), header + "encoding: gzip\nbyte skip: 3\n\n" + gzipString("xyz" + rawBytes(volume, type, true)));
    stored.push_back({t + "-skip-gz.nrrd", dir / (t + "-skip-gz.nrrd"), VolumeFormat::Auto, std::nullopt});
    std::string scaled = readFile(dir / (t + ".nii"));
    patch(scaled, 112, 2.0f);
    patch(scaled, 116, -1024.0f);
    writeFile(dir / (t + "-scaled.nii"), scaled);
    stored.push_back({t + "-scaled.nii", dir / (t + "-scaled.nii"), VolumeFormat::Auto, std::nullopt});
    return stored;
}

Volume crop(const Volume& volume, const VoxelBox& box) {
    Volume out(box.dims(), volume.spacing);
    out.sourceType = volume.sourceType;
    for (int k = box.lo[2]; k < box.hi[2]; ++k)
        for (int j = box.lo[1]; j < box.hi[1]; ++j)
            for (int i = box.lo[0]; i < box.hi[0]; ++i)
                out.at(i - box.lo[0], j - box.lo[1], k - box.lo[2]) = volume.at(i, j, k);
    return out;
}

// Same dims, spacing and source type, and the same bits in every voxel.
void requireIdentical(const Volume& expected, const Volume& actual) {
    REQUIRE(actual.dims == expected.dims);
    CHECK(actual.spacing == expected.spacing);
    CHECK(actual.sourceType == expected.sourceType);
    REQUIRE(actual.values.size() == expected.values.size());
    CHECK(std::memcmp(actual.values.data(), expected.values.data(), actual.values.size() * sizeof(float)) == 0);
}

// Corners, a voxel, the whole volume, overlapping boxes, whole rows and whole slices of a 13x7x9 volume.
const std::vector<VoxelBox> kBoxes = {
    {{0, 0, 0}, {4, 3, 2}},  {{9, 4, 7}, {13, 7, 9}}, {{0, 4, 0}, {3, 7, 9}},  {{6, 3, 4}, {7, 4, 5}},
    {{0, 0, 0}, {13, 7, 9}}, {{2, 1, 1}, {10, 6, 8}}, {{5, 0, 3}, {13, 5, 9}}, {{0, 2, 3}, {13, 5, 6}},
    {{0, 0, 2}, {13, 7, 5}},
};

const VoxelType kTypes[] = {VoxelType::Int16, VoxelType::Float32};

// Runs `work` in a child process and returns how far it raised the child's peak resident set, in KiB.
// A new process starts its peak at its current size, so neither what earlier tests allocated nor
// memory the parent freed (which the child could reuse without growing) can hide an allocation.
long peakGrowthKiB(const std::function<void()>& work) {
    int fds[2];
    REQUIRE(::pipe(fds) == 0);
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        ::close(fds[0]);
        long growth = -1;  // tells the parent that `work` threw
        try {
            rusage before{}, after{};
            ::getrusage(RUSAGE_SELF, &before);
            work();
            ::getrusage(RUSAGE_SELF, &after);
            growth = after.ru_maxrss - before.ru_maxrss;
        } catch (...) {
        }
        const bool sent = ::write(fds[1], &growth, sizeof growth) == sizeof growth;
        // _exit: the child must not run the parent's exit handlers (or remove its temp dir).
        ::_exit(sent ? 0 : 1);
    }
    ::close(fds[1]);
    long growth = -1;
    const auto got = ::read(fds[0], &growth, sizeof growth);
    ::close(fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    REQUIRE(got == static_cast<ssize_t>(sizeof growth));
    REQUIRE(growth >= 0);
    return growth;
}

}  // namespace

TEST_CASE("volume regions: every format gives readVolume's voxels for every box", "[volume_regions]") {
    TempDir dir;
    for (const VoxelType type : kTypes) {
        const Volume volume = sampleVolume(type);
        for (const StoredVolume& stored : writeEveryFormat(dir, volume)) {
            INFO(stored.name);
            const Volume whole = readVolume(stored.file, stored.format, stored.raw);
            if (stored.name.find("scaled") == std::string::npos) requireIdentical(volume, whole);
            const std::vector<Volume> regions = readVolumeRegions(stored.file, stored.format, stored.raw, kBoxes);
            REQUIRE(regions.size() == kBoxes.size());
            for (std::size_t b = 0; b < kBoxes.size(); ++b) {
                INFO("box " << toString(kBoxes[b]));
                requireIdentical(crop(whole, kBoxes[b]), regions[b]);
            }
        }
    }
}

TEST_CASE("volume regions: a NIfTI rescale applies to regions", "[volume_regions]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16);
    writeEveryFormat(dir, volume);
    const VoxelBox box{{3, 2, 1}, {8, 6, 7}};
    const Volume region = readVolumeRegions(dir / "int16-scaled.nii", VolumeFormat::Auto, std::nullopt, {box}).front();
    const Volume expected = crop(volume, box);
    for (std::size_t n = 0; n < region.values.size(); ++n) CHECK(region.values[n] == expected.values[n] * 2.0f - 1024.0f);
}

TEST_CASE("volume regions: the header gives dims, spacing and type without the data", "[volume_regions]") {
    TempDir dir;
    for (const VoxelType type : kTypes) {
        const Volume volume = sampleVolume(type);
        for (const StoredVolume& stored : writeEveryFormat(dir, volume)) {
            INFO(stored.name);
            const VolumeHeader header = readVolumeHeader(stored.file, stored.format, stored.raw);
            CHECK(header.dims == volume.dims);
            // NIfTI stores spacing as float.
            for (int a = 0; a < 3; ++a) CHECK(header.spacing[a] == Approx(volume.spacing[a]));
            CHECK(header.type == type);
        }
    }

    const Volume volume = sampleVolume(VoxelType::Int16);
    const std::string payload = rawBytes(volume, VoxelType::Int16, false);  // 1638 bytes
    SECTION("a truncated raw file") {
        writeFile(dir / "short.raw", payload.substr(0, 1000));
        const RawLayout layout{volume.dims, VoxelType::Int16, false, 0, volume.spacing};
        CHECK_THROWS_WITH(readVolumeHeader(dir / "short.raw", VolumeFormat::Raw, layout),
                          Contains("short.raw: size: expected 1638") && Contains("1000"));
    }
    SECTION("a truncated NRRD and NIfTI file") {
        writeNrrd(volume, dir / "cut.nrrd", {VoxelType::Int16, false, false});
        std::string nrrd = readFile(dir / "cut.nrrd");
        writeFile(dir / "cut.nrrd", nrrd.substr(0, nrrd.size() - 2));
        CHECK_THROWS_WITH(readVolumeHeader(dir / "cut.nrrd"), Contains("cut.nrrd: data:") && Contains("1636"));
        writeNifti(volume, dir / "cut.nii", VoxelType::Int16);
        std::string nifti = readFile(dir / "cut.nii");
        writeFile(dir / "cut.nii", nifti.substr(0, nifti.size() - 10));
        CHECK_THROWS_WITH(readVolumeHeader(dir / "cut.nii"), Contains("cut.nii: data: expected 1638") && Contains("1628"));
    }
    SECTION("a gzip stream's length is checked when it is read, even for a box at its start") {
        writeNrrd(volume, dir / "cut.nrrd", {VoxelType::Int16, true, false});
        std::string nrrd = readFile(dir / "cut.nrrd");
        writeFile(dir / "cut.nrrd", nrrd.substr(0, nrrd.size() - 30));
        CHECK(readVolumeHeader(dir / "cut.nrrd").dims == volume.dims);
        const std::vector<VoxelBox> corner = {{{0, 0, 0}, {2, 2, 2}}};
        CHECK_THROWS_WITH(readVolumeRegions(dir / "cut.nrrd", VolumeFormat::Auto, std::nullopt, corner),
                          Contains("cut.nrrd: data: gzip stream truncated"));
        writeNifti(volume, dir / "cut.nii.gz", VoxelType::Int16);
        std::string nifti = readFile(dir / "cut.nii.gz");
        writeFile(dir / "cut.nii.gz", nifti.substr(0, nifti.size() - 30));
        CHECK(readVolumeHeader(dir / "cut.nii.gz").dims == volume.dims);
        CHECK_THROWS_WITH(readVolumeRegions(dir / "cut.nii.gz", VolumeFormat::Auto, std::nullopt, corner),
                          Contains("cut.nii.gz: data: expected 1638 bytes"));
    }
}

TEST_CASE("volume regions: a box that is empty or reaches outside is an error naming it", "[volume_regions]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Float32);
    for (const StoredVolume& stored : writeEveryFormat(dir, volume)) {
        INFO(stored.name);
        auto read = [&](VoxelBox box) { return readVolumeRegions(stored.file, stored.format, stored.raw, {box}); };
        CHECK_THROWS_WITH(read({{0, 0, 0}, {14, 7, 9}}),
                          Contains("box [0,14)x[0,7)x[0,9): reaches outside the 13x7x9 voxels"));
        CHECK_THROWS_WITH(read({{-1, 0, 0}, {2, 2, 2}}), Contains("box [-1,2)x[0,2)x[0,2): reaches outside"));
        CHECK_THROWS_WITH(read({{3, 2, 1}, {3, 4, 5}}), Contains("box [3,3)x[2,4)x[1,5): is empty"));
    }
    GeneratorSpec spec;
    spec.dims = {8, 6, 4};
    CHECK_THROWS_WITH(generateVolumeRegion(spec, {{0, 0, 0}, {8, 6, 5}}), Contains("[0,8)x[0,6)x[0,5)") && Contains("outside"));
    CHECK_THROWS_WITH(generateVolumeRegion(spec, {{2, 2, 2}, {1, 3, 3}}), Contains("[2,1)x[2,3)x[2,3)") && Contains("empty"));
}

TEST_CASE("volume regions: generated regions equal generateVolume's voxels bit for bit", "[volume_regions]") {
    std::vector<GeneratorSpec> specs;
    for (const auto& [n, l, m] : {std::array{3, 2, 1}, std::array{2, 1, 0}, std::array{1, 0, 0}}) {
        GeneratorSpec spec;
        spec.kind = GeneratorKind::Hydrogen;
        spec.dims = {19, 12, 15};
        spec.spacing = {1.0, 1.5, 0.8};
        spec.n = n;
        spec.l = l;
        spec.m = m;
        specs.push_back(spec);
    }
    GeneratorSpec slab;
    slab.kind = GeneratorKind::Slab;
    slab.dims = {19, 12, 15};
    slab.value = 0.75;
    specs.push_back(slab);
    slab.thickness = 5;
    slab.axis = 0;
    specs.push_back(slab);
    GeneratorSpec sphere;
    sphere.kind = GeneratorKind::Sphere;
    sphere.dims = {19, 12, 15};
    sphere.spacing = {1.0, 2.0, 1.0};
    specs.push_back(sphere);
    GeneratorSpec noise;
    noise.kind = GeneratorKind::Noise;
    noise.dims = {19, 12, 15};
    noise.seed = 7;
    noise.feature = 4;
    specs.push_back(noise);

    const std::vector<VoxelBox> boxes = {{{0, 0, 0}, {5, 4, 3}},    {{14, 8, 11}, {19, 12, 15}}, {{9, 6, 7}, {10, 7, 8}},
                                         {{0, 0, 0}, {19, 12, 15}}, {{3, 2, 4}, {16, 11, 9}}};
    for (const GeneratorSpec& spec : specs) {
        INFO("kind " << static_cast<int>(spec.kind) << " n=" << spec.n << " l=" << spec.l << " m=" << spec.m
                     << " thickness=" << spec.thickness);
        const Volume whole = generateVolume(spec);
        for (const VoxelBox& box : boxes) {
            INFO("box " << toString(box));
            requireIdentical(crop(whole, box), generateVolumeRegion(spec, box));
        }
    }
}

TEST_CASE("volume regions: bricks from regions equal bricks from the whole volume", "[volume_regions]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16, {13, 11, 12});
    writeNrrd(volume, dir / "gz.nrrd", {VoxelType::Int16, true, false});
    writeNrrd(volume, dir / "raw.nrrd", {VoxelType::Int16, false, false});
    std::vector<VolumeSpec> specs(3);
    specs[0].file = dir / "gz.nrrd";
    specs[0].range = std::array<double, 2>{-2000.0, 2500.0};
    specs[1].file = dir / "raw.nrrd";
    specs[1].spacing = std::array<double, 3>{1.0, 2.0, 3.0};
    GeneratorSpec hydrogen;
    hydrogen.dims = volume.dims;
    specs[2].generator = hydrogen;

    struct Block {
        const char* name;
        std::array<int, 3> lo, hi;
    };
    const Block blocks[] = {
        {"interior", {4, 4, 4}, {8, 7, 8}},    {"low x face", {0, 4, 4}, {5, 7, 8}},
        {"high y face", {4, 7, 4}, {8, 11, 8}}, {"low corner", {0, 0, 0}, {5, 4, 4}},
        {"high corner", {8, 7, 8}, {13, 11, 12}}, {"one voxel thick", {12, 0, 5}, {13, 11, 6}},
        {"whole volume", {0, 0, 0}, {13, 11, 12}},
    };
    for (std::size_t s = 0; s < specs.size(); ++s) {
        const Volume loaded = loadVolume(specs[s]);
        for (const Block& block : blocks)
            for (const int ghost : {1, 2}) {
                INFO("spec " << s << " " << block.name << " ghost " << ghost);
                const Brick expected = Brick::extract(loaded, block.lo, block.hi, ghost);
                const VoxelBox box = Brick::sourceBox(volume.dims, block.lo, block.hi, ghost);
                const Volume region = loadVolumeRegions(specs[s], {box}).front();
                const Brick brick = Brick::fromRegion(region, box.lo, volume.dims, block.lo, block.hi, ghost);
                CHECK(brick.origin() == expected.origin());
                REQUIRE(brick.dims() == expected.dims());
                CHECK(brick.ghost() == ghost);
                REQUIRE(brick.type() == expected.type());
                REQUIRE(brick.bytes() == expected.bytes());
                const auto* stored = brick.values<std::byte>();
                CHECK(std::equal(stored, stored + brick.bytes(), expected.values<std::byte>()));
            }
    }

    const VoxelBox box = Brick::sourceBox(volume.dims, {4, 4, 4}, {8, 7, 8}, 2);
    CHECK(box.lo == std::array<int, 3>{2, 2, 2});
    CHECK(box.hi == std::array<int, 3>{10, 9, 10});
    const Volume small = crop(volume, {{3, 2, 2}, {10, 9, 10}});
    CHECK_THROWS_WITH(Brick::fromRegion(small, {3, 2, 2}, volume.dims, {4, 4, 4}, {8, 7, 8}, 2),
                      Contains("does not cover the voxels [2,10)x[2,9)x[2,10)"));
}

TEST_CASE("volume regions: the scene's spacing override and range mapping apply", "[volume_regions]") {
    TempDir dir;
    const Volume volume = sampleVolume(VoxelType::Int16);
    writeNifti(volume, dir / "v.nii.gz", VoxelType::Int16);
    VolumeSpec spec;
    spec.file = dir / "v.nii.gz";

    const VolumeHeader own = describeVolume(spec);
    CHECK(own.dims == volume.dims);
    CHECK(own.spacing == volume.spacing);
    CHECK(own.type == VoxelType::Int16);
    spec.spacing = std::array<double, 3>{2.0, 3.0, 4.0};
    CHECK(describeVolume(spec).spacing == *spec.spacing);
    CHECK(describeVolume(spec).dims == volume.dims);

    VolumeSpec generated;
    generated.generator = GeneratorSpec{};
    generated.generator->dims = {20, 10, 5};
    generated.generator->spacing = {1.0, 0.5, 2.0};
    CHECK(describeVolume(generated).dims == std::array<int, 3>{20, 10, 5});
    CHECK(describeVolume(generated).spacing == std::array<double, 3>{1.0, 0.5, 2.0});
    CHECK(describeVolume(generated).type == VoxelType::Float32);
    generated.spacing = std::array<double, 3>{3.0, 3.0, 3.0};
    CHECK(describeVolume(generated).spacing == *generated.spacing);

    spec.range = std::array<double, 2>{-1000.0, 1000.0};
    const Volume loaded = loadVolume(spec);
    for (const VoxelBox& box : kBoxes) {
        INFO("box " << toString(box));
        const Volume region = loadVolumeRegions(spec, {box}).front();
        CHECK(region.spacing == *spec.spacing);
        requireIdentical(crop(loaded, box), region);
        const Volume raw = crop(volume, box);
        for (std::size_t n = 0; n < region.values.size(); ++n)
            REQUIRE(region.values[n] == Approx(std::clamp((raw.values[n] + 1000.0f) / 2000.0f, 0.0f, 1.0f)));
    }
    CHECK(std::count(loaded.values.begin(), loaded.values.end(), 0.0f) > 0);
    CHECK(std::count(loaded.values.begin(), loaded.values.end(), 1.0f) > 0);
}

TEST_CASE("volume regions: reading one box of a gzip NRRD does not hold the volume", "[volume_regions][memory]") {
    TempDir dir;
    const fs::path file = dir / "big.nrrd";
    constexpr long kVolumeKiB = 256 * 256 * 64 * 4 / 1024;  // 16 MiB of float32
    // Written in a child, so the parent never holds the volume and children cannot reuse its pages.
    peakGrowthKiB([&] {
        Volume big({256, 256, 64}, {1, 1, 1});
        for (int k = 0; k < 64; ++k)
            for (int j = 0; j < 256; ++j)
                for (int i = 0; i < 256; ++i) big.at(i, j, k) = static_cast<float>((i ^ j) + k) * 0.5f;
        writeNrrd(big, file, {VoxelType::Float32, true, false});
    });
    REQUIRE(fs::exists(file));

    const VoxelBox box{{100, 120, 30}, {108, 128, 38}};
    const long regionKiB = peakGrowthKiB([&] {
        const Volume region = readVolumeRegions(file, VolumeFormat::Auto, std::nullopt, {box}).front();
        if (region.at(3, 4, 5) != static_cast<float>((103 ^ 124) + 35) * 0.5f) throw std::runtime_error("wrong value");
    });
    // The same measure sees a whole-volume read, so a small growth above means something.
    const long wholeKiB = peakGrowthKiB([&] { readVolume(file); });
    INFO("peak RSS growth: one 8^3 box " << regionKiB << " KiB, the whole volume " << wholeKiB << " KiB");
    CHECK(wholeKiB >= kVolumeKiB);
    CHECK(regionKiB < kVolumeKiB / 4);
}

TEST_CASE("voxel regions: kept in the file's type, the same voxels and bricks as floats", "[volume_regions]") {
    TempDir dir;
    for (const VoxelType type : kTypes) {
        const Volume volume = sampleVolume(type);
        for (const StoredVolume& stored : writeEveryFormat(dir, volume)) {
            INFO(stored.name);
            const std::vector<Volume> floats = readVolumeRegions(stored.file, stored.format, stored.raw, kBoxes);
            std::vector<VoxelRegion> regions = readVoxelRegions(stored.file, stored.format, stored.raw, kBoxes);
            REQUIRE(regions.size() == kBoxes.size());
            for (std::size_t b = 0; b < kBoxes.size(); ++b) {
                INFO("box " << toString(kBoxes[b]));
                // The rescale (x 2 - 1024) keeps these int16 values integers inside int16's range.
                CHECK(regions[b].storedType() == type);
                const Brick typed = Brick::fromRegion(regions[b], kBoxes[b].lo, volume.dims, kBoxes[b].lo, kBoxes[b].hi, 0);
                const Brick fromFloats = Brick::fromRegion(floats[b], kBoxes[b].lo, volume.dims, kBoxes[b].lo, kBoxes[b].hi, 0);
                REQUIRE(typed.type() == fromFloats.type());
                REQUIRE(typed.bytes() == fromFloats.bytes());
                CHECK(std::equal(typed.values<std::byte>(), typed.values<std::byte>() + typed.bytes(),
                                 fromFloats.values<std::byte>()));
                requireIdentical(floats[b], toVolume(std::move(regions[b])));
            }
        }
    }
    // ertvr info's summary without the floats: the same as from the floats, for every file.
    for (const VoxelType type : kTypes)
        for (const StoredVolume& stored : writeEveryFormat(dir, sampleVolume(type))) {
            INFO(stored.name);
            const VolumeSummary counted = summarizeVolumeFile(stored.file, stored.format, stored.raw);
            const VolumeSummary whole = summarizeVolume(readVolume(stored.file, stored.format, stored.raw));
            CHECK(counted.min == whole.min);
            CHECK(counted.max == whole.max);
            CHECK(counted.mean == whole.mean);
            CHECK(counted.histogram == whole.histogram);
        }
    // A rescale that makes fractions (slope 0.5 on odd values) or leaves int16's range turns a region to floats.
    std::string halves = readFile(dir / "int16.nii");
    patch(halves, 112, 0.5f);
    patch(halves, 116, 0.0f);
    writeFile(dir / "halves.nii", halves);
    std::string wide = readFile(dir / "int16.nii");
    patch(wide, 112, 1.0f);
    patch(wide, 116, 30000.0f);
    writeFile(dir / "wide.nii", wide);
    for (const char* name : {"halves.nii", "wide.nii"}) {
        INFO(name);
        const VoxelBox whole{{0, 0, 0}, {13, 7, 9}};
        std::vector<VoxelRegion> region = readVoxelRegions(dir / name, VolumeFormat::Auto, std::nullopt, {whole});
        CHECK(region.front().storedType() == VoxelType::Float32);
        CHECK(region.front().sourceType == VoxelType::Int16);
        requireIdentical(readVolume(dir / name), toVolume(std::move(region.front())));
    }
    // The scene's range mapping makes fractions: floats.
    writeNifti(sampleVolume(VoxelType::Int16), dir / "v.nii", VoxelType::Int16);
    VolumeSpec spec;
    spec.file = dir / "v.nii";
    CHECK(loadVoxelRegions(spec, kBoxes).front().storedType() == VoxelType::Int16);
    spec.range = std::array<double, 2>{-1000.0, 1000.0};
    CHECK(loadVoxelRegions(spec, kBoxes).front().storedType() == VoxelType::Float32);
}

TEST_CASE("voxel regions: a uint8 box takes its own size in memory, floats four times it", "[volume_regions][memory]") {
    TempDir dir;
    const fs::path file = dir / "bytes.raw";
    constexpr long kBytesKiB = 256 * 256 * 128 / 1024;  // 8 MiB of uint8
    peakGrowthKiB([&] {
        std::string bytes(static_cast<std::size_t>(kBytesKiB) * 1024, '\0');
        for (std::size_t n = 0; n < bytes.size(); ++n) bytes[n] = static_cast<char>((n * 7) % 251);
        writeFile(file, bytes);
    });
    const RawLayout layout{{256, 256, 128}, VoxelType::UInt8, false, 0, {1, 1, 1}};
    const VoxelBox box{{0, 0, 0}, {256, 256, 128}};
    const long typedKiB = peakGrowthKiB([&] {
        const std::vector<VoxelRegion> regions = readVoxelRegions(file, VolumeFormat::Raw, layout, {box});
        if (std::get<std::vector<std::uint8_t>>(regions.front().values)[1000] != (1000 * 7) % 251)
            throw std::runtime_error("wrong value");
    });
    const long floatKiB = peakGrowthKiB([&] { readVolumeRegions(file, VolumeFormat::Raw, layout, {box}); });
    INFO("peak RSS growth for 8 MiB of uint8: as uint8 " << typedKiB << " KiB, as floats " << floatKiB << " KiB");
    CHECK(floatKiB >= 4 * kBytesKiB);
    // Its own size plus what reading it costs on the way (seen: 8192 to 10304 KiB in all), and far from
    // the floats' four times: at most half of that.
    CHECK(typedKiB < 2 * kBytesKiB);
}

TEST_CASE("ertvr info's summary of a volume over several slabs is the one of the whole volume", "[volume_regions]") {
    // 70 MiB of uint8: two z slabs of at most 64 MiB, the second a partial one.
    TempDir dir;
    const std::array<int, 3> dims{1024, 1024, 70};
    std::string bytes(static_cast<std::size_t>(dims[0]) * dims[1] * dims[2], '\0');
    for (std::size_t n = 0; n < bytes.size(); ++n) bytes[n] = static_cast<char>((n / 4099 + n % 13) % 256);
    writeFile(dir / "v.raw", bytes);
    bytes = {};
    const RawLayout layout{dims, VoxelType::UInt8, false, 0, {1, 1, 1}};
    const VolumeSummary counted = summarizeVolumeFile(dir / "v.raw", VolumeFormat::Raw, layout);
    const VolumeSummary whole = summarizeVolume(readVolume(dir / "v.raw", VolumeFormat::Raw, layout));
    CHECK(counted.min == whole.min);
    CHECK(counted.max == whole.max);
    CHECK(counted.mean == whole.mean);
    CHECK(counted.histogram == whole.histogram);
    CHECK(std::accumulate(counted.histogram.begin(), counted.histogram.end(), std::uint64_t{0}) == 1024ull * 1024 * 70);
}
