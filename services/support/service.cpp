#include "service.hpp"

#include "cli_checks.hpp"
#include "zmq_transport.hpp"

#include <CLI/CLI.hpp>

#include <malloc.h>
#include <sys/prctl.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <ctime>

namespace ertvr::service {

int Service::run() {
    std::string bound;
    router_ = transport_.bindRouter(options_.bind, bound);
    if (options_.announceEndpoint) {
        std::printf("ENDPOINT %s\n", bound.c_str());
        std::fflush(stdout);
    }
    log_.info("listening on %s", bound.c_str());
    auto heardFromLauncher = transport_.now();
    for (;;) {
        const bool inSession = !launcher_.empty();
        auto in = transport_.receive(inSession ? std::min(options_.idleTimeout, options_.launcherTimeout) : options_.idleTimeout);
        if (inSession) {
            if (in && in->peer == launcher_) heardFromLauncher = transport_.now();
            heardFromLauncher = std::max(heardFromLauncher, transport_.lastHeartbeat(sessionId_));
            if (transport_.now() - heardFromLauncher > options_.launcherTimeout) {
                log_.warn("no heartbeat from the launcher for %.1f s: it is gone",
                          options_.launcherTimeout.count() / 1000.0);
                endSession("its launcher is gone");
            }
        }
        if (!in) {
            if (!launcher_.empty() || inSession) continue;
            log_.error("no message for %lld s and no launcher: exiting",
                       static_cast<long long>(options_.idleTimeout.count() / 1000));
            return 1;
        }
        if (!admit(*in)) continue;
        if (in->peer == launcher_ || launcher_.empty()) heardFromLauncher = transport_.now();
        if (const auto* release = std::get_if<proto::Release>(&in->message)) {
            if (!launcher_.empty() && release->session == sessionId_) endSession("its launcher released it");
            else ignore(*in, " for a session that is not this service's");
            continue;
        }
        try {
            if (!handle(*in)) {
                log_.info("shutdown");
                return 0;
            }
        } catch (const std::exception& e) {
            log_.error("%s", e.what());
            if (!launcher_.empty()) sendToLauncher(proto::Error{proto::kErrorFailed, e.what()});
        }
    }
}

bool Service::admit(const Incoming& in) {
    const auto* setup = std::get_if<proto::Setup>(&in.message);
    const bool launcherOnly = setup || std::holds_alternative<proto::FrameStart>(in.message) ||
                              std::holds_alternative<proto::BlockData>(in.message) ||
                              std::holds_alternative<proto::Occupancy>(in.message) ||
                              std::holds_alternative<proto::Shutdown>(in.message) ||
                              std::holds_alternative<proto::Release>(in.message) ||
                              std::holds_alternative<proto::Restyle>(in.message);
    // The session's launcher also when it reconnects (a new routing id, the same session).
    const bool ours = launcher_.empty() || in.peer == launcher_ || (setup && setup->session == sessionId_);
    if (!launcherOnly || ours) {
        if (setup) {
            if (launcher_.empty() || setup->session != sessionId_) {
                sessionId_ = setup->session;
                sessionSince_ = std::chrono::system_clock::now();
                log_.info("session %s begins", sessionId_.c_str());
            }
            launcher_ = in.peer;
        }
        return true;
    }
    if (setup) {
        const std::time_t since = std::chrono::system_clock::to_time_t(sessionSince_);
        char when[32];
        std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&since));
        const long long ago =
            std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now() - sessionSince_).count();
        const std::string text = "busy with session " + sessionId_ + " since " + when + " (" + std::to_string(ago) +
                                 " s); retry, or give the launcher --wait SECONDS";
        log_.info("refused session %s: %s", setup->session.c_str(), text.c_str());
        if (!transport_.sendTo(router_, in.peer, proto::Error{proto::kErrorBusy, text}))
            log_.warn("the refused launcher of session %s has disconnected", setup->session.c_str());
        return false;
    }
    if (foreignLaunchers_.insert(in.peer).second)
        log_.warn("ignored a %s (and ignores any more) from a launcher outside session %s",
                  std::string(proto::typeName(proto::typeOf(in.message))).c_str(), sessionId_.c_str());
    return false;
}

void Service::endSession(const char* why) {
    log_.info("session %s ends: %s", sessionId_.c_str(), why);
    launcher_.clear();
    sessionId_.clear();
    foreignLaunchers_.clear();
    onSessionEnd();
    // What a session freed stays with the allocator otherwise: the peaks of its frames and of the
    // connections of launchers that waited meanwhile, spread over the main arena and the ZeroMQ I/O
    // thread's, in pieces that later sessions do not fill, so a long-lived service's RSS crept up
    // session by session. After 4 launchers at once this hands back 570 to 590 KiB of a compositor's
    // 8.5 MiB (bench/results/2026-12-18/shared-cluster-load).
    malloc_trim(0);
}

int Service::dealerTo(const std::string& endpoint) {
    const auto found = dealers_.find(endpoint);
    if (found != dealers_.end()) return found->second;
    return dealers_[endpoint] = transport_.connectDealer(endpoint);
}

void Service::sendToLauncher(const proto::Message& message) {
    if (!transport_.sendTo(router_, launcher_, message))
        log_.warn("the launcher has disconnected: a %s for it is not delivered",
                  std::string(proto::typeName(proto::typeOf(message))).c_str());
}

void Service::ignore(const Incoming& in, const char* when) {
    const std::string what = std::string(proto::typeName(proto::typeOf(in.message))) + " message" + when;
    const std::uint64_t n = ++ignored_[what];
    if (n <= 3) log_.warn("ignored a %s", what.c_str());
    else if (n % 1000 == 0) log_.warn("ignored a %s (%llu of them so far)", what.c_str(), static_cast<unsigned long long>(n));
}

int serviceMain(int argc, char** argv, const std::string& name, const std::string& description,
                const std::function<int(const ServiceOptions&, Logger&, Transport&)>& serve) {
    CLI::App app{name + ": " + description};
    ServiceOptions options;
    std::string level = "info";
    int idleSeconds = 300, replySeconds = 60;
    double launcherSeconds = 10;
    bool dieWithParent = false;
    app.add_option("--bind", options.bind, "ZeroMQ endpoint to bind (port * picks a free one)")->envname("ERTVR_BIND");
    app.add_option("--idle-timeout", idleSeconds, "Without a session (none yet, or the last one ended), exit after this many seconds without a message")
        ->envname("ERTVR_IDLE_TIMEOUT")
        ->check(integerAtLeast(1));
    app.add_option("--reply-timeout", replySeconds, "Seconds to wait for an answer from a peer during a frame")
        ->envname("ERTVR_REPLY_TIMEOUT")
        ->check(integerAtLeast(1));
    app.add_option("--launcher-timeout", launcherSeconds,
                   "End the session when its launcher (which sends a heartbeat every second) is silent this many seconds; the service then waits for the next launcher")
        ->envname("ERTVR_LAUNCHER_TIMEOUT")
        ->check(CLI::Range(0.5, 86400.0));
    app.add_option("--log-level", level, "error, warn, info or debug")->envname("ERTVR_LOG_LEVEL");
    app.add_option("--curve-key", options.curveKey,
                   "CURVE key pair file (ertvr keygen): authenticate and encrypt every connection")
        ->envname("ERTVR_CURVE_KEY");
    app.add_option("--curve-allowed", options.curveAllowed, "File of the client public keys to admit (with --curve-key)")
        ->envname("ERTVR_CURVE_ALLOWED");
    app.add_flag("--die-with-parent", dieWithParent, "Exit when the launcher that started this process dies");
    CLI11_PARSE(app, argc, argv);
    if (dieWithParent) prctl(PR_SET_PDEATHSIG, SIGTERM);
    try {
        Logger log(name, parseLogLevel(level));
        options.idleTimeout = std::chrono::seconds(idleSeconds);
        options.replyTimeout = std::chrono::seconds(replySeconds);
        options.launcherTimeout = std::chrono::milliseconds(static_cast<long long>(launcherSeconds * 1000));
        ZmqTransport transport(log);
        transport.setSendTimeout(options.replyTimeout);
        if (!options.curveKey.empty()) {
            if (options.curveAllowed.empty())
                throw std::invalid_argument("--curve-key needs --curve-allowed: the public keys of the clients to admit");
            const KeyPair pair = readKeyPair(options.curveKey);
            const auto allowed = readAllowedKeys(options.curveAllowed);
            // Services share one key pair: it is also the key of every service this one connects to.
            transport.enableCurve({pair.publicKey, pair.secretKey, pair.publicKey, allowed});
            log.info("CURVE on: %zu client keys admitted", allowed.size());
        }
        return serve(options, log, transport);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "[%s] error: %s\n", name.c_str(), e.what());
        return 1;
    }
}

}  // namespace ertvr::service
