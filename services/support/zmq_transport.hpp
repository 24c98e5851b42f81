// ZeroMQ carrying protocol messages between the launcher, renderers and compositors: the production
// Transport.
//
// Every service binds one ROUTER socket, where its peers' requests and streams arrive tagged with the
// sender's routing id, and connects one DEALER socket to each peer it talks to. A DEALER->ROUTER
// pair keeps message order, which is what lets a renderer's "finish" follow its last subimage. Every
// message is decoded and validated on arrival; a malformed one is logged and dropped, never acted on.
#pragma once

#include "curve_keys.hpp"
#include "log.hpp"
#include "messages.hpp"
#include "process_stats.hpp"
#include "transport.hpp"

#include <zmq.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace ertvr::service {

class ZmqTransport : public Transport {
public:
    explicit ZmqTransport(const Logger& log);
    ~ZmqTransport();
    ZmqTransport(const ZmqTransport&) = delete;
    ZmqTransport& operator=(const ZmqTransport&) = delete;

    // From now on every socket uses CURVE: ROUTERs as servers with this process's key pair, admitting
    // only the allowed client keys (a ZAP handler thread checks each handshake); DEALERs as clients
    // presenting this key pair to servers holding `keys.serverKey`. Call before binding or connecting.
    void enableCurve(const CurveKeys& keys);
    // Handshakes the ZAP handler refused.
    std::uint64_t refusedClients() const { return refused_.load(); }

    // Binds a ROUTER socket ("tcp://127.0.0.1:*" picks a free port) and returns its index; `bound`
    // receives the resolved endpoint.
    int bindRouter(const std::string& endpoint, std::string& bound) override;
    // Connects a DEALER socket to a peer's ROUTER and returns its index.
    int connectDealer(const std::string& endpoint) override;

    // Lost-peer detection for the DEALER sockets connected after this call: ZeroMQ heartbeats (a
    // ZMTP ping every timeout / 4, which the peer's I/O thread answers even while the peer computes)
    // and a monitor per socket; receive() throws PeerLost once such a connection that was up is down.
    void watchPeers(std::chrono::milliseconds timeout);
    // How long the sockets made after this call keep undelivered messages once closed (default
    // 500 ms: a Shutdown reaches a live peer in far less; one that is gone must not hold up the exit).
    void setLinger(std::chrono::milliseconds linger) { linger_ = linger; }
    // How long a send on a DEALER made after this call may wait for room in its queue before it
    // throws (default 60 s, a service's default reply timeout): a peer reading too slowly, or one
    // that never completes its handshake (no CURVE, or a key it refuses) and so takes no messages.
    void setSendTimeout(std::chrono::milliseconds timeout) { sendTimeout_ = timeout; }

    void send(int socket, const proto::Message& message) override;                           // on a DEALER
    bool sendTo(int socket, const std::string& peer, const proto::Message& message) override;  // on a ROUTER
    // On a DEALER, without blocking: false if the message could not be queued (peer gone, queue full).
    bool trySend(int socket, const proto::Message& message) override;

    // The next valid message on any socket, or nothing once `timeout` has passed. Heartbeat messages
    // are consumed here (they only move lastHeartbeat() of their session); a lost watched peer throws
    // PeerLost.
    std::optional<Incoming> receive(std::chrono::milliseconds timeout) override;
    Clock::time_point now() const override { return Clock::now(); }
    Clock::time_point lastHeartbeat(const std::string& session) const override;
    double cpuMilliseconds() const override { return service::cpuMilliseconds(); }
    const std::string& endpointOf(int socket) const override { return endpoints_[static_cast<std::size_t>(socket)]; }
    bool reconnected(int socket) override;
    void hangUp(int socket) override;
    void connectAgain(int socket) override;

private:
    // False if the message could not be queued: a DEALER's queue full past the wait `flags` allow, or
    // a ROUTER's peer not connected. Counted as sent only once queued.
    bool sendFrames(int socket, const std::string* peer, const proto::Message& message,
                    zmq::send_flags flags = zmq::send_flags::none);
    void configure(zmq::socket_t& socket, bool router) const;
    // Reads one event of a watched socket's monitor; true if it says the connection went down.
    bool connectionLost(std::size_t monitor);

    struct Monitor {
        int socket;         // the watched DEALER
        zmq::socket_t pair; // receives the monitor's events
        bool up = false;    // connected at least once since the last loss
    };

    void serveZap(zmq::socket_t socket);
    void configureCurve(zmq::socket_t& socket, bool server) const;

    const Logger& log_;
    zmq::context_t context_;
    std::optional<CurveKeys> curve_;
    std::thread zap_;
    std::atomic<std::uint64_t> refused_{0};
    std::vector<zmq::socket_t> sockets_;
    std::vector<bool> isRouter_;
    std::vector<std::string> endpoints_;
    std::optional<std::chrono::milliseconds> peerTimeout_;
    std::chrono::milliseconds linger_{500};
    std::chrono::milliseconds sendTimeout_{std::chrono::seconds(60)};
    std::vector<Monitor> monitors_;
    const std::chrono::steady_clock::time_point created_ = std::chrono::steady_clock::now();
    std::map<std::string, std::chrono::steady_clock::time_point> heartbeats_;  // by session
    std::vector<zmq::pollitem_t> pollItems_;  // receive()'s, kept for the next call
    std::vector<zmq::message_t> frames_;      // receive()'s frames of one message, likewise
};

}  // namespace ertvr::service
