// How a service (renderer, compositor) and the launcher talk to their peers: one ROUTER where
// requests arrive tagged with the sender's id, one DEALER per peer it talks to, order kept per
// DEALER->ROUTER pair. The renderer's, compositor's and launcher's flows are written against this
// interface only, so the same code runs in production over ZeroMQ (ZmqTransport) and in one process
// on a virtual clock (SimulatedTransport, services/simulation/), where `ertvr simulate` runs p
// logical processes at scales this machine cannot host.
#pragma once

#include "messages.hpp"

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr::service {

// Messages a DEALER queues to its peer before a send waits for room (ZeroMQ's default send
// high-water mark, set explicitly): the production transport's only queue limit, since ROUTERs
// have none (zmq_transport.cpp says why). `ertvr simulate` reports the longest queue between one
// pair against it.
inline constexpr int kDealerHighWaterMark = 1000;

struct Traffic {
    std::uint64_t messages = 0, bytes = 0;
};

// Messages and bytes per message type, one direction.
struct TrafficByType {
    // By type value (1 to the last type; 0 unused).
    std::array<Traffic, std::variant_size_v<proto::Message> + 1> byType{};
    void add(proto::MessageType type, std::size_t bytes);
    Traffic total() const;
    // What was counted since `before` (an earlier copy of this counter).
    TrafficByType since(const TrafficByType& before) const;
    // The non-zero types, for a finish message.
    std::vector<proto::TrafficEntry> entries() const;
};

// A watched connection that was up went down: the peer's process died, or its host stopped
// answering heartbeats.
class PeerLost : public std::runtime_error {
public:
    PeerLost(int lostSocket, const std::string& endpoint)
        : std::runtime_error("lost the connection to " + endpoint), socket(lostSocket) {}
    int socket;
};

struct Incoming {
    int socket = -1;     // which of this transport's sockets it came in on
    std::string peer;    // the sender's routing id (ROUTER sockets), empty on DEALER sockets
    proto::Message message;
};

// Work a process has just done, in the units the simulation's cost model charges.
struct WorkDone {
    std::uint64_t samples = 0;           // ray-casting samples (RenderCounters::samples)
    std::uint64_t rays = 0;              // rays set up (RenderCounters::raysCast)
    std::uint64_t pixelsComposited = 0;  // subimage pixels composited into a tile
    std::uint64_t messages = 0;          // messages sent or received (encoding or decoding, the socket call)
};

class Transport {
public:
    using Clock = std::chrono::steady_clock;
    virtual ~Transport() = default;

    // Binds the ROUTER and returns its socket index; `bound` receives the resolved endpoint.
    virtual int bindRouter(const std::string& endpoint, std::string& bound) = 0;
    // Connects a DEALER to a peer's ROUTER and returns its socket index.
    virtual int connectDealer(const std::string& endpoint) = 0;

    virtual void send(int socket, const proto::Message& message) = 0;                           // on a DEALER
    // On the ROUTER: false if `peer` is not connected (it has gone; its messages cannot be routed).
    [[nodiscard]] virtual bool sendTo(int socket, const std::string& peer, const proto::Message& message) = 0;
    // On a DEALER, without blocking: false if the message could not be queued (peer gone, queue full).
    virtual bool trySend(int socket, const proto::Message& message) = 0;

    // The next valid message on any socket, or nothing once `timeout` has passed (on this
    // transport's clock). Heartbeats are consumed here; a lost watched peer throws PeerLost.
    virtual std::optional<Incoming> receive(std::chrono::milliseconds timeout) = 0;

    // The clock every wait and every reported time of the flows is measured on: real time in
    // production, the process's virtual time in the simulation.
    virtual Clock::time_point now() const = 0;
    // The last heartbeat of `session`'s launcher (the transport's creation if none yet).
    virtual Clock::time_point lastHeartbeat(const std::string& session) const = 0;
    // CPU time this process has used, in ms: measured in production, charged in the simulation.
    virtual double cpuMilliseconds() const = 0;
    // Called after each piece of charged work (a block rendered, a subimage composited). In
    // production the time has passed by itself; the simulation advances the caller's clock by the
    // work's cost.
    virtual void spent(const WorkDone& work) { (void)work; }

    virtual const std::string& endpointOf(int socket) const = 0;
    // A watched DEALER whose peer was lost: whether its connection is up again (the peer restarted
    // on the same endpoint; ZeroMQ reconnects by itself). Reads that socket's connection events only.
    virtual bool reconnected(int socket) = 0;
    // Drops a DEALER's connection but keeps the socket (and its index) for connectAgain: a peer keeps
    // buffers for each connection, so a client that only waits should hold none. Messages already
    // sent are still delivered within the linger. The simulation's channels hold nothing between
    // messages: there both do nothing.
    virtual void hangUp(int socket) { (void)socket; }
    virtual void connectAgain(int socket) { (void)socket; }

    const TrafficByType& sent() const { return sent_; }
    const TrafficByType& received() const { return received_; }
    // Messages dropped on arrival as malformed.
    std::uint64_t rejected() const { return rejected_; }

protected:
    TrafficByType sent_, received_;
    std::uint64_t rejected_ = 0;
};

}  // namespace ertvr::service
