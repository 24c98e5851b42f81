// Global ERT, schedule ready: one held request per (block, tile), all at once; a compositor answers
// each the moment the blocks in front of that piece are composited there, so every held reply is
// exact. The unit of work is the piece (a block's footprint in one tile): pieces of one block become
// ready at different times, and each is rendered (same rays, same samples) and sent as soon as it
// is. Of the pieces ready, the front-most goes first, unless one costs far less (pickNext). When none
// is ready within readyWaitMs, the front-most block's missing pieces are asked for at once, their
// transparency as it stands.
#include "frame_strategy.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

namespace ertvr::service {

class ReadySchedule : public FrameStrategy {
public:
    explicit ReadySchedule(FrameContext& renderer) : r_(renderer) {}

    void renderFrame(const proto::FrameStart& start) override {
        r_.runCyclicFrame(start, [&](const FramePlan& plan, const std::vector<Work>& work,
                                     FrameContext::FrameTotals& totals) {
            begin(start.frameId, plan, work, totals);
            run();
        });
    }

private:
    using Work = FrameContext::Work;
    struct Piece {
        std::size_t work;
        int tile;
        PixelRect rect;
    };
    struct BlockProgress {
        std::size_t piecesLeft = 0;
        bool rendered = false, exact = true;
    };

    // Asks for every piece's transparency, held, and lays out the frame's pieces.
    void begin(std::uint32_t frameId, const FramePlan& plan, const std::vector<Work>& work,
               FrameContext::FrameTotals& totals) {
        frameId_ = frameId;
        plan_ = &plan;
        work_ = &work;
        totals_ = &totals;
        for (const Work& w : work) r_.requestTransparency(frameId, w, true, totals);
        pieces_.clear();
        for (std::size_t i = 0; i < work.size(); ++i)
            for (int t : work[i].tiles)
                pieces_.push_back({i, t, intersect(work[i].footprint, r_.session().tiles.rect(t))});
        progress_.assign(work.size(), BlockProgress{});
        for (const Piece& p : pieces_) ++progress_[p.work].piecesLeft;
        pieceOf_.clear();
        for (std::size_t i = 0; i < pieces_.size(); ++i) pieceOf_[{work[pieces_[i].work].block->id, pieces_[i].tile}] = i;
        eps_ = r_.epsilon();
        readyWait_ = std::chrono::milliseconds(r_.session().setup.frame.readyWaitMs);
        arrived_.clear();
        estimatedCost_.assign(pieces_.size(), 0.0);
        arrivals_.clear();
        left_ = pieces_.size();
        forced_.assign(work.size(), false);
        front_ = 0;
    }

    void run() {
        while (left_ > 0) {
            // The front-most piece whose transparency is in; none within readyWait: the front-most
            // piece, with its transparency as it stands. (Replies are read only when no piece is known
            // to be ready: a zero-timeout receive would poll for a whole millisecond.)
            const auto deadline = r_.transport().now() + readyWait_;
            while (arrived_.empty() && left_ > 0) {  // (the last pieces may all be culled on arrival)
                const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - r_.transport().now());
                if (wait.count() <= 0 || !r_.receiveReply(frameId_, wait, *totals_, &arrivals_)) break;
                takeArrivals();
            }
            if (left_ == 0) break;
            if (arrived_.empty() && !forceFront()) continue;
            // Replies already here may make a piece further front ready: take them before choosing (a
            // zero timeout checks without waiting).
            while (r_.receiveReply(frameId_, std::chrono::milliseconds(0), *totals_, &arrivals_)) takeArrivals();
            if (left_ == 0) break;
            if (arrived_.empty()) continue;
            const std::size_t pick = pickNext();
            finishPiece(pick, tInOf(pieces_[pick]));
        }
    }

    // The front-most ready piece, or the cheapest ready one if it costs under kCheapPiece of that.
    // Why: a tile's pieces are a chain in depth, and a piece that takes microseconds (its rays nearly
    // all stopped in front) can hold the rest of its tile's chain behind a renderer's larger pieces.
    // Followed message by message in a simulated CT head frame at p = 128: two such waits of 0.5 and
    // 0.9 ms on the frame's critical chain.
    std::size_t pickNext() const {
        const std::size_t front = *arrived_.begin();
        std::size_t pick = front;
        for (std::size_t i : arrived_)
            if (estimatedCost_[i] < kCheapPiece * estimatedCost_[front] && estimatedCost_[i] < estimatedCost_[pick]) pick = i;
        return pick;
    }
    static constexpr double kCheapPiece = 0.75;

    // The front-most block with a piece left: every piece of it still waiting is asked for again, to
    // be answered at once (once per block, so a slow peer costs readyWait per block). Returns whether
    // a piece can go.
    bool forceFront() {
        while (front_ < pieces_.size() && (!r_.fetching(blockOf(pieces_[front_])) ||
                                           fetchOf(pieces_[front_]).arrived.count(pieces_[front_].tile)))
            ++front_;
        const std::size_t w = pieces_[front_].work;
        const int block = (*work_)[w].block->id;
        if (!forced_[w]) {
            forced_[w] = true;
            r_.requestNow(frameId_, block, std::vector<int>(r_.fetch(block).missing.begin(), r_.fetch(block).missing.end()),
                          *totals_);
        }
        // Until a piece can go, or the forced block's replies are all in (its pieces may all have been
        // culled on arrival, the last pieces of the frame among them).
        while (arrived_.empty() && r_.fetching(block) && !r_.fetch(block).missing.empty()) {
            r_.awaitReply(frameId_, block, *totals_, &arrivals_);
            takeArrivals();
        }
        return !arrived_.empty();
    }

    // New replies: a piece already opaque in front is sent as culled at once (it costs nothing here
    // and lets the compositor move on); the others wait their turn.
    void takeArrivals() {
        for (const auto& key : arrivals_) {
            const std::size_t i = pieceOf_.at(key);
            const std::vector<float> tIn = tInOf(pieces_[i]);
            arrived_.insert(i);
            // Its rays that will take samples, each about as long as the block's occupied cells are deep;
            // none: opaque in front.
            const float eps = eps_;
            const auto live = std::count_if(tIn.begin(), tIn.end(), [eps](float t) { return !(t < eps); });
            const CellBox& cells = r_.session().occupied[static_cast<std::size_t>(blockOf(pieces_[i]))];
            estimatedCost_[i] = static_cast<double>(live) * std::cbrt(static_cast<double>(cells.cellCount()));
            if (live == 0) finishPiece(i, tIn);
        }
        arrivals_.clear();
    }

    void finishPiece(std::size_t i, const std::vector<float>& tIn) {
        const Piece& p = pieces_[i];
        const Work& w = (*work_)[p.work];
        BlockProgress& b = progress_[p.work];
        b.exact = b.exact && fetchOf(p).arrived.at(p.tile);
        const std::vector<int> tile{p.tile};
        if (p.rect.isEmpty() || allOpaque(tIn)) {
            totals_->counters.pixelsSkippedOpaque += static_cast<std::uint64_t>(p.rect.area());
            r_.sendPieces(frameId_, w.block->id, p.rect, tile, nullptr);
        } else {
            if (!b.rendered) {
                b.rendered = true;
                r_.beforeBlockWork();
            }
            SubImage sub;
            totals_->counters += r_.castRays(w.block->brick, r_.session().blocks.block(w.block->id).cells,
                                             plan_->camera, p.rect, tIn.data(), sub);
            r_.sendPieces(frameId_, w.block->id, p.rect, tile, &sub);
        }
        arrived_.erase(i);
        --left_;
        if (--b.piecesLeft == 0) {
            ++(b.rendered ? totals_->blocksRendered : totals_->blocksCulled);
            ++(b.exact ? totals_->blocksExact : totals_->blocksStale);
            r_.endFetch(w.block->id);
        }
    }

    // The piece's transparency, row by row.
    std::vector<float> tInOf(const Piece& p) const {
        const FrameContext::TransparencyFetch& f = fetchOf(p);
        std::vector<float> t;
        t.reserve(static_cast<std::size_t>(p.rect.area()));
        for (int y = p.rect.y0; y < p.rect.y1; ++y) {
            const float* row = &f.transparency[static_cast<std::size_t>(y - f.footprint.y0) * f.footprint.width() +
                                               (p.rect.x0 - f.footprint.x0)];
            t.insert(t.end(), row, row + p.rect.width());
        }
        return t;
    }

    bool allOpaque(const std::vector<float>& tIn) const {
        const float eps = eps_;
        return std::all_of(tIn.begin(), tIn.end(), [eps](float t) { return t < eps; });
    }
    int blockOf(const Piece& p) const { return (*work_)[p.work].block->id; }
    FrameContext::TransparencyFetch& fetchOf(const Piece& p) const { return r_.fetch(blockOf(p)); }

    FrameContext& r_;
    // The current frame's.
    std::uint32_t frameId_ = 0;
    const FramePlan* plan_ = nullptr;
    const std::vector<Work>* work_ = nullptr;
    FrameContext::FrameTotals* totals_ = nullptr;
    std::vector<Piece> pieces_;                          // list L, then tile id
    std::vector<BlockProgress> progress_;                // by index in work
    std::map<std::pair<int, int>, std::size_t> pieceOf_;  // (block, tile) -> index in pieces_
    float eps_ = 0;
    std::chrono::milliseconds readyWait_{0};
    std::set<std::size_t> arrived_;              // pieces whose transparency is in, not yet done
    std::vector<double> estimatedCost_;          // by piece, once arrived: live rays x occupied depth
    std::vector<std::pair<int, int>> arrivals_;  // (block, tile) of the replies receiveReply took
    std::size_t left_ = 0;
    std::vector<bool> forced_;  // by block: its missing pieces were asked for at once
    std::size_t front_ = 0;     // every piece before it is done
};

std::unique_ptr<FrameStrategy> makeReadySchedule(FrameContext& renderer) {
    return std::make_unique<ReadySchedule>(renderer);
}

}  // namespace ertvr::service
