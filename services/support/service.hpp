// What every service (renderer, compositor) shares: its options, its ROUTER socket announced on
// stdout, and the loop that delivers messages until Shutdown, a fatal error or the idle timeout.
#pragma once

#include "log.hpp"
#include "transport.hpp"

#include <chrono>
#include <functional>
#include <string>

namespace ertvr::service {

struct ServiceOptions {
    std::string bind = "tcp://127.0.0.1:*";
    std::chrono::milliseconds idleTimeout{std::chrono::seconds(300)};
    std::chrono::milliseconds replyTimeout{std::chrono::seconds(60)};  // for any answer from a peer
    // Once in a session: exit when the launcher has sent nothing, heartbeats included, this long.
    std::chrono::milliseconds launcherTimeout{std::chrono::seconds(10)};
    std::string curveKey;      // key pair file: turns CURVE on (then curveAllowed is required)
    std::string curveAllowed;  // public keys admitted, one per line
    bool announceEndpoint = true;  // print "ENDPOINT <endpoint>" once bound (the simulation does not)
};

class Service {
public:
    // Prints "ENDPOINT <endpoint>" on stdout once bound (a launcher that started it reads it; see
    // ServiceOptions::announceEndpoint), then serves until
    // Shutdown (returns 0), the idle timeout before any setup, or, after one, the launcher's silence
    // for the launcher timeout (returns 1).
    int run();

protected:
    Service(const ServiceOptions& options, Logger& log, Transport& transport)
        : options_(options), log_(log), transport_(transport) {}
    virtual ~Service() = default;

    // Acts on one message; returns false on Shutdown. Errors are thrown: they are logged and sent to
    // the launcher, and the service waits for what comes next (a new setup, say), at most the idle
    // timeout.
    virtual bool handle(Incoming& in) = 0;
    void ignore(const Incoming& in, const char* when) const;
    // To the launcher of the current session. One that has disconnected gets nothing; that is said
    // here, and its silence ends the session after the launcher timeout (run()).
    void sendToLauncher(const proto::Message& message);

    ServiceOptions options_;
    Logger& log_;
    Transport& transport_;
    int router_ = -1;
    std::string launcher_;  // routing id of the launcher, once it has sent a setup
};

// main() of a service executable: parses --bind, --idle-timeout, --reply-timeout, --launcher-timeout, --log-level,
// --curve-key, --curve-allowed and --die-with-parent (each also from its ERTVR_* environment
// variable), then runs `serve` on a ZeroMQ transport (with CURVE when a key is given).
int serviceMain(int argc, char** argv, const std::string& name, const std::string& description,
                const std::function<int(const ServiceOptions&, Logger&, Transport&)>& serve);

}  // namespace ertvr::service
