// Turns a scene's volume section into a Volume: reads the file or runs the generator, then applies
// the scene's spacing override and value range mapping.
#pragma once

#include "scene.hpp"
#include "volume.hpp"
#include "volume_io.hpp"

#include <vector>

namespace ertvr {

Volume loadVolume(const VolumeSpec& spec);

// Dims and spacing (after the spacing override) of the scene's volume, without reading its data.
VolumeHeader describeVolume(const VolumeSpec& spec);

// The voxels of each box as loadVolume would give them, holding only the boxes (see readVolumeRegions
// and generateVolumeRegion).
std::vector<Volume> loadVolumeRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes);
// The same voxels kept in the file's type (readVoxelRegions) unless the scene's range mapping makes
// fractions of them; generators give floats.
std::vector<VoxelRegion> loadVoxelRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes);
// The same voxels, each box handed to sink as soon as it is read (see readVoxelRegions with a sink).
void loadVoxelRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes, const RegionSink& sink);

}  // namespace ertvr
