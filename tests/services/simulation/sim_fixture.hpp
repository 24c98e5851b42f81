// What the in-process tests of the services share: the real launcher (launcher::Launcher), renderers
// (RendererService) and compositors (CompositorService) on one VirtualNetwork, as `ertvr simulate`
// runs them (services/ertvr/lab/simulation_run.cpp), each over a SimulatedTransport that a test may wrap
// in a TransportShim to watch, hold back, inject or lose messages. Runs are deterministic: the same
// inputs give the same messages, the same image and the same N.
#pragma once

#include "compositor_service.hpp"
#include "launcher.hpp"
#include "renderer_service.hpp"
#include "sequential_renderer.hpp"
#include "strategy_names.hpp"
#include "simulated_cluster.hpp"
#include "simulated_transport.hpp"
#include "virtual_network.hpp"
#include "volume_source.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace ertvr::test::simfix {

using service::Incoming;
using service::Transport;

// A frame's stats as the stats file carries them (the keys the tests read).
inline nlohmann::json statsOf(const launcher::Frame& frame) { return launcher::toJson(frame.report); }

// A Transport that forwards every call to another one, recording what passes when `record` is set.
// Tests derive from it to change what passes; the traffic counters follow the inner transport's.
class TransportShim : public Transport {
public:
    explicit TransportShim(Transport& inner) : inner_(inner) {}

    struct Sent {
        int socket;
        proto::Message message;
    };
    bool record = true;
    std::vector<Sent> sentLog;            // send, sendTo and trySend, in order (sendTo with socket -1)
    std::vector<Incoming> receivedLog;    // what receive returned, in order

    int bindRouter(const std::string& endpoint, std::string& bound) override { return sync(inner_.bindRouter(endpoint, bound)); }
    int connectDealer(const std::string& endpoint) override { return sync(inner_.connectDealer(endpoint)); }
    void send(int socket, const proto::Message& message) override {
        note(socket, message);
        inner_.send(socket, message);
        sync(0);
    }
    bool sendTo(int socket, const std::string& peer, const proto::Message& message) override {
        note(-1, message);
        return sync(inner_.sendTo(socket, peer, message));
    }
    bool trySend(int socket, const proto::Message& message) override {
        note(socket, message);
        return sync(inner_.trySend(socket, message));
    }
    std::optional<Incoming> receive(std::chrono::milliseconds timeout) override {
        std::optional<Incoming> in = inner_.receive(timeout);
        sync(0);
        if (in && record) receivedLog.push_back(*in);
        return in;
    }
    Clock::time_point now() const override { return inner_.now(); }
    Clock::time_point lastHeartbeat(const std::string& session) const override { return inner_.lastHeartbeat(session); }
    double cpuMilliseconds() const override { return inner_.cpuMilliseconds(); }
    void spent(const service::WorkDone& work) override { inner_.spent(work); }
    const std::string& endpointOf(int socket) const override { return inner_.endpointOf(socket); }
    bool reconnected(int socket) override { return inner_.reconnected(socket); }

    // The messages of type M this transport sent or received, in order.
    template <class M>
    std::vector<M> sentOf() const {
        std::vector<M> out;
        for (const Sent& s : sentLog)
            if (const auto* m = std::get_if<M>(&s.message)) out.push_back(*m);
        return out;
    }
    template <class M>
    std::vector<M> receivedOf() const {
        std::vector<M> out;
        for (const Incoming& in : receivedLog)
            if (const auto* m = std::get_if<M>(&in.message)) out.push_back(*m);
        return out;
    }

protected:
    template <class T>
    T sync(T result) {
        sent_ = inner_.sent();
        received_ = inner_.received();
        rejected_ = inner_.rejected();
        return result;
    }
    void note(int socket, const proto::Message& message) {
        if (record) sentLog.push_back({socket, message});
    }
    Transport& inner_;
};

// Makes the shim of one service (its role and rank), or returns nullptr for a plain recording shim.
using ShimFactory = std::function<std::unique_ptr<TransportShim>(proto::Role role, int rank, Transport& inner)>;

// SimulatedCluster (services/simulation/simulated_cluster.hpp) with a shim around each service's
// transport: the same nodes, names and service loops.
class TestCluster {
public:
    TestCluster(sim::VirtualNetwork& network, int renderers, int compositors, const ShimFactory& shims)
        : network_(network) {
        const int launcher = network.addNode("sim://launcher");
        std::vector<std::pair<int, bool>> nodes;  // (node, renderer)
        for (int i = 0; i < compositors; ++i) {
            compositorEndpoints_.push_back("sim://compositor/" + std::to_string(i));
            nodes.emplace_back(network.addNode(compositorEndpoints_.back()), false);
        }
        for (int i = 0; i < renderers; ++i) {
            rendererEndpoints_.push_back("sim://renderer/" + std::to_string(i));
            nodes.emplace_back(network.addNode(rendererEndpoints_.back()), true);
        }
        network.enter(launcher);
        launcher_ = std::make_unique<sim::SimulatedTransport>(network, launcher);
        for (std::size_t n = 0; n < nodes.size(); ++n) {
            const auto [node, renderer] = nodes[n];
            const int rank = renderer ? static_cast<int>(n) - compositors : static_cast<int>(n);
            transports_.push_back(std::make_unique<sim::SimulatedTransport>(network, node));
            std::unique_ptr<TransportShim> shim =
                shims ? shims(renderer ? proto::Role::Renderer : proto::Role::Compositor, rank, *transports_.back()) : nullptr;
            if (!shim) shim = std::make_unique<TransportShim>(*transports_.back());
            (renderer ? rendererShims_ : compositorShims_).push_back(shim.get());
            shims_.push_back(std::move(shim));
        }
        for (std::size_t n = 0; n < nodes.size(); ++n) {
            const auto [node, renderer] = nodes[n];
            TransportShim& transport = *shims_[n];
            threads_.emplace_back([this, node = node, renderer = renderer, &transport] {
                sim::runServiceNode(network_, node, renderer, transport, service::LogLevel::Error, failures_);
            });
        }
    }
    ~TestCluster() {
        try {
            finish();
        } catch (const std::exception&) {
        }
    }
    TestCluster(const TestCluster&) = delete;
    TestCluster& operator=(const TestCluster&) = delete;

    launcher::ClusterEndpoints endpoints() const { return {rendererEndpoints_, compositorEndpoints_}; }
    sim::SimulatedTransport& launcherTransport() { return *launcher_; }
    TransportShim& renderer(int rank) { return *rendererShims_.at(static_cast<std::size_t>(rank)); }
    TransportShim& compositor(int rank) { return *compositorShims_.at(static_cast<std::size_t>(rank)); }
    // After finish(): each service that did not exit cleanly, with what it said.
    const std::vector<std::string>& failures() const { return failures_; }

    // Waits (in virtual time) until every service has exited.
    void finish() {
        if (finished_) return;
        finished_ = true;
        if (!network_.awaitOthers(launcher_->node())) {
            for (std::thread& t : threads_) t.detach();
            throw std::runtime_error("simulation deadlock");
        }
        for (std::thread& t : threads_) t.join();
    }

private:
    sim::VirtualNetwork& network_;
    std::vector<std::string> rendererEndpoints_, compositorEndpoints_;
    std::unique_ptr<sim::SimulatedTransport> launcher_;
    std::vector<std::unique_ptr<sim::SimulatedTransport>> transports_;
    std::vector<std::unique_ptr<TransportShim>> shims_;
    std::vector<TransportShim*> rendererShims_, compositorShims_;
    std::vector<std::thread> threads_;
    std::vector<std::string> failures_;
    bool finished_ = false;
};

// A small scene with plenty of depth (noise, every block partly visible): 48x40 pixels, orbit views
// at the given azimuths.
inline Scene noiseScene(const std::vector<double>& azimuths = {30}, double ertThreshold = 0.99, bool shading = false) {
    nlohmann::json views = nlohmann::json::array();
    for (double a : azimuths) views.push_back({{"orbit", {{"azimuth", a}, {"elevation", 20}}}});
    const nlohmann::json json = {
        {"volume", {{"generator", "noise"}, {"size", {24, 20, 18}}, {"feature", 5}, {"seed", 3}}},
        {"transfer_function",
         {{"points",
           {{{"value", 0.0}, {"color", {0, 0, 0}}, {"opacity", 0.0}},
            {{"value", 0.15}, {"color", {0.2, 0.4, 1.0}}, {"opacity", 0.0}},
            {{"value", 0.4}, {"color", {0.2, 0.9, 0.6}}, {"opacity", 0.25}},
            {{"value", 1.0}, {"color", {1.0, 0.9, 0.8}}, {"opacity", 0.9}}}}}},
        {"camera", {{"projection", "orthographic"}, {"views", views}}},
        {"image", {{"width", 48}, {"height", 40}}},
        {"render", {{"ert_threshold", ertThreshold}, {"macrocell", 2}, {"effects", {{"shading", shading}}}}}};
    Scene scene = parseScene(json, ".", "noise scene");
    scene.source = "noise-scene.json";  // the launcher tells the services the scene's folder
    return scene;
}

// The sequential renderer's frame of `view`, with ERT off when `ert` says none.
inline FrameResult sequential(Scene scene, int view, proto::ErtMode ert = proto::ErtMode::Global) {
    if (ert == proto::ErtMode::None) scene.render.ertThreshold = 1.0;
    const SequentialRenderer renderer(scene, loadVolume(scene.volume), 1);
    return renderer.render(view);
}

// The bound of docs/design-notes.md §1 against the sequential frame: 1e-4 without ERT; with it,
// epsilon times the brightest radiance per unit opacity (1 here, colours in [0, 1]).
inline double bound(proto::ErtMode ert) { return ert == proto::ErtMode::None ? 1e-4 : 0.01 + 1e-5; }

struct Config {
    int renderers = 3, compositors = 2;
    std::array<int, 3> blocks{4, 4, 3};
    std::array<int, 2> tiles{6, 5};
    proto::FrameOptions frame;  // block-cyclic, global ERT, schedule ready, 20 ms
    // 20 ns a sample and 2 a composited pixel (the model's defaults), 10 us and 2 GB/s: blocks of
    // this scene take tens of microseconds, messages about as long.
    sim::CostModel costs{};
    sim::NetworkModel network{};
    ShimFactory shims;
    // Wraps the launcher's transport, knowing the services' shims (nullptr: a plain recording shim).
    std::function<std::unique_ptr<TransportShim>(Transport& inner, TestCluster& cluster)> launcherShim;
};

// One run of the launcher over `views` of `scene` (each view index once, in order); the cluster and
// its shims stay readable until the Simulation is destroyed.
class Simulation {
public:
    Simulation(const Scene& scene, const Config& config)
        : network_(config.network, config.costs),
          cluster_(network_, config.renderers, config.compositors, config.shims),
          launcherLog_("launcher", service::LogLevel::Error) {
        launcher_ = config.launcherShim ? config.launcherShim(cluster_.launcherTransport(), cluster_) : nullptr;
        if (!launcher_) launcher_ = std::make_unique<TransportShim>(cluster_.launcherTransport());
        launcher::Options d;
        d.frame = config.frame;
        d.blocks = config.blocks;
        d.tiles = config.tiles;
        renderer_ = std::make_unique<launcher::Launcher>(scene, cluster_.endpoints(), d, launcherLog_, *launcher_);
    }
    ~Simulation() {
        try {
            stop();
        } catch (const std::exception&) {
        }
    }

    launcher::Frame render(int view) { return renderer_->render(view); }
    // Ends the session (the services shut down) and waits for every service; returns their failures.
    const std::vector<std::string>& stop() {
        renderer_.reset();
        cluster_.finish();
        return cluster_.failures();
    }
    TestCluster& cluster() { return cluster_; }
    TransportShim& launcher() { return *launcher_; }

private:
    sim::VirtualNetwork network_;
    TestCluster cluster_;
    service::Logger launcherLog_;
    std::unique_ptr<TransportShim> launcher_;
    std::unique_ptr<launcher::Launcher> renderer_;
};

// A frame's stats summed over its renderers or compositors.
inline std::uint64_t sumOver(const nlohmann::json& frame, const char* group, const char* key) {
    std::uint64_t sum = 0;
    for (const auto& e : frame.at(group)) sum += e.at(key).get<std::uint64_t>();
    return sum;
}

// Messages of `type` (its proto::typeName) in a per-type traffic entry of the stats, 0 if none.
inline std::uint64_t countOf(const nlohmann::json& traffic, const std::string& type) {
    return traffic.contains(type) ? traffic.at(type).at("messages").get<std::uint64_t>() : 0;
}

}  // namespace ertvr::test::simfix
