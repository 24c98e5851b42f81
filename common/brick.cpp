#include "brick.hpp"

#include <algorithm>

namespace ertvr {

Brick Brick::extract(const Volume& volume, std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    Brick brick;
    brick.ghost_ = ghost;
    for (int a = 0; a < 3; ++a) {
        brick.origin_[a] = lo[a] - ghost;
        brick.dims_[a] = hi[a] - lo[a] + 2 * ghost;
    }
    brick.values_.resize(static_cast<std::size_t>(brick.dims_[0]) * brick.dims_[1] * brick.dims_[2]);
    const auto clampTo = [](int v, int n) { return std::clamp(v, 0, n - 1); };
    std::size_t out = 0;
    for (int k = 0; k < brick.dims_[2]; ++k) {
        const int gk = clampTo(brick.origin_[2] + k, volume.dims[2]);
        for (int j = 0; j < brick.dims_[1]; ++j) {
            const int gj = clampTo(brick.origin_[1] + j, volume.dims[1]);
            const float* row = &volume.values[volume.index(0, gj, gk)];
            for (int i = 0; i < brick.dims_[0]; ++i)
                brick.values_[out++] = row[clampTo(brick.origin_[0] + i, volume.dims[0])];
        }
    }
    return brick;
}

}  // namespace ertvr
