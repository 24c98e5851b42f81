// The owner of one screen tile during a frame (paper 3.3, phases a-e): it composites the subimages
// of the blocks that overlap the tile strictly in their front-to-back order (list M), buffers those
// that arrive early, and answers transparency requests from the prefix composited so far. The
// front-to-back operator is associative, so the result does not depend on the arrival order.
#pragma once

#include "ray_caster.hpp"

#include <cstdint>
#include <map>
#include <stdexcept>
#include <vector>

namespace ertvr {

class TileCompositor {
public:
    // `order` is list M: the ids of every block whose footprint overlaps the tile, front to back.
    TileCompositor(int tileId, const PixelRect& rect, std::vector<int> order);

    // Takes block `blockId`'s subimage for this tile: `pixels` holds (r, g, b, T) for every pixel of
    // `rect` (premultiplied colour; rect may be empty: nothing rendered there). Throws
    // std::invalid_argument for a block not in M, a second subimage of a block, or a rect outside the tile.
    void accept(int blockId, const PixelRect& rect, const float* pixels);

    // The transparency of the composited prefix over `rect` (inside the tile), row by row.
    void transparency(const PixelRect& rect, float* out) const;

    bool complete() const { return next_ == order_.size(); }
    int tileId() const { return tileId_; }
    const PixelRect& rect() const { return rect_; }
    // (r, g, b, T) per pixel of the tile, row by row.
    const std::vector<float>& pixels() const { return pixels_; }
    // How far the composited prefix reaches in M.
    std::size_t composited() const { return next_; }
    std::uint64_t bufferedEarly() const { return bufferedEarly_; }

private:
    struct Pending {
        PixelRect rect;
        std::vector<float> pixels;
    };
    void composite(const PixelRect& rect, const float* pixels);
    bool inside(const PixelRect& r) const;

    int tileId_;
    PixelRect rect_;
    std::vector<int> order_;
    std::map<int, std::size_t> position_;  // block id -> index in M
    std::vector<bool> received_;
    std::size_t next_ = 0;
    std::map<std::size_t, Pending> pending_;  // by index in M
    std::vector<float> pixels_;
    std::uint64_t bufferedEarly_ = 0;
};

}  // namespace ertvr
