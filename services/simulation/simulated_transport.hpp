// The in-process Transport: one logical process's sockets on a VirtualNetwork. Messages are encoded
// and decoded by the protocol's own codec (so sizes are the wire's and every message is validated),
// and travel as the network model says. Its clock is the process's virtual clock; the launcher's
// heartbeat is taken as heard until the launcher falls silent (VirtualNetwork::awaitOthers). A
// DEALER's send waits at its peer's high-water mark, as a blocking ZeroMQ send does; a ROUTER's never.
#pragma once

#include "transport.hpp"
#include "virtual_network.hpp"

#include <string>
#include <vector>

namespace ertvr::sim {

class SimulatedTransport : public service::Transport {
public:
    SimulatedTransport(VirtualNetwork& network, int node) : network_(network), node_(node) {}

    // `endpoint` must be this node's name (or "sim://*"); a service binds one ROUTER.
    int bindRouter(const std::string& endpoint, std::string& bound) override;
    // Throws std::runtime_error when no simulated process has that name.
    int connectDealer(const std::string& endpoint) override;
    void send(int socket, const proto::Message& message) override;
    bool sendTo(int socket, const std::string& peer, const proto::Message& message) override;
    bool trySend(int socket, const proto::Message& message) override;
    std::optional<service::Incoming> receive(std::chrono::milliseconds timeout) override;
    Clock::time_point now() const override;
    // Whatever the session: the simulated launcher is heard until it falls silent.
    Clock::time_point lastHeartbeat(const std::string& session) const override;
    double cpuMilliseconds() const override { return network_.stats(node_).busyMs; }
    void spent(const service::WorkDone& work) override { network_.charge(node_, work); }
    const std::string& endpointOf(int socket) const override { return sockets_.at(static_cast<std::size_t>(socket)).endpoint; }
    bool reconnected(int) override { return false; }  // simulated processes are never lost

    int node() const { return node_; }

private:
    struct Socket {
        bool router = false;
        int peerNode = -1;  // a DEALER's peer
        std::string endpoint;
    };
    const Socket& socketAt(int socket, bool router) const;
    // A DEALER's send, which meets its peer's high-water mark as `atMark` says; false if given up.
    bool postFromDealer(int socket, const proto::Message& message, AtMark atMark);
    // The cost model's CPU for one message sent or received, on this process's clock.
    void chargeMessage();

    VirtualNetwork& network_;
    int node_;
    std::vector<Socket> sockets_;
};

}  // namespace ertvr::sim
