// What a frame strategy (frame_strategy.hpp) may use of its renderer, and nothing more: the session
// it is set up for, the blocks it holds, the transport and its clock, the steps of a block-cyclic
// frame (list L around a schedule, the transparency fetches, rendering a block, sending pieces) and
// the finish. RendererService is its one implementation; each strategy sees the renderer only
// through this, so what a strategy depends on is listed here.
#pragma once

#include "brick.hpp"
#include "frame_plan.hpp"
#include "messages.hpp"
#include "ray_caster.hpp"
#include "session.hpp"
#include "transport.hpp"

#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace ertvr::service {

class FrameContext {
public:
    struct OwnedBlock {
        int id;
        Brick brick;
    };
    struct FrameTotals {
        RenderCounters counters;
        std::uint32_t blocksRendered = 0, blocksCulled = 0, blocksExact = 0, blocksStale = 0;
        std::uint64_t transparencyRequests = 0;
        double idleMs = 0;  // waiting for transparency replies
    };
    // A block of list L that is on screen, and the tiles its footprint overlaps.
    struct Work {
        const OwnedBlock* block;
        PixelRect footprint;
        std::vector<int> tiles;
    };
    // One block's transparency, as its tiles' replies come in.
    struct TransparencyFetch {
        PixelRect footprint;
        std::vector<float> transparency;
        std::set<int> missing;       // tiles whose reply has not come
        std::map<int, bool> arrived;  // tile -> whether its reply was exact
    };

    virtual const Session& session() const = 0;
    virtual Transport& transport() = 0;
    // How long any wait for a peer's answer may take before the peer counts as gone.
    virtual std::chrono::milliseconds replyTimeout() const = 0;
    virtual const std::vector<OwnedBlock>& ownedBlocks() const = 0;
    // The ray caster's opacity threshold: transparency below it is opaque.
    virtual float epsilon() const = 0;

    // The frame of the block-cyclic method around a schedule: the plan, the work of list L, and the
    // finish to the compositors and the launcher once `schedule` has rendered and sent the work.
    using CyclicSchedule = std::function<void(const FramePlan& plan, const std::vector<Work>& work, FrameTotals& totals)>;
    virtual void runCyclicFrame(const proto::FrameStart& start, const CyclicSchedule& schedule) = 0;
    // Culls the block (every pixel of tIn below epsilon) or renders it from tIn (empty: from T = 1)
    // and sends its pieces.
    virtual void renderBlock(std::uint32_t frameId, const Work& w, const std::vector<float>& tIn, const FramePlan& plan,
                             FrameTotals& totals) = 0;
    // Asks the owners of `tiles` for the transparency in front of `block` over its footprint; `hold`:
    // to be answered once exact.
    virtual void requestTransparency(std::uint32_t frameId, const Work& w, bool hold, FrameTotals& totals) = 0;
    // Asks again for `block`'s transparency in `tiles`, to be answered at once (each replaces the held
    // request, or finds its reply already on the way).
    virtual void requestNow(std::uint32_t frameId, int block, const std::vector<int>& tiles, FrameTotals& totals) = 0;
    // Waits up to `timeout` for one message; a transparency reply goes to its block's fetch (and its
    // (block, tile) to `arrivals` if given). Returns false when nothing came. The wait counts as idle.
    virtual bool receiveReply(std::uint32_t frameId, std::chrono::milliseconds timeout, FrameTotals& totals,
                              std::vector<std::pair<int, int>>* arrivals = nullptr) = 0;
    // receiveReply with the reply timeout, for a wait on `block`'s replies: nothing within it throws,
    // naming the block (a compositor is gone).
    virtual void awaitReply(std::uint32_t frameId, int block, FrameTotals& totals,
                            std::vector<std::pair<int, int>>* arrivals = nullptr) = 0;
    // Waits for every reply to `block`'s requests (replies to other blocks' requests are kept for
    // them) and returns the transparency, one value per pixel of its footprint.
    virtual std::vector<float> awaitTransparency(std::uint32_t frameId, int block, FrameTotals& totals) = 0;
    // The current frame's fetch of `block`: whether there is one, the fetch (std::out_of_range if
    // none), and its end once the block is done.
    virtual bool fetching(int block) const = 0;
    virtual TransparencyFetch& fetch(int block) = 0;
    virtual void endFetch(int block) = 0;
    // Before a block's first rays outside renderBlock: the configured delay and the fault injection's
    // count of work.
    virtual void beforeBlockWork() = 0;
    // The ray caster on the session's threads, its work reported to the transport (which charges it
    // in the simulation).
    virtual RenderCounters castRays(const Brick& brick, const CellBox& region, const Camera& camera,
                                    const PixelRect& rect, const float* transparencyIn, SubImage& out) = 0;
    // The pieces of `sub` (nullptr: culled) over `footprint`, one per tile, to the tiles' owners.
    virtual void sendPieces(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles,
                            const SubImage* sub) = 0;

    // The DEALER to a peer's endpoint, kept across sessions.
    virtual int dealerTo(const std::string& endpoint) = 0;
    // What a wait inside a frame does with a message that is not the one it waits for: abandons the
    // frame for a setup, throws for a shutdown, otherwise logs and drops it.
    virtual void unexpectedDuringFrame(Incoming& in, const char* when) = 0;
    virtual void sendToLauncher(const proto::Message& message) = 0;
    // The finish of a frame: its counters, its traffic since `sentBefore`, its CPU time since `cpuBefore`.
    virtual proto::RendererFinish finishMessage(std::uint32_t frameId, const FrameTotals& totals, double renderMs,
                                                const TrafficByType& sentBefore, double cpuBefore) const = 0;

protected:
    ~FrameContext() = default;
};

}  // namespace ertvr::service
