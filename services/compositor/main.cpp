// ertvr-composite: a compositing process. Options (or environment): --bind (ERTVR_BIND),
// --idle-timeout (ERTVR_IDLE_TIMEOUT), --log-level (ERTVR_LOG_LEVEL), --die-with-parent.
#include "compositor_service.hpp"

#include <malloc.h>

int main(int argc, char** argv) {
    // Every frame the compositor receives about a thousand messages (subimages of up to a tile's
    // pixels, allocated by ZeroMQ's I/O thread in its own arena) and sends its tiles in batches of
    // 1 MiB. With glibc's default, freed memory at the top of a heap past 128 KiB (or twice the last
    // mmap'd chunk) goes back to the system and the next frame faults it in again, zeroed: a tenth of
    // the compositor's CPU. Its working set is a few MiB, so it keeps up to 64 MiB of freed memory.
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
    mallopt(M_MMAP_THRESHOLD, 16 << 20);
    return ertvr::service::serviceMain(
        argc, argv, "ertvr-composite", "owns screen tiles, composites subimages front to back, serves transparency",
        [](const ertvr::service::ServiceOptions& options, ertvr::service::Logger& log,
           ertvr::service::Transport& transport) {
            ertvr::service::CompositorService service(options, log, transport);
            return service.run();
        });
}
