#include "heartbeat_sender.hpp"

#include "zmq_transport.hpp"

namespace ertvr::service {

HeartbeatSender::HeartbeatSender(std::vector<std::string> endpoints, std::optional<CurveKeys> curve, std::string session,
                                 std::chrono::milliseconds interval, const Logger& log)
    : session_(std::move(session)),
      interval_(interval), log_(log), thread_(&HeartbeatSender::run, this, std::move(endpoints), std::move(curve)) {}

HeartbeatSender::~HeartbeatSender() {
    {
        std::lock_guard lock(mutex_);
        stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
}

void HeartbeatSender::run(std::vector<std::string> endpoints, std::optional<CurveKeys> curve) {
    // The sockets are made and used in this thread only.
    ZmqTransport transport(log_);
    if (curve) transport.enableCurve(*curve);
    transport.setLinger(std::chrono::milliseconds(0));  // a heartbeat nobody took is worth nothing at exit
    std::vector<int> sockets;
    for (const std::string& e : endpoints) sockets.push_back(transport.connectDealer(e));
    std::unique_lock lock(mutex_);
    while (!stop_) {
        // Never blocks: a service that is gone just has its heartbeats dropped.
        for (int s : sockets) (void)transport.trySend(s, proto::Heartbeat{session_});
        wake_.wait_for(lock, interval_, [this] { return stop_; });
    }
}

}  // namespace ertvr::service
