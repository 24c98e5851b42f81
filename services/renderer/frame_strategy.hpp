// One interface for how a renderer renders a frame, one implementation per strategy:
//   PaperSchedule (renderer_paper.cpp): the block-cyclic method, list L in order, each block's
//     transparency fetched at its turn (global ERT, schedule paper), or none (local ERT, no ERT);
//   ReadySchedule (renderer_ready.cpp): global ERT, schedule ready, pieces rendered as their exact
//     transparency arrives;
//   SrcSwap (renderer_src.cpp): SRC and SRCLB, one box with local ERT and binary swap.
// Each sees its renderer only through FrameContext (frame_context.hpp): the shared steps (sending
// pieces, transparency requests, block rendering) stay in RendererService, behind that interface.
#pragma once

#include "frame_context.hpp"
#include "messages.hpp"

#include <memory>

namespace ertvr::service {

class FrameStrategy {
public:
    virtual ~FrameStrategy() = default;
    // Renders the frame, sends its pieces and the finish.
    virtual void renderFrame(const proto::FrameStart& start) = 0;
    // A binary-swap piece that came outside a frame (a partner ahead of this renderer); kept by
    // strategies that swap, dropped by the others.
    virtual void onSwapPiece(proto::SwapPiece&& /*piece*/) {}
};

// The strategy of the renderer's current setup: its method, ERT mode and schedule.
std::unique_ptr<FrameStrategy> makeFrameStrategy(FrameContext& renderer, const proto::Setup& setup);

// The implementations' makers, each beside its strategy.
std::unique_ptr<FrameStrategy> makePaperSchedule(FrameContext& renderer);
std::unique_ptr<FrameStrategy> makeReadySchedule(FrameContext& renderer);
std::unique_ptr<FrameStrategy> makeSrcSwap(FrameContext& renderer);

}  // namespace ertvr::service
