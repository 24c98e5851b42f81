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

// The range mapping makes fractions: a region in its file's type becomes floats first.
void applySceneMapping(const VolumeSpec& spec, VoxelRegion& region) {
    if (!spec.range) {
        if (spec.spacing) region.spacing = *spec.spacing;
        return;
    }
    Volume volume = toVolume(std::move(region));
    applySceneMapping(spec, volume);
    region = VoxelRegion(std::move(volume));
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

void loadVoxelRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes, const RegionSink& sink) {
    const auto mapped = [&](std::size_t b, VoxelRegion&& region) {
        applySceneMapping(spec, region);
        sink(b, std::move(region));
    };
    if (!spec.generator) {
        readVoxelRegions(*spec.file, spec.format, spec.raw, boxes, spec.dataset, mapped);
        return;
    }
    std::vector<Volume> generated = generateVolumeRegions(*spec.generator, boxes);
    for (std::size_t b = 0; b < generated.size(); ++b) mapped(b, VoxelRegion(std::move(generated[b])));
}

std::vector<VoxelRegion> loadVoxelRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes) {
    std::vector<VoxelRegion> regions(boxes.size());
    loadVoxelRegions(spec, boxes, [&](std::size_t b, VoxelRegion&& region) { regions[b] = std::move(region); });
    return regions;
}

std::vector<Volume> loadVolumeRegions(const VolumeSpec& spec, const std::vector<VoxelBox>& boxes) {
    std::vector<Volume> volumes;
    for (VoxelRegion& region : loadVoxelRegions(spec, boxes)) volumes.push_back(toVolume(std::move(region)));
    return volumes;
}

}  // namespace ertvr
