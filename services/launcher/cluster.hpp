// Where the launcher finds its services, every source in one place: a cluster file (with dns://
// entries for every address a name resolves to), a LocalCluster of child processes, or the
// simulation's services on a virtual network.
#pragma once

#include <chrono>
#include <string>
#include <sys/types.h>
#include <vector>

namespace ertvr::sim {
class SimulatedCluster;
}

namespace ertvr::launcher {

// Where the services of a run listen.
struct ClusterEndpoints {
    std::vector<std::string> renderers, compositors;
};

// Reads a cluster file: {"renderers": ["tcp://host:port", ...], "compositors": [...]}. An entry
// "dns://NAME:PORT" stands for every address NAME resolves to (sorted), e.g. a scaled compose service.
ClusterEndpoints readClusterFile(const std::string& file);

// The simulated services' endpoints (their launcher talks over cluster.launcherTransport()).
ClusterEndpoints simulatedEndpoints(const sim::SimulatedCluster& cluster);

struct ServiceProcess {
    pid_t pid = -1;
    std::string endpoint;
};

// The services of a --local run: ertvr-render and ertvr-composite started as child processes of
// the launcher, each bound to a free port on 127.0.0.1 that it reports on its stdout. Children die
// with the launcher (PR_SET_PDEATHSIG), are terminated on Ctrl-C, and are reaped on destruction: no
// orphans whichever way the launcher ends.
class LocalCluster {
public:
    // Starts `renderers` ertvr-render and `compositors` ertvr-composite processes (from the folder of
    // this executable) and waits for each to report its endpoint.
    LocalCluster(int renderers, int compositors, const std::string& logLevel, std::chrono::seconds idleTimeout);
    ~LocalCluster();
    LocalCluster(const LocalCluster&) = delete;
    LocalCluster& operator=(const LocalCluster&) = delete;

    const std::vector<ServiceProcess>& renderers() const { return renderers_; }
    const std::vector<ServiceProcess>& compositors() const { return compositors_; }
    ClusterEndpoints endpoints() const;
    // Waits up to `grace` for every child to exit (after Shutdown), then kills the rest.
    void reap(std::chrono::milliseconds grace);

private:
    ServiceProcess spawn(const std::string& binary, const std::vector<std::string>& args);
    std::vector<ServiceProcess> renderers_, compositors_;
};

}  // namespace ertvr::launcher
