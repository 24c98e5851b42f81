// The renderer's side of the baselines SRC and SRCLB (paper section 4): one box of a block-block
// decomposition, local ERT, and binary-swap compositing among the renderers, then the final piece
// goes to the launcher. SRCLB holds a margin around its box, so the launcher can move the split
// planes per viewpoint within it.
#include "renderer_service.hpp"

#include "compositing.hpp"
#include "process_stats.hpp"

#include <stdexcept>

namespace ertvr::service {

proto::SwapPiece RendererService::awaitSwapPiece(std::uint32_t frameId, int round) {
    for (;;) {
        const auto early = swapInbox_.find({frameId, round});
        if (early != swapInbox_.end()) {
            proto::SwapPiece piece = std::move(early->second);
            swapInbox_.erase(early);
            return piece;
        }
        auto in = transport_.receive(options_.replyTimeout);
        if (!in)
            throw std::runtime_error("frame " + std::to_string(frameId) + ": no binary-swap piece for round " +
                                     std::to_string(round) + " within " +
                                     std::to_string(options_.replyTimeout.count() / 1000) + " s; a renderer is gone");
        if (auto* piece = std::get_if<proto::SwapPiece>(&in->message)) {
            swapInbox_[{piece->frameId, piece->round}] = std::move(*piece);
        } else {
            unexpectedDuringFrame(*in, " during binary swap");
        }
    }
}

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

void RendererService::renderSrcFrame(const proto::FrameStart& start) {
    if (!caster_) throw std::runtime_error("frame start before setup");
    const auto begin = transport_.now();
    const TrafficByType sentBefore = transport_.sent();
    const double cpuBefore = transport_.cpuMilliseconds();
    const proto::Setup& setup = session_->setup;
    const int rank = static_cast<int>(setup.rank);
    const KdDecomposition tree = start.splits.empty() ? *tree_ : tree_->withSplits(start.splits);
    const CellBox box = tree.box(rank);
    for (int a = 0; a < 3; ++a)
        if (box.lo[a] < holdings_.lo[a] || box.hi[a] > holdings_.hi[a])
            throw std::runtime_error("frame " + std::to_string(start.frameId) +
                                     ": the split planes move this renderer's box beyond the margin it holds");

    const Camera camera = Camera::fromView(session_->scene.camera, start.view, session_->volume,
                                           session_->scene.image.width, session_->scene.image.height);
    const PixelRect image{0, 0, session_->scene.image.width, session_->scene.image.height};
    // Local ERT (every box starts at T = 1), the rays of the box's footprint; the rest stays blank.
    SubImage sub;
    const RenderCounters counters =
        castRays(owned_.front().brick, box, camera, camera.footprint(session_->geometry.worldBox(box, setup.spacing)),
                 nullptr, sub);
    const double renderMs = std::chrono::duration<double, std::milli>(transport_.now() - begin).count();
    SubImage full;
    full.reset(image);
    for (int y = sub.rect.y0; y < sub.rect.y1; ++y)
        std::copy_n(sub.at(sub.rect.x0, y), 4 * sub.rect.width(), full.at(sub.rect.x0, y));

    const SwapSchedule schedule = binarySwapSchedule(tree, rank, camera, setup.spacing, image);
    for (const SwapStep& step : schedule.steps) {
        const int socket = peerSockets_.at(static_cast<std::size_t>(step.partner));
        if (step.kind != SwapStep::Kind::ReceiveAll)
            transport_.send(socket, proto::SwapPiece{start.frameId, step.round, step.send, copyRect(full, step.send)});
        if (step.kind == SwapStep::Kind::SendAll) continue;
        const proto::SwapPiece piece = awaitSwapPiece(start.frameId, step.round);
        if (piece.rect.x0 != step.keep.x0 || piece.rect.y0 != step.keep.y0 || piece.rect.x1 != step.keep.x1 ||
            piece.rect.y1 != step.keep.y1)
            throw std::runtime_error("frame " + std::to_string(start.frameId) + ": binary-swap round " +
                                     std::to_string(step.round) + " brought another rectangle than this renderer keeps");
        compositeRect(full, step.keep, piece.pixels, step.partnerInFront);
        transport_.spent({0, 0, static_cast<std::uint64_t>(step.keep.area())});
    }
    sendToLauncher(proto::TileResult{start.frameId, setup.rank, schedule.finalPiece, copyRect(full, schedule.finalPiece)});

    FrameTotals totals;
    totals.counters = counters;
    totals.blocksRendered = 1;
    const proto::RendererFinish finish = finishMessage(start.frameId, totals, renderMs, sentBefore, cpuBefore);
    sendToLauncher(finish);
}

}  // namespace ertvr::service
