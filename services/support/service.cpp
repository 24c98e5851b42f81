#include "service.hpp"

#include "cli_checks.hpp"
#include "zmq_transport.hpp"

#include <CLI/CLI.hpp>

#include <sys/prctl.h>

#include <algorithm>
#include <csignal>
#include <cstdio>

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
        if (in && in->peer == launcher_) heardFromLauncher = transport_.now();
        heardFromLauncher = std::max(heardFromLauncher, transport_.lastHeartbeat());
        if (inSession && transport_.now() - heardFromLauncher > options_.launcherTimeout) {
            log_.error("no heartbeat from the launcher for %.1f s: it is gone; exiting",
                       options_.launcherTimeout.count() / 1000.0);
            return 1;
        }
        if (!in) {
            if (inSession) continue;
            log_.error("no message for %lld s and no launcher: exiting",
                       static_cast<long long>(options_.idleTimeout.count() / 1000));
            return 1;
        }
        try {
            if (!handle(*in)) {
                log_.info("shutdown");
                return 0;
            }
        } catch (const std::exception& e) {
            log_.error("%s", e.what());
            if (!launcher_.empty()) sendToLauncher(proto::Error{1, e.what()});
        }
    }
}

void Service::sendToLauncher(const proto::Message& message) {
    if (!transport_.sendTo(router_, launcher_, message))
        log_.warn("the launcher has disconnected: a %s for it is not delivered",
                  std::string(proto::typeName(proto::typeOf(message))).c_str());
}

void Service::ignore(const Incoming& in, const char* when) const {
    log_.warn("ignored a %s message%s", std::string(proto::typeName(proto::typeOf(in.message))).c_str(), when);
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
    app.add_option("--idle-timeout", idleSeconds, "Before any setup, exit after this many seconds without a message")
        ->envname("ERTVR_IDLE_TIMEOUT")
        ->check(integerAtLeast(1));
    app.add_option("--reply-timeout", replySeconds, "Seconds to wait for an answer from a peer during a frame")
        ->envname("ERTVR_REPLY_TIMEOUT")
        ->check(integerAtLeast(1));
    app.add_option("--launcher-timeout", launcherSeconds,
                   "Once set up, exit when the launcher (which sends a heartbeat every second) is silent this many seconds")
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
