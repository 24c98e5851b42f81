// The block-cyclic method's paper schedule (phases 1-6 of 3.3): the blocks of list L in order; with
// global ERT each block's transparency is fetched at its turn (answered at once, exact or not, and
// with prefetch the next block's asked for while this one renders); with local ERT or none every
// block starts from T = 1.
#include "frame_strategy.hpp"

namespace ertvr::service {

class PaperSchedule : public FrameStrategy {
public:
    explicit PaperSchedule(FrameContext& renderer) : r_(renderer) {}

    void renderFrame(const proto::FrameStart& start) override {
        r_.runCyclicFrame(start, [&](const FramePlan& plan, const std::vector<FrameContext::Work>& work,
                                     FrameContext::FrameTotals& totals) { run(start.frameId, plan, work, totals); });
    }

private:
    void run(std::uint32_t frameId, const FramePlan& plan, const std::vector<FrameContext::Work>& work,
             FrameContext::FrameTotals& totals) {
        const bool global = r_.session().setup.frame.ert == proto::ErtMode::Global;
        for (std::size_t i = 0; i < work.size(); ++i) {
            const FrameContext::Work& w = work[i];
            std::vector<float> tIn;
            if (global) {
                if (!r_.fetching(w.block->id)) r_.requestTransparency(frameId, w, false, totals);
                tIn = r_.awaitTransparency(frameId, w.block->id, totals);
                if (r_.session().setup.frame.prefetch && i + 1 < work.size())
                    r_.requestTransparency(frameId, work[i + 1], false, totals);
            }
            r_.renderBlock(frameId, w, tIn, plan, totals);
        }
    }

    FrameContext& r_;
};

std::unique_ptr<FrameStrategy> makePaperSchedule(FrameContext& renderer) {
    return std::make_unique<PaperSchedule>(renderer);
}

}  // namespace ertvr::service
