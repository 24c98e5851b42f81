// `ertvr render` as a user runs it: a real process writing real files, checked against the
// renderer run in this process.
#include "image_reader.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include "../common/test_support.hpp"

#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

using namespace ertvr;
namespace fs = std::filesystem;

namespace {

fs::path tempDir() { return test::tempDir("ertvr-cli-"); }

int runErtvr(const std::string& args) {
    const std::string command = std::string(ERTVR_BINARY_DIR) + "/bin/ertvr " + args + " > /dev/null";
    return std::system(command.c_str());
}

const std::string kSlab = std::string(ERTVR_SOURCE_DIR) + "/deploy/scenes/slab.json";

}  // namespace

TEST_CASE("ertvr render writes the image the renderer computes, and the stats that go with it", "[cli]") {
    const fs::path dir = tempDir();
    REQUIRE(runErtvr("render " + kSlab + " --sequential --out " + (dir / "slab.exr").string() + " --stats " +
                     (dir / "slab.json").string() + " --threads 2") == 0);

    const Scene scene = loadScene(kSlab);
    SequentialRenderer renderer(scene, loadVolume(scene.volume), 1);
    const FrameResult expected = renderer.render(0);
    const Image written = readImage(dir / "slab.exr");
    REQUIRE(written.width == expected.image.width);
    REQUIRE(written.height == expected.image.height);
    for (std::size_t i = 0; i < written.rgba.size(); ++i) REQUIRE(written.rgba[i] == expected.image.rgba[i]);

    std::ifstream in(dir / "slab.json");
    const auto stats = nlohmann::json::parse(in);
    CHECK(stats.at("method") == "sequential");
    CHECK(stats.at("frames").size() == 1);
    CHECK(stats.at("frames")[0].at("samples").get<std::uint64_t>() == expected.counters.samples);
    CHECK(stats.at("frames")[0].at("gradient_evaluations").get<std::uint64_t>() == 0);
    CHECK(stats.at("scene") == scene.echo);
    fs::remove_all(dir);
}

TEST_CASE("several views write <stem>_<NN><ext>, and --views keeps the first K", "[cli]") {
    const fs::path dir = tempDir();
    std::ifstream in(kSlab);
    nlohmann::json scene = nlohmann::json::parse(in);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", 5}};
    std::ofstream(dir / "ring.json") << scene.dump();
    REQUIRE(runErtvr("render " + (dir / "ring.json").string() + " --views 3 --out " + (dir / "view.png").string()) == 0);
    CHECK(fs::exists(dir / "view_00.png"));
    CHECK(fs::exists(dir / "view_02.png"));
    CHECK_FALSE(fs::exists(dir / "view_03.png"));
    CHECK_FALSE(fs::exists(dir / "view.png"));
    std::ifstream statsIn(dir / "view.stats.json");
    CHECK(nlohmann::json::parse(statsIn).at("frames").size() == 3);
    fs::remove_all(dir);
}
