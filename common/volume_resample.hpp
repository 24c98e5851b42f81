// Resampling a volume onto a grid of another size, e.g. to build a large test volume from a real one.
#pragma once

#include "volume.hpp"

#include <array>

namespace ertvr {

// Trilinear interpolation between voxel centres onto newDims voxels that span the same box of voxel
// centres: the new spacing is old * (old - 1) / (new - 1) per axis (unchanged where either size is 1).
// The source type is kept, so writing the result back out uses the original type by default.
Volume resampleTrilinear(const Volume& in, std::array<int, 3> newDims);

}  // namespace ertvr
