#include "tile_grid.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace ertvr {

TileGrid::TileGrid(int width, int height, std::array<int, 2> counts) : width_(width), height_(height), counts_(counts) {
    if (counts[0] < 1 || counts[1] < 1)
        throw std::invalid_argument("--tiles: " + std::to_string(counts[0]) + " x " + std::to_string(counts[1]) +
                                    " tiles; need at least 1 along each axis");
    if (width < 0 || height < 0) throw std::invalid_argument("tile grid: negative image size");
    const std::array<int, 2> extent{width, height};
    // At most one tile per pixel along each axis, so that no tile is empty: every tile then has an
    // owner with something to send, and the launcher's count of tiles to wait for is met.
    for (int a = 0; a < 2; ++a)
        if (counts[a] > extent[a])
            throw std::invalid_argument("--tiles: " + std::to_string(counts[a]) + " tiles along " + (a == 0 ? "x" : "y") +
                                        " but the image is only " + std::to_string(extent[a]) + " pixels " +
                                        (a == 0 ? "wide" : "high") + "; need at most one tile per pixel");
    for (int a = 0; a < 2; ++a)
        for (int i = 0; i <= counts[a]; ++i)
            bounds_[a].push_back(static_cast<int>(static_cast<long long>(i) * extent[a] / counts[a]));
}

PixelRect TileGrid::rect(int tileId) const {
    if (tileId < 0 || tileId >= count()) throw std::out_of_range("tile grid: no tile " + std::to_string(tileId));
    const int tx = tileId % counts_[0], ty = tileId / counts_[0];
    return {bounds_[0][tx], bounds_[1][ty], bounds_[0][tx + 1], bounds_[1][ty + 1]};
}

std::vector<int> TileGrid::overlapping(const PixelRect& r) const {
    std::vector<int> ids;
    if (r.isEmpty()) return ids;
    // Columns and rows separately: a tile meets r exactly when its column meets [x0, x1) and its
    // row meets [y0, y1); empty tiles meet nothing.
    const auto meets = [](int lo, int hi, int rlo, int rhi) { return lo < hi && lo < rhi && rlo < hi; };
    for (int ty = 0; ty < counts_[1]; ++ty) {
        if (!meets(bounds_[1][ty], bounds_[1][ty + 1], r.y0, r.y1)) continue;
        for (int tx = 0; tx < counts_[0]; ++tx)
            if (meets(bounds_[0][tx], bounds_[0][tx + 1], r.x0, r.x1)) ids.push_back(tx + counts_[0] * ty);
    }
    return ids;
}

TileAssignment::TileAssignment(const TileGrid& tiles, int compositors) : compositors_(compositors) {
    if (compositors < 1)
        throw std::invalid_argument("--tiles: " + std::to_string(compositors) + " compositors; need at least 1");
    if (compositors > tiles.count())
        throw std::invalid_argument("--tiles: " + std::to_string(tiles.count()) + " tiles for " +
                                    std::to_string(compositors) + " compositors; need s >= c");
    const int sx = tiles.counts()[0], sy = tiles.counts()[1];
    const auto deal = [&](int m) {
        owners_.resize(static_cast<std::size_t>(tiles.count()));
        tilesOf_.assign(static_cast<std::size_t>(compositors), {});
        for (int ty = 0; ty < sy; ++ty)
            for (int tx = 0; tx < sx; ++tx) {
                const int id = tx + sx * ty;
                owners_[static_cast<std::size_t>(id)] = static_cast<int>((tx + static_cast<long long>(m) * ty) % compositors);
                tilesOf_[static_cast<std::size_t>(owners_[static_cast<std::size_t>(id)])].push_back(id);
            }
        return std::none_of(tilesOf_.begin(), tilesOf_.end(), [](const auto& list) { return list.empty(); });
    };
    int m = 1;
    while (!deal(m)) ++m;
}

}  // namespace ertvr
