// HDF5 input: datasets written here through the HDF5 library read back as the voxels written, a box
// is read from its own chunks only, and bad files are refused naming the file and the dataset.
#include "scene.hpp"
#include "volume_io.hpp"
#include "volume_source.hpp"

#include "file_fixtures.hpp"
#include "hdf5_fixtures.hpp"

#include <catch2/catch.hpp>

#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace ertvr;
using ertvr::test::Hdf5WriteOptions;
using ertvr::test::TempDir;
using ertvr::test::writeHdf5;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

// Different in every voxel (up to the type's range), non-cubic so a swapped axis shows.
Volume patternVolume(std::array<int, 3> dims, VoxelType type) {
    Volume v(dims, {1, 1, 1});
    v.sourceType = type;
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j)
            for (int i = 0; i < dims[0]; ++i) {
                const float n = static_cast<float>(i + 31 * j + 257 * k);
                float& out = v.at(i, j, k);
                switch (type) {
                    case VoxelType::UInt8: out = std::fmod(n * 7.0f, 251.0f); break;
                    case VoxelType::Int16: out = std::fmod(n * 37.0f, 6001.0f) - 3000.0f; break;
                    case VoxelType::UInt16: out = std::fmod(n * 53.0f, 65521.0f); break;
                    case VoxelType::Float32: out = n * 0.37f - 3.25f; break;
                }
            }
    return v;
}

hid_t fileTypeOf(VoxelType type) {
    switch (type) {
        case VoxelType::UInt8: return H5T_STD_U8LE;
        case VoxelType::Int16: return H5T_STD_I16BE;  // big-endian on purpose: HDF5 converts on read
        case VoxelType::UInt16: return H5T_STD_U16LE;
        case VoxelType::Float32: break;
    }
    return H5T_IEEE_F32LE;
}

// The voxels of `box` cut from `volume`.
std::vector<float> cut(const Volume& volume, const VoxelBox& box) {
    std::vector<float> out;
    for (int k = box.lo[2]; k < box.hi[2]; ++k)
        for (int j = box.lo[1]; j < box.hi[1]; ++j)
            for (int i = box.lo[0]; i < box.hi[0]; ++i) out.push_back(volume.at(i, j, k));
    return out;
}

}  // namespace

TEST_CASE("an HDF5 dataset reads as the voxels written: every type, chunked with gzip and contiguous", "[volume][hdf5]") {
    TempDir dir;
    const std::array<int, 3> dims{19, 13, 11};
    const std::vector<VoxelBox> boxes{{{0, 0, 0}, {19, 13, 11}}, {{3, 5, 2}, {17, 12, 9}}, {{18, 12, 10}, {19, 13, 11}},
                                      {{0, 7, 4}, {19, 13, 5}}};
    for (const VoxelType type : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32})
        for (const bool chunked : {true, false}) {
            INFO(toString(type) << (chunked ? " chunked gzip" : " contiguous"));
            const Volume volume = patternVolume(dims, type);
            Hdf5WriteOptions options;
            options.fileType = fileTypeOf(type);
            if (chunked) {
                options.chunk = std::array<hsize_t, 3>{4, 5, 6};  // not a divisor of the dims: partial chunks
                options.gzip = 6;
            }
            options.spacing = std::array<double, 3>{0.5, 1.25, 2.0};
            const fs::path file = dir / "v.h5";
            writeHdf5(file, "/scans/ct", volume, options);

            const VolumeHeader header = readVolumeHeader(file, VolumeFormat::Auto, std::nullopt, "/scans/ct");
            CHECK(header.dims == dims);
            CHECK(header.type == type);
            CHECK(header.spacing == std::array<double, 3>{0.5, 1.25, 2.0});
            const Volume read = readVolume(file, VolumeFormat::Hdf5, std::nullopt, "/scans/ct");
            CHECK(read.dims == dims);
            CHECK(read.sourceType == type);
            CHECK(read.values == volume.values);
            const std::vector<Volume> regions = readVolumeRegions(file, VolumeFormat::Auto, std::nullopt, boxes, "/scans/ct");
            for (std::size_t b = 0; b < boxes.size(); ++b) {
                CHECK(regions[b].dims == boxes[b].dims());
                CHECK(regions[b].values == cut(volume, boxes[b]));
            }
            // ertvr info's summary, counted slab by slab, is the one of the whole volume.
            const VolumeSummary counted = summarizeVolumeFile(file, VolumeFormat::Auto, std::nullopt, "/scans/ct");
            const VolumeSummary whole = summarizeVolume(read);
            CHECK(counted.min == whole.min);
            CHECK(counted.max == whole.max);
            CHECK(counted.mean == whole.mean);
            CHECK(counted.histogram == whole.histogram);
        }
}

TEST_CASE("HDF5: element_size_um is z y x, float64 reads as float32, the scene's spacing overrides", "[volume][hdf5]") {
    TempDir dir;
    const Volume volume = patternVolume({6, 5, 4}, VoxelType::Float32);
    Hdf5WriteOptions options;
    options.fileType = H5T_IEEE_F64LE;
    options.spacing = std::array<double, 3>{0.25, 0.5, 3.0};
    options.umOrder = true;
    writeHdf5(dir / "v.hdf5", "/v", volume, options);
    const VolumeHeader header = readVolumeHeader(dir / "v.hdf5", VolumeFormat::Auto, std::nullopt, "/v");
    CHECK(header.spacing == std::array<double, 3>{0.25, 0.5, 3.0});
    CHECK(header.type == VoxelType::Float32);
    CHECK(readVolume(dir / "v.hdf5", VolumeFormat::Auto, std::nullopt, "/v").values == volume.values);

    // Through a scene, as the renderers read it.
    std::ofstream(dir / "s.json") << R"({"volume": {"file": "v.hdf5", "dataset": "/v", "spacing": [1, 2, 3]},
        "transfer_function": {"points": [{"value": 0, "color": [1, 1, 1], "opacity": 0.5}]},
        "camera": {"orbit": {"azimuth": 0}}})";
    const Scene scene = loadScene(dir / "s.json");
    CHECK(scene.volume.format == VolumeFormat::Hdf5);
    CHECK(describeVolume(scene.volume).spacing == std::array<double, 3>{1, 2, 3});
    const VoxelBox box{{1, 1, 1}, {5, 4, 3}};
    CHECK(loadVolumeRegions(scene.volume, {box}).front().values == cut(volume, box));
}

TEST_CASE("an HDF5 hyperslab read touches only the chunks of its box", "[volume][hdf5]") {
    // Every chunk outside the box is overwritten with bytes that are no deflate stream: a read that
    // touched one would fail (HDF5's deflate filter refuses it) or give other values.
    TempDir dir;
    const fs::path file = dir / "chunks.h5";
    const Volume volume = patternVolume({32, 24, 16}, VoxelType::UInt8);
    Hdf5WriteOptions options;
    options.chunk = std::array<hsize_t, 3>{8, 8, 8};  // (z, y, x): 2 x 3 x 4 chunks
    options.gzip = 4;
    writeHdf5(file, "/v", volume, options);
    const VoxelBox box{{8, 8, 0}, {24, 16, 8}};  // chunks x 1..2, y 1, z 0

    struct Chunk {
        std::array<hsize_t, 3> offset;  // first voxel, (z, y, x)
        haddr_t address;
        hsize_t size;
    };
    std::vector<Chunk> chunks;
    {
        const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
        const hid_t d = H5Dopen2(f, "/v", H5P_DEFAULT);
        const hid_t space = H5Dget_space(d);
        hsize_t n = 0;
        REQUIRE(H5Dget_num_chunks(d, space, &n) >= 0);
        for (hsize_t c = 0; c < n; ++c) {
            Chunk chunk{};
            unsigned mask = 0;
            REQUIRE(H5Dget_chunk_info(d, space, c, chunk.offset.data(), &mask, &chunk.address, &chunk.size) >= 0);
            chunks.push_back(chunk);
        }
        H5Sclose(space);
        H5Dclose(d);
        H5Fclose(f);
    }
    REQUIRE(chunks.size() == 24);
    const auto inBox = [&](const Chunk& c) {
        return static_cast<int>(c.offset[2]) < box.hi[0] && static_cast<int>(c.offset[2]) + 8 > box.lo[0] &&
               static_cast<int>(c.offset[1]) < box.hi[1] && static_cast<int>(c.offset[1]) + 8 > box.lo[1] &&
               static_cast<int>(c.offset[0]) < box.hi[2] && static_cast<int>(c.offset[0]) + 8 > box.lo[2];
    };
    int damaged = 0;
    {
        std::fstream bytes(file, std::ios::in | std::ios::out | std::ios::binary);
        for (const Chunk& c : chunks) {
            if (inBox(c)) continue;
            bytes.seekp(static_cast<std::streamoff>(c.address));
            const std::string garbage(c.size, '\xa5');
            bytes.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
            ++damaged;
        }
    }
    REQUIRE(damaged == 22);

    CHECK(readVolumeRegions(file, VolumeFormat::Auto, std::nullopt, {box}, "/v").front().values == cut(volume, box));
    // The damage is real: one voxel more in x reaches a damaged chunk, and the whole dataset cannot be read.
    const VoxelBox wider{{7, 8, 0}, {24, 16, 8}};
    CHECK_THROWS_WITH(readVolumeRegions(file, VolumeFormat::Auto, std::nullopt, {wider}, "/v"),
                      Contains("chunks.h5: dataset /v: reading [7,24)x[8,16)x[0,8) failed"));
    CHECK_THROWS_AS(readVolume(file, VolumeFormat::Auto, std::nullopt, "/v"), VolumeError);
}

TEST_CASE("bad HDF5 files are refused with the file, the dataset and what is wrong", "[volume][hdf5]") {
    TempDir dir;
    const Volume volume = patternVolume({8, 6, 4}, VoxelType::UInt8);
    const fs::path good = dir / "good.h5";
    writeHdf5(good, "/group/v", volume);
    const auto header = [](const fs::path& f, const std::string& dataset) {
        return readVolumeHeader(f, VolumeFormat::Auto, std::nullopt, dataset);
    };

    CHECK_THROWS_WITH(header(good, "/group/w"),
                      Contains("good.h5: dataset /group/w: no such dataset in the file (datasets: /group/v)"));
    CHECK_THROWS_WITH(header(good, "/nowhere/v"), Contains("dataset /nowhere/v: no such dataset"));
    CHECK_THROWS_WITH(header(good, "/group"), Contains("dataset /group: no such dataset"));
    CHECK_THROWS_WITH(header(good, ""), Contains("good.h5: dataset: an HDF5 volume needs the path of its dataset"));
    CHECK_THROWS_WITH(header(dir / "absent.h5", "/v"), Contains("absent.h5: cannot open: No such file"));

    Hdf5WriteOptions int32;
    int32.fileType = H5T_STD_I32LE;
    writeHdf5(dir / "int32.h5", "/v", volume, int32);
    CHECK_THROWS_WITH(header(dir / "int32.h5", "/v"), Contains("int32.h5: dataset /v: unsupported type: int32"));

    writeHdf5(dir / "flat.h5", "/v", {6, 8}, std::vector<float>(48, 1.0f));
    CHECK_THROWS_WITH(header(dir / "flat.h5", "/v"), Contains("flat.h5: dataset /v: rank 2; expected a 3-D dataset"));

    std::ofstream(dir / "text.h5") << "not an HDF5 file at all\n";
    CHECK_THROWS_WITH(header(dir / "text.h5", "/v"), Contains("text.h5: format: not an HDF5 file"));

    // Cut in half: HDF5 sees that the file ends before its data.
    Hdf5WriteOptions contiguous;
    contiguous.fileType = H5T_IEEE_F32LE;
    writeHdf5(dir / "cut.h5", "/v", patternVolume({32, 32, 32}, VoxelType::Float32), contiguous);
    fs::resize_file(dir / "cut.h5", fs::file_size(dir / "cut.h5") / 2);
    CHECK_THROWS_WITH(header(dir / "cut.h5", "/v"), Contains("cut.h5: open: HDF5 cannot open it: truncated file"));

    // NaN voxels are refused as in every other format.
    Volume nan = volume;
    nan.values[5] = std::nanf("");
    Hdf5WriteOptions floats;
    floats.fileType = H5T_IEEE_F32LE;
    writeHdf5(dir / "nan.h5", "/v", nan, floats);
    CHECK_THROWS_WITH(readVolume(dir / "nan.h5", VolumeFormat::Auto, std::nullopt, "/v"),
                      Contains("nan.h5: data: voxel (5, 0, 0) is NaN"));
}

TEST_CASE("a scene names the HDF5 dataset: required for HDF5, refused for other formats", "[volume][hdf5][scene]") {
    const nlohmann::json transfer = {{"points", {{{"value", 0}, {"color", {1, 1, 1}}, {"opacity", 0.5}}}}};
    const auto parse = [&](const nlohmann::json& volume) {
        return parseScene({{"volume", volume}, {"transfer_function", transfer}, {"camera", {{"orbit", {{"azimuth", 0}}}}}},
                          "/data", "s.json");
    };
    CHECK(parse({{"file", "v.h5"}, {"dataset", "/a/b"}}).volume.dataset == "/a/b");
    CHECK(parse({{"file", "v.data"}, {"format", "hdf5"}, {"dataset", "/a"}}).volume.format == VolumeFormat::Hdf5);
    CHECK_THROWS_WITH(parse({{"file", "v.h5"}}), Contains("s.json: volume: missing required key 'dataset'"));
    CHECK_THROWS_WITH(parse({{"file", "v.nrrd"}, {"dataset", "/a"}}),
                      Contains("volume.dataset: only allowed with \"format\": \"hdf5\""));
    CHECK_THROWS_WITH(parse({{"file", "v.h5"}, {"dataset", ""}}), Contains("volume.dataset: expected a non-empty dataset path"));
    CHECK_THROWS_WITH(parse({{"generator", "sphere"}, {"dataset", "/a"}}), Contains("dataset"));
}
