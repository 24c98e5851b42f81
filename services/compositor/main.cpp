// ertvr-composite: a compositing process. Options (or environment): --bind (ERTVR_BIND),
// --idle-timeout (ERTVR_IDLE_TIMEOUT), --log-level (ERTVR_LOG_LEVEL), --die-with-parent.
#include "compositor_service.hpp"

int main(int argc, char** argv) {
    return ertvr::service::serviceMain(
        argc, argv, "ertvr-composite", "owns screen tiles, composites subimages front to back, serves transparency",
        [](const ertvr::service::ServiceOptions& options, ertvr::service::Logger& log,
           ertvr::service::Transport& transport) {
            ertvr::service::CompositorService service(options, log, transport);
            return service.run();
        });
}
