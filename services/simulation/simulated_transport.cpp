#include "simulated_transport.hpp"

#include <stdexcept>

namespace ertvr::sim {

namespace {

// A DEALER's id as its peer's ROUTER sees it: the sender's node and socket.
std::string peerId(int node, int socket) { return std::to_string(node) + ":" + std::to_string(socket); }

}  // namespace

void SimulatedTransport::chargeMessage() {
    if (network_.costs().messageNs > 0) network_.charge(node_, {0, 0, 0, 1});
}

const SimulatedTransport::Socket& SimulatedTransport::socketAt(int socket, bool router) const {
    if (socket < 0 || static_cast<std::size_t>(socket) >= sockets_.size() || sockets_[static_cast<std::size_t>(socket)].router != router)
        throw std::logic_error("simulated transport: socket " + std::to_string(socket) + " is not a " +
                               (router ? "ROUTER" : "DEALER"));
    return sockets_[static_cast<std::size_t>(socket)];
}

int SimulatedTransport::bindRouter(const std::string& endpoint, std::string& bound) {
    if (endpoint != network_.nameOf(node_) && endpoint != "sim://*")
        throw std::runtime_error("simulated transport: node " + network_.nameOf(node_) + " cannot bind " + endpoint);
    for (const Socket& s : sockets_)
        if (s.router) throw std::logic_error("simulated transport: a node binds one ROUTER");
    bound = network_.nameOf(node_);
    sockets_.push_back({true, -1, bound});
    return static_cast<int>(sockets_.size()) - 1;
}

int SimulatedTransport::connectDealer(const std::string& endpoint) {
    const int peer = network_.nodeNamed(endpoint);
    if (peer < 0) throw std::runtime_error("simulated transport: no simulated process at " + endpoint);
    sockets_.push_back({false, peer, endpoint});
    return static_cast<int>(sockets_.size()) - 1;
}

bool SimulatedTransport::postFromDealer(int socket, const proto::Message& message, sim::AtMark atMark) {
    const Socket& s = socketAt(socket, false);
    chargeMessage();
    std::vector<std::uint8_t> bytes = proto::encode(message);
    const std::size_t size = bytes.size();
    // Every service's ROUTER is its first socket (bound before it connects anywhere).
    if (!network_.post(node_, s.peerNode, {0, peerId(node_, socket), std::move(bytes)}, atMark)) return false;
    sent_.add(proto::typeOf(message), size);  // counted once queued, as ZmqTransport does
    return true;
}

void SimulatedTransport::send(int socket, const proto::Message& message) {
    (void)postFromDealer(socket, message, AtMark::Wait);
}

bool SimulatedTransport::trySend(int socket, const proto::Message& message) {
    return postFromDealer(socket, message, AtMark::GiveUp);
}

bool SimulatedTransport::sendTo(int socket, const std::string& peer, const proto::Message& message) {
    (void)socketAt(socket, true);
    const auto colon = peer.find(':');
    if (colon == std::string::npos) throw std::logic_error("simulated transport: malformed peer id '" + peer + "'");
    const int node = std::stoi(peer.substr(0, colon)), dealer = std::stoi(peer.substr(colon + 1));
    chargeMessage();
    std::vector<std::uint8_t> bytes = proto::encode(message);
    sent_.add(proto::typeOf(message), bytes.size());
    network_.post(node_, node, {dealer, "", std::move(bytes)});
    return true;  // simulated processes do not go away
}

std::optional<service::Incoming> SimulatedTransport::receive(std::chrono::milliseconds timeout) {
    const SimTime deadline = network_.now(node_) + std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
    for (;;) {
        auto envelope = network_.receive(node_, std::max<SimTime>(0, deadline - network_.now(node_)));
        if (!envelope) return std::nullopt;
        chargeMessage();
        try {
            service::Incoming in{envelope->socket, std::move(envelope->peer),
                                 proto::decode(envelope->bytes.data(), envelope->bytes.size())};
            received_.add(proto::typeOf(in.message), envelope->bytes.size());
            if (std::holds_alternative<proto::Heartbeat>(in.message)) continue;
            return in;
        } catch (const proto::ProtocolError&) {
            ++rejected_;  // the services' own encoder made it: a codec bug, counted like a bad peer's message
        }
    }
}

service::Transport::Clock::time_point SimulatedTransport::now() const {
    return Clock::time_point(std::chrono::nanoseconds(network_.now(node_)));
}

service::Transport::Clock::time_point SimulatedTransport::lastHeartbeat(const std::string&) const {
    const SimTime silent = network_.silentSince();
    return silent == kNever ? now() : Clock::time_point(std::chrono::nanoseconds(silent));
}

}  // namespace ertvr::sim
