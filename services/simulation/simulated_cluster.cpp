#include "simulated_cluster.hpp"

#include "compositor_service.hpp"
#include "renderer_service.hpp"

#include <stdexcept>

namespace ertvr::sim {

void runServiceNode(VirtualNetwork& network, int node, bool renderer, service::Transport& transport, service::LogLevel level,
                    std::vector<std::string>& failures) {
    network.enter(node);
    const std::string& name = network.nameOf(node);
    service::ServiceOptions options;
    options.bind = name;
    options.announceEndpoint = false;
    service::Logger log(name, level);
    try {
        int status = 1;
        if (renderer) {
            service::RendererService service(options, log, transport);
            status = service.run();
        } else {
            service::CompositorService service(options, log, transport);
            status = service.run();
        }
        if (status != 0) failures.push_back(name + ": exited with status " + std::to_string(status));
    } catch (const std::exception& e) {
        failures.push_back(name + ": " + e.what());
    }
    network.leave(node);
}

SimulatedCluster::SimulatedCluster(VirtualNetwork& network, int renderers, int compositors, service::LogLevel level)
    : network_(network) {
    const int launcher = network.addNode("sim://launcher");
    for (int i = 0; i < compositors; ++i) {
        compositorEndpoints_.push_back("sim://compositor/" + std::to_string(i));
        compositorNodes_.push_back(network.addNode(compositorEndpoints_.back()));
    }
    for (int i = 0; i < renderers; ++i) {
        rendererEndpoints_.push_back("sim://renderer/" + std::to_string(i));
        rendererNodes_.push_back(network.addNode(rendererEndpoints_.back()));
    }
    network.enter(launcher);
    launcher_ = std::make_unique<SimulatedTransport>(network, launcher);
    const auto start = [&](int node, bool renderer) {
        threads_.emplace_back([this, node, renderer, level] {
            SimulatedTransport transport(network_, node);
            runServiceNode(network_, node, renderer, transport, level, failures_);
        });
    };
    for (int node : compositorNodes_) start(node, false);
    for (int node : rendererNodes_) start(node, true);
}

void SimulatedCluster::finish() {
    if (finished_) return;
    finished_ = true;
    if (!network_.awaitOthers(launcher_->node())) {
        for (std::thread& t : threads_) t.detach();
        throw std::runtime_error("simulation deadlock: services are waiting and no event is left to wake them");
    }
    for (std::thread& t : threads_) t.join();
}

SimulatedCluster::~SimulatedCluster() {
    try {
        finish();
    } catch (const std::exception&) {
        // Reached only while another error unwinds (a caller that finishes calls finish() itself):
        // that error is the one to report.
    }
}

}  // namespace ertvr::sim
