// The stats file written beside every rendered image (schema in docs/stats.md).
#pragma once

#include "ray_caster.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>

namespace ertvr {

inline constexpr int kStatsVersion = 1;

nlohmann::json countersJson(const RenderCounters& counters);

// Writes `stats` as indented JSON through a temporary file, so a failed write leaves nothing behind.
void writeJsonFile(const std::filesystem::path& file, const nlohmann::json& stats);

}  // namespace ertvr
