// The empty-space-skipping grid: the volume cut into cubes of `cellSize` voxels, each with the
// minimum and maximum value that interpolation inside it can read, classified against the transfer
// table (a cell is empty when every sample in it gets opacity 0).
//
// There is one global grid, and blocks of the distributed renderers are cut on its planes, so that
// skipping is identical in every decomposition and sample counts compare exactly (docs/design-notes.md §5).
// Cell c along an axis spans voxel coordinates [plane(c), plane(c+1)); the planes sit half a voxel
// before voxel centres, the first at -0.5 and the last at dims - 0.5 (the volume's box).
#pragma once

#include "brick.hpp"
#include "camera.hpp"
#include "transfer_function.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace ertvr {

// A box of cells, half-open: [lo, hi) per axis.
struct CellBox {
    std::array<int, 3> lo{0, 0, 0}, hi{0, 0, 0};
    long long cellCount() const {
        return static_cast<long long>(hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
    }
};

// Where the cells are: shared by the macrocell grid, the blocks of a decomposition and the ray
// caster, so that every one of them puts the planes in the same place.
class CellGeometry {
public:
    CellGeometry(std::array<int, 3> volumeDims, int cellSize);

    int cellSize() const { return cellSize_; }
    const std::array<int, 3>& cells() const { return cells_; }
    const std::array<int, 3>& volumeDims() const { return dims_; }
    CellBox all() const { return {{0, 0, 0}, cells_}; }

    // Voxel coordinate of the plane in front of cell c along `axis` (c in 0..cells).
    double plane(int axis, int c) const { return std::min(c * cellSize_, dims_[axis]) - 0.5; }
    // First voxel index of cell c along `axis` (c in 0..cells; cells gives the volume's extent).
    int firstVoxel(int axis, int c) const { return std::min(c * cellSize_, dims_[axis]); }

    std::size_t cellIndex(int cx, int cy, int cz) const {
        return static_cast<std::size_t>(cx) +
               static_cast<std::size_t>(cells_[0]) * (static_cast<std::size_t>(cy) + static_cast<std::size_t>(cells_[1]) * cz);
    }
    std::size_t cellCount() const { return static_cast<std::size_t>(cells_[0]) * cells_[1] * cells_[2]; }

    // The world box of a box of cells: its planes times the spacing.
    Box worldBox(const CellBox& box, const std::array<double, 3>& spacing) const {
        Box world;
        for (int a = 0; a < 3; ++a) {
            world.lo[a] = plane(a, box.lo[a]) * spacing[a];
            world.hi[a] = plane(a, box.hi[a]) * spacing[a];
        }
        return world;
    }
    // The voxels of a box of cells: [firstVoxel(lo), firstVoxel(hi)) per axis.
    VoxelBox voxels(const CellBox& box) const {
        VoxelBox v;
        for (int a = 0; a < 3; ++a) {
            v.lo[a] = firstVoxel(a, box.lo[a]);
            v.hi[a] = firstVoxel(a, box.hi[a]);
        }
        return v;
    }

private:
    std::array<int, 3> dims_;
    int cellSize_;
    std::array<int, 3> cells_;
};

class MacrocellGrid : public CellGeometry {
public:
    MacrocellGrid(std::array<int, 3> volumeDims, int cellSize);

    // Fills the value range of the cells in `region` from `brick`, which must hold those cells'
    // voxels and one ghost voxel around them.
    void computeRanges(const Brick& brick, const CellBox& region);
    // Marks cells empty against `table`; with skipping off no cell is empty. Then measures, for
    // every cell, how far the empty space around it reaches (emptyReach).
    void classify(const TransferTable& table, bool skippingEnabled);

    // The largest number of cells a ray may leap over from here: 0 for a non-empty cell; for an
    // empty one, d >= 1 such that every cell within d - 1 cells of it (Chebyshev distance, the cube
    // of side 2d - 1 centred on it) is empty, at most kMaxReach. A ray in an empty cell can so jump
    // to where it leaves that cube, crossing empty cells only, instead of stepping cell by cell.
    // Cells whose range is unknown (held by another renderer) count as non-empty: that makes the
    // reach smaller, never wrong.
    static constexpr int kMaxReach = 16;
    const std::uint8_t* emptyReach() const { return reach_.data(); }
    // plane(axis, c) at [c] for c in 0..cells: a load where the ray caster's cell walk needs them.
    const double* planes(int axis) const { return planes_[axis].data(); }
    bool empty(std::size_t cell) const { return reach_[cell] != 0; }
    long long emptyCellCount() const;
    // The smallest box of cells that holds every non-empty cell of `region`: a ray takes samples in
    // the region only inside it. An empty box (lo = hi = region.lo) when the region is all empty.
    CellBox occupiedBox(const CellBox& region) const;

private:
    std::vector<float> min_, max_;
    std::vector<std::uint8_t> reach_;
    std::array<std::vector<double>, 3> planes_;
};

}  // namespace ertvr
