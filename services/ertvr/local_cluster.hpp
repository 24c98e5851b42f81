// The services of a --local run: ertvr-render and ertvr-composite started as child processes of
// the launcher, each bound to a free port on 127.0.0.1 that it reports on its stdout. Children die
// with the launcher (PR_SET_PDEATHSIG), are terminated on Ctrl-C, and are reaped on destruction: no
// orphans whichever way the launcher ends.
#pragma once

#include <chrono>
#include <string>
#include <sys/types.h>
#include <vector>

namespace ertvr::cli {

// Where the services of a run listen: from a cluster file, or from a LocalCluster.
struct ClusterEndpoints {
    std::vector<std::string> renderers, compositors;
};

struct ServiceProcess {
    pid_t pid = -1;
    std::string endpoint;
};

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

}  // namespace ertvr::cli
