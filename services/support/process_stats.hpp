// What a process reports about itself in the stats.
#pragma once

#include <sys/resource.h>

#include <cstdint>

namespace ertvr::service {

// Peak resident set size of this process so far, in bytes.
inline std::uint64_t peakRssBytes() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return static_cast<std::uint64_t>(usage.ru_maxrss) * 1024u;  // Linux reports KiB
}

}  // namespace ertvr::service
