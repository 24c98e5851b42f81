#include "machine_info.hpp"

#include "lab_commands.hpp"
#include "render_stats.hpp"

#include <sys/utsname.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>

namespace ertvr::cli {
namespace {
std::string utcFormat(const char* format) {
    const std::time_t now = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, format, std::gmtime(&now));
    return buf;
}
}  // namespace

std::string today() { return utcFormat("%Y-%m-%d"); }
std::string utcNow() { return utcFormat("%Y-%m-%dT%H:%M:%SZ"); }

std::string cpuModel() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown";
}

nlohmann::json machineJson() {
    utsname u{};
    uname(&u);
    return {{"cpu", cpuModel()}, {"hardware_threads", defaultThreads()}, {"kernel", std::string(u.release)},
            {"host", std::string(u.nodename)}};
}

std::string sourceCommit() {
    FILE* p = popen("git rev-parse --short HEAD 2>/dev/null", "r");
    if (!p) return "unknown";
    char buf[64] = {};
    const bool ok = std::fgets(buf, sizeof buf, p) != nullptr;
    pclose(p);
    std::string commit = ok ? std::string(buf) : "unknown";
    while (!commit.empty() && (commit.back() == '\n' || commit.back() == '\r')) commit.pop_back();
    return commit.empty() ? "unknown" : commit;
}

void completeBenchRecord(nlohmann::json& meta, const std::filesystem::path& out, std::chrono::steady_clock::time_point start,
                         const std::string& csv, const std::string& report, const std::string& command) {
    meta["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    meta["complete"] = true;
    writeJsonFile(out / "meta.json", meta);
    std::printf("%s -> %s (%.0f s)\n", csv.c_str(), (out / csv).string().c_str(), meta["duration_s"].get<double>());
    const std::string run = "python3 " + report + " " + out.string();
    if (std::system(run.c_str()) != 0)
        std::fprintf(stderr, "%s: the report (%s) failed; the CSV files are complete\n", command.c_str(), run.c_str());
}

}  // namespace ertvr::cli
