// The owner of one screen tile during a frame (paper 3.3, phases a-e): it composites the subimages
// of the blocks that overlap the tile in their front-to-back order (list M), buffers those that
// arrive early, and answers transparency requests from what is composited so far. The front-to-back
// operator is associative, so the result does not depend on the arrival order.
//
// Each block of M covers a piece of the tile (its footprint there). Only blocks whose pieces overlap
// have an order to keep: a block is composited as soon as every block in front of it in M whose
// piece overlaps its own is composited, so every pixel still sees its blocks front to back (the same
// operations in the same order as a strict walk of M: the same bits). Readiness: a block is ready
// when every block in front of it whose piece overlaps its own is composited; the transparency over
// its piece is then final, exact. Each time a block becomes ready, a listener hears of it (the
// compositor answers the requests it held for it) and the staleness of what was served for it before
// is measured.
#pragma once

#include "ray_caster.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <vector>

namespace ertvr {

class TileCompositor {
public:
    // `order` is list M: the ids of every block whose footprint overlaps the tile, front to back;
    // `pieces` their footprints (clipped to the tile or not), in the same order. Without pieces every
    // block covers the whole tile: then blocks are composited strictly in M order.
    TileCompositor(int tileId, const PixelRect& rect, std::vector<int> order, std::vector<PixelRect> pieces = {});

    // Takes block `blockId`'s subimage for this tile: `pixels` holds (r, g, b, T) for every pixel of
    // `rect` (premultiplied colour; rect may be empty: nothing rendered there). Throws
    // std::invalid_argument for a block not in M, a second subimage of a block, or a rect outside the
    // tile or the block's piece.
    void accept(int blockId, const PixelRect& rect, const float* pixels);

    // The transparency composited so far over `rect` (inside the tile), row by row.
    void transparency(const PixelRect& rect, float* out) const;

    // Whether every block in front of `blockId` in M whose piece overlaps its own is composited (a
    // block not in M: false).
    bool ready(int blockId) const;
    // The transparency for block `blockId` over `rect` (as transparency()); remembers its mean, to be
    // compared with the exact mean when the block becomes ready. Returns ready(blockId).
    bool serve(int blockId, const PixelRect& rect, float* out);
    // Called with a block's id when it becomes ready, before its subimage is composited (not for the
    // blocks ready from the start, nothing in front of them overlapping).
    void onReady(std::function<void(int blockId)> listener) { listener_ = std::move(listener); }

    // Over the serve() calls whose block has become ready: sums of the mean T served and of the exact
    // mean T over the same rects, and their count.
    struct Staleness {
        double servedSum = 0, exactSum = 0;
        std::uint64_t count = 0;
    };
    const Staleness& staleness() const { return staleness_; }

    bool complete() const { return composited_ == order_.size(); }
    int tileId() const { return tileId_; }
    const PixelRect& rect() const { return rect_; }
    // (r, g, b, T) per pixel of the tile, row by row.
    const std::vector<float>& pixels() const { return pixels_; }
    // Hands the finished tile's pixels to whoever sends them, without a copy; pixels() is empty after.
    std::vector<float> takePixels() { return std::move(pixels_); }
    // How many blocks of M are composited.
    std::size_t composited() const { return composited_; }
    std::uint64_t bufferedEarly() const { return bufferedEarly_; }

private:
    struct Pending {
        PixelRect rect;
        std::vector<float> pixels;
    };
    struct Served {
        PixelRect rect;
        double meanT;
    };
    void composite(std::size_t index, const PixelRect& rect, const float* pixels);
    bool inside(const PixelRect& r, const PixelRect& outer) const;
    // Every block in front of `index` whose piece overlaps its piece is composited.
    bool inFrontDone(std::size_t index) const;
    double meanTransparency(const PixelRect& rect) const;
    // Block `index` became ready: measure what was served for it and tell the listener.
    void becameReady(std::size_t index);

    int tileId_;
    PixelRect rect_;
    std::vector<int> order_;
    std::vector<PixelRect> pieces_;         // by index in M, clipped to the tile
    std::vector<std::vector<std::size_t>> behind_;  // by index in M: the later blocks whose pieces overlap it
    std::map<int, std::size_t> position_;   // block id -> index in M
    std::vector<bool> received_, done_, ready_;
    std::size_t composited_ = 0;
    std::map<std::size_t, Pending> pending_;  // by index in M
    std::vector<float> pixels_;
    std::uint64_t bufferedEarly_ = 0;
    std::multimap<std::size_t, Served> served_;  // by index in M, until the block is ready
    Staleness staleness_;
    std::function<void(int)> listener_;
};

}  // namespace ertvr
