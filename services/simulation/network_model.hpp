// What the simulation charges for a message: a fixed latency plus its size over the link's
// bandwidth, at the sender's and at the receiver's network interface, each of which carries one
// message at a time (so a receiver that gets many messages at once takes them one after another).
#pragma once

#include <string>

namespace ertvr::sim {

struct NetworkModel {
    double latencyUs = 10;     // one way, per message, sender to receiver
    double bandwidthGBps = 2;  // per interface, 10^9 bytes per second

    // "LATENCY_US,BANDWIDTH_GBPS", both positive; throws std::invalid_argument naming `option`.
    static NetworkModel parse(const std::string& text, const std::string& option);
    std::string describe() const;
};

// The paper's cluster (Myrinet-class) and a current one.
inline constexpr NetworkModel kMyrinet{10, 2};
inline constexpr NetworkModel kModern{2, 12.5};  // 100 Gb/s

}  // namespace ertvr::sim
