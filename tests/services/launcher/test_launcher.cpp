// The launcher in process, over the simulation's transport: a frame's typed report (every service's
// finish, the counters summed, the image), its JSON as the stats files carry it, and the cluster
// sources (a cluster file and its errors).
#include "cluster.hpp"
#include "frame_report.hpp"
#include "launcher.hpp"
#include "sequential_renderer.hpp"
#include "simulated_cluster.hpp"
#include "virtual_network.hpp"
#include "volume_source.hpp"

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

using namespace ertvr;
using Catch::Contains;

namespace {

// Renders view 0 of `scene` on r simulated renderers and c compositors with the block-cyclic method,
// ERT off.
launcher::Frame simulatedFrame(const Scene& scene, int r, int c) {
    sim::VirtualNetwork network(sim::NetworkModel{}, sim::CostModel{});
    sim::SimulatedCluster cluster(network, r, c, service::LogLevel::Warn);
    service::Logger log("test-launcher", service::LogLevel::Warn);
    launcher::Options options;
    options.blocks = {2, 2, 2};
    options.tiles = {4, 4};
    options.frame.ert = proto::ErtMode::None;  // so the image is the sequential one without ERT, to rounding
    launcher::Frame frame;
    {
        launcher::Launcher pipeline(scene, launcher::simulatedEndpoints(cluster), options, log, cluster.launcherTransport());
        frame = pipeline.render(0);
    }  // the launcher shuts the services down
    cluster.finish();
    REQUIRE(cluster.failures().empty());
    return frame;
}

}  // namespace

TEST_CASE("a simulated frame's report holds every service's finish and the summed counters", "[launcher]") {
    const Scene scene = loadScene(std::filesystem::path(ERTVR_SOURCE_DIR) / "deploy/scenes/slab.json");
    const launcher::Frame frame = simulatedFrame(scene, 3, 2);
    const launcher::FrameReport& report = frame.report;
    CHECK(report.renderers.size() == 3);
    CHECK(report.compositors.size() == 2);
    REQUIRE(report.view == 0);
    std::uint64_t samples = 0;
    for (const proto::RendererFinish& f : report.renderers) samples += f.counters.samples;
    CHECK(report.counters.samples == samples);
    CHECK(frame.samples == samples);
    CHECK(frame.wallMs == report.wallMs);
    CHECK(report.recoveries.empty());
    CHECK_FALSE(report.rejoined);
    CHECK_FALSE(report.nextSplits);  // block-cyclic: no split planes

    // The sequential renderer's frame without ERT, to rounding.
    Scene reference = scene;
    reference.render.ertThreshold = 1.0;
    const SequentialRenderer sequential(reference, loadVolume(reference.volume), 1);
    CHECK(maxDifference(frame.image, sequential.render(0).image) < 1e-4);

    const nlohmann::json json = launcher::toJson(report);
    CHECK(json["samples"] == samples);
    CHECK(json["view"] == 0);
    CHECK(json["renderers"].size() == 3);
    CHECK(json["compositors"].size() == 2);
    CHECK(json["blocks_culled"] == report.blocksCulled());
    CHECK(json["blocks_exact"].get<std::uint64_t>() + json["blocks_stale"].get<std::uint64_t>() <= 8);
    CHECK_FALSE(json.contains("recoveries"));
    CHECK_FALSE(json.contains("next_splits"));
    for (const char* key : {"rank", "render_ms", "blocks_rendered", "cpu_ms", "sent", "idle_ms"})
        CHECK(json["renderers"][0].contains(key));
}

TEST_CASE("a report's recoveries and rejoins go into its JSON, nested as they happened", "[launcher]") {
    launcher::FrameReport report;
    report.recoveries.push_back({"renderer", 1, "tcp://a:1", 4, 2, {{"compositor", 0, "tcp://b:2", 8, 1, {}, 0, 3.5, {}}}, 5, 12.5, 40.0});
    report.wallMsIncludingRecoveries = 99;
    report.rejoined = launcher::Rejoin{{{"renderer", 1, "tcp://a:1"}}, {{0, 0}, {1, 4}}, 7.5};
    report.nextSplits = std::vector<int>{3, 5};
    const nlohmann::json json = launcher::toJson(report);
    const nlohmann::json& r = json["recoveries"][0];
    CHECK(r["lost"] == "renderer");
    CHECK(r["detected_after_ms"] == 40.0);
    CHECK(r["also_lost"][0]["lost"] == "compositor");
    CHECK_FALSE(r["also_lost"][0].contains("detected_after_ms"));
    CHECK(json["wall_ms_including_recoveries"] == 99);
    CHECK(json["rejoined"]["blocks_loaded"]["1"] == 4);
    CHECK(json["rejoined"]["services"][0]["endpoint"] == "tcp://a:1");
    CHECK(json["next_splits"] == std::vector<int>{3, 5});
    CHECK(json["staleness_mean"] == 0.0);  // no reply measured
}

TEST_CASE("a cluster file names its endpoints, and a bad one is refused naming the file", "[launcher]") {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ertvr-test-launcher";
    std::filesystem::create_directories(dir);
    const auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream(dir / name) << text;
        return (dir / name).string();
    };
    const launcher::ClusterEndpoints e = launcher::readClusterFile(
        write("ok.json", R"({"renderers": ["tcp://r:1", "tcp://r:2"], "compositors": ["tcp://c:1"], "description": "x"})"));
    CHECK(e.renderers == std::vector<std::string>{"tcp://r:1", "tcp://r:2"});
    CHECK(e.compositors == std::vector<std::string>{"tcp://c:1"});
    const launcher::ClusterEndpoints local = launcher::readClusterFile(
        write("dns.json", R"({"renderers": ["dns://localhost:5555"], "compositors": ["tcp://c:1"]})"));
    CHECK_FALSE(local.renderers.empty());
    CHECK_THROWS_WITH(launcher::readClusterFile(write("empty.json", R"({"renderers": [], "compositors": ["tcp://c:1"]})")),
                      Contains("renderers: expected a non-empty array"));
    CHECK_THROWS_WITH(launcher::readClusterFile(write("extra.json", R"({"renderers": ["a"], "compositors": ["b"], "x": 1})")),
                      Contains("unknown key 'x'"));
    CHECK_THROWS_WITH(launcher::readClusterFile(write("port.json", R"({"renderers": ["dns://host"], "compositors": ["b"]})")),
                      Contains("expected dns://NAME:PORT"));
    std::filesystem::remove_all(dir);
}
