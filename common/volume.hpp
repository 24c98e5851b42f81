// A scalar volume held in memory.
//
// Conventions (NOTES.md section 8, the same as VTK): voxel (i, j, k) has its centre at
// (i*sx, j*sy, k*sz); x varies fastest in memory. Values are stored as float after any rescale
// that the file asks for (NIfTI scl_slope/scl_inter), whatever type the file held.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ertvr {

enum class VoxelType { UInt8, Int16, UInt16, Float32 };

std::string_view toString(VoxelType type);
std::size_t voxelSize(VoxelType type);

struct Volume {
    std::array<int, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    VoxelType sourceType = VoxelType::Float32;  // the type the data had where it came from
    std::vector<float> values;                  // dims[0]*dims[1]*dims[2] values, x fastest

    Volume() = default;
    Volume(std::array<int, 3> d, std::array<double, 3> s)
        : dims(d), spacing(s), values(static_cast<std::size_t>(d[0]) * d[1] * d[2], 0.0f) {}

    std::size_t voxelCount() const { return static_cast<std::size_t>(dims[0]) * dims[1] * dims[2]; }
    std::size_t index(int i, int j, int k) const {
        return static_cast<std::size_t>(i) + static_cast<std::size_t>(dims[0]) *
                                                 (static_cast<std::size_t>(j) + static_cast<std::size_t>(dims[1]) * k);
    }
    float at(int i, int j, int k) const { return values[index(i, j, k)]; }
    float& at(int i, int j, int k) { return values[index(i, j, k)]; }
};

// Half-open voxel box [lo, hi) per axis: the part of a volume a renderer holds or a reader cuts out.
struct VoxelBox {
    std::array<int, 3> lo{}, hi{};

    std::array<int, 3> dims() const { return {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}; }
};

// "[lo0,hi0)x[lo1,hi1)x[lo2,hi2)", for messages.
inline std::string toString(const VoxelBox& box) {
    std::string out;
    for (int a = 0; a < 3; ++a)
        out += (a ? ")x[" : "[") + std::to_string(box.lo[a]) + "," + std::to_string(box.hi[a]);
    return out + ")";
}

// Why `box` cannot be cut from a volume of `dims` voxels, or "" when it can.
inline std::string boxProblem(const VoxelBox& box, const std::array<int, 3>& dims) {
    for (int a = 0; a < 3; ++a)
        if (box.lo[a] >= box.hi[a]) return "is empty";
    for (int a = 0; a < 3; ++a)
        if (box.lo[a] < 0 || box.hi[a] > dims[a])
            return "reaches outside the " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                   std::to_string(dims[2]) + " voxels of the volume";
    return {};
}

}  // namespace ertvr
