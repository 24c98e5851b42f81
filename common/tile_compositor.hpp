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
#include <stdexcept>
#include <utility>
#include <vector>

namespace ertvr {

class TileCompositor {
public:
    // `order` is list M: the ids of every block whose footprint overlaps the tile, front to back;
    // `pieces` their footprints (clipped to the tile or not), in the same order. Without pieces every
    // block covers the whole tile: then blocks are composited strictly in M order.
    TileCompositor(int tileId, const PixelRect& rect, const std::vector<int>& order, const std::vector<PixelRect>& pieces = {});

    // Starts the tile afresh with a new list M and its pieces (as the constructor), keeping the
    // memory of every buffer: a compositor owns the same tiles frame after frame, and once the
    // buffers have grown to a session's lists a frame allocates nothing here.
    void reset(const std::vector<int>& order, const std::vector<PixelRect>& pieces = {});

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
    const std::vector<float>& pixels() const { return image_.pixels; }
    // Hands the finished tile's pixels to whoever sends them, without a copy, in exchange for the
    // sender's buffer (of the same size from the last frame), which reset() blanks for the next one.
    void swapPixels(std::vector<float>& other) { image_.pixels.swap(other); }
    // How many blocks of M are composited.
    std::size_t composited() const { return composited_; }
    std::uint64_t bufferedEarly() const { return bufferedEarly_; }

private:
    struct Pending {
        bool held = false;
        PixelRect rect;
        std::vector<float> pixels;
    };
    struct Served {
        PixelRect rect;
        double meanT;
    };
    void composite(std::size_t index, const PixelRect& rect, const float* pixels);
    bool inside(const PixelRect& r, const PixelRect& outer) const;
    double meanTransparency(const PixelRect& rect) const;
    // Block `index` became ready: measure what was served for it and tell the listener.
    void becameReady(std::size_t index);
    // Block `blockId`'s index in M, or npos.
    std::size_t indexOf(int blockId) const;
    static constexpr std::size_t npos = static_cast<std::size_t>(-1);

    int tileId_;
    PixelRect rect_;
    std::vector<int> order_;
    std::vector<PixelRect> pieces_;         // by index in M, clipped to the tile
    // The vectors of vectors below are by index in M and only ever grow, so that the inner ones keep
    // their memory from frame to frame; past order_.size() they are unused.
    std::vector<std::vector<std::size_t>> behind_;  // the later blocks whose pieces overlap it
    // How many blocks in front whose pieces overlap it are not composited yet; 0 is ready. A count,
    // not a walk of M per composited block, which made a tile of n blocks cost n^3 (8x8 tiles, 24^3
    // blocks: 260 us a piece).
    std::vector<std::size_t> waiting_;
    // (block id, index in M), sorted by id: a map as large as the tile's list, not as the volume's
    // block count (a dense one was 110 KB a tile with 24^3 blocks: 1.8 GB for 16,384 tiles).
    std::vector<std::pair<int, std::size_t>> position_;
    std::vector<bool> received_;
    std::size_t composited_ = 0;
    std::vector<Pending> pending_;          // the subimages buffered early (held)
    SubImage image_;                        // the tile composited so far
    std::uint64_t bufferedEarly_ = 0;
    std::vector<std::vector<Served>> served_;  // what was served for each block until it is ready
    Staleness staleness_;
    std::function<void(int)> listener_;
};

}  // namespace ertvr
