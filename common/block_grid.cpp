#include "block_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace ertvr {

namespace {

constexpr const char* kAxisNames[3] = {"x", "y", "z"};

void checkCount(const CellGeometry& geometry, int axis, int count) {
    const std::string prefix = "--blocks: " + std::to_string(count) + " blocks along " + kAxisNames[axis];
    if (count < 1) throw std::invalid_argument(prefix + "; need at least 1");
    const int cells = geometry.cells()[axis];
    if (count > cells)
        throw std::invalid_argument(prefix + " but the volume has only " + std::to_string(cells) +
                                    (cells == 1 ? " macrocell" : " macrocells") + " there (" +
                                    std::to_string(geometry.volumeDims()[axis]) + " voxels / macrocell " +
                                    std::to_string(geometry.cellSize()) + ")");
}

}  // namespace

BlockGrid::BlockGrid(const CellGeometry& geometry, std::array<double, 3> spacing, std::array<int, 3> counts)
    : geometry_(geometry), counts_(counts), spacing_(spacing) {
    for (int a = 0; a < 3; ++a) checkCount(geometry, a, counts[a]);

    // Slab boundaries per axis, in cells and in voxel coordinates; every block takes its faces
    // from these, so neighbours share them bit for bit.
    std::array<std::vector<int>, 3> cellBounds;
    for (int a = 0; a < 3; ++a) {
        const long long cells = geometry.cells()[a];
        for (int s = 0; s <= counts[a]; ++s) {
            const int c = static_cast<int>(s * cells / counts[a]);
            cellBounds[a].push_back(c);
            planes_[a].push_back(geometry.plane(a, c));
        }
    }

    blocks_.reserve(static_cast<std::size_t>(counts[0]) * counts[1] * counts[2]);
    for (int k = 0; k < counts[2]; ++k)
        for (int j = 0; j < counts[1]; ++j)
            for (int i = 0; i < counts[0]; ++i) {
                Block b;
                b.id = static_cast<int>(blocks_.size());
                b.index = {i, j, k};
                for (int a = 0; a < 3; ++a) {
                    const int s = b.index[a];
                    b.cells.lo[a] = cellBounds[a][s];
                    b.cells.hi[a] = cellBounds[a][s + 1];
                    b.voxelLo[a] = geometry.firstVoxel(a, b.cells.lo[a]);
                    b.voxelHi[a] = geometry.firstVoxel(a, b.cells.hi[a]);
                    b.world.lo[a] = planes_[a][s] * spacing[a];
                    b.world.hi[a] = planes_[a][s + 1] * spacing[a];
                }
                blocks_.push_back(b);
            }
}

std::vector<int> BlockGrid::frontToBack(const Camera& camera) const {
    struct Key {
        long long major;  // Manhattan distance (perspective); 0 for orthographic
        double depth;     // the centre's depth (orthographic) or its distance from the eye
        long long steps;  // orthographic: index steps along the view, sum of sign(d_a) * index_a
        int id;
        bool operator<(const Key& o) const {
            if (major != o.major) return major < o.major;
            if (depth != o.depth) return depth < o.depth;
            if (steps != o.steps) return steps < o.steps;
            return id < o.id;
        }
    };
    const Vec3 eye = camera.eye();
    const bool perspective = camera.projection() == Projection::Perspective;

    // Perspective: along any ray from the eye, each axis's slab index (clamped to the grid) moves
    // monotonically away from the eye's clamped slab, so the Manhattan distance grows with every
    // face crossed. Euclidean distances to centres carry no such guarantee. The eye is located in
    // voxel coordinates against the very planes the ray caster uses, so the two agree on which
    // side of a face an eye lying on it is.
    std::array<int, 3> eyeSlab{0, 0, 0};
    if (perspective)
        for (int a = 0; a < 3; ++a) {
            const auto& p = planes_[a];
            // The last slab whose front plane is at or before the eye: clamps on both sides.
            const auto it = std::upper_bound(p.begin() + 1, p.end() - 1, eye[a] / spacing_[a]);
            eyeSlab[a] = static_cast<int>(it - (p.begin() + 1));
        }

    std::vector<Key> keys;
    keys.reserve(blocks_.size());
    for (const Block& b : blocks_) {
        const Vec3 centre = b.world.center();
        if (perspective) {
            long long manhattan = 0;
            for (int a = 0; a < 3; ++a) manhattan += std::abs(b.index[a] - eyeSlab[a]);
            keys.push_back({manhattan, length(centre - eye), 0, b.id});
        } else {
            // A parallel ray crosses slabs in index order along every axis, and centres grow with
            // the index, so every term of the centre's depth grows along the ray. Rounding is
            // monotone, so it can merge two depths (a view a hair off an axis) but never swap
            // them; the exact count of index steps along the view settles those ties.
            const Vec3 d = camera.forward();
            long long steps = 0;
            for (int a = 0; a < 3; ++a) steps += static_cast<long long>((d[a] > 0) - (d[a] < 0)) * b.index[a];
            keys.push_back({0, dot(centre, d), steps, b.id});
        }
    }
    std::sort(keys.begin(), keys.end());
    std::vector<int> order;
    order.reserve(keys.size());
    for (const Key& k : keys) order.push_back(k.id);
    return order;
}

PixelRect BlockGrid::footprint(int blockId, const Camera& camera) const { return camera.footprint(block(blockId).world); }

}  // namespace ertvr
