// Screen tiles: an exact partition of the image into non-empty tiles (more tiles than pixels along an
// axis is refused), overlap queries against brute force, and the deal of tiles to compositors.
#include "tile_grid.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <stdexcept>
#include <vector>

using namespace ertvr;

namespace {

bool contains(const PixelRect& r, int x, int y) { return x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1; }

struct TileCase {
    int width, height;
    std::array<int, 2> counts;
};

const std::vector<TileCase> kCases = {
    {64, 48, {7, 5}}, {1, 1, {1, 1}}, {33, 17, {1, 1}}, {5, 3, {5, 2}}, {10, 10, {10, 10}}, {512, 512, {23, 23}}, {7, 40, {3, 13}},
};

}  // namespace

TEST_CASE("tiles partition the image exactly, none empty", "[decomposition]") {
    for (const TileCase& c : kCases) {
        INFO(c.width << "x" << c.height << " in " << c.counts[0] << "x" << c.counts[1] << " tiles");
        const TileGrid grid(c.width, c.height, c.counts);
        REQUIRE(grid.count() == c.counts[0] * c.counts[1]);
        CHECK(grid.counts() == c.counts);
        std::vector<int> cover(static_cast<std::size_t>(c.width) * c.height, 0);
        int problems = 0, empty = 0;
        for (int id = 0; id < grid.count(); ++id) {
            const PixelRect r = grid.rect(id);
            const long long tx = id % c.counts[0], ty = id / c.counts[0];
            problems += r.x0 != tx * c.width / c.counts[0] || r.x1 != (tx + 1) * c.width / c.counts[0];
            problems += r.y0 != ty * c.height / c.counts[1] || r.y1 != (ty + 1) * c.height / c.counts[1];
            problems += r.x0 < 0 || r.y0 < 0 || r.x1 > c.width || r.y1 > c.height;
            empty += r.isEmpty();
            for (int y = r.y0; y < r.y1; ++y)
                for (int x = r.x0; x < r.x1; ++x) ++cover[static_cast<std::size_t>(y) * c.width + x];
        }
        CHECK(problems == 0);
        CHECK(std::all_of(cover.begin(), cover.end(), [](int n) { return n == 1; }));
        CHECK(empty == 0);
    }
    CHECK_THROWS_AS(TileGrid(8, 8, {0, 2}), std::invalid_argument);
    CHECK_THROWS_AS(TileGrid(8, 8, {2, -1}), std::invalid_argument);
    // A tile narrower than a pixel along either axis.
    CHECK_THROWS_AS(TileGrid(5, 3, {6, 1}), std::invalid_argument);
    CHECK_THROWS_AS(TileGrid(5, 3, {1, 4}), std::invalid_argument);
    CHECK_NOTHROW(TileGrid(5, 3, {5, 3}));
}

TEST_CASE("overlapping lists exactly the tiles sharing a pixel with the rectangle in id order", "[decomposition]") {
    std::mt19937 rng(99);
    for (const TileCase& c : kCases) {
        const TileGrid grid(c.width, c.height, c.counts);
        std::uniform_int_distribution<int> xs(-3, c.width + 3), ys(-3, c.height + 3);
        int problems = 0;
        for (int n = 0; n < 300; ++n) {
            int x0 = xs(rng), x1 = xs(rng), y0 = ys(rng), y1 = ys(rng);
            // Mostly proper rectangles, some empty or inverted.
            if (n % 5 != 0) {
                if (x1 < x0) std::swap(x0, x1);
                if (y1 < y0) std::swap(y0, y1);
            }
            const PixelRect query{x0, y0, x1, y1};
            std::vector<int> expected;
            for (int id = 0; id < grid.count(); ++id) {
                const PixelRect t = grid.rect(id);
                bool shares = false;
                for (int y = std::max(t.y0, query.y0); y < std::min(t.y1, query.y1) && !shares; ++y)
                    for (int x = std::max(t.x0, query.x0); x < std::min(t.x1, query.x1) && !shares; ++x)
                        shares = contains(t, x, y) && contains(query, x, y);
                if (shares) expected.push_back(id);
            }
            problems += grid.overlapping(query) != expected;
        }
        INFO(c.width << "x" << c.height << " in " << c.counts[0] << "x" << c.counts[1] << " tiles");
        CHECK(problems == 0);
    }
    const TileGrid grid(64, 48, {4, 3});
    CHECK(grid.overlapping({0, 0, 64, 48}).size() == 12);
    CHECK(grid.overlapping({16, 16, 16, 30}).empty());
    CHECK(grid.overlapping({15, 15, 17, 17}) == std::vector<int>{0, 1, 4, 5});
}

TEST_CASE("intersect gives the common pixels or an empty rectangle", "[decomposition]") {
    const PixelRect r = intersect({0, 0, 10, 8}, {5, -2, 20, 4});
    CHECK(r.x0 == 5);
    CHECK(r.y0 == 0);
    CHECK(r.x1 == 10);
    CHECK(r.y1 == 4);
    CHECK(intersect({0, 0, 10, 8}, {10, 0, 20, 8}).isEmpty());
    CHECK(intersect({0, 0, 10, 8}, {12, 9, 20, 18}).area() == 0);
    CHECK(intersect({0, 0, 4, 4}, {0, 0, 0, 0}).isEmpty());
}

TEST_CASE("tiles go to compositors by (tx + ty) mod c and each compositor gets tiles", "[decomposition]") {
    const TileGrid grid(64, 48, {4, 3});
    for (int c = 1; c <= 6; ++c) {  // c <= sx + sy - 1: every anti-diagonal residue occurs
        const TileAssignment deal(grid, c);
        CHECK(deal.compositors() == c);
        for (int ty = 0; ty < 3; ++ty)
            for (int tx = 0; tx < 4; ++tx) CHECK(deal.owner(tx + 4 * ty) == (tx + ty) % c);
    }
    // Every c up to s: each compositor owns a tile and tilesOf agrees with owner.
    for (const TileCase& tc : kCases) {
        const TileGrid tiles(tc.width, tc.height, tc.counts);
        for (int c = 1; c <= std::min(tiles.count(), 40); ++c) {
            INFO(tc.counts[0] << "x" << tc.counts[1] << " tiles, c = " << c);
            const TileAssignment deal(tiles, c);
            int problems = 0;
            std::size_t listed = 0;
            for (int q = 0; q < c; ++q) {
                problems += deal.tilesOf(q).empty();
                problems += !std::is_sorted(deal.tilesOf(q).begin(), deal.tilesOf(q).end());
                for (int id : deal.tilesOf(q)) problems += deal.owner(id) != q;
                listed += deal.tilesOf(q).size();
            }
            for (int id = 0; id < tiles.count(); ++id) problems += deal.owners()[static_cast<std::size_t>(id)] != deal.owner(id);
            CHECK(problems == 0);
            CHECK(listed == static_cast<std::size_t>(tiles.count()));
        }
    }
    // More compositors than anti-diagonals (3x3 tiles, c = 6): still every compositor has a tile.
    const TileAssignment wide(TileGrid(30, 30, {3, 3}), 6);
    for (int q = 0; q < 6; ++q) CHECK_FALSE(wide.tilesOf(q).empty());
}

TEST_CASE("more compositors than tiles or none is an error", "[decomposition]") {
    const TileGrid grid(16, 16, {2, 2});
    CHECK_THROWS_WITH(TileAssignment(grid, 5), "--tiles: 4 tiles for 5 compositors; need s >= c");
    CHECK_THROWS_AS(TileAssignment(grid, 0), std::invalid_argument);
    CHECK_NOTHROW(TileAssignment(grid, 4));
}
