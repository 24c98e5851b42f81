#include "macrocell_grid.hpp"

#include <limits>

namespace ertvr {

CellGeometry::CellGeometry(std::array<int, 3> volumeDims, int cellSize) : dims_(volumeDims), cellSize_(cellSize) {
    for (int a = 0; a < 3; ++a) cells_[a] = (dims_[a] + cellSize_ - 1) / cellSize_;
}

MacrocellGrid::MacrocellGrid(std::array<int, 3> volumeDims, int cellSize) : CellGeometry(volumeDims, cellSize) {
    const std::size_t n = cellCount();
    min_.assign(n, std::numeric_limits<float>::max());
    max_.assign(n, std::numeric_limits<float>::lowest());
    empty_.assign(n, 0);
}

void MacrocellGrid::computeRanges(const Brick& brick, const CellBox& region) {
    // Samples in cell c lie in voxel coordinates [cM - 0.5, (c+1)M - 0.5]; trilinear interpolation
    // there reads voxels cM - 1 .. (c+1)M, and nearest-neighbour a subset of them.
    for (int cz = region.lo[2]; cz < region.hi[2]; ++cz)
        for (int cy = region.lo[1]; cy < region.hi[1]; ++cy)
            for (int cx = region.lo[0]; cx < region.hi[0]; ++cx) {
                std::array<int, 3> lo{}, hi{};
                const std::array<int, 3> c{cx, cy, cz};
                for (int a = 0; a < 3; ++a) {
                    lo[a] = std::max(firstVoxel(a, c[a]) - 1, 0);
                    hi[a] = std::min(firstVoxel(a, c[a] + 1), volumeDims()[a] - 1);
                }
                float mn = std::numeric_limits<float>::max(), mx = std::numeric_limits<float>::lowest();
                for (int k = lo[2]; k <= hi[2]; ++k)
                    for (int j = lo[1]; j <= hi[1]; ++j)
                        for (int i = lo[0]; i <= hi[0]; ++i) {
                            const float v = brick.atGlobal(i, j, k);
                            mn = std::min(mn, v);
                            mx = std::max(mx, v);
                        }
                const std::size_t index = cellIndex(cx, cy, cz);
                min_[index] = mn;
                max_[index] = mx;
            }
}

void MacrocellGrid::classify(const TransferTable& table, bool skippingEnabled) {
    for (std::size_t i = 0; i < empty_.size(); ++i)
        empty_[i] = skippingEnabled && min_[i] <= max_[i] && table.transparentOver(min_[i], max_[i]) ? 1 : 0;
}

long long MacrocellGrid::emptyCellCount() const {
    long long n = 0;
    for (auto e : empty_) n += e;
    return n;
}

}  // namespace ertvr
