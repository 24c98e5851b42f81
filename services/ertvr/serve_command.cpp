// `ertvr serve`: a live session. Sets the cluster up once (the same options as `ertvr render`),
// keeps the volume loaded in the renderers, and serves the viewer page and the render API over HTTP
// until SIGINT or SIGTERM; then ends the session as `ertvr render` does (Shutdown to its own
// services, Release to a shared cluster's).
#include "commands.hpp"

#include "cli_checks.hpp"
#include "cluster_options.hpp"
#include "live_session.hpp"
#include "strategy_names.hpp"
#include "viewer_server.hpp"
#include "volume_overview.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <thread>

namespace ertvr::cli {
namespace {

struct ServeOptions {
    std::string scene;
    std::string http = "127.0.0.1:8080";
    std::string token;
    bool compareSequential = false;
    ClusterOptions cluster;
};

struct HttpAddress {
    std::string address;
    int port = 0;
    bool loopback = false;
};

HttpAddress parseHttpAddress(const std::string& text) {
    const auto fail = [&] {
        throw std::invalid_argument("--http: expected ADDR:PORT with an IPv4 address (or localhost) and a port in "
                                    "0..65535 (0: any free port), got '" + text + "'");
    };
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || colon + 1 == text.size() || text.size() - colon > 6) fail();
    HttpAddress a;
    a.address = text.substr(0, colon) == "localhost" ? "127.0.0.1" : text.substr(0, colon);
    for (char ch : text.substr(colon + 1)) {
        if (ch < '0' || ch > '9') fail();
        a.port = a.port * 10 + (ch - '0');
    }
    in_addr parsed{};
    if (a.port > 65535 || inet_pton(AF_INET, a.address.c_str(), &parsed) != 1) fail();
    a.loopback = (ntohl(parsed.s_addr) >> 24) == 127;
    return a;
}

std::atomic<int> gStopSignal{0};
void requestStop(int signal) { gStopSignal.store(signal); }

void run(const ServeOptions& o) {
    const HttpAddress http = parseHttpAddress(o.http);
    // It travels in a URL and a cookie: no character there needs escaping.
    const bool plain = std::all_of(o.token.begin(), o.token.end(), [](unsigned char ch) {
        return std::isalnum(ch) || ch == '.' || ch == '_' || ch == '~' || ch == '-';
    });
    if (!plain || o.token.size() > 256)
        throw std::invalid_argument("--token: expected at most 256 letters, digits, '.', '_', '~' or '-'");
    if (!http.loopback && o.token.empty())
        throw std::invalid_argument("--http " + o.http +
                                    ": an address other than loopback needs --token TOKEN (then checked on every request)");
    const auto setupStart = std::chrono::steady_clock::now();
    const Scene scene = loadScene(o.scene);
    const nlohmann::json volume = volumeOverview(scene.volume, 128);
    const std::unique_ptr<launcher::Run> distributed = startDistributed(o.cluster, scene);
    launcher::Launcher& renderer = distributed->launcher();
    const double setupMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - setupStart).count();
    std::printf("%s", renderer.assignmentText().c_str());

    const nlohmann::json& setup = renderer.setupStats();
    // The tiles set up (--tiles, or the guideline's with --auto).
    LiveBase base{scene, renderer.ert(), renderer.schedule(), setup["tiles"].get<std::array<int, 2>>()};
    const nlohmann::json info = {{"scene", scene.echo},
                                 {"scene_file", scene.source.string()},
                                 {"ert", proto::nameOf(o.cluster.frame.ert)},
                                 {"schedule", proto::nameOf(o.cluster.frame.schedule)},
                                 {"renderers", setup["renderers"]},
                                 {"compositors", setup["compositors"]},
                                 {"blocks", setup["blocks"]},
                                 {"tiles", setup["tiles"]},
                                 {"setup_ms", setupMs},
                                 {"blocks_loaded", renderer.blocksLoaded()},
                                 {"mode", o.cluster.cluster.empty() ? "local" : "cluster"}};
    std::unique_ptr<SequentialReference> reference;
    if (o.compareSequential) reference = std::make_unique<SequentialReference>(scene, defaultThreads());
    LiveSession session(renderer, std::move(base), std::move(reference));
    // From here a signal ends the session cleanly (the services are told) instead of the launcher.
    std::signal(SIGINT, requestStop);
    std::signal(SIGTERM, requestStop);
    ViewerServer server(session, volume, info, http.address, http.port, o.token);
    std::printf("setup %.0f ms; serving http://%s:%d/%s\n", setupMs, http.address.c_str(), server.port(),
                o.token.empty() ? "" : "?token=TOKEN");
    std::fflush(stdout);
    while (gStopSignal.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::printf("signal %d: ending the session\n", gStopSignal.load());
}

}  // namespace

void addServeCommand(CLI::App& app) {
    auto options = std::make_shared<ServeOptions>();
    CLI::App* cmd = app.add_subcommand(
        "serve", "A live session: set the cluster up once for SCENE and serve the viewer page and the render API over HTTP");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--http", options->http,
                    "ADDR:PORT to serve HTTP on (default 127.0.0.1:8080; port 0 picks a free one, printed at start)");
    cmd->add_option("--token", options->token,
                    "A secret every request must carry (Authorization: Bearer TOKEN, or ?token=TOKEN); required for "
                    "any address other than loopback")
        ->envname("ERTVR_TOKEN");
    cmd->add_option("--threads", options->cluster.threads, "Rendering threads of each renderer process (default 1)")
        ->check(service::integerAtLeast(1));
    addClusterOptions(*cmd, options->cluster);
    cmd->add_flag("--compare-sequential", options->compareSequential,
                  "Also render every frame sequentially here (the volume in this process) and report N / N_s and the "
                  "largest difference in each frame's stats");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
