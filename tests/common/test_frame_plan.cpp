// The frame plan over occupied cells: a block's occupied box is exactly the bounding box of its
// non-empty macrocells, and its footprint still holds every pixel whose centre ray crosses one of
// them, while a block of empty space has no footprint and is in no tile's list M.
#include "block_grid.hpp"
#include "brick.hpp"
#include "frame_plan.hpp"
#include "macrocell_grid.hpp"
#include "test_support.hpp"
#include "tile_grid.hpp"
#include "transfer_function.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <vector>

using namespace ertvr;
using ertvr::test::hitBox;

namespace {

// A ball in the middle of a 64^3 volume (8-voxel cells) classified against a transfer function that
// shows any value above zero: the cells around the ball are empty space.
struct BallGrid {
    Volume volume = test::ballVolume({64, 64, 64}, 0.5);
    TransferFunction function{{{test::point(0.0, 0, 0, 0, 0), test::point(1.0, 1, 1, 1, 0.5f)}}};
    TransferTable table{function, 1.0};
    MacrocellGrid grid{volume.dims, 8};
    Brick brick = Brick::extract(volume, {0, 0, 0}, volume.dims, 1);

    explicit BallGrid(bool skipping) {
        grid.computeRanges(brick, grid.all());
        grid.classify(table, skipping);
    }
};

// The ball's 4^3 blocks, their occupied boxes and 4 x 3 tiles over a 40 x 30 image.
struct BallBlocks {
    BallGrid ball{true};
    BlockGrid blocks{ball.grid, ball.volume.spacing, {4, 4, 4}};
    std::vector<CellBox> occupied;
    Box volume = volumeBox(ball.volume.dims, ball.volume.spacing);
    TileGrid tiles{40, 30, {4, 3}};

    BallBlocks() {
        for (const Block& b : blocks.blocks()) occupied.push_back(ball.grid.occupiedBox(b.cells));
    }
};

CellBox bruteForceBox(const MacrocellGrid& grid, const CellBox& region) {
    CellBox box{region.lo, region.lo};
    bool any = false;
    for (int z = region.lo[2]; z < region.hi[2]; ++z)
        for (int y = region.lo[1]; y < region.hi[1]; ++y)
            for (int x = region.lo[0]; x < region.hi[0]; ++x) {
                if (grid.empty(grid.cellIndex(x, y, z))) continue;
                const int c[3] = {x, y, z};
                for (int a = 0; a < 3; ++a) {
                    box.lo[a] = any ? std::min(box.lo[a], c[a]) : c[a];
                    box.hi[a] = any ? std::max(box.hi[a], c[a] + 1) : c[a] + 1;
                }
                any = true;
            }
    return box;
}

}  // namespace

TEST_CASE("occupiedBox is the bounding box of the non-empty cells of a region", "[frame-plan]") {
    const BallGrid ball(true);
    const MacrocellGrid& grid = ball.grid;
    REQUIRE(grid.emptyCellCount() > 0);
    const CellBox whole = grid.occupiedBox(grid.all());
    CHECK(whole.lo == bruteForceBox(grid, grid.all()).lo);
    CHECK(whole.hi == bruteForceBox(grid, grid.all()).hi);
    CHECK(whole.cellCount() < grid.all().cellCount());
    const BlockGrid blocks(grid, ball.volume.spacing, {4, 4, 4});
    int emptyBlocks = 0;
    for (const Block& b : blocks.blocks()) {
        const CellBox box = grid.occupiedBox(b.cells), expected = bruteForceBox(grid, b.cells);
        INFO("block " << b.id);
        CHECK(box.lo == expected.lo);
        CHECK(box.hi == expected.hi);
        emptyBlocks += box.cellCount() == 0;
    }
    CHECK(emptyBlocks > 0);  // the corner blocks hold only empty space

    // With skipping off no cell is empty: every block is occupied whole.
    const BallGrid all(false);
    for (const Block& b : blocks.blocks()) {
        CHECK(all.grid.occupiedBox(b.cells).lo == b.cells.lo);
        CHECK(all.grid.occupiedBox(b.cells).hi == b.cells.hi);
    }
}

TEST_CASE("footprints of occupied cells hold every ray that crosses a non-empty cell", "[frame-plan]") {
    const BallBlocks scene;
    const BallGrid& ball = scene.ball;
    const MacrocellGrid& grid = ball.grid;
    const BlockGrid& blocks = scene.blocks;
    const std::vector<CellBox>& occupied = scene.occupied;
    const Box& volume = scene.volume;
    const TileGrid& tiles = scene.tiles;
    long long hits = 0, missing = 0;
    std::string firstMissing;
    for (const auto& [azimuth, elevation] : std::vector<std::pair<double, double>>{{0, 0}, {30, 20}, {135, -40}, {250, 75}}) {
        for (Projection projection : {Projection::Orthographic, Projection::Perspective}) {
            CameraSpec spec;
            spec.projection = projection;
            ImageSpec image;
            image.width = 40;
            image.height = 30;
            const FramePlan plan = FramePlan::make(spec, test::orbitView(azimuth, elevation), image, blocks, volume, occupied);
            const FramePlan whole = FramePlan::make(spec, test::orbitView(azimuth, elevation), image, blocks, volume,
                                                    [&] {
                                                        std::vector<CellBox> cells;
                                                        for (const Block& b : blocks.blocks()) cells.push_back(b.cells);
                                                        return cells;
                                                    }());
            CHECK(plan.order == whole.order);
            for (const Block& b : blocks.blocks()) {
                const PixelRect f = plan.footprints[static_cast<std::size_t>(b.id)];
                if (occupied[static_cast<std::size_t>(b.id)].cellCount() == 0) {
                    CHECK(f.isEmpty());
                    for (int t = 0; t < tiles.count(); ++t) {
                        const std::vector<int> m = plan.blocksOverlapping(tiles, t);
                        CHECK(std::find(m.begin(), m.end(), b.id) == m.end());
                    }
                    continue;
                }
                const PixelRect& full = whole.footprints[static_cast<std::size_t>(b.id)];
                CHECK((f.x0 >= full.x0 && f.y0 >= full.y0 && f.x1 <= full.x1 && f.y1 <= full.y1));
                const CellBox& cells = b.cells;
                for (int z = cells.lo[2]; z < cells.hi[2]; ++z)
                    for (int y = cells.lo[1]; y < cells.hi[1]; ++y)
                        for (int x = cells.lo[0]; x < cells.hi[0]; ++x) {
                            if (grid.empty(grid.cellIndex(x, y, z))) continue;
                            const Box cell = grid.worldBox({{x, y, z}, {x + 1, y + 1, z + 1}}, ball.volume.spacing);
                            for (int py = 0; py < image.height; ++py)
                                for (int px = 0; px < image.width; ++px) {
                                    double tIn = 0, tOut = 0;
                                    if (!hitBox(plan.camera.ray(px + 0.5, py + 0.5), cell, tIn, tOut)) continue;
                                    ++hits;
                                    if (px >= f.x0 && px < f.x1 && py >= f.y0 && py < f.y1) continue;
                                    if (missing++ == 0)
                                        firstMissing = "block " + std::to_string(b.id) + " pixel " + std::to_string(px) +
                                                       "," + std::to_string(py) + " outside its footprint";
                                }
                        }
            }
        }
    }
    INFO(firstMissing);
    CHECK(missing == 0);
    CHECK(hits > 1000);
}

TEST_CASE("list L holds a renderer's blocks with pieces to send, front to back along the view", "[frame-plan]") {
    const BallBlocks scene;
    const BlockGrid& blocks = scene.blocks;
    const TileGrid& tiles = scene.tiles;
    ImageSpec image;
    image.width = 40;
    image.height = 30;
    // A block-cyclic share of the blocks, listed back to front so the order cannot come from `held`.
    std::vector<int> held;
    for (int b = blocks.count() - 1; b >= 0; --b)
        if (b % 3 == 1) held.push_back(b);
    int nonEmpty = 0;
    for (const auto& [azimuth, elevation] : std::vector<std::pair<double, double>>{{0, 0}, {30, 20}, {135, -40}, {250, 75}}) {
        CameraSpec spec;
        spec.projection = Projection::Orthographic;
        const FramePlan plan = FramePlan::make(spec, test::orbitView(azimuth, elevation), image, blocks, scene.volume, scene.occupied);
        const std::vector<int> l = plan.renderList(tiles, held);
        // Exactly the held blocks that are in some tile's list M.
        for (int b = 0; b < blocks.count(); ++b) {
            bool inM = false;
            for (int t = 0; t < tiles.count(); ++t) {
                const std::vector<int> m = plan.blocksOverlapping(tiles, t);
                inM = inM || std::find(m.begin(), m.end(), b) != m.end();
            }
            const bool isHeld = std::find(held.begin(), held.end(), b) != held.end();
            CHECK((std::count(l.begin(), l.end(), b) == 1) == (isHeld && inM));
            CHECK(std::count(l.begin(), l.end(), b) <= 1);
        }
        // Front to back (orthographic): block centres at non-decreasing depth along the view.
        for (std::size_t i = 1; i < l.size(); ++i)
            CHECK(dot(blocks.block(l[i - 1]).world.center(), plan.camera.forward()) <=
                  dot(blocks.block(l[i]).world.center(), plan.camera.forward()) + 1e-6);
        nonEmpty += l.empty() ? 0 : 1;
    }
    CHECK(nonEmpty == 4);
}
