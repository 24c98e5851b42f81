#include "sequential_reference.hpp"

#include "volume_source.hpp"

namespace ertvr::cli {

SequentialReference::SequentialReference(const Scene& base, int threads)
    : volume_(loadVolume(base.volume)), threads_(threads) {}

nlohmann::json SequentialReference::compare(const LiveRequest& request, const Image& distributed) {
    Scene scene = request.scene;
    scene.camera.views = {request.view};
    if (request.ert == proto::ErtMode::None) scene.render.ertThreshold = 1.0;
    nlohmann::json style = {styleOf(scene), scene.render.ertThreshold};
    if (!renderer_ || style != style_) {
        renderer_.reset();
        scene_ = std::move(scene);
        style_ = std::move(style);
        renderer_ = std::make_unique<SequentialRenderer>(scene_, volume_, threads_);
    } else {
        scene_.camera.views = {request.view};  // renderer_ reads the view from scene_ when it renders
    }
    const FrameResult frame = renderer_->render(0);
    return {{"samples", frame.counters.samples}, {"wall_ms", frame.wallMs},
            {"max_abs_difference", maxDifference(distributed, frame.image)}};
}

}  // namespace ertvr::cli
