// The rendering process (RP): setup, holdings and the helpers every frame strategy uses (sending
// pieces, transparency requests, block rendering); each frame goes to the FrameStrategy the setup
// chose (frame_strategy.hpp). With the paper's method (renderer_paper.cpp), phases 1-6 of 3.3: it
// holds only its own blocks (plus a ghost layer); per frame it orders them front to back (list L) and
// for each block fetches the transparency of the block's footprint from the compositors that own
// those tiles, casts the pixels not yet opaque from that transparency on (global ERT), sends the
// subimage pieces to the tiles' owners, and finally reports that it has finished.
// Schedule paper (renderer_paper.cpp) takes the blocks in list L and fetches each one's transparency at its turn (answered
// at once, exact or not). Schedule ready (renderer_ready.cpp) asks for every block's transparency at the frame's start,
// held by the compositors until exact, and renders the first block of L whose replies are all in;
// when none is complete within readyWaitMs it fetches its front-most block's transparency as it stands.
// With the baselines SRC and SRCLB (renderer_src.cpp): it holds one box of a block-block
// decomposition (plus SRCLB's margin), renders it with local ERT, and composites with the other
// renderers by binary swap.
// It talks only through its Transport and keeps time only on the transport's clock: ertvr-render runs
// it over ZeroMQ, `ertvr simulate` runs hundreds of it over the simulated transport, where each
// renderer's frame runs as its own process of the virtual clock (one at a time), so the waits below
// advance virtual time.
#pragma once

#include "brick.hpp"
#include "fault_injection.hpp"
#include "frame_context.hpp"
#include "frame_strategy.hpp"
#include "kd_decomposition.hpp"
#include "log.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"
#include "render_delay.hpp"
#include "service.hpp"
#include "session.hpp"
#include "transfer_function.hpp"
#include "volume_io.hpp"

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace ertvr::service {

// The strategies reach it only through FrameContext (privately inherited: the service hands itself
// to makeFrameStrategy and to no one else).
class RendererService : public Service, private FrameContext {
public:
    RendererService(const ServiceOptions& options, Logger& log, Transport& transport)
        : Service(options, log, transport), fault_(proto::Role::Renderer) {}

private:
    bool handle(Incoming& in) override;
    // A setup that arrives while a frame is being rendered: the launcher lost a service and deals the
    // work again, so this frame is abandoned (its late messages carry an old frame id and are
    // dropped) and the new setup takes over.
    struct FrameInterrupted {
        proto::Setup setup;
    };

    void onSetup(const proto::Setup& setup);
    // A live session's new transfer function, render settings or image size, over the bricks held
    // (renderer_restyle.cpp); answers Ready with no block loaded.
    void onRestyle(const proto::Restyle& restyle);
    void onSessionEnd() override;
    // The Ready of a setup or a restyle: its blocks' occupied cells (paper's method), from the
    // classification. They are also this renderer's frame plans' from then on: it plans only its own
    // blocks, so it needs no one else's (only the compositors get the launcher's occupancy).
    proto::Ready readyMessage(std::uint32_t blocksLoaded);
    // Reads (or receives) the voxels this renderer holds and builds its bricks and macrocell ranges;
    // the bricks of `kept` it still holds are used as they are. Returns how many blocks it read.
    std::uint32_t loadHoldings(std::vector<OwnedBlock> kept);
    // The launcher's BlockData pieces of `boxes` (setup with shipBlocks): each holding goes to take as
    // its last slab arrives.
    void receiveShippedRegions(const std::vector<VoxelBox>& boxes, const RegionSink& take);
    // The complete fetch of `block`, counted as exact or stale; the fetch is gone afterwards.
    std::vector<float> takeTransparency(int block, FrameTotals& totals);

    // FrameContext (frame_context.hpp says what each does).
    const Session& session() const override { return *session_; }
    Transport& transport() override { return transport_; }
    std::chrono::milliseconds replyTimeout() const override { return options_.replyTimeout; }
    const std::vector<OwnedBlock>& ownedBlocks() const override { return owned_; }
    float epsilon() const override { return caster_->epsilon(); }
    void runCyclicFrame(const proto::FrameStart& start, const CyclicSchedule& schedule) override;
    void renderBlock(std::uint32_t frameId, const Work& w, const std::vector<float>& tIn, const FramePlan& plan,
                     FrameTotals& totals) override;
    void requestTransparency(std::uint32_t frameId, const Work& w, bool hold, FrameTotals& totals) override;
    void requestNow(std::uint32_t frameId, int block, const std::vector<int>& tiles, FrameTotals& totals) override;
    bool receiveReply(std::uint32_t frameId, std::chrono::milliseconds timeout, FrameTotals& totals,
                      std::vector<std::pair<int, int>>* arrivals = nullptr) override;
    void awaitReply(std::uint32_t frameId, int block, FrameTotals& totals,
                    std::vector<std::pair<int, int>>* arrivals = nullptr) override;
    std::vector<float> awaitTransparency(std::uint32_t frameId, int block, FrameTotals& totals) override;
    bool fetching(int block) const override { return fetches_.count(block) > 0; }
    TransparencyFetch& fetch(int block) override { return fetches_.at(block); }
    void endFetch(int block) override { fetches_.erase(block); }
    void beforeBlockWork() override {
        delay_.beforeBlock();
        fault_.countWork();
    }
    RenderCounters castRays(const Brick& brick, const CellBox& region, const Camera& camera, const PixelRect& rect,
                            const float* transparencyIn, SubImage& out) override;
    void sendPieces(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles,
                    const SubImage* sub) override;
    int dealerTo(const std::string& endpoint) override { return Service::dealerTo(endpoint); }
    void unexpectedDuringFrame(Incoming& in, const char* when) override;
    void sendToLauncher(const proto::Message& message) override { Service::sendToLauncher(message); }
    proto::RendererFinish finishMessage(std::uint32_t frameId, const FrameTotals& totals, double renderMs,
                                        const TrafficByType& sentBefore, double cpuBefore) const override;

    std::unique_ptr<Session> session_;
    // Sends one transparency_request to each compositor owning some of `tiles`, for all its pieces of
    // `footprint` (one message per compositor, not per tile: a block overlaps tens of tiles at scale).
    void sendRequests(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles, bool hold,
                      FrameTotals& totals);

    std::vector<int> compositorSockets_;  // DEALER per compositor rank
    // sendRequests' transparency_requests, one per compositor, kept as messages so that sending one
    // copies nothing and its pieces' storage serves every block.
    std::vector<proto::Message> requests_;
    std::vector<proto::Message> subimages_;  // to each compositor, its buffers kept for the next block
    std::vector<OwnedBlock> owned_;
    std::map<int, TransparencyFetch> fetches_;  // by block id, in the current frame
    std::unique_ptr<FrameStrategy> strategy_;   // the setup's, made once it is loaded
    std::unique_ptr<TransferFunction> function_;
    std::unique_ptr<TransferTable> table_;
    std::unique_ptr<MacrocellGrid> grid_;
    std::unique_ptr<RayCaster> caster_;
    FaultInjection fault_;
    RenderDelay delay_;
};

}  // namespace ertvr::service
