// The launcher's side of a distributed frame. The paper's method: cuts the volume into blocks and
// deals them to the renderers (BlockAssignment), deals the tiles to the compositors, sends every
// service its Setup, then per frame starts the compositors, then the renderers, and gathers the final
// tiles. SRC and SRCLB: renderers only, one box each of a block-block decomposition; they composite
// by binary swap and send their final pieces; for SRCLB the launcher moves the split planes after
// every frame to balance the render times it was told.
#pragma once

#include "heartbeat_sender.hpp"
#include "image.hpp"
#include "kd_decomposition.hpp"
#include "cluster.hpp"
#include "frame_report.hpp"
#include "log.hpp"
#include "messages.hpp"
#include "scene.hpp"
#include "setup_progress.hpp"
#include "volume_io.hpp"
#include "zmq_transport.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ertvr::launcher {

// The fields of a Setup that come from the scene and its volume's header (the launcher fills in the
// decomposition, owners and options); shared with tools that reason about what a renderer holds.
proto::Setup sceneSetup(const Scene& scene, const VolumeHeader& header);

struct Options {
    proto::FrameOptions frame;  // the method, ERT mode, schedule and their knobs, sent in every Setup
    int marginVoxels = 0;  // SRCLB
    std::array<int, 3> blocks{4, 4, 4};
    std::array<int, 2> tiles{8, 8};
    int serviceThreads = 1;
    bool shipBlocks = false;  // send every renderer its voxels (paper phase 1) instead of letting it read them
    proto::PixelEncoding subimageEncoding = proto::PixelEncoding::Float32;  // precision of subimages on the wire
    std::chrono::seconds timeout{60};  // for every answer the launcher waits for
    // A connection silent this long (ZeroMQ heartbeats every peerTimeout / 4) counts as a lost service.
    std::chrono::milliseconds peerTimeout{5000};
    std::optional<service::CurveKeys> curve;  // CURVE: the launcher's key pair and the services' public key
    // At the end: Shutdown ends the services (they are this launcher's: --local, the simulation, or
    // --shutdown-services); otherwise Release ends only the session, and the services wait for the
    // next launcher.
    bool shutdownServices = true;
    // A service busy with another launcher's session refuses the setup; retry for up to this long
    // (0: fail at once, naming that session).
    std::chrono::seconds wait{0};
};

struct Frame {
    Image image;
    double wallMs = 0;          // report.wallMs
    std::uint64_t samples = 0;  // report.counters.samples
    FrameReport report;         // N total and per renderer, times, traffic, memory, recoveries
};

// Faults: every service connection is watched (ZeroMQ heartbeats, options.peerTimeout). When a
// renderer or compositor is lost, at setup or mid-frame, its blocks (or tiles) are dealt to the
// survivors, every survivor gets a new setup (renderers load or are shipped their new blocks), and the
// frame is rendered again from the start; the frame's stats list each recovery. With no renderer or
// no compositor left, render() throws.
class Launcher {
public:
    // Connects to the services over ZeroMQ (CURVE and peer watching as the options say, a heartbeat
    // thread) and sends them their Setup; waits until all are ready.
    Launcher(const Scene& scene, const ClusterEndpoints& endpoints, const Options& options,
                        service::Logger& log);
    // The same over `transport` (the simulation's): no heartbeat thread, CURVE or peer watching, and
    // every time in the stats on the transport's clock.
    Launcher(const Scene& scene, const ClusterEndpoints& endpoints, const Options& options,
                        service::Logger& log, service::Transport& transport);
    ~Launcher();

    Frame render(int viewIndex);
    // A view that need not be one of the scene's (a live session's camera).
    Frame render(const ViewSpec& view);
    // Between frames, the block-cyclic method only: `next` is the scene with another transfer
    // function, render settings, projection or image size over the same volume and macrocells
    // (std::invalid_argument naming the field otherwise). Every service gets a Restyle and rebuilds
    // its tables from what it holds; only when `next` needs a wider ghost layer than the bricks have
    // (shading turned on) is it a new setup, and the renderers read their blocks again. Returns the
    // blocks the renderers read for it (0 for a restyle).
    std::uint64_t restyle(const Scene& next);
    // Between frames: another ERT mode or schedule, a new setup of the same blocks (the renderers keep
    // their bricks unless blocks are shipped). Returns the blocks the renderers read for it.
    std::uint64_t changeModes(proto::ErtMode ert, proto::Schedule schedule);
    proto::ErtMode ert() const { return options_.frame.ert; }
    proto::Schedule schedule() const { return options_.frame.schedule; }
    // The blocks the renderers read (or were shipped) for the last setup.
    std::uint64_t blocksLoaded() const;
    const Scene& scene() const { return scene_; }
    const nlohmann::json& setupStats() const { return setupStats_; }
    const std::string& assignmentText() const { return assignmentText_; }

private:
    Launcher(const Scene& scene, const ClusterEndpoints& endpoints, const Options& options,
                        service::Logger& log, service::Transport* external);
    struct Peer {
        int socket;            // DEALER
        std::string endpoint;
        int firstRank;         // its rank in the first assignment
    };
    struct Lost {
        Peer peer;
        bool renderer;
    };
    // setup_'s owners (or the SRC tree) for the live services: the first assignment with each lost
    // service's share dealt to the others (recover() says how).
    void assignShares();
    // At a frame boundary: every lost service whose connection is up again (restarted on its
    // endpoint) gets its first share back, and everyone a new setup; returns who came back, the
    // blocks each renderer read for it and the setup time (nothing when none came back).
    std::optional<Rejoin> rejoin();
    // From the last setup's readies, by renderer rank: the blocks each read for it.
    std::map<int, std::uint64_t> blocksLoadedByRenderer() const;
    // Sends every live service its setup for the current assignment and waits until all are ready.
    void configure();
    void waitUnconnected(std::chrono::milliseconds pause);
    void startHeartbeat();
    // Shutdown (or Release, as options.shutdownServices says) to every live service, without
    // blocking on one that is gone.
    void endServices();
    // One round of setups: true when every service is ready; false when some refused as busy (those
    // that accepted are released again). `busy` receives a refusal's text.
    bool trySetup(std::string& busy);
    // Notes the occupied cells a renderer's Ready reports (of the blocks setup_ gives it; throws for
    // any other), and sends every live service all blocks' (throws if one was not reported).
    void takeOccupied(const proto::Ready& ready, int socket);
    void sendOccupancy();
    // One attempt at a frame; throws service::PeerLost when a live service is lost meanwhile.
    Frame renderOnce(const ViewSpec& view);
    // Takes frame `frameId`'s tiles into frame.image and its finish messages into frame.report,
    // until every tile and every service's finish is in.
    void gatherFrame(std::uint32_t frameId, Frame& frame);
    // Sends every live service `restyle`, waits until all are ready, then sends the new Occupancy.
    void sendRestyle(const proto::Restyle& restyle);
    // Removes the lost service, deals its blocks or tiles to the survivors and sets everyone up again;
    // returns what happened, for the frame's stats.
    Recovery recover(const service::PeerLost& lost);
    // With shipBlocks: reads every renderer's holdings and ships each renderer its blocks in turn, a
    // few ahead of what `progress` says it has made bricks of, calling takeOne (one message into the
    // setup's answers) while every renderer still to be shipped is that far ahead; none to a renderer
    // that refused (`refused`, by rank).
    void shipBlocks(const proto::Setup& rendererSetup, const SetupProgress& progress,
                    const std::function<bool(int)>& refused, const std::function<void()>& takeOne);
    // One block's voxels to a renderer in z-slabs of BlockData, as its holding number `holding`.
    void sendSlabs(int socket, std::uint32_t holding, const VoxelBox& box, const VoxelRegion& region);
    // Waits for one message from any service; throws on timeout (naming who is missing) or on an
    // Error, and PeerLost when a live service is lost (a service lost before is no news).
    service::Incoming receiveOrThrow(const std::string& waitingFor);
    // `message` to every compositor, then one Ready from each (a frame start, the occupied cells).
    void sendToCompositorsAndAwait(const proto::Message& message, const std::string& waitingFor);

    Scene scene_;  // as set up, or as the last restyle left it
    // The ghost layer of the renderers' bricks (1, or 2 with shading: Session::ghost), as the last
    // setup read them; a restyle keeps them.
    int ghostHeld_ = 1;
    Options options_;
    service::Logger& log_;
    std::unique_ptr<service::ZmqTransport> zmq_;  // unless another transport was given
    service::Transport& transport_;
    std::unique_ptr<service::HeartbeatSender> heartbeat_;
    std::string session_;                        // "ID@HOST", in every setup and heartbeat
    std::vector<Peer> renderers_, compositors_;  // the live services, in rank order
    std::vector<Lost> lost_;                     // in the order they were lost
    std::vector<std::int32_t> firstBlockOwner_, firstTileOwner_;
    proto::Setup setup_;                         // what every setup shares; owners and ranks per service
    std::array<int, 3> volumeDims_{};
    std::size_t expectedTiles_ = 0;              // tile results per frame
    std::vector<std::optional<CellBox>> occupied_;  // by block id, as the renderers last reported
    std::unique_ptr<KdDecomposition> tree_;      // SRC and SRCLB
    std::vector<int> splits_;                    // SRCLB: the planes of the next frame
    int marginCells_ = 0;
    std::uint32_t nextFrame_ = 0;
    nlohmann::json setupStats_;
    std::string assignmentText_;
};

}  // namespace ertvr::launcher
