// The compositing process (CP), paper 3.3 phases a-e: owns a set of screen tiles; per frame it builds
// list M for each tile, answers the renderers' transparency requests from the composited prefix,
// composites their subimages in M order (buffering early ones, TileCompositor), and when every
// renderer has finished sends its tiles' final pixels to the launcher. A request marked
// holdUntilReady is kept until its block is ready for the tile (TileCompositor::ready) and answered
// then, exact. A state machine driven by its messages (handle()), over whichever Transport it is
// given: ZeroMQ in ertvr-composite, the simulated transport in `ertvr simulate`.
#pragma once

#include "fault_injection.hpp"
#include "log.hpp"
#include "service.hpp"
#include "session.hpp"
#include "tile_compositor.hpp"

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace ertvr::service {

class CompositorService : public Service {
public:
    CompositorService(const ServiceOptions& options, Logger& log, Transport& transport)
        : Service(options, log, transport), fault_(proto::Role::Compositor) {}

private:
    bool handle(Incoming& in) override;
    void onSetup(const proto::Setup& setup);
    // A live session's new scene between frames: only the image size (the tile grid) and the frame
    // plans' camera matter here, both in the session.
    void onRestyle(const proto::Restyle& restyle);
    void onSessionEnd() override;
    // The blocks' occupied cells, which cut the footprints of every later frame's lists M.
    void onOccupancy(const proto::Occupancy& o);
    void onFrameStart(const proto::FrameStart& start);
    void onTransparencyRequest(const std::string& peer, const proto::TransparencyRequest& request);
    // One piece of a transparency request: answered now, or held until the block is ready for the tile.
    void onRequestedPiece(const std::string& peer, const proto::TransparencyRequest& request, const proto::TilePiece& piece);
    void onSubimage(const proto::Subimage& sub);
    void onRendererFinish(const proto::RendererFinish& finish);
    void finishFrame();
    // Sends batch `b` to the launcher, its tiles' pixels swapped in (once per frame).
    void sendBatch(std::size_t b);
    // The session's tiles and batches, built once per session (setup, restyle) and reused by every
    // frame: built anew each frame, they (with the reply) were a third of a frame's allocations.
    void buildTiles();
    TileCompositor* tile(std::uint32_t frameId, std::uint32_t tileId, const char* what);
    // The transparency of `block` over `piece` of the current frame, for `peer`: added to the reply
    // for (peer, block) that sendReplies() sends once the message at hand is handled.
    void reply(const std::string& peer, TileCompositor& t, std::uint32_t block, const proto::TilePiece& piece);
    void sendReplies();
    // The prefix of `tileId` reached `blockId`: the requests held for it are answered, now exact.
    void answerHeld(int tileId, int blockId);

    std::unique_ptr<Session> session_;
    std::optional<std::uint32_t> frame_;
    std::map<int, TileCompositor> tiles_;  // this compositor's tiles, reset at each frame's start
    std::vector<PixelRect> pieces_;        // a tile's pieces, while its frame starts
    // The frame's TileBatch messages, each with its tiles' ids, rects and pixel buffers; the pixels
    // are swapped with the tiles' at the frame's end. Kept as messages: sending a TileBatch made a
    // proto::Message of it, a copy of every pixel.
    std::vector<proto::Message> batches_;
    // A batch goes as soon as its last tile is complete, so the image's transfer to the launcher
    // overlaps the rest of the frame (at p = 128 on a 2 GB/s link it was 2 ms after the last
    // subimage); batches of tiles with nothing to composite wait for the frame's end. By tile id:
    // its batch; by batch: its tiles not yet complete this frame, and whether it has gone.
    std::map<int, std::size_t> batchOf_;
    std::vector<std::size_t> batchTilesLeft_;
    std::vector<bool> batchSent_;
    // The replies made while one message is handled, one per (renderer, block): a subimage can make
    // a block ready in several tiles at once, and a request's pieces are mostly answered together.
    // The first repliesUsed_ are this message's; all keep their buffers for the next (kept as
    // messages: a TransparencyReply sent as such was copied into a proto::Message).
    struct PendingReply {
        std::string peer;
        proto::Message message = proto::TransparencyReply{};
    };
    std::vector<PendingReply> replies_;
    std::size_t repliesUsed_ = 0;
    std::uint32_t renderersFinished_ = 0;
    std::uint64_t requestsServed_ = 0, requestsHeld_ = 0;
    // (tile, block, peer) -> the piece held until the block is ready for the tile; and those held
    // ones already answered, whose duplicate (a renderer that stopped waiting) needs no second reply.
    using RequestKey = std::tuple<std::uint32_t, std::uint32_t, std::string>;
    std::map<RequestKey, proto::TilePiece> held_;
    std::set<RequestKey> answeredHeld_;
    std::set<std::string> disconnected_;  // renderers this frame's replies could not reach (said once each)
    TrafficByType receivedBefore_;  // at the frame's start
    FaultInjection fault_;
    std::optional<std::uint32_t> abandoned_;  // the frame a setup interrupted, whose stragglers are expected
    double cpuBefore_ = 0;          // CPU ms at the frame's start
};

}  // namespace ertvr::service
