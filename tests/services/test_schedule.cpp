// The renderers' schedules (--schedule paper|ready) through real processes: with ready the image still
// equals the sequential one over the whole configuration grid and renders no fewer samples than the
// sequential renderer; with one renderer slowed down (ERTVR_TEST_DELAY_MS), ready renders no more
// samples than paper, and with a short bounded wait the others are not held up by the slow one.
#include "distributed_fixtures.hpp"

using namespace ertvr;
using namespace ertvr::test;

namespace {

std::uint64_t renderersSum(const nlohmann::json& frame, const char* key) {
    std::uint64_t sum = 0;
    for (const auto& r : frame.at("renderers")) sum += r.at(key).get<std::uint64_t>();
    return sum;
}

}  // namespace

TEST_CASE("schedule ready: the image equals the sequential one over the whole grid, N >= N_s", "[distributed][schedule]") {
    for (const Config& k : kGrid) {
        INFO(describe(k));
        const fs::path dir = distTempDir();
        std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
        const double bound = 0.01 * (k.shading ? 1.2 : 1.0) + 1e-5;  // as in test_distributed.cpp
        const Run seqOn = runSequential(dir / "on.json");
        const Run ready = runDistributed(dir, dir / "on.json", k, "global", "--schedule ready");
        CHECK(maxDifference(ready.image, seqOn.image) <= bound);
        CHECK(static_cast<double>(ready.samples) >= 0.999 * static_cast<double>(seqOn.samples));
        // Every on-screen block is counted once, exact or stale, rendered or culled.
        CHECK(ready.frame.at("blocks_exact").get<std::uint64_t>() + ready.frame.at("blocks_stale").get<std::uint64_t>() ==
              renderersSum(ready.frame, "blocks_rendered") + renderersSum(ready.frame, "blocks_culled"));
        CHECK(ready.frame.at("staleness_mean").get<double>() >= -1e-6);
        fs::remove_all(dir);
    }
}

TEST_CASE("a slow renderer: ready renders no more samples than paper and waits only for exact transparency",
          "[distributed][schedule]") {
    // Renderer 1 sleeps 30 ms before each block: with paper the others fetch transparency that misses
    // its blocks; with ready (a wait longer than the slow renderer takes) every block waits until exact.
    const std::string slow = "ERTVR_TEST_DELAY_MS=1:30";
    for (double azimuth : {30.0, 160.0, 250.0}) {
        const Config k{3, 2, "4x4x4", "8x8", azimuth, 20, false, false, R"({"generator": "hydrogen", "size": 48, "extent": 20})"};
        INFO(describe(k));
        const fs::path dir = distTempDir();
        std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
        const Run seqOn = runSequential(dir / "on.json");
        const Run paper = runDistributed(dir, dir / "on.json", k, "global", "--schedule paper", slow);
        const Run ready = runDistributed(dir, dir / "on.json", k, "global", "--schedule ready --ready-wait 20000", slow);
        CHECK(ready.samples <= paper.samples);
        CHECK(ready.frame.at("blocks_stale").get<std::uint64_t>() == 0);
        CHECK(ready.frame.at("staleness_mean").get<double>() == Approx(0.0).margin(1e-6));
        CHECK(static_cast<double>(ready.samples) >= 0.999 * static_cast<double>(seqOn.samples));
        const double bound = 0.01 + 1e-5;
        CHECK(maxDifference(ready.image, seqOn.image) <= bound);
        CHECK(maxDifference(paper.image, seqOn.image) <= bound);
        fs::remove_all(dir);
    }
}

TEST_CASE("a slow renderer does not hold the others beyond the bounded wait", "[distributed][schedule]") {
    // Renderer 1 sleeps 200 ms before each block it renders. With --ready-wait 20 a renderer waits at
    // most 20 ms per block for exact transparency before it renders with what it gets, so the others
    // finish long before the slow one, and the frame takes the slow renderer's own time plus slack.
    constexpr int delayMs = 200, waitMs = 20;
    const Config k{3, 2, "4x4x4", "8x8", 30, 20, false, false, R"({"generator": "hydrogen", "size": 48, "extent": 20})"};
    const fs::path dir = distTempDir();
    std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
    const Run ready = runDistributed(dir, dir / "on.json", k, "global", "--schedule ready --ready-wait " + std::to_string(waitMs),
                                     "ERTVR_TEST_DELAY_MS=1:" + std::to_string(delayMs));
    double slowMs = 0;
    std::uint64_t slowBlocks = 0;
    for (const auto& r : ready.frame.at("renderers"))
        if (r.at("rank").get<int>() == 1) {
            slowMs = r.at("render_ms").get<double>();
            slowBlocks = r.at("blocks_rendered").get<std::uint64_t>();
        }
    REQUIRE(slowBlocks >= 3);
    CHECK(slowMs >= static_cast<double>(slowBlocks * delayMs));  // the hook did sleep
    const double slackMs = 2000;
    CHECK(ready.frame.at("wall_ms").get<double>() <= static_cast<double>(slowBlocks * delayMs) + slackMs);
    for (const auto& r : ready.frame.at("renderers")) {
        if (r.at("rank").get<int>() == 1) continue;
        INFO("renderer " << r.at("rank").get<int>());
        const auto blocks = r.at("blocks_rendered").get<std::uint64_t>() + r.at("blocks_culled").get<std::uint64_t>();
        CHECK(r.at("render_ms").get<double>() <= static_cast<double>(blocks * waitMs) + slackMs);
        CHECK(r.at("render_ms").get<double>() < slowMs);
    }
    fs::remove_all(dir);
}
