// The launcher's pulse: a thread of its own, with its own ZeroMQ context and one DEALER per service,
// sends every service a Heartbeat of the launcher's session every `interval` for as long as this
// object lives, whatever the launcher's main thread is doing (rendering a sequential reference,
// writing an image). A service that hears none of its session's for its --launcher-timeout concludes
// the launcher is gone and ends the session.
#pragma once

#include "curve_keys.hpp"
#include "log.hpp"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace ertvr::service {

class HeartbeatSender {
public:
    HeartbeatSender(std::vector<std::string> endpoints, std::optional<CurveKeys> curve, std::string session,
                    std::chrono::milliseconds interval, const Logger& log);
    ~HeartbeatSender();
    HeartbeatSender(const HeartbeatSender&) = delete;
    HeartbeatSender& operator=(const HeartbeatSender&) = delete;

private:
    void run(std::vector<std::string> endpoints, std::optional<CurveKeys> curve);

    std::string session_;
    std::chrono::milliseconds interval_;
    const Logger& log_;
    std::mutex mutex_;
    std::condition_variable wake_;
    bool stop_ = false;
    std::thread thread_;
};

}  // namespace ertvr::service
