#include "cluster_options.hpp"

#include "cli_checks.hpp"
#include "frame_options_cli.hpp"
#include "commands.hpp"
#include "guideline.hpp"
#include "tuning.hpp"
#include "volume_source.hpp"

#include <stdexcept>

namespace ertvr::cli {

namespace {

// Every renderer of the block-cyclic method needs a block, as every compositor needs a tile (s >= c).
void checkEveryRendererHasABlock(const std::array<int, 3>& blocks, std::size_t renderers) {
    const long long v = 1LL * blocks[0] * blocks[1] * blocks[2];
    if (v < static_cast<long long>(renderers))
        throw std::invalid_argument("--blocks: " + std::to_string(v) + " blocks for " + std::to_string(renderers) +
                                    " renderers; need v >= r");
}

}  // namespace

std::unique_ptr<launcher::Run> startDistributed(const ClusterOptions& o, const Scene& scene) {
    const proto::Method method = o.frame.method;
    launcher::Options d;
    d.blocks = parseDims(o.blocks, "--blocks");
    d.tiles = parseDimsPair(o.tiles, "--tiles");
    d.serviceThreads = o.threads > 0 ? o.threads : 1;
    d.timeout = std::chrono::seconds(o.timeout);
    d.shipBlocks = o.shipBlocks;
    d.subimageEncoding = proto::parsePixelEncoding(o.subimagePrecision);
    d.peerTimeout = std::chrono::milliseconds(static_cast<long long>(o.peerTimeout * 1000));
    if (!o.curveKey.empty() || !o.curveServer.empty()) {
        if (o.curveKey.empty() || o.curveServer.empty())
            throw std::invalid_argument("--curve-key and --curve-server go together");
        const service::KeyPair pair = service::readKeyPair(o.curveKey);
        d.curve = service::CurveKeys{pair.publicKey, pair.secretKey, service::readPublicKey(o.curveServer), {}};
    }
    d.frame = o.frame;
    d.marginVoxels = o.marginVoxels;
    const service::Logger log("ertvr", service::parseLogLevel(o.logLevel));
    launcher::ClusterEndpoints endpoints;
    if (o.local && !o.cluster.empty()) throw std::invalid_argument("--local and --cluster exclude each other");
    if ((o.shutdownServices || o.waitSeconds > 0) && o.cluster.empty())
        throw std::invalid_argument(std::string(o.shutdownServices ? "--shutdown-services" : "--wait") +
                                    ": only with --cluster (--local services are this run's own)");
    if (!o.cluster.empty()) {
        // Services someone else started outlive this run unless it is told to end them.
        d.shutdownServices = o.shutdownServices;
        d.wait = std::chrono::seconds(o.waitSeconds);
        endpoints = launcher::readClusterFile(o.cluster);
        if (method != proto::Method::Cyclic) endpoints.compositors.clear();
        if (method == proto::Method::Cyclic) checkEveryRendererHasABlock(d.blocks, endpoints.renderers.size());
    } else {
        int renderers = o.renderers, compositors = o.compositors;
        if (method != proto::Method::Cyclic) {
            // SRC and SRCLB: p renderers that composite among themselves.
            renderers = o.processes > 0 ? o.processes : (o.renderers > 0 ? o.renderers : 4);
            compositors = 0;
        } else if (o.autoTune || (o.processes > 0 && renderers == 0 && compositors == 0)) {
            // The guideline: the split (paper equations 1 and 2) from costs measured here; with --auto
            // also v and s, searched by timing frames here.
            ProcessPlan plan;
            if (o.autoTune) {
                plan = launcher::tune(scene, o.processes > 0 ? o.processes : 4, 2, true).plan;
            } else {
                const VolumeHeader header = describeVolume(scene.volume);
                plan = planProcesses({o.processes, true, measureCosts(), header.dims, scene.render.macrocellSize,
                                      {scene.image.width, scene.image.height}, d.blocks, d.tiles},
                                     GridRule::Given);
            }
            renderers = plan.split.renderers;
            compositors = plan.split.compositors;
            d.blocks = plan.blocks;
            d.tiles = plan.tiles;
        } else {
            if (renderers == 0) renderers = o.processes > 0 ? o.processes - std::max(compositors, 1) : 3;
            if (compositors == 0) compositors = o.processes > 0 ? o.processes - renderers : 1;
        }
        if (renderers < 1) throw std::invalid_argument("--renderers: expected at least 1");
        if (method == proto::Method::Cyclic && compositors < 1)
            throw std::invalid_argument("--compositors: expected at least 1");
        if (method == proto::Method::Cyclic) checkEveryRendererHasABlock(d.blocks, static_cast<std::size_t>(renderers));
        return std::make_unique<launcher::Run>(
            scene, launcher::LocalServices{renderers, compositors, o.logLevel, std::chrono::seconds(o.timeout * 5)}, d, log);
    }
    return std::make_unique<launcher::Run>(scene, endpoints, d, log);
}

void addClusterOptions(CLI::App& cmd, ClusterOptions& o) {
    cmd.add_option("--processes", o.processes,
                   "Processes p: for src and srclb p renderers; for cyclic r + c = p, split by the guideline "
                   "(equations 1 and 2, w1 and w2 measured here) unless --renderers or --compositors are given")
        ->check(service::integerAtLeast(1));
    cmd.add_option("--renderers", o.renderers, "Renderer processes r (with --local; default 3)")
        ->check(service::integerAtLeast(1));
    cmd.add_option("--compositors", o.compositors, "Compositor processes c (with --local; default 1)")
        ->check(service::integerAtLeast(1));
    cmd.add_flag("--auto", o.autoTune,
                 "Choose r, c, v and s with the paper's guideline for --processes p (default 4), as ertvr tune does");
    cmd.add_option("--blocks", o.blocks, "Volume blocks VXxVYxVZ, dealt cyclically to the renderers (default 4x4x4)");
    cmd.add_option("--tiles", o.tiles, "Screen tiles SXxSY, dealt to the compositors (default 8x8)");
    addFrameOptions(cmd, o.frame, FrameOptionSet::ModesAndKnobs);
    cmd.add_flag("--local", o.local, "Start the renderers and compositors here as child processes (the default)");
    cmd.add_option("--cluster", o.cluster,
                   "Use services already running at the endpoints of this file (deploy/cluster.example.json)");
    cmd.add_option("--timeout", o.timeout, "Seconds to wait for any answer from a service (default 60)")
        ->check(service::integerAtLeast(1));
    cmd.add_flag("--shutdown-services", o.shutdownServices,
                 "With --cluster: end the services when done (by default they stay for the next launcher)");
    cmd.add_option("--wait", o.waitSeconds,
                   "With --cluster: when a service is busy with another launcher's session, retry for up to this many "
                   "seconds (default 0: fail at once with the busy message)")
        ->check(CLI::Range(0, 86400));
    cmd.add_flag("--ship-blocks", o.shipBlocks,
                 "Send every renderer its blocks from here at setup, so renderers need no access to the data (the "
                 "default in docker compose); otherwise each renderer reads its blocks from the scene's path");
    cmd.add_option("--subimage-precision", o.subimagePrecision,
                   "Precision of each channel of the subimages renderers send: float (default, exact), half or 8bit")
        ->check(CLI::IsMember({"float", "half", "8bit"}));
    cmd.add_option("--peer-timeout", o.peerTimeout,
                   "Seconds a connection to a service may stay silent (ZeroMQ heartbeats) before the service counts "
                   "as lost; its work is then dealt to the others and the frame rendered again (default 5)")
        ->check(CLI::Range(0.1, 3600.0));
    cmd.add_option("--curve-key", o.curveKey,
                   "CURVE: this launcher's key pair file (ertvr keygen); its public key must be in the services' "
                   "allowed file")
        ->envname("ERTVR_CURVE_KEY");
    cmd.add_option("--curve-server", o.curveServer, "CURVE: the services' public key file")->envname("ERTVR_CURVE_SERVER");
    cmd.add_option("--log-level", o.logLevel, "Services' log level: error, warn (default), info, debug")
        ->check(CLI::IsMember({"error", "warn", "info", "debug"}));
}

}  // namespace ertvr::cli
