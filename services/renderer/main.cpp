// ertvr-render: a rendering process. Options or environment: --bind / ERTVR_BIND,
// --idle-timeout / ERTVR_IDLE_TIMEOUT and --reply-timeout / ERTVR_REPLY_TIMEOUT (seconds), --log-level / ERTVR_LOG_LEVEL.
#include "renderer_service.hpp"

#include <CLI/CLI.hpp>

#include <sys/prctl.h>

#include <csignal>

int main(int argc, char** argv) {
    CLI::App app{"ertvr-render: renders its blocks of the volume with global early ray termination"};
    ertvr::service::RendererOptions options;
    std::string level = "info";
    int idleSeconds = 300;
    bool dieWithParent = false;
    app.add_option("--bind", options.bind, "ZeroMQ endpoint to bind (port * picks a free one)")->envname("ERTVR_BIND");
    app.add_option("--idle-timeout", idleSeconds, "Exit after this many seconds without a message")
        ->envname("ERTVR_IDLE_TIMEOUT")
        ->check(CLI::PositiveNumber);
    int replySeconds = 60;
    app.add_option("--reply-timeout", replySeconds, "Seconds to wait for a compositor's transparency reply")
        ->envname("ERTVR_REPLY_TIMEOUT")
        ->check(CLI::PositiveNumber);
    app.add_option("--log-level", level, "error, warn, info or debug")->envname("ERTVR_LOG_LEVEL");
    app.add_flag("--die-with-parent", dieWithParent, "Exit when the launcher that started this process dies");
    CLI11_PARSE(app, argc, argv);
    if (dieWithParent) prctl(PR_SET_PDEATHSIG, SIGTERM);
    try {
        ertvr::service::Logger log("ertvr-render", ertvr::service::parseLogLevel(level));
        options.idleTimeout = std::chrono::seconds(idleSeconds);
        options.replyTimeout = std::chrono::seconds(replySeconds);
        ertvr::service::RendererService service(options, log);
        return service.run();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "[ertvr-render] error: %s\n", e.what());
        return 1;
    }
}
