// Built-in volumes, so the default scene and the tests need no download.
#pragma once

#include "volume.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ertvr {

enum class GeneratorKind {
    Hydrogen,  // probability density |psi_nlm|^2 of the hydrogen atom, scaled so the maximum is 1
    Slab,      // `value` inside a slab of `thickness` voxels centred in the box, normal to `axis`; 0 outside
    Sphere,    // `value` inside a ball of `radius` (fraction of the half extent of the box); 0 outside
    Noise,     // smooth value noise in [0, 1], deterministic for a given seed
};

struct GeneratorSpec {
    GeneratorKind kind = GeneratorKind::Hydrogen;
    std::array<int, 3> dims{64, 64, 64};
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    // hydrogen
    int n = 3, l = 2, m = 0;
    double extent = 0.0;  // half width of the box in Bohr radii; 0 picks 3 n^2
    // slab and sphere
    double value = 1.0;
    double thickness = 0.0;  // slab: voxels; 0 means the whole box
    int axis = 2;            // slab normal: 0 = x, 1 = y, 2 = z
    double radius = 0.8;     // sphere
    // noise
    std::uint64_t seed = 1;
    double feature = 8.0;  // noise: feature size in voxels
};

// Builds the volume; runs in parallel over slices. Parameters are assumed valid (the scene parser checks them).
Volume generateVolume(const GeneratorSpec& spec);

// The voxels of `box` (non-empty, inside spec.dims) exactly as generateVolume gives them, holding only
// the box: hydrogen's normalisation still takes the maximum over the whole grid, evaluated voxel by
// voxel, which costs as much time as generating the whole volume. A box that is empty or reaches
// outside the grid throws std::invalid_argument naming it.
Volume generateVolumeRegion(const GeneratorSpec& spec, const VoxelBox& box);
// Several regions at once: the hydrogen density's normalisation (the peak over the whole grid) is
// computed once for all of them.
std::vector<Volume> generateVolumeRegions(const GeneratorSpec& spec, const std::vector<VoxelBox>& boxes);

}  // namespace ertvr
