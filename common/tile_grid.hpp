// The screen cut into sx x sy tiles (paper 3.4), dealt to c compositors. A compositor owns the
// accumulated transparency and the image of its tiles; screen-parallel compositing lets pieces of
// a subimage be composited while a block in front of other pieces is still being rendered.
#pragma once

#include "ray_caster.hpp"

#include <array>
#include <vector>

namespace ertvr {

class TileGrid {
public:
    // counts (sx, sy) >= 1, else std::invalid_argument. Tile i along x gets pixels
    // [floor(i*W/sx), floor((i+1)*W/sx)); tiles are empty when there are more tiles than pixels.
    TileGrid(int width, int height, std::array<int, 2> counts);

    int count() const { return counts_[0] * counts_[1]; }
    const std::array<int, 2>& counts() const { return counts_; }
    int width() const { return width_; }
    int height() const { return height_; }
    PixelRect rect(int tileId) const;  // id = tx + sx*ty

    // Tiles whose rect meets r (non-empty intersection), in id order.
    std::vector<int> overlapping(const PixelRect& r) const;

private:
    int width_, height_;
    std::array<int, 2> counts_;
    std::array<std::vector<int>, 2> bounds_;  // pixel boundaries of the tile columns and rows
};

class TileAssignment {
public:
    // owner(tx, ty) = (tx + ty) mod c, dealing each anti-diagonal of tiles to consecutive
    // compositors so every row and column is spread over them. When c exceeds the sx + sy - 1
    // anti-diagonals some compositor would get nothing; then the smallest m in [2, sx] for which
    // (tx + m*ty) mod c reaches every compositor is used (m = sx always does: it is row-major
    // order). Throws std::invalid_argument when compositors < 1 or compositors > tiles.
    TileAssignment(const TileGrid& tiles, int compositors);

    int owner(int tileId) const { return owners_.at(static_cast<std::size_t>(tileId)); }
    const std::vector<int>& tilesOf(int compositor) const { return tilesOf_.at(static_cast<std::size_t>(compositor)); }
    const std::vector<int>& owners() const { return owners_; }  // owner per tile id
    int compositors() const { return compositors_; }

private:
    int compositors_;
    std::vector<int> owners_;
    std::vector<std::vector<int>> tilesOf_;
};

}  // namespace ertvr
