// The rendering process (RP). With the paper's method (renderer_service.cpp), phases 1-6 of 3.3: it
// holds only its own blocks (plus a ghost layer); per frame it orders them front to back (list L) and
// for each block fetches the transparency of the block's footprint from the compositors that own
// those tiles, casts the pixels not yet opaque from that transparency on (global ERT), sends the
// subimage pieces to the tiles' owners, and finally reports that it has finished.
// With the baselines SRC and SRCLB (renderer_src.cpp): it holds one box of a block-block
// decomposition (plus SRCLB's margin), renders it with local ERT, and composites with the other
// renderers by binary swap.
#pragma once

#include "brick.hpp"
#include "fault_injection.hpp"
#include "kd_decomposition.hpp"
#include "log.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"
#include "service.hpp"
#include "session.hpp"
#include "transfer_function.hpp"
#include "zmq_transport.hpp"

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace ertvr::service {

class RendererService : public Service {
public:
    RendererService(const ServiceOptions& options, Logger& log)
        : Service(options, log), fault_(proto::Role::Renderer) {}

private:
    bool handle(Incoming& in) override;
    // A setup that arrives while a frame is being rendered: the launcher lost a service and deals the
    // work again, so this frame is abandoned (its late messages carry an old frame id and are
    // dropped) and the new setup takes over.
    struct FrameInterrupted {
        std::string peer;
        proto::Setup setup;
    };
    // What a wait inside a frame does with a message that is not the one it waits for: throws
    // FrameInterrupted for a setup, an error for a shutdown, otherwise logs and drops it.
    void unexpectedDuringFrame(Incoming& in, const char* when);
    struct OwnedBlock {
        int id;
        Brick brick;
    };
    struct FrameTotals {
        RenderCounters counters;
        std::uint32_t blocksRendered = 0, blocksCulled = 0;
        std::uint64_t transparencyRequests = 0;
    };

    void onSetup(const std::string& peer, const proto::Setup& setup);
    // Reads (or receives) the voxels this renderer holds and builds its bricks and macrocell ranges.
    void loadHoldings();
    // The launcher's BlockData pieces of `boxes` (setup with shipBlocks).
    std::vector<Volume> receiveShippedRegions(const std::vector<VoxelBox>& boxes);
    void renderFrame(const proto::FrameStart& start);
    // Asks the owners of `tiles` for the transparency in front of `block` over its footprint.
    void requestTransparency(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles,
                             FrameTotals& totals);
    // Waits for every reply to `block`'s requests (replies to other blocks' requests are kept for
    // them) and returns the transparency, one value per pixel of its footprint.
    std::vector<float> awaitTransparency(std::uint32_t frameId, int block);
    // SRC and SRCLB.
    void renderSrcFrame(const proto::FrameStart& start);
    proto::SwapPiece awaitSwapPiece(std::uint32_t frameId, int round);
    void sendPieces(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles,
                    const SubImage* sub);

    // The finish of a frame: its counters, its traffic since `sentBefore`, its CPU time since `cpuBefore`.
    proto::RendererFinish finishMessage(std::uint32_t frameId, const FrameTotals& totals, double renderMs,
                                        const TrafficByType& sentBefore, double cpuBefore) const;

    std::unique_ptr<Session> session_;
    std::vector<int> compositorSockets_;  // DEALER per compositor rank
    std::vector<OwnedBlock> owned_;
    struct TransparencyFetch {
        PixelRect footprint;
        std::vector<float> transparency;
        std::size_t pending = 0;
    };
    std::map<int, TransparencyFetch> fetches_;  // by block id, in the current frame
    std::unique_ptr<KdDecomposition> tree_;     // SRC and SRCLB: the nominal decomposition
    CellBox holdings_;                          // SRC and SRCLB: the cells this renderer holds
    std::vector<int> peerSockets_;              // SRC and SRCLB: DEALER per renderer rank (-1: itself)
    std::map<std::pair<std::uint32_t, int>, proto::SwapPiece> swapInbox_;  // by (frame, round): pieces that came early
    std::unique_ptr<TransferFunction> function_;
    std::unique_ptr<TransferTable> table_;
    std::unique_ptr<MacrocellGrid> grid_;
    std::unique_ptr<RayCaster> caster_;
    FaultInjection fault_;
};

}  // namespace ertvr::service
