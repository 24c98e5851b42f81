#include "run.hpp"

namespace ertvr::launcher {

Run::Run(const Scene& scene, const LocalServices& local, const Options& options, service::Logger log)
    : log_(std::move(log)),
      local_(std::make_unique<LocalCluster>(local.renderers, local.compositors, local.logLevel, local.idleTimeout)) {
    try {
        launcher_ = std::make_unique<Launcher>(scene, local_->endpoints(), options, log_);
    } catch (...) {
        local_->reap(std::chrono::milliseconds(0));
        throw;
    }
}

Run::Run(const Scene& scene, const ClusterEndpoints& endpoints, const Options& options, service::Logger log)
    : log_(std::move(log)), launcher_(std::make_unique<Launcher>(scene, endpoints, options, log_)) {}

}  // namespace ertvr::launcher
