// A launcher and, for a --local run, the services it started, owned together and destroyed in the
// right order: the launcher first (it ends the services' session, Shutdown or Release), then the
// local services are reaped. Every distributed run of the command line stands on one of these.
#pragma once

#include "cluster.hpp"
#include "launcher.hpp"
#include "log.hpp"
#include "scene.hpp"

#include <chrono>
#include <memory>
#include <string>

namespace ertvr::launcher {

// The services a --local run starts here: their counts, log level and idle timeout.
struct LocalServices {
    int renderers = 3, compositors = 1;
    std::string logLevel = "warn";
    std::chrono::seconds idleTimeout{600};
};

class Run {
public:
    // Starts the local services and sets them up for `scene`. A failed setup sent them no Shutdown:
    // they are reaped at once rather than after the grace a clean end gets.
    Run(const Scene& scene, const LocalServices& local, const Options& options, service::Logger log);
    // Services already running at `endpoints` (a cluster file).
    Run(const Scene& scene, const ClusterEndpoints& endpoints, const Options& options, service::Logger log);
    Run(const Run&) = delete;
    Run& operator=(const Run&) = delete;

    Launcher& launcher() { return *launcher_; }
    Launcher* operator->() { return launcher_.get(); }
    // The services this run started (null for services elsewhere).
    const LocalCluster* local() const { return local_.get(); }

private:
    service::Logger log_;                  // the launcher's
    std::unique_ptr<LocalCluster> local_;  // declared before the launcher: outlives it
    std::unique_ptr<Launcher> launcher_;
};

}  // namespace ertvr::launcher
