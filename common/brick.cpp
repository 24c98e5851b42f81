#include "brick.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace ertvr {

Brick Brick::extract(const Volume& volume, std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    return fromRegion(volume, {0, 0, 0}, volume.dims, lo, hi, ghost);
}

VoxelBox Brick::sourceBox(std::array<int, 3> volumeDims, std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    VoxelBox box;
    for (int a = 0; a < 3; ++a) {
        box.lo[a] = std::max(lo[a] - ghost, 0);
        box.hi[a] = std::min(hi[a] + ghost, volumeDims[a]);
    }
    return box;
}

Brick Brick::fromRegion(const Volume& region, std::array<int, 3> regionLo, std::array<int, 3> volumeDims,
                        std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    const VoxelBox needed = sourceBox(volumeDims, lo, hi, ghost);
    for (int a = 0; a < 3; ++a)
        if (regionLo[a] > needed.lo[a] || regionLo[a] + region.dims[a] < needed.hi[a])
            throw std::invalid_argument("brick: the region starting at voxel (" + std::to_string(regionLo[0]) + ", " +
                                        std::to_string(regionLo[1]) + ", " + std::to_string(regionLo[2]) +
                                        ") does not cover the voxels " + toString(needed) + " the brick needs");
    Brick brick;
    brick.ghost_ = ghost;
    for (int a = 0; a < 3; ++a) {
        brick.origin_[a] = lo[a] - ghost;
        brick.dims_[a] = hi[a] - lo[a] + 2 * ghost;
    }
    brick.values_.resize(static_cast<std::size_t>(brick.dims_[0]) * brick.dims_[1] * brick.dims_[2]);
    // The volume index of a stored element, clamped to the volume (edge voxels repeat), then made
    // relative to the region.
    const auto source = [&](int a, int stored) {
        return std::clamp(brick.origin_[a] + stored, 0, volumeDims[a] - 1) - regionLo[a];
    };
    std::size_t out = 0;
    for (int k = 0; k < brick.dims_[2]; ++k) {
        const int rk = source(2, k);
        for (int j = 0; j < brick.dims_[1]; ++j) {
            const float* row = &region.values[region.index(0, source(1, j), rk)];
            for (int i = 0; i < brick.dims_[0]; ++i) brick.values_[out++] = row[source(0, i)];
        }
    }
    return brick;
}

}  // namespace ertvr
