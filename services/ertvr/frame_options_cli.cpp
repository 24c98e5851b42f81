#include "frame_options_cli.hpp"

namespace ertvr::cli {

void addFrameOptions(CLI::App& cmd, proto::FrameOptions& o, FrameOptionSet set) {
    if (set == FrameOptionSet::ModesAndKnobs) {
        addNameOption(cmd, "--ert", o.ert,
                      "Early ray termination: global (transparency shared through the compositors, the default), "
                      "local (each block starts at T = 1) or none");
        addNameOption(cmd, "--schedule", o.schedule,
                      "Global ERT: the order renderers take their blocks in. paper: front to back, each block's "
                      "transparency fetched at its turn as it stands; ready: every block's transparency asked for at "
                      "once, held by the compositors until exact, and the first block whose transparency is all in "
                      "rendered first (default ready)");
    }
    // Parsed as an int, so a negative wait gets the range's message rather than a failed conversion.
    cmd.add_option_function<int>(
           "--ready-wait", [&o](int ms) { o.readyWaitMs = static_cast<std::uint32_t>(ms); },
           "Schedule ready: milliseconds a renderer waits for exact transparency before it renders its front-most "
           "block with the transparency as it stands (default 20; virtual ms when simulated)")
        ->check(CLI::Range(0, 600000));
    cmd.add_flag("--prefetch", o.prefetch,
                 "Renderers request the next block's transparency before rendering the current one (overlaps "
                 "communication with rendering; the transparency then misses the current block)");
}

}  // namespace ertvr::cli
