// N_s for a live session's frames (`ertvr serve --compare-sequential`): the sequential renderer over
// the whole volume, held in the launcher, so each frame's N / N_s and its largest difference to the
// sequential image are known, as `ertvr render --compare-sequential` reports them. It is rebuilt
// (its brick and tables) when a request's style differs from the last one's; a new camera only
// changes the view it renders. It costs the launcher the volume as floats and a sequential frame per
// frame, so it is off unless asked for.
#pragma once

#include "image.hpp"
#include "live_request.hpp"
#include "sequential_renderer.hpp"
#include "volume.hpp"

#include <nlohmann/json.hpp>

#include <memory>

namespace ertvr::cli {

class SequentialReference {
public:
    SequentialReference(const Scene& base, int threads);

    // {"samples", "wall_ms", "max_abs_difference"} of the sequential frame for `request`, against
    // `distributed`; with ERT none the sequential renderer runs without ERT too.
    nlohmann::json compare(const LiveRequest& request, const Image& distributed);

private:
    Volume volume_;
    int threads_;
    Scene scene_;           // the request's scene with its one view; renderer_ renders it
    nlohmann::json style_;  // styleOf(scene_), and the ERT threshold it was built with
    std::unique_ptr<SequentialRenderer> renderer_;
};

}  // namespace ertvr::cli
