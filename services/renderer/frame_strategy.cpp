#include "frame_strategy.hpp"

namespace ertvr::service {

std::unique_ptr<FrameStrategy> makeFrameStrategy(FrameContext& renderer, const proto::Setup& setup) {
    if (setup.frame.method != proto::Method::Cyclic) return makeSrcSwap(renderer);
    if (setup.frame.ert == proto::ErtMode::Global && setup.frame.schedule == proto::Schedule::Ready)
        return makeReadySchedule(renderer);
    return makePaperSchedule(renderer);
}

}  // namespace ertvr::service
