// The paper's guideline (section 4.2) run on this machine for one scene: measures w1 and w2, splits
// the processes into renderers and compositors by equations (1) and (2), then raises v from r and s
// from c, timing real distributed frames on a local cluster, until the frame time stops falling.
// `ertvr tune` reports it; `ertvr render --auto` renders with what it chooses.
#pragma once

#include "guideline.hpp"
#include "scene.hpp"

namespace ertvr::cli {

// Runs the whole search: every candidate is a fresh local cluster of the split's renderers and
// compositors with global ERT, timed as the mean wall time of `views` frames (views 0, 1, ... of the
// scene, starting over when it has fewer) after one warm-up frame. With `verbose`, prints the costs,
// the split and every measurement as it is taken. Throws std::invalid_argument naming "--processes"
// for processes < 2.
TunedParameters tuneParameters(const Scene& scene, int processes, int views, bool verbose);

}  // namespace ertvr::cli
