#include "brick.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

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

namespace {

// Copies the stored elements into `out` as T; false (and `out` unfinished) as soon as a value is not
// exactly a T.
template <class T, class Source>
bool copyAs(std::vector<std::byte>& out, const std::array<int, 3>& dims, const Source& source) {
    out.resize(static_cast<std::size_t>(dims[0]) * dims[1] * dims[2] * sizeof(T) + Brick::kPadding);
    T* values = reinterpret_cast<T*>(out.data());
    std::size_t next = 0;
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j) {
            const auto row = source(j, k);
            for (int i = 0; i < dims[0]; ++i) {
                const float v = row(i);
                if constexpr (std::is_same_v<T, float>) {
                    values[next++] = v;
                } else {
                    // Written so that NaN fails too.
                    if (!(v >= static_cast<float>(std::numeric_limits<T>::min()) &&
                          v <= static_cast<float>(std::numeric_limits<T>::max())))
                        return false;
                    const T t = static_cast<T>(v);
                    if (static_cast<float>(t) != v) return false;
                    values[next++] = t;
                }
            }
        }
    return true;
}

}  // namespace

Brick Brick::fromRegion(const Volume& region, std::array<int, 3> regionLo, std::array<int, 3> volumeDims,
                        std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    return build(region.values.data(), region.dims, region.sourceType, regionLo, volumeDims, lo, hi, ghost);
}

Brick Brick::fromRegion(const VoxelRegion& region, std::array<int, 3> regionLo, std::array<int, 3> volumeDims,
                        std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    return std::visit(
        [&](const auto& values) {
            return build(values.data(), region.dims, region.sourceType, regionLo, volumeDims, lo, hi, ghost);
        },
        region.values);
}

template <class S>
Brick Brick::build(const S* values, std::array<int, 3> regionDims, VoxelType sourceType, std::array<int, 3> regionLo,
                   std::array<int, 3> volumeDims, std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    const VoxelBox needed = sourceBox(volumeDims, lo, hi, ghost);
    for (int a = 0; a < 3; ++a)
        if (regionLo[a] > needed.lo[a] || regionLo[a] + regionDims[a] < needed.hi[a])
            throw std::invalid_argument("brick: the region starting at voxel (" + std::to_string(regionLo[0]) + ", " +
                                        std::to_string(regionLo[1]) + ", " + std::to_string(regionLo[2]) +
                                        ") does not cover the voxels " + toString(needed) + " the brick needs");
    Brick brick;
    brick.ghost_ = ghost;
    for (int a = 0; a < 3; ++a) {
        brick.origin_[a] = lo[a] - ghost;
        brick.dims_[a] = hi[a] - lo[a] + 2 * ghost;
    }
    // The volume index of a stored element, clamped to the volume (edge voxels repeat), then made
    // relative to the region.
    const auto sourceIndex = [&](int a, int stored) {
        return std::clamp(brick.origin_[a] + stored, 0, volumeDims[a] - 1) - regionLo[a];
    };
    const auto source = [&](int j, int k) {
        const S* row = values + static_cast<std::size_t>(regionDims[0]) *
                                    (static_cast<std::size_t>(sourceIndex(1, j)) +
                                     static_cast<std::size_t>(regionDims[1]) * static_cast<std::size_t>(sourceIndex(2, k)));
        return [row, &sourceIndex](int i) { return static_cast<float>(row[sourceIndex(0, i)]); };
    };
    // Voxels stored in an integer type stay in it; floats become the source type when every value is one.
    const VoxelType narrow = std::is_same_v<S, float> ? sourceType : voxelTypeOf<S>();
    const bool native = withVoxelType(narrow, [&](auto tag) {
        using T = typename decltype(tag)::type;
        return copyAs<T>(brick.storage_, brick.dims_, source);
    });
    brick.type_ = native ? narrow : VoxelType::Float32;
    if (!native) copyAs<float>(brick.storage_, brick.dims_, source);
    return brick;
}

float Brick::atGlobal(int i, int j, int k) const {
    const std::size_t index = static_cast<std::size_t>(i - origin_[0]) +
                              static_cast<std::size_t>(dims_[0]) *
                                  (static_cast<std::size_t>(j - origin_[1]) +
                                   static_cast<std::size_t>(dims_[1]) * static_cast<std::size_t>(k - origin_[2]));
    return withVoxelType(type_, [&](auto tag) {
        using T = typename decltype(tag)::type;
        return static_cast<float>(values<T>()[index]);
    });
}

}  // namespace ertvr
