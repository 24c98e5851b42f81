// `ertvr render`: renders a scene and writes the image(s) and the stats file, with the distributed
// pipeline (renderers and compositors over ZeroMQ, the default) or the sequential renderer.
#include "commands.hpp"

#include "cli_checks.hpp"

#include "distributed_render.hpp"
#include "guideline.hpp"
#include "tune.hpp"
#include "image_file.hpp"
#include "local_cluster.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

namespace ertvr::cli {
namespace {

struct RenderOptions {
    std::string scene;
    std::string out;
    std::string stats;
    int views = 0;  // 0: all
    int threads = 0;
    bool sequential = false;
    std::string method = "cyclic";
    int processes = 0;   // 0: --renderers/--compositors decide
    int marginVoxels = 16;
    std::string pngEncoding = "srgb";
    // distributed
    int renderers = 0, compositors = 0;  // 0: not given (3 and 1, or from --processes)
    bool autoTune = false;
    std::string blocks = "4x4x4", tiles = "8x8";
    std::string ert = "global";
    std::string cluster;
    bool shutdownServices = false;  // --cluster: Shutdown instead of Release at the end
    int waitSeconds = 0;            // --cluster: how long to retry a busy cluster
    bool local = false;  // the default unless --cluster is given
    int timeout = 60;
    bool compareSequential = false;
    bool prefetch = false;
    std::string schedule = "ready";
    int readyWaitMs = 20;
    bool shipBlocks = false;
    std::string subimagePrecision = "float";
    double peerTimeout = 5;
    std::string curveKey, curveServer;
    std::string logLevel = "warn";
};

// One view: FILE. Several: <stem>_<NN><ext>, numbered from 00.
std::filesystem::path viewOutput(const std::filesystem::path& out, int view, int viewCount) {
    if (viewCount == 1) return out;
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "_%02d", view);
    return out.parent_path() / (out.stem().string() + suffix + out.extension().string());
}

proto::ErtMode parseErt(const std::string& text) {
    if (text == "global") return proto::ErtMode::Global;
    if (text == "local") return proto::ErtMode::Local;
    return proto::ErtMode::None;
}

// Every renderer of the block-cyclic method needs a block, as every compositor needs a tile (s >= c).
void checkEveryRendererHasABlock(const std::array<int, 3>& blocks, std::size_t renderers) {
    const long long v = 1LL * blocks[0] * blocks[1] * blocks[2];
    if (v < static_cast<long long>(renderers))
        throw std::invalid_argument("--blocks: " + std::to_string(v) + " blocks for " + std::to_string(renderers) +
                                    " renderers; need v >= r");
}

struct RenderedView {
    Image image;
    double wallMs;
    std::uint64_t samples;
    nlohmann::json stats;
};

void run(const RenderOptions& o) {
    const auto setupStart = std::chrono::steady_clock::now();
    Scene scene = loadScene(o.scene);
    const int viewCount = o.views > 0 ? std::min<int>(o.views, static_cast<int>(scene.camera.views.size()))
                                      : static_cast<int>(scene.camera.views.size());
    const std::filesystem::path out = o.out.empty() ? std::filesystem::path("out") / (scene.source.stem().string() + ".png")
                                                    : std::filesystem::path(o.out);
    const std::string ext = out.extension().string();
    if (ext != ".png" && ext != ".exr")
        throw std::invalid_argument("--out: expected a file name ending in .png or .exr, got '" + out.string() + "'");
    const std::filesystem::path statsPath =
        o.stats.empty() ? out.parent_path() / (out.stem().string() + ".stats.json") : std::filesystem::path(o.stats);
    const PngEncoding encoding = o.pngEncoding == "linear" ? PngEncoding::Linear : PngEncoding::Srgb;
    const int threads = o.threads > 0 ? o.threads : defaultThreads();
    const bool distributed = !o.sequential && o.method != "sequential";
    const proto::Method method = o.method == "src" ? proto::Method::Src
                                 : o.method == "srclb" ? proto::Method::Srclb
                                                       : proto::Method::Cyclic;
    const proto::ErtMode ert = parseErt(o.ert);

    nlohmann::json stats;
    stats["ertvr_stats_version"] = kStatsVersion;
    stats["scene_file"] = scene.source.string();
    stats["scene"] = scene.echo;
    stats["image"] = {{"width", scene.image.width}, {"height", scene.image.height}, {"png_encoding", o.pngEncoding}};

    // The sequential renderer: the method itself, or the reference a distributed run is compared with.
    // With --ert none the reference renders without ERT too.
    Scene reference = scene;
    if (ert == proto::ErtMode::None) reference.render.ertThreshold = 1.0;
    std::unique_ptr<SequentialRenderer> sequential;
    if (!distributed || o.compareSequential) {
        Volume volume = loadVolume(reference.volume);
        stats["volume"] = {{"dims", volume.dims}, {"spacing", volume.spacing}, {"source_type", std::string(toString(volume.sourceType))}};
        sequential = std::make_unique<SequentialRenderer>(reference, std::move(volume), threads);
        stats["macrocells"] = {{"size", sequential->grid().cellSize()},
                               {"cells", sequential->grid().cells()},
                               {"empty", sequential->grid().emptyCellCount()}};
    }

    std::unique_ptr<LocalCluster> cluster;
    std::unique_ptr<service::Logger> log;
    std::unique_ptr<DistributedRenderer> pipeline;
    std::function<RenderedView(int)> renderView;
    if (distributed) {
        DistributedOptions d;
        d.blocks = parseDims(o.blocks, "--blocks");
        d.tiles = parseDimsPair(o.tiles, "--tiles");
        d.ert = ert;
        d.serviceThreads = o.threads > 0 ? o.threads : 1;
        d.timeout = std::chrono::seconds(o.timeout);
        d.prefetch = o.prefetch;
        d.schedule = o.schedule == "ready" ? proto::Schedule::Ready : proto::Schedule::Paper;
        d.readyWaitMs = o.readyWaitMs;
        d.shipBlocks = o.shipBlocks;
        d.subimageEncoding = proto::parsePixelEncoding(o.subimagePrecision);
        d.peerTimeout = std::chrono::milliseconds(static_cast<long long>(o.peerTimeout * 1000));
        if (!o.curveKey.empty() || !o.curveServer.empty()) {
            if (o.curveKey.empty() || o.curveServer.empty())
                throw std::invalid_argument("--curve-key and --curve-server go together");
            const service::KeyPair pair = service::readKeyPair(o.curveKey);
            d.curve = service::CurveKeys{pair.publicKey, pair.secretKey, service::readPublicKey(o.curveServer), {}};
        }
        d.method = method;
        d.marginVoxels = o.marginVoxels;
        ClusterEndpoints endpoints;
        if (o.local && !o.cluster.empty()) throw std::invalid_argument("--local and --cluster exclude each other");
        if ((o.shutdownServices || o.waitSeconds > 0) && o.cluster.empty())
            throw std::invalid_argument(std::string(o.shutdownServices ? "--shutdown-services" : "--wait") +
                                        ": only with --cluster (--local services are this run's own)");
        if (!o.cluster.empty()) {
            // Services someone else started outlive this run unless it is told to end them.
            d.shutdownServices = o.shutdownServices;
            d.wait = std::chrono::seconds(o.waitSeconds);
            endpoints = readClusterFile(o.cluster);
            if (method != proto::Method::Cyclic) endpoints.compositors.clear();
            if (method == proto::Method::Cyclic) checkEveryRendererHasABlock(d.blocks, endpoints.renderers.size());
        } else {
            int renderers = o.renderers, compositors = o.compositors;
            if (method != proto::Method::Cyclic) {
                // SRC and SRCLB: p renderers that composite among themselves.
                renderers = o.processes > 0 ? o.processes : (o.renderers > 0 ? o.renderers : 4);
                compositors = 0;
            } else if (o.autoTune) {
                const TunedParameters t = tuneParameters(scene, o.processes > 0 ? o.processes : 4, 2, true);
                renderers = t.renderers;
                compositors = t.compositors;
                d.blocks = t.blocks;
                d.tiles = t.tiles;
            } else if (o.processes > 0 && renderers == 0 && compositors == 0) {
                // The guideline's split (paper equations 1 and 2) from costs measured here.
                const VolumeHeader header = describeVolume(scene.volume);
                const double voxels = static_cast<double>(header.dims[0]) * header.dims[1] * header.dims[2];
                const double pixels = static_cast<double>(scene.image.width) * scene.image.height;
                const ProcessSplit split =
                    splitProcesses(o.processes, measureCosts(), std::cbrt(voxels), std::sqrt(pixels));
                renderers = split.renderers;
                compositors = split.compositors;
            } else {
                if (renderers == 0) renderers = o.processes > 0 ? o.processes - std::max(compositors, 1) : 3;
                if (compositors == 0) compositors = o.processes > 0 ? o.processes - renderers : 1;
            }
            if (renderers < 1) throw std::invalid_argument("--renderers: expected at least 1");
            if (method == proto::Method::Cyclic && compositors < 1)
                throw std::invalid_argument("--compositors: expected at least 1");
            if (method == proto::Method::Cyclic) checkEveryRendererHasABlock(d.blocks, static_cast<std::size_t>(renderers));
            cluster = std::make_unique<LocalCluster>(renderers, compositors, o.logLevel, std::chrono::seconds(o.timeout * 5));
            endpoints = cluster->endpoints();
        }
        log = std::make_unique<service::Logger>("ertvr", service::parseLogLevel(o.logLevel));
        try {
            pipeline = std::make_unique<DistributedRenderer>(scene, endpoints, d, *log);
        } catch (...) {
            // A failed setup sends the services no shutdown: end them now rather than after the grace
            // a clean exit gets.
            if (cluster) cluster->reap(std::chrono::milliseconds(0));
            throw;
        }
        std::printf("%s", pipeline->assignmentText().c_str());
        stats["method"] = o.method;
        stats["ert"] = o.ert;
        stats["cluster"] = pipeline->setupStats();
        stats["cluster"]["mode"] = o.cluster.empty() ? "local" : "cluster";
        renderView = [&](int view) {
            DistributedFrame f = pipeline->render(view);
            return RenderedView{std::move(f.image), f.wallMs, f.samples, std::move(f.stats)};
        };
    } else {
        stats["method"] = "sequential";
        stats["threads"] = threads;
        stats["volume"]["brick_bytes"] = sequential->brick().bytes();
        renderView = [&](int view) {
            const double cpuBefore = service::cpuMilliseconds();
            FrameResult f = sequential->render(view);
            nlohmann::json entry = countersJson(f.counters);
            entry["view"] = view;
            entry["wall_ms"] = f.wallMs;
            // All rendering threads' CPU: unlike the wall time, not inflated by other programs.
            entry["cpu_ms"] = service::cpuMilliseconds() - cpuBefore;
            return RenderedView{std::move(f.image), f.wallMs, f.counters.samples, std::move(entry)};
        };
    }
    stats["setup_ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - setupStart).count();

    // Render everything before writing anything, so a failure leaves no image behind.
    std::vector<RenderedView> rendered;
    for (int view = 0; view < viewCount; ++view) {
        rendered.push_back(renderView(view));
        RenderedView& r = rendered.back();
        std::printf("view %d: %.1f ms, N = %llu samples", view, r.wallMs, static_cast<unsigned long long>(r.samples));
        if (distributed && sequential) {
            const FrameResult s = sequential->render(view);
            const double ratio = static_cast<double>(r.samples) / static_cast<double>(std::max<std::uint64_t>(s.counters.samples, 1));
            const double diff = maxDifference(r.image, s.image);
            r.stats["sequential"] = {{"samples", s.counters.samples}, {"wall_ms", s.wallMs}, {"max_abs_difference", diff}};
            r.stats["samples_ratio_to_sequential"] = ratio;
            // SRC and SRCLB never share transparency: their ERT is local unless it is off.
            const std::string label = method == proto::Method::Cyclic ? o.ert
                                      : ert == proto::ErtMode::None     ? o.method + ", none"
                                                                        : o.method + ", local";
            std::printf(", N (%s) / N_sequential = %.4f, max |difference| to sequential = %.2g", label.c_str(), ratio, diff);
        }
        std::printf("\n");
    }
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    if (!statsPath.parent_path().empty()) std::filesystem::create_directories(statsPath.parent_path());
    nlohmann::json frames = nlohmann::json::array();
    double totalMs = 0;
    std::uint64_t totalSamples = 0;
    for (int view = 0; view < viewCount; ++view) {
        RenderedView& r = rendered[static_cast<std::size_t>(view)];
        const std::filesystem::path file = viewOutput(out, view, viewCount);
        writeImage(r.image, file, scene.image.background, encoding);
        r.stats["output"] = file.string();
        frames.push_back(r.stats);
        totalMs += r.wallMs;
        totalSamples += r.samples;
        std::printf("-> %s\n", file.string().c_str());
    }
    stats["frames"] = frames;
    stats["totals"] = {{"frames", viewCount}, {"wall_ms", totalMs}, {"samples", totalSamples}};
    writeJsonFile(statsPath, stats);
    std::printf("stats -> %s\n", statsPath.string().c_str());
}

}  // namespace

void addRenderCommand(CLI::App& app) {
    auto options = std::make_shared<RenderOptions>();
    CLI::App* cmd = app.add_subcommand("render", "Render a scene file to an image (PNG or EXR) and a stats file");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--out", options->out,
                    "Image file, .png (8-bit, over the background) or .exr (float premultiplied RGBA). With several "
                    "views, <stem>_<NN><ext> per view. Default out/<scene name>.png");
    cmd->add_option("--stats", options->stats, "Stats file (JSON). Default <out stem>.stats.json beside the image");
    cmd->add_option("--views", options->views, "Render only the first K views of the scene (default all)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--threads", options->threads,
                    "Rendering threads: of the sequential renderer (default all cores), or of each renderer process "
                    "(default 1)")
        ->check(service::integerAtLeast(1));
    cmd->add_flag("--sequential", options->sequential,
                  "Use the sequential ray caster in this process (the reference; same as --method sequential)");
    cmd->add_option("--method", options->method,
                    "cyclic (the paper: block-cyclic decomposition, compositors, global ERT; the default), src "
                    "(block-block decomposition, local ERT, binary-swap compositing), srclb (src with marginal "
                    "regions that move per viewpoint to balance the render times), sequential")
        ->check(CLI::IsMember({"cyclic", "src", "srclb", "sequential"}));
    cmd->add_option("--processes", options->processes,
                    "Processes p: for src and srclb p renderers; for cyclic r + c = p, split by the guideline "
                    "(equations 1 and 2, w1 and w2 measured here) unless --renderers or --compositors are given")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--margin", options->marginVoxels, "srclb: the marginal region in voxels (default 16)")
        ->check(service::integerAtLeast(0));
    cmd->add_option("--png-encoding", options->pngEncoding,
                    "How PNG stores linear colour: srgb (default) or linear (as VTK and ParaView write it)")
        ->check(CLI::IsMember({"srgb", "linear"}));
    cmd->add_option("--renderers", options->renderers, "Renderer processes r (with --local; default 3)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--compositors", options->compositors, "Compositor processes c (with --local; default 1)")
        ->check(service::integerAtLeast(1));
    cmd->add_flag("--auto", options->autoTune,
                  "Choose r, c, v and s with the paper's guideline for --processes p (default 4), as ertvr tune does");
    cmd->add_option("--blocks", options->blocks, "Volume blocks VXxVYxVZ, dealt cyclically to the renderers (default 4x4x4)");
    cmd->add_option("--tiles", options->tiles, "Screen tiles SXxSY, dealt to the compositors (default 8x8)");
    cmd->add_option("--ert", options->ert,
                    "Early ray termination: global (transparency shared through the compositors, the default), local "
                    "(each block starts at T = 1) or none")
        ->check(CLI::IsMember({"global", "local", "none"}));
    cmd->add_flag("--local", options->local, "Start the renderers and compositors here as child processes (the default)");
    cmd->add_option("--cluster", options->cluster,
                    "Use services already running at the endpoints of this file (deploy/cluster.example.json)");
    cmd->add_option("--timeout", options->timeout, "Seconds to wait for any answer from a service (default 60)")
        ->check(service::integerAtLeast(1));
    cmd->add_flag("--shutdown-services", options->shutdownServices,
                  "With --cluster: end the services when done (by default they stay for the next launcher)");
    cmd->add_option("--wait", options->waitSeconds,
                    "With --cluster: when a service is busy with another launcher's session, retry for up to this many "
                    "seconds (default 0: fail at once with the busy message)")
        ->check(CLI::Range(0, 86400));
    cmd->add_flag("--prefetch", options->prefetch,
                  "Renderers request the next block's transparency before rendering the current one (overlaps "
                  "communication with rendering; the transparency then misses the current block)");
    cmd->add_option("--schedule", options->schedule,
                    "Global ERT: the order renderers take their blocks in. paper: front to back, each block's "
                    "transparency fetched at its turn as it stands; ready: every block's transparency asked for at "
                    "once, held by the compositors until exact, and the first block whose transparency is all in "
                    "rendered first (default ready)")
        ->check(CLI::IsMember({"paper", "ready"}));
    cmd->add_option("--ready-wait", options->readyWaitMs,
                    "Schedule ready: milliseconds a renderer waits for exact transparency before it renders its "
                    "front-most block with the transparency as it stands (default 20)")
        ->check(CLI::Range(0, 600000));
    cmd->add_flag("--ship-blocks", options->shipBlocks,
                  "Send every renderer its blocks from here at setup, so renderers need no access to the data (the "
                  "default in docker compose); otherwise each renderer reads its blocks from the scene's path");
    cmd->add_option("--subimage-precision", options->subimagePrecision,
                    "Precision of each channel of the subimages renderers send: float (default, exact), half or 8bit")
        ->check(CLI::IsMember({"float", "half", "8bit"}));
    cmd->add_option("--peer-timeout", options->peerTimeout,
                    "Seconds a connection to a service may stay silent (ZeroMQ heartbeats) before the service counts "
                    "as lost; its work is then dealt to the others and the frame rendered again (default 5)")
        ->check(CLI::Range(0.1, 3600.0));
    cmd->add_option("--curve-key", options->curveKey,
                    "CURVE: this launcher's key pair file (ertvr keygen); its public key must be in the services' "
                    "allowed file")
        ->envname("ERTVR_CURVE_KEY");
    cmd->add_option("--curve-server", options->curveServer, "CURVE: the services' public key file")
        ->envname("ERTVR_CURVE_SERVER");
    cmd->add_flag("--compare-sequential", options->compareSequential,
                  "Also render each view sequentially here and report N / N_sequential and the largest difference");
    cmd->add_option("--log-level", options->logLevel, "Services' log level: error, warn (default), info, debug")
        ->check(CLI::IsMember({"error", "warn", "info", "debug"}));
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
