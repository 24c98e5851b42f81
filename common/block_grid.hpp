// The volume cut into v = vx x vy x vz blocks on macrocell planes (paper 3.1, docs/design-notes.md §5): the unit
// of work a renderer takes, of data it holds and of subimages it sends.
//
// Blocks are cut on the global macrocell grid's planes so that empty-space skipping, and with it the
// sample count, is the same in every decomposition. A block's world box is made of the same planes
// the ray caster clips against, so adjacent blocks share faces exactly.
#pragma once

#include "camera.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"

#include <array>
#include <vector>

namespace ertvr {

struct Block {
    int id = 0;                          // i + vx*(j + vy*k)
    std::array<int, 3> index{0, 0, 0};   // (i, j, k) in the block grid
    CellBox cells;                       // its macrocells, half-open
    std::array<int, 3> voxelLo{0, 0, 0}, voxelHi{0, 0, 0};  // its voxels [lo, hi)
    Box world;                           // voxel-coordinate planes plane(lo)..plane(hi) times spacing
};

class BlockGrid {
public:
    // Cuts the macrocell grid into counts[0] x counts[1] x counts[2] blocks; block i along an axis
    // of C cells cut v ways gets cells [floor(i*C/v), floor((i+1)*C/v)). Throws std::invalid_argument
    // naming the axis when a count is < 1 or exceeds the cells along that axis.
    BlockGrid(const CellGeometry& geometry, std::array<double, 3> spacing, std::array<int, 3> counts);

    const std::vector<Block>& blocks() const { return blocks_; }
    int count() const { return static_cast<int>(blocks_.size()); }
    const Block& block(int id) const { return blocks_.at(static_cast<std::size_t>(id)); }
    const std::array<int, 3>& counts() const { return counts_; }

    // All block ids in a visibility order, front to back (docs/design-notes.md §2): along every ray, the blocks
    // it crosses come in the order it enters them. Orthographic: by (centre . forward), rounding
    // ties by the index steps along the view, then by id. Perspective: by the Manhattan distance in
    // block indices from the block holding the eye (clamped into the grid), ties by the distance
    // from the eye to the centre, then by id. Deterministic, so every process gets the same list.
    std::vector<int> frontToBack(const Camera& camera) const;

    // A rectangle, clamped to the image, holding every pixel whose centre ray can take samples in
    // the block: the projected corners' bounds with one pixel of margin; the whole image when the
    // block reaches the eye plane under perspective; empty when no such pixel can exist.
    PixelRect footprint(int blockId, const Camera& camera) const;
    // The same for a box of cells inside a block (its occupied cells, MacrocellGrid::occupiedBox):
    // its world box is made of the very planes the ray caster clips against.
    PixelRect footprint(const CellBox& cells, const Camera& camera) const {
        return camera.footprint(geometry_.worldBox(cells, spacing_));
    }

private:
    CellGeometry geometry_;
    std::array<int, 3> counts_;
    std::array<double, 3> spacing_;
    std::vector<Block> blocks_;
    // Voxel coordinate of the plane in front of block slab s along each axis (s in 0..counts).
    std::array<std::vector<double>, 3> planes_;
};

}  // namespace ertvr
