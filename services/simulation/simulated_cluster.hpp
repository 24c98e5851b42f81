// The services of a simulated run: `renderers` RendererService and `compositors` CompositorService,
// each on a thread of its own as a process of the VirtualNetwork, running the same code as
// ertvr-render and ertvr-composite, plus the launcher's node, which the constructing thread becomes.
// The destructor waits (in virtual time) until every service has exited, and joins them.
#pragma once

#include "log.hpp"
#include "simulated_transport.hpp"
#include "virtual_network.hpp"

#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace ertvr::sim {

// Runs one renderer or compositor on `node` over `transport` until it ends, as that node's thread
// (entering and leaving the network around it); a failure or a non-zero exit is appended to
// `failures` (the network runs one node at a time, so the vector needs no lock).
void runServiceNode(VirtualNetwork& network, int node, bool renderer, service::Transport& transport, service::LogLevel level,
                    std::vector<std::string>& failures);

class SimulatedCluster {
public:
    SimulatedCluster(VirtualNetwork& network, int renderers, int compositors, service::LogLevel level);
    ~SimulatedCluster();
    SimulatedCluster(const SimulatedCluster&) = delete;
    SimulatedCluster& operator=(const SimulatedCluster&) = delete;

    // The endpoints to give the launcher (a launcher::Launcher over launcherTransport()).
    const std::vector<std::string>& rendererEndpoints() const { return rendererEndpoints_; }
    const std::vector<std::string>& compositorEndpoints() const { return compositorEndpoints_; }
    SimulatedTransport& launcherTransport() { return *launcher_; }
    int rendererNode(int rank) const { return rendererNodes_.at(static_cast<std::size_t>(rank)); }
    int compositorNode(int rank) const { return compositorNodes_.at(static_cast<std::size_t>(rank)); }
    // After finish(): the services that did not exit cleanly, with their error; empty when all did.
    const std::vector<std::string>& failures() const { return failures_; }

    // Waits until every service has exited; after a deadlock, leaves their threads blocked (the
    // process is about to end) and throws.
    void finish();

private:
    VirtualNetwork& network_;
    std::vector<std::string> rendererEndpoints_, compositorEndpoints_;
    std::unique_ptr<SimulatedTransport> launcher_;
    std::vector<int> rendererNodes_, compositorNodes_;
    std::vector<std::thread> threads_;
    std::vector<std::string> failures_;
    bool finished_ = false;
};

}  // namespace ertvr::sim
