// The voxels one renderer holds: a box of the volume plus a ghost layer on every side.
//
// Trilinear interpolation near a face reads the neighbour voxels, and central-difference gradients
// read one voxel further: a brick keeps `ghost` extra voxels (1, or 2 with shading) copied from the
// neighbouring region. Outside the volume the edge voxels repeat (clamp to edge), so the sampler
// never tests a bound.
#pragma once

#include "volume.hpp"

#include <array>
#include <cstddef>
#include <vector>

namespace ertvr {

class Brick {
public:
    // Copies voxels [lo, hi) of `volume` (voxel indices, per axis) and `ghost` voxels around them.
    static Brick extract(const Volume& volume, std::array<int, 3> lo, std::array<int, 3> hi, int ghost);

    // The voxels a brick of [lo, hi) with `ghost` needs from the volume: [lo - ghost, hi + ghost)
    // clamped to [0, volumeDims), since the voxels beyond the volume repeat its edge.
    static VoxelBox sourceBox(std::array<int, 3> volumeDims, std::array<int, 3> lo, std::array<int, 3> hi, int ghost);

    // Like extract(), from a region of the volume whose voxel (0, 0, 0) is the volume's `regionLo`
    // and which covers sourceBox(volumeDims, lo, hi, ghost); a region that does not cover it throws
    // std::invalid_argument.
    static Brick fromRegion(const Volume& region, std::array<int, 3> regionLo, std::array<int, 3> volumeDims,
                            std::array<int, 3> lo, std::array<int, 3> hi, int ghost);

    // Global voxel index of stored element (0, 0, 0): lo - ghost.
    const std::array<int, 3>& origin() const { return origin_; }
    // Stored extent per axis, ghost included.
    const std::array<int, 3>& dims() const { return dims_; }
    int ghost() const { return ghost_; }
    const float* data() const { return values_.data(); }
    std::size_t bytes() const { return values_.size() * sizeof(float); }

    // Value at a global voxel index that lies inside the stored extent.
    float atGlobal(int i, int j, int k) const {
        return values_[static_cast<std::size_t>(i - origin_[0]) +
                       static_cast<std::size_t>(dims_[0]) *
                           (static_cast<std::size_t>(j - origin_[1]) +
                            static_cast<std::size_t>(dims_[1]) * static_cast<std::size_t>(k - origin_[2]))];
    }

private:
    std::array<int, 3> origin_{0, 0, 0};
    std::array<int, 3> dims_{0, 0, 0};
    int ghost_ = 0;
    std::vector<float> values_;
};

}  // namespace ertvr
