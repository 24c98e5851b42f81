// Recovery after a lost renderer, in process: renderer 1 dies in the middle of frame 0 (its process
// stops: nothing more leaves it), and the launcher hears that its connection is gone, as the
// production transport's connection watch tells it (service::PeerLost). The launcher deals the lost
// renderer's blocks to the two others, sets them up again and renders the frame from the start: the
// image is the sequential one within the usual bound, every block is rendered or culled once, and
// the next frame is rendered by the survivors alone.
#include "sim_fixture.hpp"

#include <algorithm>
#include <map>
#include <set>

using namespace ertvr;
using namespace ertvr::test::simfix;

namespace {

struct Killed : std::runtime_error {
    Killed() : std::runtime_error("killed by the test") {}
};

// Who has died and who has been reported lost, shared by the dying renderer and the launcher.
struct Deaths {
    std::vector<std::string> dead;  // endpoints, in the order they died
    std::set<std::string> reported;
};

// A renderer's transport that dies at its `after`-th subimage: that send throws, every later send
// is lost, and every receive throws, so the service's loop ends as a killed process's would.
class DyingRenderer : public TransportShim {
public:
    DyingRenderer(Transport& inner, std::string endpoint, int after, Deaths& deaths)
        : TransportShim(inner), endpoint_(std::move(endpoint)), after_(after), deaths_(deaths) {}

    void send(int socket, const proto::Message& message) override {
        if (dead_) return;
        if (std::holds_alternative<proto::Subimage>(message) && ++subimages_ == after_) die();
        TransportShim::send(socket, message);
    }
    bool sendTo(int socket, const std::string& peer, const proto::Message& message) override {
        return dead_ ? true : TransportShim::sendTo(socket, peer, message);
    }
    bool trySend(int socket, const proto::Message& message) override {
        return dead_ ? true : TransportShim::trySend(socket, message);
    }
    std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
        if (dead_) throw Killed();
        return TransportShim::receive(timeout);
    }

private:
    [[noreturn]] void die() {
        dead_ = true;
        deaths_.dead.push_back(endpoint_);
        throw Killed();
    }
    std::string endpoint_;
    int after_, subimages_ = 0;
    bool dead_ = false;
    Deaths& deaths_;
};

// The launcher's transport: a connection whose peer has died is lost (PeerLost on the next receive,
// once per peer), noticed within a millisecond of virtual time.
class WatchingLauncher : public TransportShim {
public:
    WatchingLauncher(Transport& inner, Deaths& deaths) : TransportShim(inner), deaths_(deaths) {}
    std::size_t sentWhenLost = 0;  // sentLog's size when the loss was reported
    int lostSocket = -1;

    int connectDealer(const std::string& endpoint) override {
        const int socket = TransportShim::connectDealer(endpoint);
        sockets_[endpoint] = socket;
        return socket;
    }
    std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
        const auto deadline = now() + timeout;
        for (;;) {
            for (const std::string& endpoint : deaths_.dead)
                if (deaths_.reported.insert(endpoint).second) {
                    sentWhenLost = sentLog.size();
                    lostSocket = sockets_.at(endpoint);
                    throw service::PeerLost(lostSocket, endpoint);
                }
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now());
            std::optional<Incoming> in =
                TransportShim::receive(std::clamp(left, std::chrono::milliseconds(0), std::chrono::milliseconds(1)));
            if (in || left.count() <= 0) return in;
        }
    }

private:
    Deaths& deaths_;
    std::map<std::string, int> sockets_;
};

}  // namespace

TEST_CASE("a renderer lost mid-frame: its blocks go to the others and the frame is the sequential one",
          "[simulation][recovery]") {
    const Scene scene = noiseScene({30, 120});
    for (const proto::ErtMode ert : {proto::ErtMode::Global, proto::ErtMode::None}) {
        INFO("ERT " << proto::nameOf(ert));
        Config config;
        config.frame.ert = ert;
        config.frame.readyWaitMs = 1000;
        // The same frames without a fault: what every block rendered or culled once adds up to.
        launcher::Frame unfaulted;
        {
            Simulation plain(scene, config);
            unfaulted = plain.render(0);
            CHECK(plain.stop().empty());
        }

        Deaths deaths;
        WatchingLauncher* launcher = nullptr;
        config.shims = [&deaths](proto::Role role, int rank, Transport& inner) -> std::unique_ptr<TransportShim> {
            if (role != proto::Role::Renderer || rank != 1) return nullptr;
            return std::make_unique<DyingRenderer>(inner, "sim://renderer/1", 3, deaths);
        };
        config.launcherShim = [&](Transport& inner, TestCluster&) {
            auto shim = std::make_unique<WatchingLauncher>(inner, deaths);
            launcher = shim.get();
            return shim;
        };
        Simulation s(scene, config);
        const launcher::Frame frame = s.render(0);
        REQUIRE(deaths.dead == std::vector<std::string>{"sim://renderer/1"});
        REQUIRE(statsOf(frame).contains("recoveries"));
        const nlohmann::json recoveries = statsOf(frame).at("recoveries");
        REQUIRE(recoveries.size() == 1);
        CHECK(recoveries[0].at("lost") == "renderer");
        CHECK(recoveries[0].at("rank") == 1);
        CHECK(recoveries[0].at("survivors") == 2);
        CHECK(recoveries[0].at("moved").get<int>() > 0);
        CHECK(statsOf(frame).at("renderers").size() == 2);

        const FrameResult seq = sequential(scene, 0, ert);
        CHECK(maxDifference(frame.image, seq.image) <= bound(ert));
        if (ert == proto::ErtMode::None) CHECK(frame.samples == seq.counters.samples);
        else CHECK(static_cast<double>(frame.samples) == Approx(static_cast<double>(seq.counters.samples)).epsilon(1e-3));
        CHECK(frame.samples == unfaulted.samples);
        const auto blocksDone = [](const nlohmann::json& f) {
            return sumOver(f, "renderers", "blocks_rendered") + sumOver(f, "renderers", "blocks_culled");
        };
        CHECK(blocksDone(statsOf(frame)) == blocksDone(statsOf(unfaulted)));

        // The next frame, by the survivors alone, no recovery needed.
        const launcher::Frame next = s.render(1);
        CHECK_FALSE(statsOf(next).contains("recoveries"));
        CHECK(statsOf(next).at("renderers").size() == 2);
        CHECK(maxDifference(next.image, sequential(scene, 1, ert).image) <= bound(ert));

        // Nothing went to the lost renderer after it was reported lost, and it alone failed.
        int sentToLost = 0;
        for (std::size_t i = launcher->sentWhenLost; i < launcher->sentLog.size(); ++i)
            sentToLost += launcher->sentLog[i].socket == launcher->lostSocket;
        CHECK(sentToLost == 0);
        const std::vector<std::string> failures = s.stop();
        REQUIRE(failures.size() == 1);
        CHECK(failures[0] == "sim://renderer/1: killed by the test");
    }
}
