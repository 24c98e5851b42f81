// The macrocell grid: cells on planes half a voxel before voxel centres, each with the value range
// interpolation inside it can read, classified empty against the transfer table; how far empty
// space reaches from each cell; the box of a region's occupied cells. Checked against brute force.
#include "macrocell_grid.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>

using namespace ertvr;

namespace {

// Opacity 0 up to 0.5, rising to 1 at 1: a cell whose values are all 0 is empty, one that reads a 1 is not.
TransferTable table() {
    TransferFunctionSpec spec;
    spec.points = {{0.0, {0, 0, 0, 0}}, {0.5, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 1}}};
    return TransferTable(TransferFunction(spec), 1.0);
}

// Zeros with a 1 at each of `ones`.
Volume sparse(std::array<int, 3> dims, const std::vector<std::array<int, 3>>& ones) {
    Volume v(dims, {1, 1, 1});
    for (const auto& p : ones) v.at(p[0], p[1], p[2]) = 1.0f;
    return v;
}

MacrocellGrid classified(const Volume& v, int cellSize, bool skipping = true) {
    MacrocellGrid grid(v.dims, cellSize);
    grid.computeRanges(Brick::extract(v, {0, 0, 0}, v.dims, 1), grid.all());
    grid.classify(table(), skipping);
    return grid;
}

// Brute force: the largest value among the voxels interpolation in cell c reads, voxels cM - 1 .. (c+1)M
// along each axis, clamped to the volume.
float cellMax(const Volume& v, int size, std::array<int, 3> c) {
    float m = 0;
    for (int k = std::max(c[2] * size - 1, 0); k <= std::min((c[2] + 1) * size, v.dims[2] - 1); ++k)
        for (int j = std::max(c[1] * size - 1, 0); j <= std::min((c[1] + 1) * size, v.dims[1] - 1); ++j)
            for (int i = std::max(c[0] * size - 1, 0); i <= std::min((c[0] + 1) * size, v.dims[0] - 1); ++i)
                m = std::max(m, v.at(i, j, k));
    return m;
}

}  // namespace

TEST_CASE("cells cover the volume, their planes half a voxel before voxel centres", "[macrocell]") {
    const CellGeometry g({17, 8, 1}, 8);
    CHECK(g.cells() == std::array<int, 3>{3, 1, 1});  // the last cell along x holds one voxel
    CHECK(g.plane(0, 0) == -0.5);
    CHECK(g.plane(0, 1) == 7.5);
    CHECK(g.plane(0, 3) == 16.5);  // the volume's face, not 23.5
    CHECK(g.plane(2, 1) == 0.5);
    CHECK(g.firstVoxel(0, 3) == 17);
    const VoxelBox last = g.voxels({{2, 0, 0}, {3, 1, 1}});
    CHECK(last.lo == std::array<int, 3>{16, 0, 0});
    CHECK(last.hi == std::array<int, 3>{17, 8, 1});
    const Box world = g.worldBox(g.all(), {2.0, 1.0, 3.0});
    CHECK(world.lo[0] == -1.0);
    CHECK(world.hi[0] == 33.0);
    CHECK(world.hi[2] == 1.5);
}

TEST_CASE("a cell is empty exactly when no voxel its interpolation reads is visible", "[macrocell]") {
    // Ones inside a cell, on a cell's first and last voxel (read by the neighbour cell too) and at a corner.
    const Volume v = sparse({20, 18, 13}, {{5, 5, 5}, {8, 2, 2}, {15, 9, 3}, {19, 17, 12}});
    for (int size : {4, 5, 8}) {
        INFO("cell size " << size);
        const MacrocellGrid grid = classified(v, size);
        long long empty = 0;
        int wrong = 0;
        for (int z = 0; z < grid.cells()[2]; ++z)
            for (int y = 0; y < grid.cells()[1]; ++y)
                for (int x = 0; x < grid.cells()[0]; ++x) {
                    const bool expected = cellMax(v, size, {x, y, z}) == 0.0f;
                    empty += expected;
                    if (grid.empty(grid.cellIndex(x, y, z)) != expected) ++wrong;
                }
        CHECK(wrong == 0);
        CHECK(grid.emptyCellCount() == empty);
        CHECK(empty < static_cast<long long>(grid.cellCount()));
        CHECK(empty > 0);
    }
}

TEST_CASE("with skipping off no cell is empty and none reaches", "[macrocell]") {
    const MacrocellGrid grid = classified(sparse({16, 16, 16}, {{1, 1, 1}}), 4, false);
    CHECK(grid.emptyCellCount() == 0);
    for (std::size_t c = 0; c < grid.cellCount(); ++c) CHECK(grid.emptyReach()[c] == 0);
}

TEST_CASE("an empty cell reaches as far as the nearest non-empty cell, never across one", "[macrocell]") {
    const Volume v = sparse({160, 40, 24}, {{3, 3, 3}, {60, 30, 20}});
    const MacrocellGrid grid = classified(v, 2);
    const auto n = grid.cells();
    std::vector<std::array<int, 3>> occupied;
    for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y)
            for (int x = 0; x < n[0]; ++x)
                if (!grid.empty(grid.cellIndex(x, y, z))) occupied.push_back({x, y, z});
    REQUIRE(!occupied.empty());
    int wrong = 0, leaps = 0;
    for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y)
            for (int x = 0; x < n[0]; ++x) {
                // Brute force: the Chebyshev distance to the nearest non-empty cell (0 for one).
                int nearest = 1 << 30;
                for (const auto& c : occupied)
                    nearest = std::min(nearest, std::max({std::abs(c[0] - x), std::abs(c[1] - y), std::abs(c[2] - z)}));
                const int d = grid.emptyReach()[grid.cellIndex(x, y, z)];
                // d - 1 cells around are empty, so d may not exceed the distance; and it is the
                // distance, up to the cap, or leaps would be shorter than they can be.
                if (d != std::min(nearest, MacrocellGrid::kMaxReach)) ++wrong;
                leaps += d > 1;
            }
    CHECK(wrong == 0);
    CHECK(leaps > 0);
    CHECK(grid.emptyReach()[grid.cellIndex(47, 10, 2)] == MacrocellGrid::kMaxReach);  // 17 cells from the nearest
}

TEST_CASE("the occupied box of a region is the bounding box of its non-empty cells", "[macrocell]") {
    const Volume v = sparse({32, 32, 32}, {{9, 4, 20}, {14, 26, 21}});
    const MacrocellGrid grid = classified(v, 4);
    for (const CellBox region : {grid.all(), CellBox{{0, 0, 4}, {4, 4, 8}}, CellBox{{2, 0, 0}, {8, 4, 8}},
                                 CellBox{{0, 0, 0}, {2, 2, 2}}}) {
        CellBox expected{region.lo, region.lo};
        bool any = false;
        for (int z = region.lo[2]; z < region.hi[2]; ++z)
            for (int y = region.lo[1]; y < region.hi[1]; ++y)
                for (int x = region.lo[0]; x < region.hi[0]; ++x) {
                    if (grid.empty(grid.cellIndex(x, y, z))) continue;
                    const std::array<int, 3> c{x, y, z};
                    for (int a = 0; a < 3; ++a) {
                        expected.lo[a] = any ? std::min(expected.lo[a], c[a]) : c[a];
                        expected.hi[a] = any ? std::max(expected.hi[a], c[a] + 1) : c[a] + 1;
                    }
                    any = true;
                }
        const CellBox got = grid.occupiedBox(region);
        INFO("region [" << region.lo[0] << "," << region.lo[1] << "," << region.lo[2] << ")-[" << region.hi[0] << ","
                        << region.hi[1] << "," << region.hi[2] << ")");
        CHECK(got.lo == expected.lo);
        CHECK(got.hi == expected.hi);
    }
}
