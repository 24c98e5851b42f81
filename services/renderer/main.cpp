// ertvr-render: a rendering process. Options (or environment): --bind (ERTVR_BIND),
// --idle-timeout (ERTVR_IDLE_TIMEOUT), --reply-timeout (ERTVR_REPLY_TIMEOUT), --log-level
// (ERTVR_LOG_LEVEL), --die-with-parent.
#include "renderer_service.hpp"

int main(int argc, char** argv) {
    return ertvr::service::serviceMain(
        argc, argv, "ertvr-render", "renders its blocks of the volume with global early ray termination",
        [](const ertvr::service::ServiceOptions& options, ertvr::service::Logger& log,
           ertvr::service::Transport& transport) {
            ertvr::service::RendererService service(options, log, transport);
            return service.run();
        });
}
