#include "virtual_network.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace ertvr::sim {

VirtualNetwork::VirtualNetwork(NetworkModel network, CostModel costs, int cores, std::size_t dealerHighWaterMark)
    : network_(network),
      costs_(costs),
      coreFree_(static_cast<std::size_t>(std::max(0, cores)), 0),
      dealerHighWaterMark_(dealerHighWaterMark) {}

int VirtualNetwork::addNode(const std::string& name) {
    const std::lock_guard lock(mutex_);
    nodes_.emplace_back().name = name;
    return static_cast<int>(nodes_.size()) - 1;
}

int VirtualNetwork::nodeNamed(const std::string& name) const {
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < nodes_.size(); ++i)
        if (nodes_[i].name == name) return static_cast<int>(i);
    return -1;
}

SimTime VirtualNetwork::wakeTime(const Node& n) const {
    switch (n.state) {
    case State::Computing:
    case State::Blocked: return n.deadline;
    case State::Waiting: return n.inbox.empty() ? n.deadline : std::min(n.deadline, n.inbox.front().at);
    case State::Running: return n.clock;
    case State::Done: break;
    }
    return kNever;
}

void VirtualNetwork::handOver() {
    int best = -1;
    SimTime bestTime = kNever;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        const SimTime t = wakeTime(nodes_[i]);
        if (t < bestTime) {
            best = static_cast<int>(i);
            bestTime = t;
        }
    }
    if (best < 0) {
        // Nothing can happen any more: the first live node waiting forever (awaitOthers) decides.
        for (std::size_t i = 0; i < nodes_.size() && best < 0; ++i)
            if (nodes_[i].state == State::Waiting) {
                best = static_cast<int>(i);
                bestTime = nodes_[i].clock;
            }
        if (best < 0) {
            running_ = -1;
            return;
        }
    }
    Node& next = nodes_[static_cast<std::size_t>(best)];
    next.clock = std::max(next.clock, bestTime);
    running_ = best;
    next.turn.notify_one();
}

void VirtualNetwork::yield(int node, std::unique_lock<std::mutex>& lock) {
    handOver();
    Node& n = nodes_[static_cast<std::size_t>(node)];
    n.turn.wait(lock, [&] { return running_ == node; });
    n.state = State::Running;
}

void VirtualNetwork::enter(int node) {
    std::unique_lock lock(mutex_);
    Node& n = nodes_.at(static_cast<std::size_t>(node));
    if (running_ < 0) running_ = node;
    n.turn.wait(lock, [&] { return running_ == node; });
    n.state = State::Running;
}

void VirtualNetwork::leave(int node) {
    const std::lock_guard lock(mutex_);
    Node& n = nodes_.at(static_cast<std::size_t>(node));
    n.state = State::Done;
    // A send waiting for room here would wait for ever: it goes on, to a peer that reads no more.
    for (Node& other : nodes_)
        if (other.state == State::Blocked && other.blockedOn == node) other.deadline = n.clock;
    handOver();
}

bool VirtualNetwork::post(int from, int to, Envelope envelope, AtMark atMark) {
    std::unique_lock lock(mutex_);
    Node& sender = nodes_.at(static_cast<std::size_t>(from));
    Node& receiver = nodes_.at(static_cast<std::size_t>(to));
    if (receiver.unread.size() < nodes_.size()) {
        receiver.unread.resize(nodes_.size(), 0);
        receiver.limitedUnread.resize(nodes_.size(), 0);
    }
    const bool limited = atMark != AtMark::Unbounded && dealerHighWaterMark_ > 0;
    std::size_t& queued = receiver.limitedUnread[static_cast<std::size_t>(from)];
    // A receiver that has ended takes nothing more: a real sender would wait out its send timeout.
    if (limited && queued >= dealerHighWaterMark_ && receiver.state != State::Done) {
        if (atMark == AtMark::GiveUp) return false;
        ++sender.stats.hwmWaits;
        const SimTime before = sender.clock;
        sender.state = State::Blocked;
        sender.blockedOn = to;
        sender.deadline = kNever;  // until take() makes room
        yield(from, lock);
        sender.blockedOn = -1;
        sender.stats.hwmWaitMs += static_cast<double>(sender.clock - before) / 1e6;
    }
    const std::size_t size = envelope.bytes.size();
    // 1 GB/s is one byte per nanosecond.
    const SimTime transfer = std::llround(static_cast<double>(size) / network_.bandwidthGBps);
    const SimTime latency = std::llround(network_.latencyUs * 1000.0);
    const SimTime txStart = std::max(sender.clock, sender.txFree);
    sender.txFree = txStart + transfer;
    const SimTime reach = txStart + latency;
    const SimTime rxStart = std::max(reach, receiver.rxFree);
    receiver.stats.contentionMs += static_cast<double>(rxStart - reach) / 1e6;
    const SimTime at = rxStart + transfer;
    receiver.rxFree = at;
    ++sender.stats.messagesOut;
    sender.stats.bytesOut += size;
    receiver.stats.peerQueueMax = std::max(receiver.stats.peerQueueMax, ++receiver.unread[static_cast<std::size_t>(from)]);
    if (limited) ++queued;
    receiver.inbox.push_back({at, seq_++, from, limited, std::move(envelope)});
    std::push_heap(receiver.inbox.begin(), receiver.inbox.end(), std::greater<>());
    return true;
}

VirtualNetwork::Arrival VirtualNetwork::take(Node& n, int node) {
    std::pop_heap(n.inbox.begin(), n.inbox.end(), std::greater<>());
    Arrival a = std::move(n.inbox.back());
    n.inbox.pop_back();
    const auto from = static_cast<std::size_t>(a.from);
    --n.unread[from];
    if (a.limited) {
        Node& sender = nodes_[from];
        // Room again below the mark: the waiting send goes on at the moment this node reads.
        if (--n.limitedUnread[from] < dealerHighWaterMark_ && sender.state == State::Blocked && sender.blockedOn == node)
            sender.deadline = n.clock;
    }
    return a;
}

std::optional<Envelope> VirtualNetwork::receive(int node, SimTime timeout) {
    std::unique_lock lock(mutex_);
    Node& n = nodes_.at(static_cast<std::size_t>(node));
    const auto arrived = [&] { return !n.inbox.empty() && n.inbox.front().at <= n.clock; };
    if (!arrived()) {
        n.state = State::Waiting;
        n.deadline = timeout >= kNever - n.clock ? kNever : n.clock + timeout;
        const SimTime before = n.clock;
        yield(node, lock);
        n.stats.idleMs += static_cast<double>(n.clock - before) / 1e6;
        if (!arrived()) return std::nullopt;
    }
    const std::size_t backlog = static_cast<std::size_t>(
        std::count_if(n.inbox.begin(), n.inbox.end(), [&](const Arrival& a) { return a.at <= n.clock; }));
    n.stats.queueMax = std::max(n.stats.queueMax, backlog);
    n.queueSum += static_cast<double>(backlog);
    ++n.takes;
    Envelope envelope = take(n, node).envelope;
    ++n.stats.messagesIn;
    n.stats.bytesIn += envelope.bytes.size();
    return envelope;
}

void VirtualNetwork::charge(int node, const service::WorkDone& work) {
    const SimTime cost = costs_.chargeNs(work);
    if (cost <= 0) return;
    std::unique_lock lock(mutex_);
    Node& n = nodes_.at(static_cast<std::size_t>(node));
    SimTime start = n.clock;
    if (!coreFree_.empty()) {
        const auto core = std::min_element(coreFree_.begin(), coreFree_.end());
        start = std::max(start, *core);
        *core = start + cost;
    }
    n.stats.busyMs += static_cast<double>(cost) / 1e6;
    n.state = State::Computing;
    n.deadline = start + cost;
    yield(node, lock);
}

SimTime VirtualNetwork::now(int node) const {
    const std::lock_guard lock(mutex_);
    return nodes_.at(static_cast<std::size_t>(node)).clock;
}

bool VirtualNetwork::awaitOthers(int node) {
    std::unique_lock lock(mutex_);
    Node& n = nodes_.at(static_cast<std::size_t>(node));
    silentSince_ = n.clock;
    const auto othersAlive = [&] {
        for (std::size_t i = 0; i < nodes_.size(); ++i)
            if (static_cast<int>(i) != node && nodes_[i].state != State::Done) return true;
        return false;
    };
    while (othersAlive()) {
        n.state = State::Waiting;
        n.deadline = kNever;
        yield(node, lock);
        bool dropped = false;
        while (!n.inbox.empty() && n.inbox.front().at <= n.clock) {
            (void)take(n, node);
            dropped = true;
        }
        if (!dropped && othersAlive()) return false;  // woken with nothing to do while others live
    }
    n.state = State::Done;
    return true;
}

NodeStats VirtualNetwork::stats(int node) const {
    const std::lock_guard lock(mutex_);
    const Node& n = nodes_.at(static_cast<std::size_t>(node));
    NodeStats s = n.stats;
    s.queueMean = n.takes > 0 ? n.queueSum / static_cast<double>(n.takes) : 0;
    return s;
}

void VirtualNetwork::resetQueueStats() {
    const std::lock_guard lock(mutex_);
    for (Node& n : nodes_) {
        n.stats.queueMax = 0;
        n.stats.peerQueueMax = n.unread.empty() ? 0 : *std::max_element(n.unread.begin(), n.unread.end());
        n.queueSum = 0;
        n.takes = 0;
    }
}

}  // namespace ertvr::sim
