#include "zmq_transport.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ertvr::service {

ZmqTransport::ZmqTransport(const Logger& log) : log_(log), context_(1) {}

ZmqTransport::~ZmqTransport() {
    if (zap_.joinable()) {
        // Makes the handler's blocking receive fail, so the thread ends before the context does.
        context_.shutdown();
        zap_.join();
    }
}

void ZmqTransport::enableCurve(const CurveKeys& keys) {
    curve_ = keys;
    // The ZAP endpoint must be bound before any CURVE server socket exists.
    zmq::socket_t zap(context_, zmq::socket_type::rep);
    zap.bind("inproc://zeromq.zap.01");
    zap_ = std::thread(&ZmqTransport::serveZap, this, std::move(zap));
}

void ZmqTransport::serveZap(zmq::socket_t socket) {
    // ZAP (ZeroMQ RFC 27): version, request id, domain, address, identity, mechanism, credentials.
    try {
        for (;;) {
            std::vector<zmq::message_t> request;
            do {
                request.emplace_back();
                (void)socket.recv(request.back(), zmq::recv_flags::none);
            } while (request.back().more());
            bool admitted = false;
            std::string address;
            if (request.size() >= 7 && request[5].to_string() == "CURVE" && request[6].size() == 32) {
                char z85[41];
                zmq_z85_encode(z85, static_cast<const std::uint8_t*>(request[6].data()), 32);
                admitted = curve_->allowed.count(z85) > 0;
                address = request[3].to_string();
            }
            if (!admitted) {
                ++refused_;
                log_.warn("refused a client at %s: its CURVE key is not in the allowed list",
                          address.empty() ? "?" : address.c_str());
            }
            const std::string requestId = request.size() > 1 ? request[1].to_string() : "";
            socket.send(zmq::str_buffer("1.0"), zmq::send_flags::sndmore);
            socket.send(zmq::buffer(requestId), zmq::send_flags::sndmore);
            socket.send(admitted ? zmq::str_buffer("200") : zmq::str_buffer("400"), zmq::send_flags::sndmore);
            socket.send(admitted ? zmq::str_buffer("OK") : zmq::str_buffer("key not allowed"), zmq::send_flags::sndmore);
            socket.send(zmq::str_buffer(""), zmq::send_flags::sndmore);
            socket.send(zmq::str_buffer(""), zmq::send_flags::none);
        }
    } catch (const zmq::error_t&) {
        // The context is shutting down.
    }
}

void ZmqTransport::configureCurve(zmq::socket_t& socket, bool server) const {
    if (!curve_) return;
    if (server) {
        socket.set(zmq::sockopt::curve_server, true);
        socket.set(zmq::sockopt::curve_secretkey, curve_->secretKey);
        socket.set(zmq::sockopt::zap_domain, "ertvr");
    } else {
        socket.set(zmq::sockopt::curve_serverkey, curve_->serverKey);
        socket.set(zmq::sockopt::curve_publickey, curve_->publicKey);
        socket.set(zmq::sockopt::curve_secretkey, curve_->secretKey);
    }
}

void ZmqTransport::configure(zmq::socket_t& socket, bool router) const {
    // Bounded shutdown: unsent messages are kept at most this long after close.
    socket.set(zmq::sockopt::linger, static_cast<int>(linger_.count()));
    // The transport refuses anything larger than the protocol allows before it is even buffered.
    socket.set(zmq::sockopt::maxmsgsize, static_cast<std::int64_t>(proto::kMaxMessageBytes));
    if (router) {
        // A ROUTER drops silently what it cannot route, and what goes to a peer whose queue holds
        // its send high-water mark (1000 by default: tile results, transparency replies). So: an
        // unroutable send is an error (ROUTER_MANDATORY), and no limit on the queue (SNDHWM 0), which
        // is safe because a ROUTER here only answers and streams a frame's results, whose count per
        // peer the frame bounds (Setup's tiles and blocks); the peers read them as they come.
        socket.set(zmq::sockopt::router_mandatory, true);
        socket.set(zmq::sockopt::sndhwm, 0);
    } else {
        // A DEALER at its high-water mark blocks rather than drops: that is the back pressure that
        // keeps a fast renderer (or the launcher shipping blocks) from queueing without bound. The
        // peer's ROUTER never blocks, so the wait ends as it reads; bounded all the same.
        socket.set(zmq::sockopt::sndhwm, kDealerHighWaterMark);
        socket.set(zmq::sockopt::sndtimeo, static_cast<int>(sendTimeout_.count()));
    }
}

int ZmqTransport::bindRouter(const std::string& endpoint, std::string& bound) {
    zmq::socket_t socket(context_, zmq::socket_type::router);
    configure(socket, true);
    configureCurve(socket, true);
    try {
        socket.bind(endpoint);
    } catch (const zmq::error_t& e) {
        throw std::runtime_error("cannot bind " + endpoint + ": " + e.what());
    }
    bound = socket.get(zmq::sockopt::last_endpoint);
    sockets_.push_back(std::move(socket));
    isRouter_.push_back(true);
    endpoints_.push_back(bound);
    return static_cast<int>(sockets_.size()) - 1;
}

int ZmqTransport::connectDealer(const std::string& endpoint) {
    zmq::socket_t socket(context_, zmq::socket_type::dealer);
    configure(socket, false);
    configureCurve(socket, false);
    const int index = static_cast<int>(sockets_.size());
    if (peerTimeout_) {
        const auto ms = static_cast<int>(peerTimeout_->count());
        socket.set(zmq::sockopt::heartbeat_ivl, std::max(1, ms / 4));
        socket.set(zmq::sockopt::heartbeat_timeout, ms);
        socket.set(zmq::sockopt::heartbeat_ttl, ms);
        // A lost peer restarted on its endpoint is found again within ~10 ms (then backing off to 1 s
        // while it stays away), so it can rejoin at the next frame boundary.
        socket.set(zmq::sockopt::reconnect_ivl, 10);
        socket.set(zmq::sockopt::reconnect_ivl_max, 1000);
        // Events go to an inproc PAIR that receive() polls with the sockets (inproc names are per context).
        const std::string address = "inproc://ertvr-monitor-" + std::to_string(index);
        if (zmq_socket_monitor(socket.handle(), address.c_str(), ZMQ_EVENT_CONNECTED | ZMQ_EVENT_DISCONNECTED) != 0)
            throw std::runtime_error("cannot monitor the connection to " + endpoint + ": " + zmq_strerror(zmq_errno()));
        zmq::socket_t pair(context_, zmq::socket_type::pair);
        pair.connect(address);
        monitors_.push_back({index, std::move(pair), false});
    }
    try {
        socket.connect(endpoint);
    } catch (const zmq::error_t& e) {
        throw std::runtime_error("cannot connect to " + endpoint + ": " + e.what());
    }
    sockets_.push_back(std::move(socket));
    isRouter_.push_back(false);
    endpoints_.push_back(endpoint);
    return index;
}

void ZmqTransport::watchPeers(std::chrono::milliseconds timeout) { peerTimeout_ = timeout; }

Transport::Clock::time_point ZmqTransport::lastHeartbeat(const std::string& session) const {
    const auto found = heartbeats_.find(session);
    return found == heartbeats_.end() ? created_ : found->second;
}

bool ZmqTransport::reconnected(int socket) {
    for (std::size_t m = 0; m < monitors_.size(); ++m) {
        if (monitors_[m].socket != socket) continue;
        zmq::pollitem_t item{monitors_[m].pair.handle(), 0, ZMQ_POLLIN, 0};
        while (zmq::poll(&item, 1, std::chrono::milliseconds(0)) > 0) (void)connectionLost(m);
        return monitors_[m].up;
    }
    return false;  // not watched: a loss could not have been seen
}

void ZmqTransport::hangUp(int socket) {
    // The monitor must not report this disconnection as a lost peer: its pending events are read
    // first (a connection made before must not count as up afterwards), then it counts as down.
    for (std::size_t m = 0; m < monitors_.size(); ++m) {
        if (monitors_[m].socket != socket) continue;
        zmq::pollitem_t item{monitors_[m].pair.handle(), 0, ZMQ_POLLIN, 0};
        while (zmq::poll(&item, 1, std::chrono::milliseconds(0)) > 0) (void)connectionLost(m);
        monitors_[m].up = false;
    }
    const auto s = static_cast<std::size_t>(socket);
    try {
        sockets_[s].disconnect(endpoints_[s]);
    } catch (const zmq::error_t&) {
        // ENOENT: ZeroMQ had dropped the connection already; nothing is held.
    }
}

void ZmqTransport::connectAgain(int socket) {
    const auto s = static_cast<std::size_t>(socket);
    try {
        sockets_[s].connect(endpoints_[s]);
    } catch (const zmq::error_t& e) {
        throw std::runtime_error("cannot connect to " + endpoints_[s] + ": " + e.what());
    }
}

bool ZmqTransport::connectionLost(std::size_t m) {
    Monitor& monitor = monitors_[m];
    // An event is two frames: u16 event and u32 value (native order), then the endpoint.
    zmq::message_t event, address;
    (void)monitor.pair.recv(event, zmq::recv_flags::none);
    if (event.more()) (void)monitor.pair.recv(address, zmq::recv_flags::none);
    if (event.size() < sizeof(std::uint16_t)) return false;
    std::uint16_t id = 0;
    std::memcpy(&id, event.data(), sizeof id);
    if (id == ZMQ_EVENT_CONNECTED) monitor.up = true;
    if (id != ZMQ_EVENT_DISCONNECTED || !monitor.up) return false;
    monitor.up = false;
    return true;
}

bool ZmqTransport::sendFrames(int socket, const std::string* peer, const proto::Message& message,
                              zmq::send_flags flags) {
    zmq::socket_t& s = sockets_.at(static_cast<std::size_t>(socket));
    // The encoded bytes are handed to ZeroMQ without a copy; it frees them once sent.
    auto* bytes = new std::vector<std::uint8_t>(proto::encode(message));
    const std::size_t size = bytes->size();
    zmq::message_t body(
        bytes->data(), bytes->size(), [](void*, void* hint) { delete static_cast<std::vector<std::uint8_t>*>(hint); },
        bytes);
    try {
        if (peer && !s.send(zmq::buffer(*peer), flags | zmq::send_flags::sndmore)) return false;
        if (!s.send(body, flags)) return false;
    } catch (const zmq::error_t& e) {
        // EHOSTUNREACH from ROUTER_MANDATORY: the peer has disconnected.
        if (peer && e.num() == EHOSTUNREACH) return false;
        throw std::runtime_error("cannot send a " + std::string(proto::typeName(proto::typeOf(message))) + " on " +
                                 endpoints_[static_cast<std::size_t>(socket)] + ": " + e.what());
    }
    sent_.add(proto::typeOf(message), size);
    return true;
}

bool ZmqTransport::trySend(int socket, const proto::Message& message) {
    return sendFrames(socket, nullptr, message, zmq::send_flags::dontwait);
}

void ZmqTransport::send(int socket, const proto::Message& message) {
    if (!sendFrames(socket, nullptr, message))
        throw std::runtime_error("no answer within " + std::to_string(sendTimeout_.count() / 1000) + " s while sending a " +
                                 std::string(proto::typeName(proto::typeOf(message))) + " to " +
                                 endpoints_[static_cast<std::size_t>(socket)] +
                                 ": its queue stays full (the peer is not running, reads too slowly, or refuses this "
                                 "client: no CURVE, or a key it does not admit)");
}

bool ZmqTransport::sendTo(int socket, const std::string& peer, const proto::Message& message) {
    // False only for a peer that is gone: a ROUTER's queues have no limit (configure()).
    return sendFrames(socket, &peer, message);
}

std::optional<Incoming> ZmqTransport::receive(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    // The poll items and the frames are kept between calls: a receive per message (a compositor takes
    // about a thousand a frame) allocated both each time.
    std::vector<zmq::pollitem_t>& items = pollItems_;
    items.clear();
    for (auto& s : sockets_) items.push_back({s.handle(), 0, ZMQ_POLLIN, 0});
    for (auto& m : monitors_) items.push_back({m.pair.handle(), 0, ZMQ_POLLIN, 0});
    // Polls at least once (timeout 0 is a check without waiting), rounding the time left up to whole
    // milliseconds so that no poll spins on a zero timeout until the deadline.
    for (bool first = true;; first = false) {
        const auto now = std::chrono::steady_clock::now();
        if (!first && now >= deadline) return std::nullopt;
        zmq::poll(items, std::max(std::chrono::ceil<std::chrono::milliseconds>(deadline - now), std::chrono::milliseconds(0)));
        for (std::size_t m = 0; m < monitors_.size(); ++m)
            if ((items[sockets_.size() + m].revents & ZMQ_POLLIN) && connectionLost(m)) {
                const int socket = monitors_[m].socket;
                throw PeerLost(socket, endpoints_[static_cast<std::size_t>(socket)]);
            }
        for (std::size_t i = 0; i < sockets_.size(); ++i) {
            if (!(items[i].revents & ZMQ_POLLIN)) continue;
            std::vector<zmq::message_t>& frames = frames_;
            frames.clear();
            do {
                frames.emplace_back();
                (void)sockets_[i].recv(frames.back(), zmq::recv_flags::none);
            } while (frames.back().more());
            Incoming in;
            in.socket = static_cast<int>(i);
            const std::size_t expected = isRouter_[i] ? 2 : 1;
            if (frames.size() != expected) {
                ++rejected_;
                log_.warn("dropped a message of %zu frames on %s (expected %zu)", frames.size(), endpoints_[i].c_str(),
                          expected);
                continue;
            }
            if (isRouter_[i]) in.peer = frames[0].to_string();
            const zmq::message_t& body = frames.back();
            try {
                in.message = proto::decode(static_cast<const std::uint8_t*>(body.data()), body.size());
            } catch (const proto::ProtocolError& e) {
                ++rejected_;
                log_.warn("dropped a malformed message on %s: %s", endpoints_[i].c_str(), e.what());
                continue;
            }
            received_.add(proto::typeOf(in.message), body.size());
            frames.clear();  // the decoded message holds its own copy: the received bytes go now, not at the next call
            if (const auto* beat = std::get_if<proto::Heartbeat>(&in.message)) {
                const auto heard = std::chrono::steady_clock::now();
                heartbeats_[beat->session] = heard;
                // A long-lived service hears many sessions: forget those silent for a minute (far past
                // any launcher timeout), so the table stays small.
                if (heartbeats_.size() > 64)
                    std::erase_if(heartbeats_, [&](const auto& h) { return heard - h.second > std::chrono::minutes(1); });
                continue;
            }
            return in;
        }
    }
}

}  // namespace ertvr::service
