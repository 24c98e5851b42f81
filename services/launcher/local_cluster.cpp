#include "cluster.hpp"

#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <thread>

namespace ertvr::launcher {
namespace {

// Children to terminate from the signal handler (async-signal-safe: a fixed array and kill()).
constexpr int kMaxChildren = 4096;
std::array<std::atomic<pid_t>, kMaxChildren> gChildren{};

void terminateChildren(int signal) {
    for (auto& pid : gChildren) {
        const pid_t p = pid.load();
        if (p > 0) kill(p, SIGTERM);
    }
    _exit(128 + signal);
}

void track(pid_t pid) {
    for (auto& slot : gChildren) {
        pid_t expected = 0;
        if (slot.compare_exchange_strong(expected, pid)) return;
    }
}

void untrack(pid_t pid) {
    for (auto& slot : gChildren) {
        pid_t expected = pid;
        if (slot.compare_exchange_strong(expected, 0)) return;
    }
}

std::filesystem::path binaryFolder() { return std::filesystem::read_symlink("/proc/self/exe").parent_path(); }

// Reads the child's "ENDPOINT <endpoint>" line within the timeout.
std::string readEndpoint(int fd, pid_t pid, const std::string& binary) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (line.find('\n') == std::string::npos) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        pollfd p{fd, POLLIN, 0};
        if (left.count() <= 0 || poll(&p, 1, static_cast<int>(left.count())) <= 0)
            throw std::runtime_error(binary + " (pid " + std::to_string(pid) + ") did not report its endpoint within 20 s");
        char buf[256];
        const ssize_t n = read(fd, buf, sizeof buf);
        if (n <= 0) throw std::runtime_error(binary + " (pid " + std::to_string(pid) + ") exited before reporting its endpoint");
        line.append(buf, static_cast<std::size_t>(n));
    }
    line.resize(line.find('\n'));
    if (line.rfind("ENDPOINT ", 0) != 0) throw std::runtime_error(binary + " printed '" + line + "' instead of its endpoint");
    return line.substr(9);
}

}  // namespace

LocalCluster::LocalCluster(int renderers, int compositors, const std::string& logLevel, std::chrono::seconds idleTimeout) {
    std::signal(SIGINT, terminateChildren);
    std::signal(SIGTERM, terminateChildren);
    std::signal(SIGHUP, terminateChildren);
    const std::vector<std::string> args{"--bind", "tcp://127.0.0.1:*", "--die-with-parent", "--log-level", logLevel,
                                        "--idle-timeout", std::to_string(idleTimeout.count())};
    try {
        for (int i = 0; i < compositors; ++i) compositors_.push_back(spawn("ertvr-composite", args));
        for (int i = 0; i < renderers; ++i) renderers_.push_back(spawn("ertvr-render", args));
    } catch (...) {
        reap(std::chrono::milliseconds(0));
        throw;
    }
}

LocalCluster::~LocalCluster() { reap(std::chrono::milliseconds(3000)); }

ClusterEndpoints LocalCluster::endpoints() const {
    ClusterEndpoints e;
    for (const auto& p : renderers_) e.renderers.push_back(p.endpoint);
    for (const auto& p : compositors_) e.compositors.push_back(p.endpoint);
    return e;
}

ServiceProcess LocalCluster::spawn(const std::string& binary, const std::vector<std::string>& args) {
    const std::string path = (binaryFolder() / binary).string();
    if (access(path.c_str(), X_OK) != 0) throw std::runtime_error(path + ": not found or not executable (build it first)");
    int pipeFds[2];
    if (pipe(pipeFds) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    if (pid == 0) {
        // Die with the launcher even if it is killed with SIGKILL; check the parent did not die first.
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) _exit(1);
        dup2(pipeFds[1], STDOUT_FILENO);
        close(pipeFds[0]);
        close(pipeFds[1]);
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(path.c_str()));
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(path.c_str(), argv.data());
        _exit(127);
    }
    track(pid);
    close(pipeFds[1]);
    ServiceProcess process{pid, {}};
    try {
        process.endpoint = readEndpoint(pipeFds[0], pid, binary);
    } catch (...) {
        close(pipeFds[0]);
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
        untrack(pid);
        throw;
    }
    close(pipeFds[0]);
    return process;
}

void LocalCluster::reap(std::chrono::milliseconds grace) {
    std::vector<ServiceProcess*> all;
    for (auto& p : renderers_) all.push_back(&p);
    for (auto& p : compositors_) all.push_back(&p);
    const auto deadline = std::chrono::steady_clock::now() + grace;
    for (;;) {
        bool running = false;
        for (ServiceProcess* p : all) {
            if (p->pid <= 0) continue;
            if (waitpid(p->pid, nullptr, WNOHANG) == p->pid) {
                untrack(p->pid);
                p->pid = -1;
            } else {
                running = true;
            }
        }
        if (!running) return;
        if (std::chrono::steady_clock::now() >= deadline) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (ServiceProcess* p : all) {
        if (p->pid <= 0) continue;
        kill(p->pid, SIGKILL);
        waitpid(p->pid, nullptr, 0);
        untrack(p->pid);
        p->pid = -1;
    }
}

}  // namespace ertvr::launcher
