// The machine, date and commit a benchmark records beside its figures.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace ertvr::cli {

std::string today();         // YYYY-MM-DD, UTC
std::string utcNow();        // YYYY-MM-DDTHH:MM:SSZ
std::string cpuModel();      // from /proc/cpuinfo
// cpu, hardware_threads, kernel, host.
nlohmann::json machineJson();
// The commit of the source tree the executable runs in (git rev-parse), or "unknown".
std::string sourceCommit();

}  // namespace ertvr::cli
