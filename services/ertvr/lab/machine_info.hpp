// The machine, date and commit a benchmark records beside its figures.
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <string>

namespace ertvr::cli {

std::string today();         // YYYY-MM-DD, UTC
std::string utcNow();        // YYYY-MM-DDTHH:MM:SSZ
std::string cpuModel();      // from /proc/cpuinfo
// cpu, hardware_threads, kernel, host.
nlohmann::json machineJson();
// The commit of the source tree the executable runs in (git rev-parse), or "unknown".
std::string sourceCommit();

// Ends a benchmark's record in `out`: its duration since `start` and "complete" in meta.json, a line
// naming `csv` (the run's main file), then `python3 REPORT OUT` for its tables and plots. A report that
// fails is said on stderr by `command`; the CSV files stay complete.
void completeBenchRecord(nlohmann::json& meta, const std::filesystem::path& out, std::chrono::steady_clock::time_point start,
                         const std::string& csv, const std::string& report, const std::string& command);

}  // namespace ertvr::cli
