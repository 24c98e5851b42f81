#include "volume_resample.hpp"

#include "parallel_for.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace ertvr {
namespace {

// For one axis: the source cell each destination sample falls in and the weight of its upper voxel.
struct AxisMap {
    std::vector<int> lower;
    std::vector<double> weight;
};

AxisMap mapAxis(int oldSize, int newSize) {
    AxisMap map;
    map.lower.resize(static_cast<std::size_t>(newSize));
    map.weight.resize(static_cast<std::size_t>(newSize));
    for (int i = 0; i < newSize; ++i) {
        // Source index coordinate of sample i; computed as a ratio so the last sample lands exactly on
        // the last source voxel.
        const double u = (oldSize > 1 && newSize > 1)
                             ? static_cast<double>(i) * (oldSize - 1) / (newSize - 1)
                             : 0.0;
        const int lower = std::clamp(static_cast<int>(std::floor(u)), 0, std::max(oldSize - 2, 0));
        map.lower[static_cast<std::size_t>(i)] = lower;
        map.weight[static_cast<std::size_t>(i)] = oldSize > 1 ? u - lower : 0.0;
    }
    return map;
}

}  // namespace

Volume resampleTrilinear(const Volume& in, std::array<int, 3> newDims) {
    std::array<double, 3> spacing = in.spacing;
    for (int a = 0; a < 3; ++a)
        if (in.dims[a] > 1 && newDims[a] > 1) spacing[a] = in.spacing[a] * (in.dims[a] - 1) / (newDims[a] - 1);
    Volume out(newDims, spacing);
    out.sourceType = in.sourceType;

    const AxisMap mx = mapAxis(in.dims[0], newDims[0]);
    const AxisMap my = mapAxis(in.dims[1], newDims[1]);
    const AxisMap mz = mapAxis(in.dims[2], newDims[2]);
    // Neighbour offsets; zero along an axis of one voxel, so no read leaves the volume.
    const std::size_t dx = in.dims[0] > 1 ? 1 : 0;
    const std::size_t dy = in.dims[1] > 1 ? static_cast<std::size_t>(in.dims[0]) : 0;
    const std::size_t dz = in.dims[2] > 1 ? static_cast<std::size_t>(in.dims[0]) * in.dims[1] : 0;

    auto slice = [&](int k) {
        const double wz = mz.weight[static_cast<std::size_t>(k)];
        for (int j = 0; j < newDims[1]; ++j) {
            const double wy = my.weight[static_cast<std::size_t>(j)];
            for (int i = 0; i < newDims[0]; ++i) {
                const double wx = mx.weight[static_cast<std::size_t>(i)];
                const float* v = in.values.data() + in.index(mx.lower[static_cast<std::size_t>(i)],
                                                            my.lower[static_cast<std::size_t>(j)],
                                                            mz.lower[static_cast<std::size_t>(k)]);
                auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
                const double c00 = lerp(v[0], v[dx], wx), c10 = lerp(v[dy], v[dy + dx], wx);
                const double c01 = lerp(v[dz], v[dz + dx], wx), c11 = lerp(v[dz + dy], v[dz + dy + dx], wx);
                out.at(i, j, k) = static_cast<float>(lerp(lerp(c00, c10, wy), lerp(c01, c11, wy), wz));
            }
        }
    };

    parallelFor(newDims[2], slice);
    return out;
}

}  // namespace ertvr
