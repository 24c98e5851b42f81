#include "volume_source.hpp"

#include <algorithm>

namespace ertvr {
namespace {

// What the scene asks of every voxel it loads, so a region gets exactly what the whole volume would.
void applySceneMapping(const VolumeSpec& spec, Volume& volume) {
    if (spec.spacing) volume.spacing = *spec.spacing;
    if (spec.range) {
        const float lo = static_cast<float>((*spec.range)[0]);
        const float scale = static_cast<float>(1.0 / ((*spec.range)[1] - (*spec.range)[0]));
        for (float& v : volume.values) v = std::clamp((v - lo) * scale, 0.0f, 1.0f);
    }
}

}  // namespace

Volume loadVolume(const VolumeSpec& spec) {
    Volume volume = spec.generator ? generateVolume(*spec.generator) : readVolume(*spec.file, spec.format, spec.raw, spec.dataset);
    applySceneMapping(spec, volume);
    return volume;
}

VolumeHeader describeVolume(const VolumeSpec& spec) {
    VolumeHeader header = spec.generator
                              ? VolumeHeader{spec.generator->dims, spec.generator->spacing, VoxelType::Float32}
                              : readVolumeHeader(*spec.file, spec.format, spec.raw, spec.dataset);
    if (spec.spacing) header.spacing = *spec.spacing;
    return header;
}

std::vector<Volume> loadVolumeRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes) {
    std::vector<Volume> regions;
    if (spec.generator) {
        regions = generateVolumeRegions(*spec.generator, boxes);
    } else {
        regions = readVolumeRegions(*spec.file, spec.format, spec.raw, boxes, spec.dataset);
    }
    for (Volume& region : regions) applySceneMapping(spec, region);
    return regions;
}

}  // namespace ertvr
