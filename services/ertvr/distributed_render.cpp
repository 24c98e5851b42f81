#include "distributed_render.hpp"

#include "block_assignment.hpp"
#include "block_grid.hpp"
#include "macrocell_grid.hpp"
#include "render_stats.hpp"
#include "session.hpp"
#include "tile_grid.hpp"
#include "volume_source.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>

#include <filesystem>
#include <set>
#include <fstream>
#include <stdexcept>

namespace ertvr::cli {

namespace {

// "dns://NAME:PORT": every address NAME resolves to, as tcp:// endpoints in sorted order, so that a
// scaled compose service or a Kubernetes headless service is found by its name.
std::vector<std::string> expandEndpoint(const std::string& file, const std::string& entry) {
    if (entry.rfind("dns://", 0) != 0) return {entry};
    const std::string hostPort = entry.substr(6);
    const auto colon = hostPort.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == hostPort.size())
        throw std::runtime_error(file + ": " + entry + ": expected dns://NAME:PORT");
    const std::string host = hostPort.substr(0, colon), port = hostPort.substr(colon + 1);
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (const int rc = getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0)
        throw std::runtime_error(file + ": " + entry + ": cannot resolve " + host + ": " + gai_strerror(rc));
    std::set<std::string> endpoints;
    for (addrinfo* a = found; a; a = a->ai_next) {
        char text[INET6_ADDRSTRLEN] = {};
        const void* address = a->ai_family == AF_INET ? static_cast<const void*>(&reinterpret_cast<sockaddr_in*>(a->ai_addr)->sin_addr)
                                                      : static_cast<const void*>(&reinterpret_cast<sockaddr_in6*>(a->ai_addr)->sin6_addr);
        inet_ntop(a->ai_family, address, text, sizeof text);
        endpoints.insert(a->ai_family == AF_INET6 ? "tcp://[" + std::string(text) + "]:" + port
                                                  : "tcp://" + std::string(text) + ":" + port);
    }
    freeaddrinfo(found);
    return {endpoints.begin(), endpoints.end()};
}

}  // namespace

ClusterEndpoints readClusterFile(const std::string& file) {
    std::ifstream in(file);
    if (!in) throw std::runtime_error(file + ": cannot open cluster file");
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error(file + ": invalid JSON: " + e.what());
    }
    ClusterEndpoints endpoints;
    for (const char* key : {"renderers", "compositors"}) {
        if (!json.is_object() || !json.contains(key) || !json[key].is_array() || json[key].empty())
            throw std::runtime_error(file + ": " + key + ": expected a non-empty array of endpoints");
        for (const auto& e : json[key]) {
            if (!e.is_string()) throw std::runtime_error(file + ": " + key + ": expected endpoint strings, got " + e.dump());
            auto& list = std::string(key) == "renderers" ? endpoints.renderers : endpoints.compositors;
            for (const std::string& endpoint : expandEndpoint(file, e.get<std::string>())) list.push_back(endpoint);
        }
    }
    for (const auto& [key, value] : json.items())
        if (key != "renderers" && key != "compositors" && key != "description")
            throw std::runtime_error(file + ": unknown key '" + key + "'");
    return endpoints;
}

namespace {
nlohmann::json trafficJson(const std::vector<proto::TrafficEntry>& traffic) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& e : traffic) out[std::string(proto::typeName(e.type))] = {{"messages", e.messages}, {"bytes", e.bytes}};
    return out;
}
}  // namespace

DistributedRenderer::DistributedRenderer(const Scene& scene, const ClusterEndpoints& endpoints,
                                         const DistributedOptions& options, service::Logger& log)
    : scene_(scene), options_(options), log_(log), transport_(log) {
    const int r = static_cast<int>(endpoints.renderers.size()), c = static_cast<int>(endpoints.compositors.size());
    const VolumeHeader header = describeVolume(scene.volume);
    volumeDims_ = header.dims;
    const CellGeometry geometry(header.dims, scene.render.macrocellSize);
    const bool cyclic = options.method == proto::Method::Cyclic;
    if (!cyclic && c != 0) throw std::invalid_argument("SRC and SRCLB take no compositors");

    proto::Setup setup;
    setup.sceneJson = scene.echo.dump();
    setup.sceneDir = std::filesystem::absolute(scene.source).parent_path().string();
    setup.volumeDims = header.dims;
    setup.spacing = header.spacing;
    setup.cellSize = scene.render.macrocellSize;
    setup.imageWidth = scene.image.width;
    setup.imageHeight = scene.image.height;
    setup.renderers = static_cast<std::uint32_t>(r);
    setup.compositors = static_cast<std::uint32_t>(c);
    setup.ert = options.ert;
    setup.threads = static_cast<std::uint32_t>(options.serviceThreads);
    setup.prefetch = options.prefetch;
    setup.method = options.method;
    setup.subimageEncoding = options.subimageEncoding;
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
        setup.compositorEndpoints = endpoints.compositors;
        expectedTiles_ = static_cast<std::size_t>(tiles.count());
    } else {
        tree_ = std::make_unique<KdDecomposition>(geometry, r);
        // The margin in whole macrocells, since boxes move on cell planes.
        marginCells_ = options.method == proto::Method::Srclb
                           ? (options.marginVoxels + scene.render.macrocellSize - 1) / scene.render.macrocellSize
                           : 0;
        setup.blockCounts = {1, 1, 1};
        setup.tileCounts = {1, 1};
        setup.peerEndpoints = endpoints.renderers;
        setup.marginCells = marginCells_;
        expectedTiles_ = static_cast<std::size_t>(r);  // every renderer's final binary-swap piece
        assignmentText_ = std::string(options.method == proto::Method::Src ? "SRC" : "SRCLB") + ": " +
                          std::to_string(r) + " boxes by recursive bisection, binary-swap compositing" +
                          (marginCells_ > 0 ? ", margin " + std::to_string(marginCells_) + " macrocells" : "") + "\n";
    }

    if (options.curve) transport_.enableCurve(*options.curve);
    for (const auto& e : endpoints.compositors) compositors_.push_back(transport_.connectDealer(e));
    for (const auto& e : endpoints.renderers) renderers_.push_back(transport_.connectDealer(e));
    setup.role = proto::Role::Compositor;
    for (int i = 0; i < c; ++i) {
        setup.rank = static_cast<std::uint32_t>(i);
        transport_.send(compositors_[static_cast<std::size_t>(i)], setup);
    }
    setup.role = proto::Role::Renderer;
    setup.shipBlocks = options.shipBlocks;
    for (int i = 0; i < r; ++i) {
        setup.rank = static_cast<std::uint32_t>(i);
        transport_.send(renderers_[static_cast<std::size_t>(i)], setup);
        if (options.shipBlocks) shipHoldings(setup);
    }
    nlohmann::json ready = nlohmann::json::array();
    std::set<int> answered;
    while (static_cast<int>(answered.size()) < r + c) {
        service::Incoming in;
        try {
            in = receiveOrThrow("every service to finish its setup");
        } catch (const std::runtime_error& e) {
            std::string missing;
            for (int s : compositors_) if (!answered.count(s)) missing += " " + transport_.endpointOf(s);
            for (int s : renderers_) if (!answered.count(s)) missing += " " + transport_.endpointOf(s);
            throw std::runtime_error(std::string(e.what()) + " (no ready from:" + missing + ")");
        }
        const auto* m = std::get_if<proto::Ready>(&in.message);
        if (!m) throw std::runtime_error("expected a ready message after setup");
        answered.insert(in.socket);
        ready.push_back({{"role", m->role == proto::Role::Renderer ? "renderer" : "compositor"},
                         {"rank", m->rank},
                         {"peak_rss_bytes", m->peakRssBytes}});
    }
    setupStats_ = {{"method", cyclic ? "cyclic" : (options.method == proto::Method::Src ? "src" : "srclb")},
                   {"renderers", r}, {"compositors", c}, {"blocks", options.blocks}, {"tiles", options.tiles},
                   {"margin_cells", marginCells_}, {"prefetch", options.prefetch},
                   {"subimage_encoding", proto::pixelEncodingName(options.subimageEncoding)},
                   {"block_owner", setup.blockOwner}, {"tile_owner", setup.tileOwner}, {"ready", ready},
                   {"volume_bytes", header.dims[0] * static_cast<std::uint64_t>(header.dims[1]) * header.dims[2] * 4u}};
}

DistributedRenderer::~DistributedRenderer() {
    for (int s : compositors_) transport_.send(s, proto::Shutdown{});
    for (int s : renderers_) transport_.send(s, proto::Shutdown{});
}

void DistributedRenderer::shipHoldings(const proto::Setup& rendererSetup) {
    // One renderer at a time, so the launcher holds at most one renderer's share of the volume.
    const service::Session session(rendererSetup);
    const auto holdings = session.holdings(static_cast<int>(rendererSetup.rank));
    std::vector<VoxelBox> boxes;
    for (const auto& h : holdings) boxes.push_back(h.source);
    const std::vector<Volume> regions = loadVolumeRegions(scene_.volume, boxes);
    constexpr std::size_t kSlabValues = std::size_t(8) << 20;  // 32 MiB of floats per message at most
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        const VoxelBox& b = boxes[i];
        const std::size_t slice = static_cast<std::size_t>(b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]);
        const int slabDepth = static_cast<int>(std::max<std::size_t>(1, kSlabValues / slice));
        for (int z = b.lo[2]; z < b.hi[2]; z += slabDepth) {
            proto::BlockData piece{static_cast<std::uint32_t>(i), {b.lo[0], b.lo[1], z},
                                   {b.hi[0], b.hi[1], std::min(z + slabDepth, b.hi[2])}, {}};
            const auto first = regions[i].values.begin() + static_cast<std::ptrdiff_t>(slice * (z - b.lo[2]));
            piece.values.assign(first, first + static_cast<std::ptrdiff_t>(slice * (piece.hi[2] - z)));
            transport_.send(renderers_[rendererSetup.rank], piece);
        }
    }
}

service::Incoming DistributedRenderer::receiveOrThrow(const std::string& waitingFor) {
    auto in = transport_.receive(options_.timeout);
    if (!in)
        throw std::runtime_error("no answer within " + std::to_string(options_.timeout.count()) + " s while waiting for " +
                                 waitingFor + "; a service is gone or stuck");
    if (const auto* e = std::get_if<proto::Error>(&in->message))
        throw std::runtime_error("service at " + transport_.endpointOf(in->socket) + " reported: " + e->text);
    return std::move(*in);
}

DistributedFrame DistributedRenderer::render(int viewIndex) {
    const std::uint32_t frameId = nextFrame_++;
    const proto::FrameStart start{frameId, scene_.camera.views.at(static_cast<std::size_t>(viewIndex)),
                                  std::vector<std::int32_t>(splits_.begin(), splits_.end())};
    const auto begin = std::chrono::steady_clock::now();

    for (int s : compositors_) transport_.send(s, start);
    for (std::size_t acked = 0; acked < compositors_.size();) {
        const service::Incoming in = receiveOrThrow("the compositors to accept frame " + std::to_string(frameId));
        if (std::holds_alternative<proto::Ready>(in.message)) ++acked;
    }
    for (int s : renderers_) transport_.send(s, start);

    DistributedFrame frame;
    frame.image = Image(scene_.image.width, scene_.image.height);
    const std::size_t tiles = expectedTiles_;
    std::size_t tilesReceived = 0, renderersDone = 0, compositorsDone = 0;
    nlohmann::json perRenderer = nlohmann::json::array(), perCompositor = nlohmann::json::array();
    RenderCounters total;
    while (tilesReceived < tiles || renderersDone < renderers_.size() || compositorsDone < compositors_.size()) {
        service::Incoming in = receiveOrThrow("frame " + std::to_string(frameId) + " (" + std::to_string(tilesReceived) +
                                              "/" + std::to_string(tiles) + " tiles, " + std::to_string(renderersDone) +
                                              " renderers finished)");
        if (const auto* t = std::get_if<proto::TileResult>(&in.message)) {
            if (t->frameId != frameId) continue;
            const PixelRect& r = t->rect;
            for (int y = r.y0; y < r.y1; ++y)
                for (int x = r.x0; x < r.x1; ++x) {
                    const float* p = &t->pixels[4 * (static_cast<std::size_t>(y - r.y0) * r.width() + (x - r.x0))];
                    float* q = frame.image.at(x, y);
                    q[0] = p[0];
                    q[1] = p[1];
                    q[2] = p[2];
                    q[3] = 1.0f - p[3];
                }
            ++tilesReceived;
        } else if (const auto* f = std::get_if<proto::RendererFinish>(&in.message)) {
            total += f->counters;
            nlohmann::json entry = countersJson(f->counters);
            entry["rank"] = f->rank;
            entry["render_ms"] = f->renderMs;
            entry["blocks_rendered"] = f->blocksRendered;
            entry["blocks_culled"] = f->blocksCulled;
            entry["transparency_requests"] = f->transparencyRequests;
            entry["messages_sent"] = f->messagesSent;
            entry["bytes_sent"] = f->bytesSent;
            entry["peak_rss_bytes"] = f->peakRssBytes;
            entry["sent"] = trafficJson(f->traffic);
            entry["cpu_ms"] = f->cpuMs;
            perRenderer.push_back(entry);
            ++renderersDone;
        } else if (const auto* d = std::get_if<proto::CompositorFinish>(&in.message)) {
            perCompositor.push_back({{"rank", d->rank},
                                     {"subimages_composited", d->subimagesComposited},
                                     {"subimages_buffered_early", d->subimagesBufferedEarly},
                                     {"transparency_requests_served", d->transparencyRequestsServed},
                                     {"messages_received", d->messagesReceived},
                                     {"bytes_received", d->bytesReceived},
                                     {"peak_rss_bytes", d->peakRssBytes},
                                     {"received", trafficJson(d->traffic)},
                                     {"cpu_ms", d->cpuMs}});
            ++compositorsDone;
        }
    }
    frame.wallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
    frame.samples = total.samples;
    frame.stats = countersJson(total);
    frame.stats["view"] = viewIndex;
    frame.stats["wall_ms"] = frame.wallMs;
    std::uint64_t culled = 0;
    for (const auto& e : perRenderer) culled += e["blocks_culled"].get<std::uint64_t>();
    frame.stats["blocks_culled"] = culled;
    frame.stats["renderers"] = perRenderer;
    frame.stats["compositors"] = perCompositor;
    if (tree_ && marginCells_ > 0) {
        // SRCLB: balance the next viewpoint on the render times measured at this one.
        std::vector<double> renderMs(renderers_.size(), 0.0);
        for (const auto& e : perRenderer) renderMs.at(e["rank"].get<std::size_t>()) = e["render_ms"].get<double>();
        const KdDecomposition current = splits_.empty() ? *tree_ : tree_->withSplits(splits_);
        splits_ = current.balancedSplits(renderMs, marginCells_);
        frame.stats["next_splits"] = splits_;
    }
    return frame;
}

}  // namespace ertvr::cli
