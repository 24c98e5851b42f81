// What a process reports about itself in the stats.
#pragma once

#include <sys/resource.h>

#include <cstdint>
#include <fstream>
#include <string>

namespace ertvr::service {

// Peak resident set size of this process so far, in bytes: VmHWM from /proc/self/status. (Not
// getrusage's ru_maxrss, which Linux carries over from the parent across fork and exec, so a service
// started by a large launcher would report the launcher's peak.)
inline std::uint64_t peakRssBytes() {
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024u;  // reported in kB
    return 0;
}

// CPU time (user + system) this process has used so far, in milliseconds.
inline double cpuMilliseconds() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    const auto ms = [](const timeval& t) { return t.tv_sec * 1000.0 + t.tv_usec / 1000.0; };
    return ms(usage.ru_utime) + ms(usage.ru_stime);
}

}  // namespace ertvr::service
