// The voxels one renderer holds: a box of the volume plus a ghost layer on every side.
//
// Trilinear interpolation near a face reads the neighbour voxels, and central-difference gradients
// read one voxel further: a brick keeps `ghost` extra voxels (1, or 2 with shading) copied from the
// neighbouring region. Outside the volume the edge voxels repeat (clamp to edge), so the sampler
// never tests a bound.
//
// A brick stores its voxels in the type the file held (uint8, uint16, int16) whenever every value
// still is one of that type (no rescale, no range mapping turned it into a fraction), and as float
// otherwise: a uint8 volume takes a quarter of the memory and of the cache traffic. The kernel
// converts each voxel to float exactly (every value of these types is a float), so the samples, and
// so the image, do not depend on which type a brick chose.
#pragma once

#include "volume.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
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
    // The same from voxels kept in their stored type: a region of uint8, int16 or uint16 makes a
    // brick of that type; a float region is narrowed to its source type as above when it can be.
    static Brick fromRegion(const VoxelRegion& region, std::array<int, 3> regionLo, std::array<int, 3> volumeDims,
                            std::array<int, 3> lo, std::array<int, 3> hi, int ghost);

    // Global voxel index of stored element (0, 0, 0): lo - ghost.
    const std::array<int, 3>& origin() const { return origin_; }
    // Stored extent per axis, ghost included.
    const std::array<int, 3>& dims() const { return dims_; }
    int ghost() const { return ghost_; }
    // The type the voxels are stored in.
    VoxelType type() const { return type_; }
    // The stored voxels, x fastest; T must be the stored type.
    template <class T>
    const T* values() const {
        return reinterpret_cast<const T*>(storage_.data());
    }
    std::size_t bytes() const { return storage_.size() - kPadding; }

    // Bytes kept after the last voxel: the kernel reads voxels narrower than 32 bits in 32-bit
    // words, which may reach up to 3 bytes past the last one.
    static constexpr std::size_t kPadding = 4;

    // Value at a global voxel index that lies inside the stored extent.
    float atGlobal(int i, int j, int k) const;

private:
    template <class S>
    static Brick build(const S* values, std::array<int, 3> regionDims, VoxelType sourceType, std::array<int, 3> regionLo,
                       std::array<int, 3> volumeDims, std::array<int, 3> lo, std::array<int, 3> hi, int ghost);

    std::array<int, 3> origin_{0, 0, 0};
    std::array<int, 3> dims_{0, 0, 0};
    int ghost_ = 0;
    VoxelType type_ = VoxelType::Float32;
    std::vector<std::byte> storage_;  // operator new aligns it for any voxel type
};

}  // namespace ertvr
