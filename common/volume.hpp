// A scalar volume held in memory, and a box of it in the type the file stores (VoxelRegion).
//
// Conventions (docs/design-notes.md §8, the same as VTK): voxel (i, j, k) has its centre at
// (i*sx, j*sy, k*sz); x varies fastest in memory. A Volume's values are stored as float after any
// rescale that the file asks for (NIfTI scl_slope/scl_inter), whatever type the file held.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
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

// Calls fn(std::type_identity<T>{}) with T the C++ type of `type` (the callee takes T as
// `typename decltype(tag)::type`): one place that turns the runtime voxel type into a template argument.
template <class Fn>
decltype(auto) withVoxelType(VoxelType type, Fn&& fn) {
    switch (type) {
        case VoxelType::UInt8: return fn(std::type_identity<std::uint8_t>{});
        case VoxelType::Int16: return fn(std::type_identity<std::int16_t>{});
        case VoxelType::UInt16: return fn(std::type_identity<std::uint16_t>{});
        case VoxelType::Float32: break;
    }
    return fn(std::type_identity<float>{});
}

// The inverse: the VoxelType of a C++ voxel type.
template <class T>
constexpr VoxelType voxelTypeOf() {
    if constexpr (std::is_same_v<T, std::uint8_t>) return VoxelType::UInt8;
    else if constexpr (std::is_same_v<T, std::int16_t>) return VoxelType::Int16;
    else if constexpr (std::is_same_v<T, std::uint16_t>) return VoxelType::UInt16;
    else return VoxelType::Float32;
}

// Voxels of a box as read, stored in the file's type (uint8, int16, uint16) unless a rescale or the
// scene's range mapping made fractions of them, then as float (so are float files and generators).
// What a renderer reads its blocks into before it builds their bricks: a uint8 share takes a quarter
// of the memory a Volume of floats would.
struct VoxelRegion {
    // Alternatives in the order of VoxelType, so values.index() is the stored type.
    using Values = std::variant<std::vector<std::uint8_t>, std::vector<std::int16_t>, std::vector<std::uint16_t>,
                                std::vector<float>>;
    std::array<int, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    VoxelType sourceType = VoxelType::Float32;  // the type the data had where it came from, as Volume's
    Values values;                              // dims[0]*dims[1]*dims[2] voxels, x fastest

    VoxelRegion() = default;
    // Zero voxels stored as `stored`.
    VoxelRegion(std::array<int, 3> d, std::array<double, 3> s, VoxelType stored, VoxelType source)
        : dims(d), spacing(s), sourceType(source) {
        withVoxelType(stored, [&](auto tag) {
            values.emplace<std::vector<typename decltype(tag)::type>>(static_cast<std::size_t>(d[0]) * d[1] * d[2]);
        });
    }
    // The volume's floats, moved.
    explicit VoxelRegion(Volume&& volume);

    VoxelType storedType() const { return static_cast<VoxelType>(values.index()); }
    std::size_t voxelCount() const { return static_cast<std::size_t>(dims[0]) * dims[1] * dims[2]; }
    std::size_t index(int i, int j, int k) const {
        return static_cast<std::size_t>(i) + static_cast<std::size_t>(dims[0]) *
                                                 (static_cast<std::size_t>(j) + static_cast<std::size_t>(dims[1]) * k);
    }
};

// The region as a Volume of floats (the values converted exactly; moved when they are floats).
Volume toVolume(VoxelRegion&& region);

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
