#include "launcher.hpp"

#include "strategy_names.hpp"

#include "block_assignment.hpp"
#include "block_grid.hpp"
#include "macrocell_grid.hpp"
#include "render_stats.hpp"
#include "session.hpp"
#include "tile_grid.hpp"
#include "volume_source.hpp"


#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>

namespace ertvr::launcher {

namespace {

// "ID@HOST": random enough that two launchers never share one, readable in a busy service's refusal.
std::string newSessionId() {
    char host[256] = "localhost";
    (void)gethostname(host, sizeof host - 1);
    char id[16];
    std::snprintf(id, sizeof id, "%08x", std::random_device{}());
    return std::string(id) + "@" + host;
}

}  // namespace

proto::Setup sceneSetup(const Scene& scene, const VolumeHeader& header) {
    proto::Setup setup;
    setup.sceneJson = scene.echo.dump();
    setup.sceneDir = std::filesystem::absolute(scene.source).parent_path().string();
    setup.volumeDims = header.dims;
    setup.spacing = header.spacing;
    setup.cellSize = scene.render.macrocellSize;
    setup.imageWidth = scene.image.width;
    setup.imageHeight = scene.image.height;
    return setup;
}

Launcher::Launcher(const Scene& scene, const ClusterEndpoints& endpoints,
                                         const Options& options, service::Logger& log)
    : Launcher(scene, endpoints, options, log, nullptr) {}

Launcher::Launcher(const Scene& scene, const ClusterEndpoints& endpoints,
                                         const Options& options, service::Logger& log,
                                         service::Transport& transport)
    : Launcher(scene, endpoints, options, log, &transport) {}

Launcher::Launcher(const Scene& scene, const ClusterEndpoints& endpoints,
                                         const Options& options, service::Logger& log,
                                         service::Transport* external)
    : scene_(scene),
      options_(options),
      log_(log),
      zmq_(external ? nullptr : std::make_unique<service::ZmqTransport>(log)),
      transport_(external ? *external : *zmq_),
      session_(newSessionId()) {
    ghostHeld_ = scene.render.shading.enabled ? 2 : 1;
    const int r = static_cast<int>(endpoints.renderers.size()), c = static_cast<int>(endpoints.compositors.size());
    const VolumeHeader header = describeVolume(scene.volume);
    volumeDims_ = header.dims;
    const CellGeometry geometry(header.dims, scene.render.macrocellSize);
    const bool cyclic = options.frame.method == proto::Method::Cyclic;
    if (!cyclic && c != 0) throw std::invalid_argument("SRC and SRCLB take no compositors");

    setup_ = sceneSetup(scene, header);
    proto::Setup& setup = setup_;
    setup.session = session_;
    setup.frame = options.frame;
    setup.threads = static_cast<std::uint32_t>(options.serviceThreads);
    setup.subimageEncoding = options.subimageEncoding;
    setup.shipBlocks = options.shipBlocks;
    if (cyclic) {
        const BlockGrid blocks(geometry, header.spacing, options.blocks);
        const BlockAssignment assignment(options.blocks, r);
        const TileGrid tiles(scene.image.width, scene.image.height, options.tiles);
        const TileAssignment tileAssignment(tiles, c);
        assignmentText_ = assignment.describe();
        setup.blockCounts = options.blocks;
        setup.tileCounts = options.tiles;
        setup.blockOwner = assignment.owners();
        setup.tileOwner = tileAssignment.owners();
        expectedTiles_ = static_cast<std::size_t>(tiles.count());
    } else {
        tree_ = std::make_unique<KdDecomposition>(geometry, r);
        // The margin in whole macrocells, since boxes move on cell planes.
        marginCells_ = options.frame.method == proto::Method::Srclb
                           ? (options.marginVoxels + scene.render.macrocellSize - 1) / scene.render.macrocellSize
                           : 0;
        setup.blockCounts = {1, 1, 1};
        setup.tileCounts = {1, 1};
        setup.marginCells = marginCells_;
        expectedTiles_ = static_cast<std::size_t>(r);  // every renderer's final binary-swap piece
        assignmentText_ = std::string(options.frame.method == proto::Method::Src ? "SRC" : "SRCLB") + ": " +
                          std::to_string(r) + " boxes by recursive bisection, binary-swap compositing" +
                          (marginCells_ > 0 ? ", margin " + std::to_string(marginCells_) + " macrocells" : "") + "\n";
    }

    if (zmq_) {
        if (options.curve) zmq_->enableCurve(*options.curve);
        zmq_->watchPeers(options.peerTimeout);
        zmq_->setSendTimeout(options.timeout);
    }
    for (const auto& e : endpoints.compositors)
        compositors_.push_back({transport_.connectDealer(e), e, static_cast<int>(compositors_.size())});
    for (const auto& e : endpoints.renderers)
        renderers_.push_back({transport_.connectDealer(e), e, static_cast<int>(renderers_.size())});
    firstBlockOwner_ = setup_.blockOwner;
    firstTileOwner_ = setup_.tileOwner;
    startHeartbeat();
    try {
        try {
            configure();
        } catch (const service::PeerLost& lost) {
            (void)recover(lost);  // a service lost during the first setup: start with the others
        }
    } catch (...) {
        // No destructor runs for a half-built object: tell the services that answered to go now (or
        // to end the session), rather than leave them to the launcher timeout.
        endServices();
        throw;
    }
    // In the file's own type, as the renderers' bricks hold it (a float file, or a scene that maps
    // the values to fractions, holds 4 bytes a voxel).
    setupStats_["volume_bytes"] = header.dims[0] * static_cast<std::uint64_t>(header.dims[1]) * header.dims[2] * voxelSize(header.type);
}

Launcher::~Launcher() { endServices(); }

void Launcher::endServices() {
    const proto::Message end = options_.shutdownServices ? proto::Message(proto::Shutdown{}) : proto::Release{session_};
    for (const Peer& p : compositors_) (void)transport_.trySend(p.socket, end);
    for (const Peer& p : renderers_) (void)transport_.trySend(p.socket, end);
}

void Launcher::configure() {
    // A shared cluster serves one launcher at a time. Refused by a busy service, this launcher lets go
    // of those that accepted (so two launchers never hold half a cluster each) and retries after a
    // random pause while --wait lasts.
    const auto giveUp = transport_.now() + options_.wait;
    std::mt19937 random(std::random_device{}());
    for (std::string busy;;) {
        if (trySetup(busy)) return;
        const auto pause = std::chrono::milliseconds(std::uniform_int_distribution<int>(200, 800)(random));
        if (transport_.now() + pause > giveUp)
            throw std::runtime_error(busy + (options_.wait.count() > 0 ? " (waited " + std::to_string(options_.wait.count()) + " s)" : ""));
        log_.info("%s; trying again in %lld ms", busy.c_str(), static_cast<long long>(pause.count()));
        waitUnconnected(pause);
    }
}

// A service keeps buffers for every peer connected to it (about 45 KiB a connection), so launchers
// queued with --wait on a shared cluster would grow its memory with their number: while it waits,
// this launcher holds no connection to any service, heartbeats included, and dials them again after.
void Launcher::waitUnconnected(std::chrono::milliseconds pause) {
    heartbeat_.reset();
    for (const std::vector<Peer>* peers : {&compositors_, &renderers_})
        for (const Peer& p : *peers) transport_.hangUp(p.socket);
    std::this_thread::sleep_for(pause);
    for (const std::vector<Peer>* peers : {&compositors_, &renderers_})
        for (const Peer& p : *peers) transport_.connectAgain(p.socket);
    startHeartbeat();
}

void Launcher::startHeartbeat() {
    if (!zmq_) return;  // the simulation: a launcher that lives as long as its services
    std::vector<std::string> everyone;
    for (const std::vector<Peer>* peers : {&compositors_, &renderers_})
        for (const Peer& p : *peers) everyone.push_back(p.endpoint);
    heartbeat_ = std::make_unique<service::HeartbeatSender>(everyone, options_.curve, session_, std::chrono::seconds(1), log_);
}

bool Launcher::trySetup(std::string& busy) {
    const int r = static_cast<int>(renderers_.size()), c = static_cast<int>(compositors_.size());
    proto::Setup setup = setup_;
    setup.renderers = static_cast<std::uint32_t>(r);
    setup.compositors = static_cast<std::uint32_t>(c);
    setup.compositorEndpoints.clear();
    for (const Peer& p : compositors_) setup.compositorEndpoints.push_back(p.endpoint);
    setup.peerEndpoints.clear();
    if (tree_)
        for (const Peer& p : renderers_) setup.peerEndpoints.push_back(p.endpoint);
    setup.role = proto::Role::Compositor;
    setup.shipBlocks = false;
    for (int i = 0; i < c; ++i) {
        setup.rank = static_cast<std::uint32_t>(i);
        transport_.send(compositors_[static_cast<std::size_t>(i)].socket, setup);
    }
    setup.role = proto::Role::Renderer;
    setup.shipBlocks = setup_.shipBlocks;
    for (int i = 0; i < r; ++i) {
        setup.rank = static_cast<std::uint32_t>(i);
        transport_.send(renderers_[static_cast<std::size_t>(i)].socket, setup);
    }
    nlohmann::json ready = nlohmann::json::array();
    std::set<int> answered, refused;
    occupied_.assign(setup.blockOwner.size(), std::nullopt);
    SetupProgress progress(r, transport_.now());
    // Takes one service's message into this setup's answers: a ready, a refusal or a renderer's progress.
    const auto takeOne = [&] {
        service::Incoming in;
        try {
            in = receiveOrThrow("every service to finish its setup");
        } catch (const service::PeerLost&) {
            throw;
        } catch (const std::runtime_error& e) {
            std::string missing;
            for (const Peer& p : compositors_) if (!answered.count(p.socket)) missing += " " + p.endpoint;
            for (const Peer& p : renderers_) if (!answered.count(p.socket)) missing += " " + p.endpoint;
            throw std::runtime_error(std::string(e.what()) + " (no ready from:" + missing + ")");
        }
        // After a recovery, the abandoned frame's last messages may still come in: only answers to
        // this setup count, a ready or a refusal (each service sends one), and progress before them.
        if (const auto* p = std::get_if<proto::SetupProgress>(&in.message)) {
            const auto peer = std::find_if(renderers_.begin(), renderers_.end(), [&](const Peer& q) { return q.socket == in.socket; });
            if (peer != renderers_.end() && !answered.count(in.socket)) {
                progress.take(static_cast<std::size_t>(peer - renderers_.begin()), *p);
                if (const auto line = progress.line(transport_.now())) log_.info("setup: %s", line->c_str());
            }
            return;
        }
        if (const auto* e = std::get_if<proto::Error>(&in.message); e && e->code == proto::kErrorBusy) {
            answered.insert(in.socket);
            refused.insert(in.socket);
            busy = "service at " + transport_.endpointOf(in.socket) + " is " + e->text;
            return;
        }
        const auto* m = std::get_if<proto::Ready>(&in.message);
        if (!m) return;
        answered.insert(in.socket);
        takeOccupied(*m, in.socket);
        ready.push_back({{"role", m->role == proto::Role::Renderer ? "renderer" : "compositor"},
                         {"rank", m->rank},
                         {"peak_rss_bytes", m->peakRssBytes},
                         {"blocks_loaded", m->blocksLoaded}});
    };
    if (setup.shipBlocks)
        shipBlocks(setup, progress, [&](int rank) { return refused.count(renderers_[static_cast<std::size_t>(rank)].socket) > 0; },
                   takeOne);
    while (static_cast<int>(answered.size()) < r + c) takeOne();
    log_.info("setup: %s", progress.summary(transport_.now()).c_str());
    if (!refused.empty()) {
        for (const std::vector<Peer>* peers : {&compositors_, &renderers_})
            for (const Peer& p : *peers)
                if (!refused.count(p.socket)) transport_.send(p.socket, proto::Release{session_});
        return false;
    }
    const bool cyclic = !tree_;
    if (cyclic) sendOccupancy();
    setupStats_["method"] = proto::nameOf(options_.frame.method);
    setupStats_["renderers"] = r;
    setupStats_["compositors"] = c;
    setupStats_["blocks"] = options_.blocks;
    setupStats_["tiles"] = options_.tiles;
    setupStats_["margin_cells"] = marginCells_;
    setupStats_["prefetch"] = options_.frame.prefetch;
    setupStats_["schedule"] = proto::nameOf(options_.frame.schedule);
    setupStats_["ready_wait_ms"] = options_.frame.readyWaitMs;
    setupStats_["subimage_encoding"] = proto::pixelEncodingName(options_.subimageEncoding);
    setupStats_["block_owner"] = setup.blockOwner;
    setupStats_["tile_owner"] = setup.tileOwner;
    setupStats_["ready"] = ready;
    setupStats_["progress"] = progress.shown();
    setupStats_["session"] = session_;
    return true;
}

void Launcher::takeOccupied(const proto::Ready& ready, int socket) {
    for (const proto::OccupiedBlock& o : ready.occupied) {
        if (ready.role != proto::Role::Renderer || o.block >= occupied_.size() ||
            setup_.blockOwner[o.block] != static_cast<std::int32_t>(ready.rank))
            throw std::runtime_error("renderer at " + transport_.endpointOf(socket) + " reported block " +
                                     std::to_string(o.block) + ", which it does not hold");
        occupied_[o.block] = o.cells;
    }
}

void Launcher::sendToCompositorsAndAwait(const proto::Message& message, const std::string& waitingFor) {
    for (const Peer& p : compositors_) transport_.send(p.socket, message);
    for (std::size_t acked = 0; acked < compositors_.size();) {
        const service::Incoming in = receiveOrThrow(waitingFor);
        if (std::holds_alternative<proto::Ready>(in.message)) ++acked;
    }
}

void Launcher::sendOccupancy() {
    // Every process cuts its footprints to the occupied cells, so all must have the same boxes before
    // the next frame. A renderer plans only its own blocks, whose cells it reported itself; the
    // compositors plan every block, so only they get all the boxes (at 872 renderers and 9,261 blocks
    // sending them to everyone was 227 MB through the launcher's link). Each acknowledges, so the
    // setup, not the first frame, pays for the transfer.
    proto::Occupancy occupancy;
    long long cells = 0, blocks = 0;
    for (std::size_t b = 0; b < occupied_.size(); ++b) {
        if (!occupied_[b]) throw std::runtime_error("no renderer reported the occupied cells of block " + std::to_string(b));
        occupancy.cells.push_back(*occupied_[b]);
        cells += occupied_[b]->cellCount();
        blocks += occupied_[b]->cellCount() > 0;
    }
    sendToCompositorsAndAwait(occupancy, "the compositors to take the occupied cells");
    setupStats_["blocks_occupied"] = blocks;
    setupStats_["occupied_cells"] = cells;
}

void Launcher::assignShares() {
    // From the first assignment: every lost service's share, in the order they were lost, dealt in
    // turn to the services of its role still live then; the others keep theirs. Ranks are then the
    // live services' positions (they stay in their first order), so a service that rejoins gets
    // exactly its first share back.
    const auto deal = [&](const std::vector<std::int32_t>& first, bool renderer, const std::vector<Peer>& live) {
        std::vector<std::int32_t> owners = first;
        std::vector<int> alive;
        for (const Peer& p : live) alive.push_back(p.firstRank);
        for (const Lost& l : lost_) alive.push_back(l.peer.firstRank);
        std::sort(alive.begin(), alive.end());
        for (const Lost& l : lost_) {
            if (l.renderer != renderer) continue;
            alive.erase(std::find(alive.begin(), alive.end(), l.peer.firstRank));
            std::size_t moved = 0;
            for (std::int32_t& owner : owners)
                if (owner == l.peer.firstRank) owner = alive[moved++ % alive.size()];
        }
        for (std::int32_t& owner : owners)
            owner = static_cast<std::int32_t>(std::find_if(live.begin(), live.end(), [&](const Peer& p) {
                                                  return p.firstRank == owner;
                                              }) - live.begin());
        return owners;
    };
    if (tree_) {
        tree_ = std::make_unique<KdDecomposition>(CellGeometry(volumeDims_, scene_.render.macrocellSize),
                                                  static_cast<int>(renderers_.size()));
        splits_.clear();
        expectedTiles_ = renderers_.size();
    } else {
        setup_.blockOwner = deal(firstBlockOwner_, true, renderers_);
        setup_.tileOwner = deal(firstTileOwner_, false, compositors_);
    }
}

Recovery Launcher::recover(const service::PeerLost& lost) {
    const auto detected = transport_.now();
    const auto find = [&](std::vector<Peer>& peers) {
        return std::find_if(peers.begin(), peers.end(), [&](const Peer& p) { return p.socket == lost.socket; });
    };
    const bool isRenderer = find(renderers_) != renderers_.end();
    std::vector<Peer>& peers = isRenderer ? renderers_ : compositors_;
    const auto it = find(peers);
    const int rank = static_cast<int>(it - peers.begin());
    const std::string endpoint = it->endpoint, role = isRenderer ? "renderer" : "compositor";
    lost_.push_back({*it, isRenderer});
    peers.erase(it);
    if (peers.empty())
        throw std::runtime_error("lost " + role + " " + std::to_string(rank) + " at " + endpoint + " and no " + role +
                                 " is left; stopping");
    int moved = tree_ && isRenderer ? 1 : 0;
    for (std::int32_t owner : isRenderer ? setup_.blockOwner : setup_.tileOwner) moved += owner == rank;
    assignShares();
    const int survivors = static_cast<int>(peers.size());
    log_.warn("lost %s %d at %s; its %d %s go to the %d others, and the frame is rendered again", role.c_str(), rank,
              endpoint.c_str(), moved, isRenderer ? (tree_ ? "box" : "blocks") : "tiles", survivors);
    Recovery recovery{role, rank, endpoint, moved, survivors, {}, 0, 0, std::nullopt};
    try {
        configure();
    } catch (const service::PeerLost& again) {  // another one lost while setting up: it goes too (recursively)
        recovery.alsoLost.push_back(recover(again));
    }
    recovery.blocksLoaded = blocksLoaded();  // by the renderers of the new setup: what they did not hold before
    recovery.setupMs = std::chrono::duration<double, std::milli>(transport_.now() - detected).count();
    return recovery;
}

std::map<int, std::uint64_t> Launcher::blocksLoadedByRenderer() const {
    std::map<int, std::uint64_t> loaded;
    for (const auto& r : setupStats_.at("ready"))
        if (r["role"] == "renderer") loaded[r["rank"].get<int>()] = r["blocks_loaded"].get<std::uint64_t>();
    return loaded;
}

std::optional<Rejoin> Launcher::rejoin() {
    Rejoin back;
    for (auto it = lost_.begin(); it != lost_.end();) {
        if (!transport_.reconnected(it->peer.socket)) {
            ++it;
            continue;
        }
        std::vector<Peer>& peers = it->renderer ? renderers_ : compositors_;
        const int firstRank = it->peer.firstRank;
        peers.insert(std::find_if(peers.begin(), peers.end(), [&](const Peer& p) { return p.firstRank > firstRank; }),
                     it->peer);
        log_.info("%s %d at %s is back: it takes its share again", it->renderer ? "renderer" : "compositor", firstRank,
                  it->peer.endpoint.c_str());
        back.services.push_back({it->renderer ? "renderer" : "compositor", firstRank, it->peer.endpoint});
        it = lost_.erase(it);
    }
    if (back.services.empty()) return std::nullopt;
    const auto begin = transport_.now();
    assignShares();
    configure();  // a PeerLost here is the caller's to recover from, as in a frame
    back.blocksLoaded = blocksLoadedByRenderer();
    back.setupMs = std::chrono::duration<double, std::milli>(transport_.now() - begin).count();
    return back;
}

void Launcher::shipBlocks(const proto::Setup& rendererSetup, const SetupProgress& progress,
                                     const std::function<bool(int)>& refused, const std::function<void()>& takeOne) {
    // Every renderer's holdings in one read, dealt in turn (holding 0 of each renderer, then holding 1,
    // ...), so that every renderer makes bricks while the launcher reads. A renderer is shipped its next
    // block only while fewer than kWindow of those it was shipped are unreported; meanwhile the
    // launcher takes the services' messages. So the launcher holds about one block (gzip NRRD and NIfTI:
    // the blocks across the current z slice, streamed once), never the volume, and no socket queues
    // more than kWindow blocks.
    constexpr std::uint32_t kWindow = 2;
    const service::Session session(rendererSetup);
    const int r = static_cast<int>(renderers_.size());
    std::vector<std::vector<service::Session::Holding>> holdings;
    for (int rank = 0; rank < r; ++rank) holdings.push_back(session.holdings(rank));
    std::size_t most = 0;
    for (const auto& h : holdings) most = std::max(most, h.size());
    std::vector<std::pair<int, std::uint32_t>> dealt;  // (rank, holding) of every box, in reading order
    std::vector<VoxelBox> boxes;
    for (std::size_t k = 0; k < most; ++k)
        for (int rank = 0; rank < r; ++rank)
            if (k < holdings[static_cast<std::size_t>(rank)].size()) {
                dealt.emplace_back(rank, static_cast<std::uint32_t>(k));
                boxes.push_back(holdings[static_cast<std::size_t>(rank)][k].source);
            }
    std::vector<std::uint32_t> shipped(static_cast<std::size_t>(r), 0);
    // In the file's type, as it ships and as the renderer will hold it.
    loadVoxelRegions(scene_.volume, boxes, [&](std::size_t b, VoxelRegion&& region) {
        const auto [rank, holding] = dealt[b];
        const auto who = static_cast<std::size_t>(rank);
        while (!refused(rank) && shipped[who] >= progress.ready(who) + kWindow) takeOne();
        if (refused(rank)) return;  // busy with another launcher's session: it takes no blocks
        sendSlabs(renderers_[who].socket, holding, boxes[b], region);
        ++shipped[who];
    });
}

void Launcher::sendSlabs(int socket, std::uint32_t holding, const VoxelBox& b, const VoxelRegion& region) {
    constexpr std::size_t kSlabBytes = std::size_t(32) << 20;  // per message at most
    const std::size_t slice = static_cast<std::size_t>(b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]);
    const int slabDepth = static_cast<int>(std::max<std::size_t>(1, kSlabBytes / (slice * voxelSize(region.storedType()))));
    for (int z = b.lo[2]; z < b.hi[2]; z += slabDepth) {
        proto::BlockData piece{holding, {b.lo[0], b.lo[1], z}, {b.hi[0], b.hi[1], std::min(z + slabDepth, b.hi[2])},
                               region.sourceType, {}};
        std::visit(
            [&](const auto& values) {
                const auto first = values.begin() + static_cast<std::ptrdiff_t>(slice * (z - b.lo[2]));
                piece.values = std::decay_t<decltype(values)>(first, first + static_cast<std::ptrdiff_t>(slice * (piece.hi[2] - z)));
            },
            region.values);
        transport_.send(socket, std::move(piece));  // as an lvalue, the slab would be copied into the message
    }
}

service::Incoming Launcher::receiveOrThrow(const std::string& waitingFor) {
    const auto deadline = transport_.now() + options_.timeout;
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - transport_.now());
        std::optional<service::Incoming> in;
        try {
            in = transport_.receive(std::max(left, std::chrono::milliseconds(0)));
        } catch (const service::PeerLost& lost) {
            const auto live = [&](const std::vector<Peer>& peers) {
                return std::any_of(peers.begin(), peers.end(), [&](const Peer& p) { return p.socket == lost.socket; });
            };
            if (live(renderers_) || live(compositors_)) throw;
            continue;
        }
        if (!in)
            throw std::runtime_error("no answer within " + std::to_string(options_.timeout.count()) + " s while waiting for " +
                                     waitingFor + "; a service is gone or stuck");
        if (const auto* e = std::get_if<proto::Error>(&in->message); e && e->code != proto::kErrorBusy)
            throw std::runtime_error("service at " + transport_.endpointOf(in->socket) + " reported: " + e->text);
        return std::move(*in);
    }
}

Frame Launcher::render(int viewIndex) {
    Frame frame = render(scene_.camera.views.at(static_cast<std::size_t>(viewIndex)));
    frame.report.view = viewIndex;
    return frame;
}

std::uint64_t Launcher::restyle(const Scene& next) {
    if (tree_) throw std::invalid_argument("--method: a live session restyles the block-cyclic method only");
    if (next.echo.at("volume") != scene_.echo.at("volume"))
        throw std::invalid_argument("volume: cannot change in a live session (its blocks are loaded); start a new one");
    if (next.render.macrocellSize != scene_.render.macrocellSize)
        throw std::invalid_argument("render.macrocell: cannot change in a live session (the blocks are cut on its "
                                    "planes); start a new one");
    (void)TileGrid(next.image.width, next.image.height, options_.tiles);  // throws: more tiles than pixels
    const int ghost = next.render.shading.enabled ? 2 : 1;
    scene_ = next;
    setup_.sceneJson = next.echo.dump();
    setup_.imageWidth = next.image.width;
    setup_.imageHeight = next.image.height;
    if (ghost > ghostHeld_) {
        try {
            configure();
        } catch (const service::PeerLost& lost) {
            (void)recover(lost);
        }
        ghostHeld_ = ghost;
        return blocksLoaded();
    }
    sendRestyle({setup_.sceneJson, next.image.width, next.image.height});
    return 0;
}

std::uint64_t Launcher::changeModes(proto::ErtMode ert, proto::Schedule schedule) {
    options_.frame.ert = setup_.frame.ert = ert;
    options_.frame.schedule = setup_.frame.schedule = schedule;
    try {
        configure();
    } catch (const service::PeerLost& lost) {
        (void)recover(lost);  // the survivors set up with the new modes
    }
    return blocksLoaded();
}

std::uint64_t Launcher::blocksLoaded() const {
    std::uint64_t loaded = 0;
    for (const auto& [rank, blocks] : blocksLoadedByRenderer()) loaded += blocks;
    return loaded;
}

void Launcher::sendRestyle(const proto::Restyle& restyle) {
    try {
        for (const Peer& p : compositors_) transport_.send(p.socket, restyle);
        for (const Peer& p : renderers_) transport_.send(p.socket, restyle);
        // The transfer function decides which cells are empty: the renderers report them anew.
        occupied_.assign(setup_.blockOwner.size(), std::nullopt);
        for (std::size_t ready = 0; ready < compositors_.size() + renderers_.size();) {
            const service::Incoming in = receiveOrThrow("every service to rebuild its tables for the new scene");
            const auto* m = std::get_if<proto::Ready>(&in.message);
            if (!m) continue;
            takeOccupied(*m, in.socket);
            ++ready;
        }
        sendOccupancy();
    } catch (const service::PeerLost& lost) {
        // The survivors get a setup of the new scene (setup_ has it): those that restyled keep their
        // bricks, the others read theirs again.
        (void)recover(lost);
    }
}

Frame Launcher::render(const ViewSpec& view) {
    using Ms = std::chrono::duration<double, std::milli>;
    const auto begin = transport_.now();
    std::vector<Recovery> recoveries;
    std::optional<Rejoin> rejoined;
    for (bool first = true;; first = false) {
        const auto attempt = transport_.now();
        try {
            // At the frame boundary: a lost service that is back (restarted on its endpoint) rejoins.
            if (first && !lost_.empty()) rejoined = rejoin();
            Frame frame = renderOnce(view);
            frame.report.rejoined = std::move(rejoined);
            if (!recoveries.empty()) {
                frame.report.recoveries = std::move(recoveries);
                frame.report.wallMsIncludingRecoveries = Ms(transport_.now() - begin).count();
            }
            return frame;
        } catch (const service::PeerLost& lost) {
            const double detectedAfter = Ms(transport_.now() - attempt).count();
            recoveries.push_back(recover(lost));
            recoveries.back().detectedAfterMs = detectedAfter;  // from the start of the failed attempt
        }
    }
}

Frame Launcher::renderOnce(const ViewSpec& view) {
    const std::uint32_t frameId = nextFrame_++;
    const proto::FrameStart start{frameId, view,
                                  std::vector<std::int32_t>(splits_.begin(), splits_.end())};
    const auto begin = transport_.now();

    sendToCompositorsAndAwait(start, "the compositors to accept frame " + std::to_string(frameId));
    for (const Peer& p : renderers_) transport_.send(p.socket, start);

    Frame frame;
    frame.image = Image(scene_.image.width, scene_.image.height);
    gatherFrame(frameId, frame);
    FrameReport& report = frame.report;
    report.wallMs = std::chrono::duration<double, std::milli>(transport_.now() - begin).count();
    frame.wallMs = report.wallMs;
    frame.samples = report.counters.samples;
    if (tree_ && marginCells_ > 0) {
        // SRCLB: balance the next viewpoint on the render times measured at this one.
        std::vector<double> renderMs(renderers_.size(), 0.0);
        for (const proto::RendererFinish& f : report.renderers) renderMs.at(f.rank) = f.renderMs;
        const KdDecomposition current = splits_.empty() ? *tree_ : tree_->withSplits(splits_);
        splits_ = current.balancedSplits(renderMs, marginCells_);
        report.nextSplits = splits_;
    }
    return frame;
}

void Launcher::gatherFrame(std::uint32_t frameId, Frame& frame) {
    const std::size_t tiles = expectedTiles_;
    std::size_t tilesReceived = 0;
    FrameReport& report = frame.report;
    const auto place = [&](const PixelRect& r, const std::vector<float>& pixels) {
        for (int y = r.y0; y < r.y1; ++y)
            for (int x = r.x0; x < r.x1; ++x) {
                const float* p = &pixels[4 * (static_cast<std::size_t>(y - r.y0) * r.width() + (x - r.x0))];
                float* q = frame.image.at(x, y);
                q[0] = p[0];
                q[1] = p[1];
                q[2] = p[2];
                q[3] = 1.0f - p[3];
            }
        ++tilesReceived;
    };
    // Messages of a frame abandoned in a recovery carry another frame id: they are dropped.
    while (tilesReceived < tiles || report.renderers.size() < renderers_.size() ||
           report.compositors.size() < compositors_.size()) {
        service::Incoming in = receiveOrThrow("frame " + std::to_string(frameId) + " (" + std::to_string(tilesReceived) +
                                              "/" + std::to_string(tiles) + " tiles, " +
                                              std::to_string(report.renderers.size()) + " renderers finished)");
        if (const auto* b = std::get_if<proto::TileBatch>(&in.message)) {
            if (b->frameId != frameId) continue;
            for (const proto::TileBatch::Tile& t : b->tiles) place(t.rect, t.pixels);
        } else if (const auto* t = std::get_if<proto::TileResult>(&in.message)) {
            if (t->frameId != frameId) continue;
            place(t->rect, t->pixels);
        } else if (auto* f = std::get_if<proto::RendererFinish>(&in.message)) {
            if (f->frameId != frameId) continue;
            report.counters += f->counters;
            report.renderers.push_back(std::move(*f));
        } else if (auto* d = std::get_if<proto::CompositorFinish>(&in.message)) {
            if (d->frameId != frameId) continue;
            report.compositors.push_back(std::move(*d));
        }
    }
}

}  // namespace ertvr::launcher
