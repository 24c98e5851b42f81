#include "network_model.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace ertvr::sim {

NetworkModel NetworkModel::parse(const std::string& text, const std::string& option) {
    NetworkModel model;
    char rest = 0;
    if (std::sscanf(text.c_str(), "%lf,%lf%c", &model.latencyUs, &model.bandwidthGBps, &rest) != 2 ||
        !std::isfinite(model.latencyUs) || !std::isfinite(model.bandwidthGBps) || model.latencyUs < 0 ||
        model.bandwidthGBps <= 0)
        throw std::invalid_argument(option + ": expected LATENCY_US,BANDWIDTH_GBPS (latency >= 0, bandwidth > 0), got '" +
                                    text + "'");
    return model;
}

std::string NetworkModel::describe() const {
    char text[96];
    std::snprintf(text, sizeof text, "latency %.3g us, bandwidth %.3g GB/s", latencyUs, bandwidthGBps);
    return text;
}

}  // namespace ertvr::sim
