// The compositing process (CP), paper 3.3 phases a-e: owns a set of screen tiles; per frame it builds
// list M for each tile, answers the renderers' transparency requests from the composited prefix,
// composites their subimages in M order (buffering early ones, TileCompositor), and when every
// renderer has finished sends its tiles' final pixels to the launcher.
#pragma once

#include "log.hpp"
#include "session.hpp"
#include "tile_compositor.hpp"
#include "zmq_transport.hpp"

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>

namespace ertvr::service {

struct CompositorOptions {
    std::string bind = "tcp://127.0.0.1:*";
    std::chrono::milliseconds idleTimeout{std::chrono::seconds(300)};
};

class CompositorService {
public:
    CompositorService(const CompositorOptions& options, Logger& log);
    // Prints "ENDPOINT <endpoint>" on stdout once bound (the launcher reads it), then serves until
    // Shutdown (returns 0) or a fatal error / idle timeout (returns 1).
    int run();

private:
    void onSetup(const std::string& peer, const proto::Setup& setup);
    void onFrameStart(const proto::FrameStart& start);
    void onTransparencyRequest(const std::string& peer, const proto::TransparencyRequest& request);
    void onSubimage(const proto::Subimage& sub);
    void onRendererFinish(const proto::RendererFinish& finish);
    void finishFrame();
    void fail(const std::string& text);
    TileCompositor* tile(std::uint32_t frameId, std::uint32_t tileId, const char* what);

    CompositorOptions options_;
    Logger& log_;
    ZmqTransport transport_;
    int router_ = -1;
    std::string launcher_;  // routing id of the launcher
    std::unique_ptr<Session> session_;
    std::optional<std::uint32_t> frame_;
    std::map<int, TileCompositor> tiles_;  // this compositor's tiles in the current frame
    std::uint32_t renderersFinished_ = 0;
    std::uint64_t requestsServed_ = 0;
    TrafficByType receivedBefore_;  // at the frame's start
    double cpuBefore_ = 0;          // CPU ms at the frame's start
};

}  // namespace ertvr::service
