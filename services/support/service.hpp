// What every service (renderer, compositor) shares: its options, its ROUTER socket announced on
// stdout, the loop that delivers messages until Shutdown, a fatal error or the idle timeout, and
// the session: one launcher at a time, whose setup starts it and whose Release (or silence) ends it.
// Another launcher's setup meanwhile is refused as busy, so a shared cluster serves its users in
// turn and never abandons a frame for a newcomer.
#pragma once

#include "log.hpp"
#include "transport.hpp"

#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <string>

namespace ertvr::service {

struct ServiceOptions {
    std::string bind = "tcp://127.0.0.1:*";
    std::chrono::milliseconds idleTimeout{std::chrono::seconds(300)};  // without a session
    std::chrono::milliseconds replyTimeout{std::chrono::seconds(60)};  // for any answer from a peer
    // Once in a session: end it when the launcher has sent nothing, heartbeats included, this long.
    std::chrono::milliseconds launcherTimeout{std::chrono::seconds(10)};
    std::string curveKey;      // key pair file: turns CURVE on (then curveAllowed is required)
    std::string curveAllowed;  // public keys admitted, one per line
    bool announceEndpoint = true;  // print "ENDPOINT <endpoint>" once bound (the simulation does not)
};

class Service {
public:
    // Prints "ENDPOINT <endpoint>" on stdout once bound (a launcher that started it reads it; see
    // ServiceOptions::announceEndpoint), then serves sessions until Shutdown from the session's
    // launcher, or from any peer outside a session (returns 0), or the idle timeout without a
    // session (returns 1). A launcher silent for the launcher timeout loses its session.
    int run();

protected:
    Service(const ServiceOptions& options, Logger& log, Transport& transport)
        : options_(options), log_(log), transport_(transport) {}
    virtual ~Service() = default;

    // Acts on one message; returns false on Shutdown. Errors are thrown: they are logged and sent to
    // the launcher, and the service waits for what comes next (a new setup, say), at most the idle
    // timeout.
    virtual bool handle(Incoming& in) = 0;
    // The session has ended (Release, or the launcher's silence): free what it held.
    virtual void onSessionEnd() = 0;
    // Logs a message dropped as unexpected: the first three of each kind, then every 1000th with the
    // count (a frame abandoned mid-way leaves thousands of stragglers).
    void ignore(const Incoming& in, const char* when);
    // Every message passes here before it is acted on, in run() and in a service's own waits. True:
    // act on it (a setup then makes its sender the launcher). False: it was dealt with here (a setup
    // refused as busy; what only a launcher sends, from a launcher that is not the session's).
    bool admit(const Incoming& in);
    // The DEALER to `endpoint`, connected on first use and kept across sessions (a socket per setup
    // would pile up over a long-lived service's sessions).
    int dealerTo(const std::string& endpoint);
    // To the launcher of the current session. One that has disconnected gets nothing; that is said
    // here, and its silence ends the session after the launcher timeout (run()).
    void sendToLauncher(const proto::Message& message);

    ServiceOptions options_;
    Logger& log_;
    Transport& transport_;
    int router_ = -1;
    std::string launcher_;  // routing id of the session's launcher; empty without a session

private:
    void endSession(const char* why);

    std::string sessionId_;                               // the launcher's, from its setup
    std::chrono::system_clock::time_point sessionSince_;  // when its first setup came
    std::set<std::string> foreignLaunchers_;              // peers already told about (logged once each)
    std::map<std::string, int> dealers_;
    std::map<std::string, std::uint64_t> ignored_;  // by message type and circumstance
};

// main() of a service executable: parses --bind, --idle-timeout, --reply-timeout, --launcher-timeout, --log-level,
// --curve-key, --curve-allowed and --die-with-parent (each also from its ERTVR_* environment
// variable), then runs `serve` on a ZeroMQ transport (with CURVE when a key is given).
int serviceMain(int argc, char** argv, const std::string& name, const std::string& description,
                const std::function<int(const ServiceOptions&, Logger&, Transport&)>& serve);

}  // namespace ertvr::service
