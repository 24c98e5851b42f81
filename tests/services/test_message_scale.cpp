// Frames whose message count per pair of processes is far past ZeroMQ's high-water mark (1000): real
// processes over TCP must lose nothing (the image equals the sequential one, every count adds up),
// and `ertvr simulate` must send exactly the messages the real run sends.
#include "transport.hpp"

#include "distributed_fixtures.hpp"

#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>

using namespace ertvr;
using namespace ertvr::test;
namespace fs = std::filesystem;

namespace {

// The distributed tests' scene at `width` x `height`.
fs::path writeScene(const fs::path& dir, const Config& k, int width, int height, double threshold) {
    nlohmann::json scene = sceneJson(k, threshold);
    scene["image"] = {{"width", width}, {"height", height}};
    const fs::path path = dir / ("scene-" + std::to_string(threshold) + ".json");
    std::ofstream(path) << scene.dump();
    return path;
}

nlohmann::json readJson(const fs::path& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
}

// Messages by type (not bytes: a subimage's size depends on what was rendered, which the paper
// schedule's transparency-as-it-stands makes depend on timing), heartbeats left out (the real
// launcher sends one a second, the simulated one none).
nlohmann::json messageCounts(const nlohmann::json& traffic) {
    nlohmann::json counts = nlohmann::json::object();
    for (const auto& [type, entry] : traffic.items())
        if (type != "heartbeat") counts[type] = entry.at("messages");
    return counts;
}

}  // namespace

TEST_CASE("s = 64x64 and 128x128 on 512x512: no tile, reply or subimage is lost", "[distributed][scale]") {
    for (const char* tiles : {"64x64", "128x128"}) {
        const Config k{3, 2, "4x4x4", tiles, 30, 20, false, false, kHydrogen};
        INFO(describe(k));
        const fs::path dir = distTempDir();
        const fs::path off = writeScene(dir, k, 512, 512, 1.0), on = writeScene(dir, k, 512, 512, 0.99);
        const Run seqOff = runSequential(off);
        const Run none = runDistributed(dir, off, k, "none");
        CHECK(maxDifference(none.image, seqOff.image) <= 1e-4);
        CHECK(none.samples == seqOff.samples);
        const Run seqOn = runSequential(on);
        const Run global = runDistributed(dir, on, k, "global");
        CHECK(maxDifference(global.image, seqOn.image) <= 0.01 + 1e-5);
        CHECK(static_cast<double>(global.samples) >= 0.999 * static_cast<double>(seqOn.samples));
        fs::remove_all(dir);
    }
}

TEST_CASE("v = 16x16x16 with r = 8 and c = 4 renders the sequential image", "[distributed][scale]") {
    const Config k{8, 4, "16x16x16", "32x32", 200, -40, true, true, R"({"generator": "hydrogen", "size": 64})"};
    const fs::path dir = distTempDir();
    const fs::path on = writeScene(dir, k, 256, 256, 0.99);
    const Run seqOn = runSequential(on);
    const Run global = runDistributed(dir, on, k, "global");
    CHECK(maxDifference(global.image, seqOn.image) <= 0.01 * 1.2 + 1e-5);
    CHECK(global.frame.at("renderers").size() == 8);
    CHECK(global.frame.at("compositors").size() == 4);
    fs::remove_all(dir);
}

TEST_CASE("over 13 times the high-water mark per pair: every message arrives, as many as the simulation sends",
          "[distributed][scale][simulation]") {
    // Paper schedule: one request and one subimage per block and compositor, fixed by the geometry,
    // so the real and the simulated run must send the same messages, not just about as many (their
    // samples may differ: each reply is the transparency as it stands when asked). 24^3 blocks of 2
    // voxels make 6,912 blocks a renderer, over 13 times the mark in requests and subimages alone.
    // Noise leaves next to no empty space, so nearly every block projects over its whole footprint.
    const Config k{2, 1, "24x24x24", "128x128", 30, 20, false, false, R"({"generator": "noise", "size": 48, "feature": 6})", 2};
    const fs::path dir = distTempDir();
    const fs::path on = writeScene(dir, k, 256, 256, 0.99);
    const Run seqOn = runSequential(on);
    // 13,824 blocks make a long frame: at 512x512 under ASan on a 2-core Xeon it took over 30 s.
    const Run real = runDistributed(dir, on, k, "global", "--schedule paper", "", 300);
    CHECK(maxDifference(real.image, seqOn.image) <= 0.01 + 1e-5);

    const std::string simulate = kErtvr + " simulate " + on.string() +
                                 " --renderers 2 --compositors 1 --blocks 24x24x24 --tiles 128x128 --schedule paper" +
                                 " --cost 1,0,1 --no-reference --out " + (dir / "sim.exr").string() + " --stats " +
                                 (dir / "sim.json").string() + " > " + (dir / "sim.txt").string() + " 2>&1";
    REQUIRE(std::system(simulate.c_str()) == 0);
    const nlohmann::json sim = readJson(dir / "sim.json").at("frames")[0];
    CHECK(maxDifference(readImage(dir / "sim.exr"), seqOn.image) <= 0.01 + 1e-5);

    // One compositor: each renderer's messages all go to it, and it sends every tile to the launcher.
    const auto byRank = [](const nlohmann::json& list, std::size_t rank) {
        for (const auto& e : list)
            if (e.at("rank").get<std::size_t>() == rank) return e;
        FAIL("no rank " << rank);
        return nlohmann::json();
    };
    for (std::size_t rank = 0; rank < 2; ++rank) {
        const nlohmann::json r = byRank(real.frame.at("renderers"), rank), s = byRank(sim.at("renderers"), rank);
        INFO("renderer " << rank);
        CHECK(r.at("messages_sent").get<int>() >= 13 * service::kDealerHighWaterMark);
        CHECK(messageCounts(r.at("sent")) == messageCounts(s.at("sent")));
        CHECK(r.at("transparency_requests") == s.at("transparency_requests"));
    }
    const nlohmann::json rc = byRank(real.frame.at("compositors"), 0), sc = byRank(sim.at("compositors"), 0);
    CHECK(messageCounts(rc.at("received")) == messageCounts(sc.at("received")));
    CHECK(rc.at("transparency_requests_served") == sc.at("transparency_requests_served"));
    CHECK(rc.at("subimages_composited") == sc.at("subimages_composited"));
    // Over 13 times the mark in the frame, but never the mark at once: on the paper schedule a renderer
    // waits for a block's replies before it renders the block, so no DEALER's send waits there (the
    // wait itself: test_simulate_cli), and since the compositor batches its tiles no queue between one
    // pair reaches it either (16,385 tile results to the launcher did before).
    CHECK(sim.at("simulation").at("hwm_waits").get<int>() == 0);
    CHECK(sim.at("simulation").at("peer_queue_max").get<int>() < service::kDealerHighWaterMark);
    fs::remove_all(dir);
}
