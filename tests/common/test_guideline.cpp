// The guideline of the paper's section 4.2: the split of p into renderers and compositors, the stop
// rule of the v and s searches, the candidate grids, and the cost measurement.
#include "guideline.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

using namespace ertvr;

namespace {

long long product3(const std::array<int, 3>& v) { return static_cast<long long>(v[0]) * v[1] * v[2]; }
long long product2(const std::array<int, 2>& v) { return static_cast<long long>(v[0]) * v[1]; }

// Exactly one axis one higher, the others equal.
template <std::size_t N>
bool raisedByOne(const std::array<int, N>& before, const std::array<int, N>& after) {
    int raised = 0;
    for (std::size_t a = 0; a < N; ++a) {
        if (after[a] == before[a] + 1) ++raised;
        else if (after[a] != before[a]) return false;
    }
    return raised == 1;
}

}  // namespace

TEST_CASE("w1 = w2 gives r/c = 2n and every split sums to p", "[guideline]") {
    const GuidelineCosts equal{1e-8, 1e-8};
    for (double n : {1.0, 4.0, 64.0, 512.0}) {
        for (int p = 2; p <= 200; ++p) {
            const ProcessSplit s = splitProcesses(p, equal, n, n);
            CHECK(s.ratio == Approx(2 * n));
            CHECK(s.renderers + s.compositors == p);
            CHECK(s.renderers >= 1);
            CHECK(s.compositors >= 1);
        }
    }
    // n = 4: r/c = 8. p = 9 and 18 split exactly.
    CHECK(splitProcesses(9, equal, 4, 4).renderers == 8);
    CHECK(splitProcesses(18, equal, 4, 4).renderers == 16);
    CHECK(splitProcesses(18, equal, 4, 4).compositors == 2);
}

TEST_CASE("the real r* rounds to the neighbour whose slower side is faster", "[guideline]") {
    // r/c = 8, p = 12: r* = 10.67, yet r = 11 leaves one compositor with 11/8 of a renderer's work
    // (max(8/11, 1/1) = 1) while r = 10 gives max(8/10, 1/2) = 0.8.
    const ProcessSplit a = splitProcesses(12, {1e-8, 1e-8}, 4, 4);
    CHECK(a.renderers == 10);
    CHECK(a.compositors == 2);
    // r/c = 3 (w1 = 2 w2, n = 1), p = 6: r* = 4.5; r = 4 gives max(0.75, 0.5), r = 5 max(0.6, 1).
    const ProcessSplit b = splitProcesses(6, {2e-9, 1e-9}, 1, 1);
    CHECK(b.ratio == Approx(3));
    CHECK(b.renderers == 4);
    // A tie goes to more renderers: r/c = 1, p = 3 gives max(1, 0.5) for r = 1 and max(0.5, 1) for r = 2.
    CHECK(splitProcesses(3, {0, 1e-9}, 1, 1).renderers == 2);
}

TEST_CASE("small p, huge and tiny ratios", "[guideline]") {
    for (double ratioN : {1e-3, 1.0, 1e6}) {
        const ProcessSplit s = splitProcesses(2, {1e-8, 1e-8}, ratioN, ratioN);
        CHECK(s.renderers == 1);
        CHECK(s.compositors == 1);
    }
    // The paper's 512^3 volume on a 512^2 screen, w1 = w2: r/c = 1024, one compositor up to p = 1025.
    CHECK(splitProcesses(128, {1e-8, 1e-8}, 512, 512).compositors == 1);
    CHECK(splitProcesses(1025, {1e-8, 1e-8}, 512, 512).compositors == 1);
    // A tiny volume on a huge screen: compositing dominates, one renderer.
    const ProcessSplit tiny = splitProcesses(64, {1e-8, 1e-8}, 1, 1000);
    CHECK(tiny.ratio == Approx(2e-6));
    CHECK(tiny.renderers == 1);
    CHECK(tiny.compositors == 63);
}

TEST_CASE("a non-cubic volume and screen enter by their voxel and pixel counts", "[guideline]") {
    // 512 x 512 x 133 voxels on 512 x 512 pixels: voxels / pixels = 133.
    const double volumeN = std::cbrt(512.0 * 512.0 * 133.0), screenN = std::sqrt(512.0 * 512.0);
    CHECK(splitProcesses(4, {3e-9, 1e-9}, volumeN, screenN).ratio == Approx(4 * 133.0));
}

TEST_CASE("an effective r/c of 7 reproduces the splits of Table 2", "[guideline]") {
    // Table 2 (D1 skull) uses r = 3, 7, 14, 27, 55, 109 for p = 4 .. 128, so c/p is 1/8 to 1/6: an
    // effective r/c of about 6 to 7. Equation (1) with the paper's n = 512 gives r/c >= 512 whatever
    // w1 and w2 are, so the paper's measured granularity cannot have been per voxel of n^3; the
    // regime is reached here with w1 = 6 w2 and voxels = pixels (volumeN = 4, screenN = 8): r/c = 7.
    const GuidelineCosts costs{6e-9, 1e-9};
    const std::vector<std::pair<int, int>> expected{{4, 3}, {8, 7}, {16, 14}, {32, 28}, {64, 56}, {128, 112}};
    const std::vector<int> table2{3, 7, 14, 27, 55, 109};
    for (std::size_t i = 0; i < expected.size(); ++i) {
        const ProcessSplit s = splitProcesses(expected[i].first, costs, 4, 8);
        CHECK(s.ratio == Approx(7));
        CHECK(s.renderers == expected[i].second);
        CHECK(std::abs(s.renderers - table2[i]) <= 3);
    }
    // p = 16: r = 14, c = 2, as for D1 and D3.
    CHECK(splitProcesses(16, costs, 4, 8).compositors == 2);
}

TEST_CASE("fewer than two processes and bad costs are refused", "[guideline]") {
    for (int p : {1, 0, -3}) {
        try {
            splitProcesses(p, {1e-8, 1e-8}, 256, 512);
            FAIL("no exception for p = " << p);
        } catch (const std::invalid_argument& e) {
            CHECK(std::string(e.what()).find("--processes") != std::string::npos);
        }
    }
    CHECK_THROWS_AS(splitProcesses(4, {1e-8, 0}, 256, 512), std::invalid_argument);
    CHECK_THROWS_AS(splitProcesses(4, {-1e-8, 1e-8}, 256, 512), std::invalid_argument);
    CHECK_THROWS_AS(splitProcesses(4, {1e-8, 1e-8}, 0, 512), std::invalid_argument);
    CHECK_THROWS_AS(splitProcesses(4, {NAN, 1e-8}, 256, 512), std::invalid_argument);
}

TEST_CASE("the stop rule takes the value at which time stops falling", "[guideline]") {
    // Falling all the way: the last value.
    CHECK(stopWhenNoLongerFalling({{1, 100}, {2, 90}, {3, 80}}) == 3);
    // Flat within the 3% tolerance: the first value.
    CHECK(stopWhenNoLongerFalling({{1, 100}, {2, 99}, {3, 98}}) == 1);
    // Rising: the first value.
    CHECK(stopWhenNoLongerFalling({{1, 100}, {2, 120}}) == 1);
    // Falls, then rises: where it turned, even if it would fall again later.
    CHECK(stopWhenNoLongerFalling({{4, 100}, {8, 80}, {12, 85}, {18, 60}}) == 8);
    // Just beyond the tolerance still counts as falling.
    CHECK(stopWhenNoLongerFalling({{1, 100}, {2, 96.9}, {3, 96.0}}) == 2);
    CHECK(stopWhenNoLongerFalling({{1, 100}, {2, 99}}, 0.0) == 2);
    CHECK(stopWhenNoLongerFalling({{7, 50}}) == 7);
    CHECK_THROWS_AS(stopWhenNoLongerFalling({}), std::invalid_argument);
}

TEST_CASE("block candidates start at r blocks and grow one axis at a time", "[guideline]") {
    using V = std::array<int, 3>;
    CHECK(blockCandidates(3, {32, 32, 32}, 6) == std::vector<V>{{2, 2, 1}, {2, 2, 2}, {3, 2, 2}, {3, 3, 2}, {3, 3, 3}, {4, 3, 3}});
    CHECK(blockCandidates(1, {32, 32, 32}, 2) == std::vector<V>{{1, 1, 1}, {2, 1, 1}});
    CHECK(blockCandidates(64, {32, 32, 32}, 1) == std::vector<V>{{4, 4, 4}});
    // A flat volume (64 x 64 x 17 macrocells, like the chest CT): z is raised only once its blocks
    // are the longest.
    CHECK(blockCandidates(3, {64, 64, 17}, 4) == std::vector<V>{{2, 2, 1}, {3, 2, 1}, {3, 3, 1}, {4, 3, 1}});
    // Never beyond the macrocells, and the list ends when every axis is full.
    CHECK(blockCandidates(2, {2, 1, 2}, 10) == std::vector<V>{{2, 1, 1}, {2, 1, 2}});

    for (int r : {1, 2, 3, 5, 7, 14, 27, 55, 106}) {
        for (const V& cells : {V{32, 32, 32}, V{64, 64, 17}, V{8, 3, 40}, V{13, 13, 13}}) {
            const auto list = blockCandidates(r, cells, 6);
            REQUIRE(!list.empty());
            CHECK(list.size() <= 6);
            CHECK(product3(list.front()) >= r);
            for (std::size_t i = 0; i < list.size(); ++i) {
                for (int a = 0; a < 3; ++a) CHECK(list[i][a] <= cells[a]);
                if (i > 0) {
                    CHECK(raisedByOne(list[i - 1], list[i]));
                    CHECK(product3(list[i]) > product3(list[i - 1]));
                }
            }
        }
    }
    CHECK_THROWS_AS(blockCandidates(9, {2, 2, 2}, 6), std::invalid_argument);
    CHECK_THROWS_AS(blockCandidates(3, {32, 32, 32}, 0), std::invalid_argument);
}

TEST_CASE("tile candidates start at c tiles and grow alternately", "[guideline]") {
    using S = std::array<int, 2>;
    CHECK(tileCandidates(1, {512, 512}, 6) == std::vector<S>{{1, 1}, {2, 1}, {2, 2}, {3, 2}, {3, 3}, {4, 3}});
    CHECK(tileCandidates(3, {512, 512}, 3) == std::vector<S>{{2, 2}, {3, 2}, {3, 3}});
    // A wide screen: x first until the tiles are square.
    CHECK(tileCandidates(1, {512, 128}, 6) == std::vector<S>{{1, 1}, {2, 1}, {3, 1}, {4, 1}, {5, 1}, {5, 2}});
    CHECK(tileCandidates(2, {2, 1}, 6) == std::vector<S>{{2, 1}});
    for (int c : {1, 2, 5, 19, 22}) {
        const auto list = tileCandidates(c, {512, 384}, 6);
        CHECK(product2(list.front()) >= c);
        for (std::size_t i = 1; i < list.size(); ++i) CHECK(raisedByOne(list[i - 1], list[i]));
    }
    CHECK_THROWS_AS(tileCandidates(5, {2, 2}, 6), std::invalid_argument);
}
TEST_CASE("the ready schedule's tiles: 3.5 per block per axis, never under eight pixels, never fewer", "[guideline]") {
    using S = std::array<int, 2>;
    // The paper's Table 2 rows for D1 at p = 4 and 128 (512x512 screen): v 2^3 keeps s = 23x23,
    // v 8^3 raises 14x14 to 28x28; 7 blocks per axis round 24.5 up.
    CHECK(readyScheduleTiles({23, 23}, {2, 2, 2}, {512, 512}) == S{23, 23});
    CHECK(readyScheduleTiles({14, 14}, {8, 8, 8}, {512, 512}) == S{28, 28});
    CHECK(readyScheduleTiles({22, 22}, {7, 7, 7}, {512, 512}) == S{25, 25});
    // The longest axis of a non-cubic block grid decides; each screen axis is capped at 8-pixel tiles.
    CHECK(readyScheduleTiles({8, 8}, {4, 4, 16}, {512, 256}) == S{56, 32});
    CHECK(readyScheduleTiles({20, 20}, {20, 20, 20}, {1024, 1024}) == S{70, 70});
    // A grid already finer than the cap stays as it is.
    CHECK(readyScheduleTiles({100, 3}, {2, 2, 2}, {512, 512}) == S{100, 7});
    CHECK(readyScheduleTiles({4, 4}, {8, 8, 8}, {16, 4}) == S{4, 4});
}


TEST_CASE("the costs of a sample and of a composited pixel are measured", "[guideline]") {
    CostProbe probe;
    probe.volumeSize = 24;
    probe.imageSize = 32;
    probe.tileSize = 64;
    probe.blocks = 8;
    probe.repetitions = 3;
    const GuidelineCosts costs = measureCosts(probe);
    CHECK(std::isfinite(costs.w1));
    CHECK(std::isfinite(costs.w2));
    CHECK(costs.w1 > 0);
    CHECK(costs.w2 > 0);
    // Nanoseconds, not milliseconds: a sample and a pixel are a few dozen operations each.
    CHECK(costs.w1 < 1e-5);
    CHECK(costs.w2 < 1e-5);
    probe.repetitions = 0;
    CHECK_THROWS_AS(measureCosts(probe), std::invalid_argument);
}

TEST_CASE("planProcesses: p renderers without compositors, the split with the given or cyclic grids", "[guideline]") {
    PlanInput in;
    in.processes = 6;
    in.costs = {1, 1};
    in.volumeDims = {64, 64, 64};
    in.cellSize = 8;
    in.image = {64, 64};
    in.blocks = {3, 2, 1};
    in.tiles = {1, 1};
    in.compositors = false;
    const ProcessPlan src = planProcesses(in, GridRule::Cyclic);
    CHECK(src.split.renderers == 6);
    CHECK(src.split.compositors == 0);
    CHECK(src.blocks == std::array<int, 3>{3, 2, 1});  // untouched: SRC cuts its own boxes

    in.compositors = true;
    const ProcessSplit split = splitProcesses(6, in.costs, 64, 64);
    const ProcessPlan given = planProcesses(in, GridRule::Given);
    CHECK(given.split.renderers == split.renderers);
    CHECK(given.split.compositors == split.compositors);
    CHECK(given.blocks == std::array<int, 3>{3, 2, 1});
    CHECK(given.tiles == std::array<int, 2>{1, 1});

    const ProcessPlan cyclic = planProcesses(in, GridRule::Cyclic);
    CHECK(cyclic.blocks == cyclicBlockGrid(split.renderers, {8, 8, 8}));
    CHECK(cyclic.tiles == tilesForCompositors({1, 1}, split.compositors));
    CHECK(product2(cyclic.tiles) >= split.compositors);
    CHECK_THROWS_WITH(planProcesses({1, true, {1, 1}}, GridRule::Given), Catch::Contains("--processes"));
}

TEST_CASE("planProcesses: the search raises v, then s, each until the time stops falling", "[guideline]") {
    PlanInput in;
    in.processes = 4;
    in.costs = {1e-9, 1e-9};
    in.volumeDims = {64, 64, 64};
    in.cellSize = 8;
    in.image = {256, 256};
    std::vector<std::pair<bool, int>> asked;
    // v: the second candidate is fastest; s: every step is faster (the last candidate wins).
    const ProcessPlan plan = planProcesses(in, GridRule::Search, [&](const GridTrial& t) {
        asked.emplace_back(t.raisingTiles, t.index);
        if (!t.raisingTiles) return t.index == 1 ? 50.0 : 100.0;
        return 100.0 - 10.0 * t.index;
    });
    const auto v = blockCandidates(plan.split.renderers, {8, 8, 8}, kGridSearchCandidates);
    const auto s = tileCandidates(plan.split.compositors, {256, 256}, kGridSearchCandidates);
    CHECK(plan.blocks == v[1]);
    CHECK(plan.tiles == s.back());
    REQUIRE(asked.size() == 3 + s.size());  // v: 0, 1 and 2 (not faster: stop); s: all of them
    CHECK(asked[2] == std::pair{false, 2});
    CHECK(asked[3] == std::pair{true, 0});
}
