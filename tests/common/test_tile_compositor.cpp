// The tile owner composites in list-M order whatever order the subimages arrive in.
#include "tile_compositor.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <numeric>
#include <random>

using namespace ertvr;

namespace {

struct Piece {
    int block;
    PixelRect rect;
    std::vector<float> pixels;
};

// Random subimages inside `tile` (some empty), one per block of `order`.
std::vector<Piece> randomPieces(const PixelRect& tile, const std::vector<int>& order, std::mt19937& rng) {
    std::uniform_int_distribution<int> xs(tile.x0, tile.x1), ys(tile.y0, tile.y1);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::vector<Piece> pieces;
    for (int b : order) {
        int x0 = xs(rng), x1 = xs(rng), y0 = ys(rng), y1 = ys(rng);
        PixelRect r{std::min(x0, x1), std::min(y0, y1), std::max(x0, x1), std::max(y0, y1)};
        std::vector<float> px(4 * static_cast<std::size_t>(r.area()));
        for (std::size_t i = 0; i < px.size(); i += 4) {
            const float t = unit(rng);
            px[i] = unit(rng) * (1 - t);
            px[i + 1] = unit(rng) * (1 - t);
            px[i + 2] = unit(rng) * (1 - t);
            px[i + 3] = t;
        }
        pieces.push_back({b, r, std::move(px)});
    }
    return pieces;
}

}  // namespace

TEST_CASE("shuffled arrival gives the same pixels as arrival in list-M order", "[tile_compositor]") {
    std::mt19937 rng(7);
    const PixelRect tile{16, 8, 40, 27};
    const std::vector<int> order{5, 2, 9, 0, 7, 3, 11, 4, 8, 1};
    const std::vector<Piece> pieces = randomPieces(tile, order, rng);

    TileCompositor inOrder(3, tile, order);
    for (const Piece& p : pieces) inOrder.accept(p.block, p.rect, p.pixels.data());
    REQUIRE(inOrder.complete());
    CHECK(inOrder.bufferedEarly() == 0);

    for (int trial = 0; trial < 20; ++trial) {
        std::vector<std::size_t> arrival(pieces.size());
        std::iota(arrival.begin(), arrival.end(), 0);
        std::shuffle(arrival.begin(), arrival.end(), rng);
        TileCompositor shuffled(3, tile, order);
        for (std::size_t i : arrival) {
            CHECK_FALSE(shuffled.complete());
            shuffled.accept(pieces[i].block, pieces[i].rect, pieces[i].pixels.data());
        }
        REQUIRE(shuffled.complete());
        CHECK(shuffled.pixels() == inOrder.pixels());  // bit for bit: same operations in the same order
    }
}

TEST_CASE("transparency requests see the composited prefix only", "[tile_compositor]") {
    const PixelRect tile{0, 0, 2, 1};
    TileCompositor c(0, tile, {4, 6});
    const std::vector<float> half{0.1f, 0.1f, 0.1f, 0.5f, 0.2f, 0.2f, 0.2f, 0.25f};
    float t[2];
    c.accept(6, tile, half.data());  // back block first: buffered
    c.transparency(tile, t);
    CHECK(t[0] == 1.0f);
    CHECK(t[1] == 1.0f);
    c.accept(4, tile, half.data());  // front block: both composite
    c.transparency(tile, t);
    CHECK(t[0] == Approx(0.25f));
    CHECK(t[1] == Approx(0.0625f));
    CHECK(c.pixels()[0] == Approx(0.1f + 0.5f * 0.1f));
    CHECK(c.bufferedEarly() == 1);
}

TEST_CASE("a subimage from a block outside M, twice, or outside the tile is refused", "[tile_compositor]") {
    const PixelRect tile{0, 0, 4, 4};
    TileCompositor c(1, tile, {0, 1});
    const std::vector<float> one{0, 0, 0, 1};
    CHECK_THROWS_WITH(c.accept(9, {0, 0, 1, 1}, one.data()), Catch::Contains("block 9 does not overlap"));
    c.accept(1, {0, 0, 1, 1}, one.data());
    CHECK_THROWS_WITH(c.accept(1, {0, 0, 1, 1}, one.data()), Catch::Contains("second subimage"));
    CHECK_THROWS_WITH(c.accept(0, {3, 3, 5, 4}, one.data()), Catch::Contains("outside the tile"));
}

TEST_CASE("with footprints, shuffled arrival gives the same bits as a strict walk of M", "[tile_compositor]") {
    // Blocks whose footprints do not overlap are composited in any order; the pixels must still be
    // those of compositing every subimage in M order.
    std::mt19937 rng(11);
    const PixelRect tile{0, 0, 30, 20};
    const std::vector<int> order{4, 1, 6, 0, 3, 5, 2, 7};
    const std::vector<Piece> pieces = randomPieces(tile, order, rng);
    std::vector<PixelRect> footprints;
    for (const Piece& p : pieces) footprints.push_back(p.rect);  // each subimage fills its footprint
    TileCompositor strict(0, tile, order);
    for (const Piece& p : pieces) strict.accept(p.block, p.rect, p.pixels.data());
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<Piece> shuffled = pieces;
        std::shuffle(shuffled.begin(), shuffled.end(), rng);
        TileCompositor t(0, tile, order, footprints);
        for (const Piece& p : shuffled) t.accept(p.block, p.rect, p.pixels.data());
        REQUIRE(t.complete());
        CHECK(t.pixels() == strict.pixels());
    }
}

TEST_CASE("readiness: a block is ready once every overlapping block in front of it is composited", "[tile_compositor]") {
    const PixelRect tile{0, 0, 10, 10};
    // M = 7, 3, 5: 7 covers the left half, 3 the right half, 5 the whole tile.
    const std::vector<PixelRect> footprints{{0, 0, 5, 10}, {5, 0, 10, 10}, {0, 0, 10, 10}};
    TileCompositor t(0, tile, {7, 3, 5}, footprints);
    std::vector<int> heard;
    t.onReady([&](int block) { heard.push_back(block); });
    CHECK(t.ready(7));
    CHECK(t.ready(3));  // nothing in front of it overlaps it
    CHECK_FALSE(t.ready(5));
    CHECK_FALSE(t.ready(99));  // not in M

    const std::vector<float> half(4 * 50, 0.0f);  // opaque black: T = 0
    std::vector<float> clear(4 * 50, 0.0f);
    for (std::size_t i = 3; i < clear.size(); i += 4) clear[i] = 0.5f;  // T = 0.5
    std::vector<float> out(100);
    CHECK_FALSE(t.serve(5, tile, out.data()));  // served T = 1 everywhere, not exact
    t.accept(3, {5, 0, 10, 10}, clear.data());
    CHECK(heard.empty());
    CHECK_FALSE(t.ready(5));
    t.accept(7, {0, 0, 5, 10}, half.data());
    CHECK(heard == std::vector<int>{5});
    CHECK(t.ready(5));
    // Staleness of the early reply: served mean 1, exact mean (0 + 0.5) / 2.
    CHECK(t.staleness().count == 1);
    CHECK(t.staleness().servedSum == Approx(1.0));
    CHECK(t.staleness().exactSum == Approx(0.25));
    // Served now: exact, and counted with no staleness.
    CHECK(t.serve(5, tile, out.data()));
    CHECK(out[0] == 0.0f);
    CHECK(out[9] == 0.5f);
    CHECK(t.staleness().count == 2);
    CHECK(t.staleness().servedSum - t.staleness().exactSum == Approx(0.75));
}

TEST_CASE("without footprints readiness is the composited prefix of M", "[tile_compositor]") {
    const PixelRect tile{0, 0, 4, 4};
    TileCompositor t(0, tile, {2, 0, 1});
    std::vector<int> heard;
    t.onReady([&](int block) { heard.push_back(block); });
    CHECK(t.ready(2));
    CHECK_FALSE(t.ready(0));
    CHECK_FALSE(t.ready(1));
    t.accept(1, {}, nullptr);  // early: buffered, nothing becomes ready
    CHECK(heard.empty());
    t.accept(2, {}, nullptr);  // 0 becomes ready; 1 still waits for 0
    CHECK(heard == std::vector<int>{0});
    CHECK_FALSE(t.ready(1));
    t.accept(0, {}, nullptr);  // 1 becomes ready, and its buffered subimage goes in
    CHECK(heard == std::vector<int>{0, 1});
    CHECK(t.complete());
}

TEST_CASE("a subimage outside its block's footprint is refused", "[tile_compositor]") {
    TileCompositor t(0, {0, 0, 10, 10}, {1, 2}, {{0, 0, 5, 10}, {5, 0, 10, 10}});
    const std::vector<float> px(4 * 4, 0.5f);
    CHECK_THROWS_WITH(t.accept(1, {4, 0, 6, 2}, px.data()), Catch::Contains("outside its footprint"));
    CHECK_THROWS_AS(TileCompositor(0, {0, 0, 10, 10}, {1, 2}, {{0, 0, 5, 10}}), std::invalid_argument);
}

TEST_CASE("a tile reset for the next frame composites as a fresh one, whatever the last frame left", "[tile_compositor]") {
    // The compositor keeps its tiles for a session and resets them each frame: nothing of a frame
    // (buffered subimages, served means, readiness, pixels swapped out to be sent) may reach the next.
    std::mt19937 rng(5);
    const PixelRect tile{8, 4, 32, 20};
    TileCompositor reused(2, tile, {});
    const std::vector<std::vector<int>> frames{{3, 1, 4, 0, 6, 2}, {7, 5}, {9, 0, 8, 2, 1, 6, 3, 5}, {}, {4, 2, 0}};
    for (const std::vector<int>& order : frames) {
        const std::vector<Piece> pieces = randomPieces(tile, order, rng);
        std::vector<PixelRect> footprints;
        for (const Piece& p : pieces) footprints.push_back(p.rect);
        std::vector<std::size_t> arrival(pieces.size());
        std::iota(arrival.begin(), arrival.end(), 0);
        std::shuffle(arrival.begin(), arrival.end(), rng);

        reused.reset(order, footprints);
        TileCompositor fresh(2, tile, order, footprints);
        std::vector<int> heardReused, heardFresh;
        reused.onReady([&](int block) { heardReused.push_back(block); });
        fresh.onReady([&](int block) { heardFresh.push_back(block); });
        std::vector<float> servedReused(static_cast<std::size_t>(tile.area())), servedFresh(servedReused.size());
        for (std::size_t i : arrival) {
            const Piece& p = pieces[i];
            CHECK(reused.serve(p.block, tile, servedReused.data()) == fresh.serve(p.block, tile, servedFresh.data()));
            CHECK(servedReused == servedFresh);
            reused.accept(p.block, p.rect, p.pixels.data());
            fresh.accept(p.block, p.rect, p.pixels.data());
        }
        REQUIRE(reused.complete());
        CHECK(reused.composited() == order.size());
        CHECK(reused.pixels() == fresh.pixels());  // bit for bit
        CHECK(reused.bufferedEarly() == fresh.bufferedEarly());
        CHECK(reused.staleness().count == fresh.staleness().count);
        CHECK(reused.staleness().servedSum == fresh.staleness().servedSum);
        CHECK(reused.staleness().exactSum == fresh.staleness().exactSum);
        CHECK(heardReused == heardFresh);
        // As the compositor sends it: the pixels go out, a used buffer of the last frame comes back.
        std::vector<float> sent(fresh.pixels().size(), -7.0f);
        reused.swapPixels(sent);
        CHECK(sent == fresh.pixels());
    }
}
