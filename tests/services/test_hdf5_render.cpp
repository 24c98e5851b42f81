// An HDF5 volume (chunked, gzip-compressed, written here through the HDF5 library) renders the same
// image as the same voxels in a raw file, sequentially and distributed, with renderers reading their
// own hyperslabs or the launcher shipping them.
#include "distributed_fixtures.hpp"

#include "../common/hdf5_fixtures.hpp"

#include "volume_generators.hpp"

#include <cmath>
#include <fstream>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// uint8 voxels with structure at several scales: smooth noise, quantised.
Volume byteVolume() {
    GeneratorSpec noise;
    noise.kind = GeneratorKind::Noise;
    noise.dims = {30, 26, 22};
    noise.feature = 5;
    noise.seed = 7;
    Volume v = generateVolume(noise);
    for (float& x : v.values) x = std::round(x * 255.0f);
    v.sourceType = VoxelType::UInt8;
    return v;
}

// The distributed tests' scene on a volume file, the transfer function's values on the uint8 scale.
nlohmann::json fileScene(Config k, double threshold, const nlohmann::json& volume) {
    k.volume = volume.dump();
    nlohmann::json scene = sceneJson(k, threshold);
    for (auto& point : scene["transfer_function"]["points"]) point["value"] = point["value"].get<double>() * 255.0;
    return scene;
}

}  // namespace

TEST_CASE("an HDF5 volume renders as the same voxels in raw, sequential and distributed", "[distributed][hdf5]") {
    const fs::path dir = distTempDir();
    const Volume volume = byteVolume();
    Hdf5WriteOptions options;
    options.chunk = std::array<hsize_t, 3>{7, 9, 8};  // (z, y, x), cut across the blocks
    options.gzip = 6;
    options.spacing = std::array<double, 3>{1.0, 1.2, 1.5};
    writeHdf5(dir / "v.h5", "/simulation/density", volume, options);
    {
        // uint8 on disk: values 0..255, which a (signed) char cannot hold.
        std::vector<unsigned char> bytes(volume.values.begin(), volume.values.end());
        std::ofstream(dir / "v.raw", std::ios::binary)
            .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    }
    const nlohmann::json raw = {{"file", "v.raw"},
                                {"raw", {{"dims", {30, 26, 22}}, {"type", "uint8"}}},
                                {"spacing", {1.0, 1.2, 1.5}}};
    const nlohmann::json hdf5 = {{"file", "v.h5"}, {"dataset", "/simulation/density"}};

    for (const Config& k : {Config{3, 2, "4x3x3", "5x4", 30, 20, false, false, hdf5.dump()},
                            Config{2, 1, "3x3x2", "4x4", 200, -40, true, true, hdf5.dump()}}) {
        INFO(describe(k));
        std::ofstream(dir / "raw.json") << fileScene(k, 1.0, raw).dump();
        std::ofstream(dir / "h5.json") << fileScene(k, 1.0, hdf5).dump();
        const Run fromRaw = runSequential(dir / "raw.json");
        const Run fromHdf5 = runSequential(dir / "h5.json");
        CHECK(maxDifference(fromHdf5.image, fromRaw.image) == 0.0);
        CHECK(fromHdf5.samples == fromRaw.samples);
        CHECK(fromHdf5.samples > 0);

        // Without ERT the distributed image equals the sequential one to rounding, sample for sample.
        const Run read = runDistributed(dir, dir / "h5.json", k, "none");
        CHECK(maxDifference(read.image, fromHdf5.image) <= 1e-4);
        CHECK(read.samples == fromHdf5.samples);
        const Run shipped = runDistributed(dir, dir / "h5.json", k, "none", "--ship-blocks");
        CHECK(maxDifference(shipped.image, fromHdf5.image) <= 1e-4);
        CHECK(shipped.samples == fromHdf5.samples);

        // With ERT the bound of the distributed tests: the remaining transparency times the brightest sample.
        std::ofstream(dir / "h5-on.json") << fileScene(k, 0.99, hdf5).dump();
        const Run seqOn = runSequential(dir / "h5-on.json");
        const Run global = runDistributed(dir, dir / "h5-on.json", k, "global");
        CHECK(maxDifference(global.image, seqOn.image) <= 0.01 * (k.shading ? 1.2 : 1.0) + 1e-5);
    }
    fs::remove_all(dir);
}

TEST_CASE("a setup reports every block as it arrives, read or shipped, from HDF5 and from a gzip NRRD stream",
          "[distributed][hdf5][ship]") {
    const fs::path dir = distTempDir();
    const Volume volume = byteVolume();
    Hdf5WriteOptions options;
    options.chunk = std::array<hsize_t, 3>{7, 9, 8};
    options.gzip = 6;
    writeHdf5(dir / "v.h5", "/density", volume, options);
    // Streamed once, slice by slice: the boxes are handed on as the stream passes their last slice.
    writeNrrd(volume, dir / "v.nrrd", NrrdWriteOptions{VoxelType::UInt8, true, false});
    const Config k{3, 2, "4x3x3", "5x4", 30, 20, false, false, ""};
    const int blocks = 4 * 3 * 3;
    for (const nlohmann::json& source : {nlohmann::json{{"file", "v.h5"}, {"dataset", "/density"}},
                                         nlohmann::json{{"file", "v.nrrd"}}}) {
        std::ofstream(dir / "s.json") << fileScene(k, 1.0, source).dump();
        const Run sequential = runSequential(dir / "s.json");
        for (const std::string ship : {"", "--ship-blocks"}) {
            INFO(source.dump() << " " << ship);
            const Run run = runDistributed(dir, dir / "s.json", k, "none", ship);
            CHECK(maxDifference(run.image, sequential.image) <= 1e-4);
            CHECK(run.samples == sequential.samples);
            std::ifstream in(dir / "d-none.json");
            const auto stats = nlohmann::json::parse(in);
            const auto& cluster = stats.at("cluster");
            // The last line the launcher gave: every renderer's every block a brick.
            const auto& progress = cluster.at("progress");
            REQUIRE(!progress.empty());
            CHECK(progress.back().at("ready") == blocks);
            CHECK(progress.back().at("total") == blocks);
            std::uint64_t loaded = 0;
            for (const auto& r : cluster.at("ready"))
                if (r.at("role") == "renderer") loaded += r.at("blocks_loaded").get<std::uint64_t>();
            CHECK(loaded == static_cast<std::uint64_t>(blocks));
            // At most one line a second besides the last, however many blocks arrive.
            CHECK(progress.size() <= static_cast<std::size_t>(stats.at("setup_ms").get<double>() / 1000.0) + 2);
        }
    }
    fs::remove_all(dir);
}
