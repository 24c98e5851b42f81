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
    : counts_(counts), spacing_(spacing) {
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

PixelRect BlockGrid::footprint(int blockId, const Camera& camera) const {
    const Box& box = block(blockId).world;
    const PixelRect whole{0, 0, camera.width(), camera.height()};
    const Vec3 eye = camera.eye(), forward = camera.forward();

    // Rays start on the eye plane (t >= 0) and every point of a ray beyond it lies in front of it:
    // a block entirely at or behind the plane takes no sample.
    std::array<Vec3, 8> corners;
    bool anyInFront = false, anyBehind = false;
    for (int c = 0; c < 8; ++c) {
        corners[c] = {(c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y, (c & 4) ? box.hi.z : box.lo.z};
        const double depth = dot(corners[c] - eye, forward);
        (depth > 0.0 ? anyInFront : anyBehind) = true;
    }
    if (!anyInFront) return {};
    // Under perspective a box reaching the eye plane projects without bound.
    if (anyBehind && camera.projection() == Projection::Perspective) return whole;

    // The projection is linear (orthographic) or a perspective map of a box wholly in front, so
    // the box's image lies in the hull of its corners' images.
    constexpr double kInf = std::numeric_limits<double>::infinity();
    double minX = kInf, minY = kInf, maxX = -kInf, maxY = -kInf;
    for (const Vec3& corner : corners) {
        double px = 0, py = 0;
        camera.project(corner, px, py);
        minX = std::min(minX, px);
        maxX = std::max(maxX, px);
        minY = std::min(minY, py);
        maxY = std::max(maxY, py);
    }
    // Pixel x casts through x + 0.5; one pixel of margin each side absorbs rounding. Clamping in
    // double first keeps huge coordinates of near-plane corners from overflowing int.
    const auto clampTo = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
    const PixelRect r{clampTo(std::floor(minX) - 1.0, whole.x1), clampTo(std::floor(minY) - 1.0, whole.y1),
                      clampTo(std::ceil(maxX) + 1.0, whole.x1), clampTo(std::ceil(maxY) + 1.0, whole.y1)};
    return r.isEmpty() ? PixelRect{} : r;
}

}  // namespace ertvr
