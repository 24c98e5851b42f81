// Stale frame ids, in process: messages of a frame other than the current one reach a compositor
// (subimages, transparency requests, finishes) or a renderer (transparency replies) in the middle of
// a frame, as the stragglers of an abandoned frame would. They are dropped by their frame id: the
// frame is the one rendered without them, to the bit, and no stale request is answered. The same
// replies given the current frame's id do change the frame, so the injection does reach the code.
#include "sim_fixture.hpp"

#include <map>

using namespace ertvr;
using namespace ertvr::test::simfix;

namespace {

// The launcher's transport, which right after each FrameStart of frame `target` sends on the same
// connection the messages `inject` gives for that service (endpoint), so they arrive mid-frame.
class Injector : public TransportShim {
public:
    using Make = std::function<std::vector<proto::Message>(const std::string& endpoint)>;
    Injector(Transport& inner, std::uint32_t target, Make inject) : TransportShim(inner), target_(target), inject_(std::move(inject)) {}
    std::size_t injected = 0;

    void send(int socket, const proto::Message& message) override {
        TransportShim::send(socket, message);
        const auto* start = std::get_if<proto::FrameStart>(&message);
        if (!start || start->frameId != target_) return;
        for (const proto::Message& m : inject_(endpointOf(socket))) {
            inner_.send(socket, m);
            ++injected;
        }
        sync(0);
    }

private:
    std::uint32_t target_;
    Make inject_;
};

template <class M>
proto::Message withFrame(M m, std::uint32_t frameId) {
    m.frameId = frameId;
    return m;
}

// What the renderers sent to the compositor at `endpoint` during frame 0, as frames `ids`.
std::vector<proto::Message> rendererTrafficTo(TestCluster& cluster, int renderers, const std::string& endpoint,
                                              const std::vector<std::uint32_t>& ids) {
    std::vector<proto::Message> out;
    for (int r = 0; r < renderers; ++r) {
        TransportShim& t = cluster.renderer(r);
        for (const TransportShim::Sent& s : t.sentLog) {
            if (s.socket < 0 || t.endpointOf(s.socket) != endpoint) continue;
            for (std::uint32_t id : ids) {
                if (const auto* q = std::get_if<proto::TransparencyRequest>(&s.message); q && q->frameId == 0)
                    out.push_back(withFrame(*q, id));
                if (const auto* sub = std::get_if<proto::Subimage>(&s.message); sub && sub->frameId == 0)
                    out.push_back(withFrame(*sub, id));
                if (const auto* f = std::get_if<proto::RendererFinish>(&s.message); f && f->frameId == 0)
                    out.push_back(withFrame(*f, id));
            }
        }
    }
    return out;
}

// Replies of transparency 0 (everything in front opaque) to every request renderer 0 made in frame 0.
std::vector<proto::Message> opaqueReplies(TestCluster& cluster, std::uint32_t id) {
    std::vector<proto::Message> out;
    for (const proto::TransparencyRequest& q : cluster.renderer(0).sentOf<proto::TransparencyRequest>())
        if (q.frameId == 0)
            for (const proto::TilePiece& piece : q.pieces)
                out.push_back(proto::TransparencyReply{id, q.blockId, {{piece.tileId, piece.rect, true}},
                                                       std::vector<float>(static_cast<std::size_t>(piece.rect.area()), 0.0f)});
    return out;
}

struct Outcome {
    launcher::Frame frame;
    std::size_t injected = 0, repliesToLauncher = 0;
};

// Frames 0 and 1 of the same view; `make` chooses what is injected into frame 1 (none if empty).
Outcome run(const std::function<std::vector<proto::Message>(TestCluster&, const std::string&)>& make) {
    const Scene scene = noiseScene({30, 30});
    Config config;
    config.frame.readyWaitMs = 1000;  // every transparency exact: the frame does not depend on timing
    Injector* injector = nullptr;
    config.launcherShim = [&](Transport& inner, TestCluster& cluster) {
        auto shim = std::make_unique<Injector>(inner, 1, [&make, &cluster](const std::string& endpoint) {
            return make ? make(cluster, endpoint) : std::vector<proto::Message>{};
        });
        injector = shim.get();
        return shim;
    };
    Simulation s(scene, config);
    Outcome out;
    s.render(0);
    out.frame = s.render(1);
    out.injected = injector->injected;
    out.repliesToLauncher = s.launcher().receivedOf<proto::TransparencyReply>().size();
    CHECK(s.stop().empty());
    return out;
}

bool isCompositor(const std::string& endpoint) { return endpoint.rfind("sim://compositor/", 0) == 0; }

}  // namespace

TEST_CASE("stale frame ids: a compositor drops another frame's subimages, requests and finishes", "[simulation][stale]") {
    const Outcome plain = run({});
    const Outcome stale = run([](TestCluster& cluster, const std::string& endpoint) {
        // Frame 0's traffic again (stale), and as frame 7 (not begun).
        return isCompositor(endpoint) ? rendererTrafficTo(cluster, 3, endpoint, {0, 7}) : std::vector<proto::Message>{};
    });
    REQUIRE(stale.injected > 0);
    CHECK(maxDifference(stale.frame.image, plain.frame.image) == 0.0);
    CHECK(stale.frame.samples == plain.frame.samples);
    CHECK(sumOver(statsOf(stale.frame), "compositors", "subimages_composited") ==
          sumOver(statsOf(plain.frame), "compositors", "subimages_composited"));
    CHECK(sumOver(statsOf(stale.frame), "compositors", "transparency_requests_served") ==
          sumOver(statsOf(plain.frame), "compositors", "transparency_requests_served"));
    // They did arrive: the compositors received that many more messages in the frame.
    CHECK(sumOver(statsOf(stale.frame), "compositors", "messages_received") ==
          sumOver(statsOf(plain.frame), "compositors", "messages_received") + stale.injected);
    CHECK(stale.repliesToLauncher == 0);  // no stale request answered
}

TEST_CASE("stale frame ids: a renderer ignores transparency replies of another frame", "[simulation][stale]") {
    const Outcome plain = run({});
    const auto inject = [](std::uint32_t id) {
        return [id](TestCluster& cluster, const std::string& endpoint) {
            return endpoint == "sim://renderer/0" ? opaqueReplies(cluster, id) : std::vector<proto::Message>{};
        };
    };
    const Outcome stale = run(inject(0));
    REQUIRE(stale.injected > 0);
    CHECK(maxDifference(stale.frame.image, plain.frame.image) == 0.0);
    CHECK(stale.frame.samples == plain.frame.samples);
    CHECK(statsOf(stale.frame).at("blocks_culled") == statsOf(plain.frame).at("blocks_culled"));
    // The same replies as frame 1's own are taken: renderer 0 culls what they cover.
    const Outcome current = run(inject(1));
    CHECK(statsOf(current.frame).at("blocks_culled").get<std::uint64_t>() >
          statsOf(plain.frame).at("blocks_culled").get<std::uint64_t>());
    CHECK(maxDifference(current.frame.image, plain.frame.image) > 0.05);
}
