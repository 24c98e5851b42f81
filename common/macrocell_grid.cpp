#include "macrocell_grid.hpp"

#include <algorithm>
#include <limits>
#include <type_traits>

namespace ertvr {

CellGeometry::CellGeometry(std::array<int, 3> volumeDims, int cellSize) : dims_(volumeDims), cellSize_(cellSize) {
    for (int a = 0; a < 3; ++a) cells_[a] = (dims_[a] + cellSize_ - 1) / cellSize_;
}

MacrocellGrid::MacrocellGrid(std::array<int, 3> volumeDims, int cellSize) : CellGeometry(volumeDims, cellSize) {
    const std::size_t n = cellCount();
    min_.assign(n, std::numeric_limits<float>::max());
    max_.assign(n, std::numeric_limits<float>::lowest());
    reach_.assign(n, 0);
    for (int a = 0; a < 3; ++a) {
        planes_[a].resize(static_cast<std::size_t>(cells()[a]) + 1);
        for (int c = 0; c <= cells()[a]; ++c) planes_[a][static_cast<std::size_t>(c)] = plane(a, c);
    }
}

void MacrocellGrid::computeRanges(const Brick& brick, const CellBox& region) {
    withVoxelType(brick.type(), [&](auto tag) {
        using T = typename decltype(tag)::type;
        const T* values = brick.values<T>();
        const std::array<int, 3>& origin = brick.origin();
        const std::size_t strideY = static_cast<std::size_t>(brick.dims()[0]),
                          strideZ = strideY * static_cast<std::size_t>(brick.dims()[1]);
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
                    T mn = std::numeric_limits<T>::max(), mx = std::numeric_limits<T>::lowest();
                    for (int k = lo[2]; k <= hi[2]; ++k)
                        for (int j = lo[1]; j <= hi[1]; ++j) {
                            const T* row = values + static_cast<std::size_t>(lo[0] - origin[0]) +
                                           strideY * static_cast<std::size_t>(j - origin[1]) +
                                           strideZ * static_cast<std::size_t>(k - origin[2]);
                            for (int i = 0; i <= hi[0] - lo[0]; ++i) {
                                mn = std::min(mn, row[i]);
                                mx = std::max(mx, row[i]);
                            }
                        }
                    const std::size_t index = cellIndex(cx, cy, cz);
                    min_[index] = static_cast<float>(mn);
                    max_[index] = static_cast<float>(mx);
                }
    });
}

void MacrocellGrid::classify(const TransferTable& table, bool skippingEnabled) {
    for (std::size_t i = 0; i < reach_.size(); ++i)
        reach_[i] = skippingEnabled && min_[i] <= max_[i] && table.transparentOver(min_[i], max_[i]) ? 1 : 0;
    // The chessboard distance to the nearest non-empty cell, by relaxation: an empty cell reaches
    // one further than the least of its 26 neighbours (a separable minimum over 3 cells along each
    // axis; beyond the grid counts as empty, since rays are clipped to the volume anyway).
    const std::array<int, 3> n = cells();
    std::vector<std::uint8_t> spread(reach_.size());
    const auto minAlong = [&](const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out, int axis) {
        const std::size_t stride = axis == 0 ? 1 : axis == 1 ? static_cast<std::size_t>(n[0]) : static_cast<std::size_t>(n[0]) * n[1];
        for (int z = 0; z < n[2]; ++z)
            for (int y = 0; y < n[1]; ++y)
                for (int x = 0; x < n[0]; ++x) {
                    const int at = axis == 0 ? x : axis == 1 ? y : z;
                    const std::size_t i = cellIndex(x, y, z);
                    std::uint8_t m = in[i];
                    if (at > 0) m = std::min(m, in[i - stride]);
                    if (at + 1 < n[axis]) m = std::min(m, in[i + stride]);
                    out[i] = m;
                }
    };
    std::vector<std::uint8_t> next(reach_.size());
    for (int round = 1; round < kMaxReach; ++round) {
        minAlong(reach_, next, 0);
        minAlong(next, spread, 1);
        minAlong(spread, next, 2);
        bool changed = false;
        for (std::size_t i = 0; i < reach_.size(); ++i)
            if (reach_[i] != 0 && next[i] + 1 > reach_[i]) {
                reach_[i] = static_cast<std::uint8_t>(std::min(next[i] + 1, kMaxReach));
                changed = true;
            }
        if (!changed) break;
    }
}

long long MacrocellGrid::emptyCellCount() const {
    long long n = 0;
    for (auto e : reach_) n += e != 0;
    return n;
}

CellBox MacrocellGrid::occupiedBox(const CellBox& region) const {
    CellBox box{region.hi, region.lo};  // grows from inside out; stays inverted while nothing is found
    for (int z = region.lo[2]; z < region.hi[2]; ++z)
        for (int y = region.lo[1]; y < region.hi[1]; ++y)
            for (int x = region.lo[0]; x < region.hi[0]; ++x) {
                if (empty(cellIndex(x, y, z))) continue;
                const int cell[3] = {x, y, z};
                for (int a = 0; a < 3; ++a) {
                    box.lo[a] = std::min(box.lo[a], cell[a]);
                    box.hi[a] = std::max(box.hi[a], cell[a] + 1);
                }
            }
    if (box.hi[0] <= box.lo[0]) return {region.lo, region.lo};
    return box;
}

}  // namespace ertvr
