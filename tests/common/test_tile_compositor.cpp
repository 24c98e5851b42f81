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
