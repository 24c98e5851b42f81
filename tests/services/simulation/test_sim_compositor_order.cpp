// The compositor's ordering, in process: it composites each tile's subimages in list M order,
// buffering those that arrive early, so the order they arrive in does not matter. Here every
// compositor's transport holds the subimages back and hands them over in the reverse of their
// arrival (each renderer's still before its finish): the frame is the in-order one to the bit, the
// sequential one within the bound, with many more subimages buffered early.
#include "sim_fixture.hpp"

#include <deque>

using namespace ertvr;
using namespace ertvr::test::simfix;

namespace {

class Reversing : public TransportShim {
public:
    using TransportShim::TransportShim;
    std::size_t reversed = 0;  // the subimages' pieces handed over reversed

    std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
        for (;;) {
            if (!ready_.empty()) {
                Incoming in = std::move(ready_.front());
                ready_.pop_front();
                return in;
            }
            std::optional<Incoming> in = TransportShim::receive(timeout);
            if (!in) return in;
            if (std::holds_alternative<proto::Subimage>(in->message)) {
                held_.push_back(std::move(*in));
                continue;
            }
            if (std::holds_alternative<proto::RendererFinish>(in->message)) {
                for (const Incoming& h : held_) reversed += std::get<proto::Subimage>(h.message).pieces.size();
                ready_.insert(ready_.end(), std::make_move_iterator(held_.rbegin()), std::make_move_iterator(held_.rend()));
                held_.clear();
            }
            ready_.push_back(std::move(*in));
        }
    }

private:
    std::vector<Incoming> held_;
    std::deque<Incoming> ready_;
};

}  // namespace

TEST_CASE("the compositor composites in list M order whatever order its subimages arrive in", "[simulation][order]") {
    const Scene scene = noiseScene({30});
    // Local ERT and none: no renderer waits for the compositors, so holding subimages back is safe.
    for (const proto::ErtMode ert : {proto::ErtMode::None, proto::ErtMode::Local}) {
        INFO("ERT " << proto::nameOf(ert));
        Config config;
        config.frame.ert = ert;
        Simulation inOrder(scene, config);
        const launcher::Frame plain = inOrder.render(0);
        CHECK(inOrder.stop().empty());

        std::vector<Reversing*> shims;
        config.shims = [&shims](proto::Role role, int, Transport& inner) -> std::unique_ptr<TransportShim> {
            if (role != proto::Role::Compositor) return nullptr;
            auto shim = std::make_unique<Reversing>(inner);
            shims.push_back(shim.get());
            return shim;
        };
        Simulation s(scene, config);
        const launcher::Frame reversed = s.render(0);
        std::size_t held = 0;
        for (const Reversing* r : shims) held += r->reversed;
        CHECK(held == sumOver(statsOf(plain), "compositors", "subimages_composited"));
        CHECK(maxDifference(reversed.image, plain.image) == 0.0);
        CHECK(reversed.samples == plain.samples);
        CHECK(sumOver(statsOf(reversed), "compositors", "subimages_composited") ==
              sumOver(statsOf(plain), "compositors", "subimages_composited"));
        CHECK(sumOver(statsOf(reversed), "compositors", "subimages_buffered_early") >
              sumOver(statsOf(plain), "compositors", "subimages_buffered_early"));
        CHECK(maxDifference(reversed.image, sequential(scene, 0, ert).image) <= bound(ert));
        if (ert == proto::ErtMode::None) CHECK(reversed.samples == sequential(scene, 0, ert).counters.samples);
        CHECK(s.stop().empty());
    }
}
