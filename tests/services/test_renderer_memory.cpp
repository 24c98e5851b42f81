// The renderers hold their share of the volume in the file's type: a uint8 volume costs each renderer
// about its share of bytes (plus the ghost layer), not four times it in floats while it sets up.
#include "distributed_fixtures.hpp"

#include "../common/hdf5_fixtures.hpp"

#include <fstream>

using namespace ertvr;
using namespace ertvr::test;

TEST_CASE("a renderer's peak RSS stays within 1.2 x its uint8 share + 64 MiB", "[distributed][hdf5][memory]") {
    const fs::path dir = distTempDir();
    // 512 x 512 x 256 uint8 (64 MiB): with r = 2 a share of 32 MiB, whose floats alone (128 MiB) would
    // pass the bound of 102.4 MiB.
    const std::vector<hsize_t> shape{256, 512, 512};
    std::vector<float> voxels(256 * 512 * 512);
    for (std::size_t n = 0; n < voxels.size(); ++n) voxels[n] = static_cast<float>((n % 509) * 61 % 251);
    Hdf5WriteOptions options;
    options.chunk = std::array<hsize_t, 3>{32, 64, 64};
    writeHdf5(dir / "big.h5", "/v", shape, voxels, options);
    voxels = {};
    const Config k{2, 1, "4x4x4", "4x4", 30, 20, false, false, R"({"file": "big.h5", "dataset": "/v"})"};
    nlohmann::json scene = sceneJson(k, 0.99);
    for (auto& point : scene["transfer_function"]["points"]) point["value"] = point["value"].get<double>() * 255.0;
    std::ofstream(dir / "s.json") << scene.dump();

    const Run run = runDistributed(dir, dir / "s.json", k, "global");
    std::ifstream in(dir / "d-global.json");
    const auto stats = nlohmann::json::parse(in);
    const double share = stats.at("cluster").at("volume_bytes").get<double>() / k.r;
    REQUIRE(share == 32.0 * 1048576);
    const double bound = 1.2 * share + 64.0 * 1048576;
    REQUIRE(run.frame.at("renderers").size() == 2);
    for (const auto& renderer : run.frame.at("renderers")) {
        const double rss = renderer.at("peak_rss_bytes").get<double>();
        INFO("renderer " << renderer.at("rank") << ": peak RSS " << rss / 1048576 << " MiB, bound " << bound / 1048576 << " MiB");
        CHECK(rss <= bound);
        CHECK(rss >= share);  // it holds its share: the measure sees the voxels
    }
    fs::remove_all(dir);
}
