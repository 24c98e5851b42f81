// ertvr-composite: a compositing process. Options or environment: --bind / ERTVR_BIND,
// --idle-timeout / ERTVR_IDLE_TIMEOUT (seconds), --log-level / ERTVR_LOG_LEVEL.
#include "compositor_service.hpp"

#include <CLI/CLI.hpp>

#include <sys/prctl.h>

#include <csignal>

int main(int argc, char** argv) {
    CLI::App app{"ertvr-composite: owns screen tiles, composites subimages front to back, serves transparency"};
    ertvr::service::CompositorOptions options;
    std::string level = "info";
    int idleSeconds = 300;
    bool dieWithParent = false;
    app.add_option("--bind", options.bind, "ZeroMQ endpoint to bind (port * picks a free one)")->envname("ERTVR_BIND");
    app.add_option("--idle-timeout", idleSeconds, "Exit after this many seconds without a message")
        ->envname("ERTVR_IDLE_TIMEOUT")
        ->check(CLI::PositiveNumber);
    app.add_option("--log-level", level, "error, warn, info or debug")->envname("ERTVR_LOG_LEVEL");
    app.add_flag("--die-with-parent", dieWithParent, "Exit when the launcher that started this process dies");
    CLI11_PARSE(app, argc, argv);
    if (dieWithParent) prctl(PR_SET_PDEATHSIG, SIGTERM);
    try {
        ertvr::service::Logger log("ertvr-composite", ertvr::service::parseLogLevel(level));
        options.idleTimeout = std::chrono::seconds(idleSeconds);
        ertvr::service::CompositorService service(options, log);
        return service.run();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "[ertvr-composite] error: %s\n", e.what());
        return 1;
    }
}
