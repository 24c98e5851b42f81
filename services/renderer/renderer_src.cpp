// The renderer's side of the baselines SRC and SRCLB (paper section 4): one box of a block-block
// decomposition, local ERT, and binary-swap compositing among the renderers, then the final piece
// goes to the launcher. SRCLB holds a margin around its box, so the launcher can move the split
// planes per viewpoint within it.
#include "frame_strategy.hpp"

#include "compositing.hpp"
#include "kd_decomposition.hpp"
#include "process_stats.hpp"

#include <stdexcept>

namespace ertvr::service {

namespace {

std::vector<float> copyRect(const SubImage& image, const PixelRect& r) {
    std::vector<float> out;
    out.reserve(4 * static_cast<std::size_t>(r.area()));
    for (int y = r.y0; y < r.y1; ++y) out.insert(out.end(), image.at(r.x0, y), image.at(r.x0, y) + 4 * r.width());
    return out;
}

// Composites a partner's pixels of `r` with this renderer's, in the order the decomposition says.
void compositeRect(SubImage& image, const PixelRect& r, const std::vector<float>& partner, bool partnerInFront) {
    for (int y = r.y0; y < r.y1; ++y) {
        float* mine = image.at(r.x0, y);
        const float* theirs = &partner[4 * static_cast<std::size_t>(y - r.y0) * r.width()];
        if (partnerInFront) compositeOver(theirs, mine, static_cast<std::size_t>(r.width()));
        else compositeUnder(mine, theirs, static_cast<std::size_t>(r.width()));
    }
}

}  // namespace

// Its state: the nominal decomposition, the cells it holds, its peers' sockets and the pieces that
// came early.
class SrcSwap : public FrameStrategy {
public:
    explicit SrcSwap(FrameContext& renderer)
        : r_(renderer),
          tree_(r_.session().geometry, static_cast<int>(r_.session().setup.renderers)),
          holdings_(r_.session().holdings(static_cast<int>(r_.session().setup.rank)).front().cells) {
        const proto::Setup& setup = r_.session().setup;
        for (std::size_t i = 0; i < setup.peerEndpoints.size(); ++i)
            peerSockets_.push_back(i == setup.rank ? -1 : r_.dealerTo(setup.peerEndpoints[i]));
    }

    void renderFrame(const proto::FrameStart& start) override;
    void onSwapPiece(proto::SwapPiece&& piece) override {
        swapInbox_[{piece.frameId, piece.round}] = std::move(piece);
    }

private:
    // Checks that the frame's split planes keep this renderer's box within what it holds.
    CellBox frameBox(const proto::FrameStart& start, const KdDecomposition& tree) const;
    // Binary swap of `full` with the peers; returns the final piece's rectangle.
    PixelRect swap(std::uint32_t frameId, const KdDecomposition& tree, const Camera& camera, SubImage& full);
    proto::SwapPiece awaitSwapPiece(std::uint32_t frameId, int round);

    FrameContext& r_;
    KdDecomposition tree_;             // the nominal decomposition
    CellBox holdings_;                 // the cells this renderer holds
    std::vector<int> peerSockets_;     // DEALER per renderer rank (-1: itself)
    std::map<std::pair<std::uint32_t, int>, proto::SwapPiece> swapInbox_;  // by (frame, round): pieces that came early
};

proto::SwapPiece SrcSwap::awaitSwapPiece(std::uint32_t frameId, int round) {
    for (;;) {
        const auto early = swapInbox_.find({frameId, round});
        if (early != swapInbox_.end()) {
            proto::SwapPiece piece = std::move(early->second);
            swapInbox_.erase(early);
            return piece;
        }
        auto in = r_.transport().receive(r_.replyTimeout());
        if (!in)
            throw std::runtime_error("frame " + std::to_string(frameId) + ": no binary-swap piece for round " +
                                     std::to_string(round) + " within " +
                                     std::to_string(r_.replyTimeout().count() / 1000) + " s; a renderer is gone");
        if (auto* piece = std::get_if<proto::SwapPiece>(&in->message)) {
            swapInbox_[{piece->frameId, piece->round}] = std::move(*piece);
        } else {
            r_.unexpectedDuringFrame(*in, " during binary swap");
        }
    }
}

CellBox SrcSwap::frameBox(const proto::FrameStart& start, const KdDecomposition& tree) const {
    const CellBox box = tree.box(static_cast<int>(r_.session().setup.rank));
    for (int a = 0; a < 3; ++a)
        if (box.lo[a] < holdings_.lo[a] || box.hi[a] > holdings_.hi[a])
            throw std::runtime_error("frame " + std::to_string(start.frameId) +
                                     ": the split planes move this renderer's box beyond the margin it holds");
    return box;
}

PixelRect SrcSwap::swap(std::uint32_t frameId, const KdDecomposition& tree, const Camera& camera, SubImage& full) {
    const proto::Setup& setup = r_.session().setup;
    const SwapSchedule schedule = binarySwapSchedule(tree, static_cast<int>(setup.rank), camera, setup.spacing, full.rect);
    for (const SwapStep& step : schedule.steps) {
        const int socket = peerSockets_.at(static_cast<std::size_t>(step.partner));
        if (step.kind != SwapStep::Kind::ReceiveAll)
            r_.transport().send(socket, proto::SwapPiece{frameId, step.round, step.send, copyRect(full, step.send)});
        if (step.kind == SwapStep::Kind::SendAll) continue;
        const proto::SwapPiece piece = awaitSwapPiece(frameId, step.round);
        if (piece.rect.x0 != step.keep.x0 || piece.rect.y0 != step.keep.y0 || piece.rect.x1 != step.keep.x1 ||
            piece.rect.y1 != step.keep.y1)
            throw std::runtime_error("frame " + std::to_string(frameId) + ": binary-swap round " +
                                     std::to_string(step.round) + " brought another rectangle than this renderer keeps");
        compositeRect(full, step.keep, piece.pixels, step.partnerInFront);
        r_.transport().spent({0, 0, static_cast<std::uint64_t>(step.keep.area())});
    }
    return schedule.finalPiece;
}

void SrcSwap::renderFrame(const proto::FrameStart& start) {
    const auto begin = r_.transport().now();
    const TrafficByType sentBefore = r_.transport().sent();
    const double cpuBefore = r_.transport().cpuMilliseconds();
    const Session& session = r_.session();
    const KdDecomposition tree = start.splits.empty() ? tree_ : tree_.withSplits(start.splits);
    const CellBox box = frameBox(start, tree);

    const Camera camera = Camera::fromView(session.scene.camera, start.view, session.volume, session.scene.image.width,
                                           session.scene.image.height);
    const PixelRect image{0, 0, session.scene.image.width, session.scene.image.height};
    // Local ERT (every box starts at T = 1), the rays of the box's footprint; the rest stays blank.
    SubImage sub;
    const RenderCounters counters =
        r_.castRays(r_.ownedBlocks().front().brick, box, camera,
                    camera.footprint(session.geometry.worldBox(box, session.setup.spacing)), nullptr, sub);
    const double renderMs = std::chrono::duration<double, std::milli>(r_.transport().now() - begin).count();
    SubImage full;
    full.reset(image);
    for (int y = sub.rect.y0; y < sub.rect.y1; ++y)
        std::copy_n(sub.at(sub.rect.x0, y), 4 * sub.rect.width(), full.at(sub.rect.x0, y));

    const PixelRect finalPiece = swap(start.frameId, tree, camera, full);
    r_.sendToLauncher(proto::TileResult{start.frameId, session.setup.rank, finalPiece, copyRect(full, finalPiece)});

    FrameContext::FrameTotals totals;
    totals.counters = counters;
    totals.blocksRendered = 1;
    r_.sendToLauncher(r_.finishMessage(start.frameId, totals, renderMs, sentBefore, cpuBefore));
}

std::unique_ptr<FrameStrategy> makeSrcSwap(FrameContext& renderer) { return std::make_unique<SrcSwap>(renderer); }

}  // namespace ertvr::service
