// The discrete-event clock of `ertvr simulate`: p logical processes, each a thread running a real
// service's code, of which exactly one runs at any moment. Every process has its own virtual clock;
// the one whose next event (a message arriving, a wait timing out, charged work ending) is earliest
// runs next (ties: the lowest node), so every send and every charge happens in virtual-time order,
// and the same inputs give the same run. Work is charged by the CostModel, messages by the
// NetworkModel: latency plus size / bandwidth at the sender's interface and again at the receiver's,
// each interface carrying one message at a time. Optionally the processes share `cores` CPU cores
// (work waits for a free one, first come first served), to model p processes on a smaller machine.
// A DEALER's send waits, as ZeroMQ's does, while its peer holds the high-water mark of its messages.
#pragma once

#include "cost_model.hpp"
#include "network_model.hpp"
#include "transport.hpp"

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace ertvr::sim {

using SimTime = std::int64_t;  // nanoseconds since the simulation began
inline constexpr SimTime kNever = std::numeric_limits<SimTime>::max();

// One message on the simulated wire: its encoded bytes and where it lands.
struct Envelope {
    int socket = -1;   // the receiver's socket it arrives on
    std::string peer;  // the sender's id on a ROUTER, empty on a DEALER
    std::vector<std::uint8_t> bytes;
};

struct NodeStats {
    double busyMs = 0;          // charged work
    double idleMs = 0;          // waiting in receive
    double contentionMs = 0;    // messages to it waiting for its busy interface
    std::uint64_t messagesIn = 0, bytesIn = 0, messagesOut = 0, bytesOut = 0;
    std::size_t queueMax = 0;   // messages arrived and not yet taken, at most (seen at each take)
    double queueMean = 0;       // the same, averaged over the takes
    // Messages from one sender posted to it and not yet taken, at most over its senders: what
    // ZeroMQ would hold for that pair (the sender's queue, the wire, its own). Past the send
    // high-water mark a real DEALER waits for room, a ROUTER's queue grows (zmq_transport.cpp).
    std::size_t peerQueueMax = 0;
    // This process's DEALER sends that found their peer at the high-water mark, and the virtual time
    // it spent waiting for room there.
    std::uint64_t hwmWaits = 0;
    double hwmWaitMs = 0;
};

// How a send meets the high-water mark: a ROUTER's queue to a peer has none (SNDHWM 0); a DEALER's
// send waits for room (a blocking send) or gives up (ZMQ_DONTWAIT).
enum class AtMark { Unbounded, Wait, GiveUp };

class VirtualNetwork {
public:
    // cores: 0 gives every process a core of its own. dealerHighWaterMark: the messages a DEALER may
    // have unread at its peer before its next send waits (0: no limit, to compare a run without it).
    VirtualNetwork(NetworkModel network, CostModel costs, int cores = 0,
                   std::size_t dealerHighWaterMark = static_cast<std::size_t>(service::kDealerHighWaterMark));

    // Adds a process named `name` (its endpoint); all are added before the first one enters.
    int addNode(const std::string& name);
    // The node of an endpoint, or -1.
    int nodeNamed(const std::string& name) const;
    const std::string& nameOf(int node) const { return nodes_.at(static_cast<std::size_t>(node)).name; }
    int nodeCount() const { return static_cast<int>(nodes_.size()); }

    // The calling thread becomes `node`'s process and waits for its first turn (the first node to
    // enter runs at once). leave(): the process has ended; the next one runs.
    void enter(int node);
    void leave(int node);

    // From `from`'s process, at its clock: `envelope` travels to node `to`. With AtMark::Wait, while
    // `to` has the high-water mark of `from`'s limited messages posted and not yet taken, the sender
    // waits in virtual time until `to` takes one (as a blocking send on a real DEALER does; its wait
    // then ends when the peer reads); with AtMark::GiveUp it returns false there and posts nothing.
    bool post(int from, int to, Envelope envelope, AtMark atMark = AtMark::Unbounded);
    // The next message that has arrived for `node`, waiting up to `timeout` ns of virtual time.
    std::optional<Envelope> receive(int node, SimTime timeout);
    // Advances `node`'s clock by the cost of `work` (after waiting for a core, if they are shared).
    void charge(int node, const service::WorkDone& work);
    SimTime now(int node) const;

    // From the first node, once it will send nothing more: lets the others run until every one has
    // left (true), or until none can run any more while some are alive (false: a deadlock, their
    // threads stay blocked). Messages that still reach it are dropped.
    bool awaitOthers(int node);
    // When the first node began awaitOthers (it is silent from then on), or kNever.
    SimTime silentSince() const { return silentSince_; }

    NodeStats stats(int node) const;
    // Starts the queue-length statistics afresh (at a frame's start).
    void resetQueueStats();
    const NetworkModel& network() const { return network_; }
    const CostModel& costs() const { return costs_; }

private:
    struct Arrival {
        SimTime at;
        std::uint64_t seq;  // posting order, so ties keep the order of sending
        int from;
        bool limited;  // a DEALER's: counts against the sender's high-water mark at this node
        Envelope envelope;
        bool operator>(const Arrival& o) const { return at != o.at ? at > o.at : seq > o.seq; }
    };
    // Blocked: a send waiting at the high-water mark, until the peer takes a message (deadline then).
    enum class State { Waiting, Computing, Blocked, Running, Done };
    struct Node {
        std::string name;
        State state = State::Waiting;
        SimTime clock = 0;
        SimTime deadline = 0;  // Waiting: when the wait times out; Computing: when the work ends
        std::vector<Arrival> inbox;  // a heap, earliest on top (std::push_heap with std::greater)
        SimTime txFree = 0, rxFree = 0;  // when its interface is free to send, to receive
        NodeStats stats;
        double queueSum = 0;
        std::uint64_t takes = 0;
        std::vector<std::size_t> unread;  // by sender: posted to this node, not yet taken
        std::vector<std::size_t> limitedUnread;  // by sender: the same, of its DEALER sends only
        int blockedOn = -1;  // Blocked: the peer whose queue of this node's messages is full
        std::condition_variable turn;
    };
    // When `n` has something to do next.
    SimTime wakeTime(const Node& n) const;
    // The caller (the running node) gives up its turn; returns once it is `node`'s turn again.
    void yield(int node, std::unique_lock<std::mutex>& lock);
    // Picks the node to run next and wakes it (none when every node has left).
    void handOver();
    // `n` (node `node`) takes its earliest arrival, which must have arrived; a sender waiting at
    // the high-water mark for room at `n` may go on from now.
    Arrival take(Node& n, int node);

    NetworkModel network_;
    CostModel costs_;
    std::vector<SimTime> coreFree_;  // empty: one core per process
    std::size_t dealerHighWaterMark_;
    mutable std::mutex mutex_;
    std::deque<Node> nodes_;  // a deque: nodes hold condition variables, which cannot move
    int running_ = -1;
    std::uint64_t seq_ = 0;
    SimTime silentSince_ = kNever;
};

}  // namespace ertvr::sim
