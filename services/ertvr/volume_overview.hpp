// What the viewer's transfer-function editor shows of a live session's volume (GET /api/volume):
// dims, spacing, the type in the file, and the range and histogram of the values the transfer
// function sees (after the scene's range mapping).
#pragma once

#include "scene.hpp"

#include <nlohmann/json.hpp>

namespace ertvr::cli {

// Reads the volume in z slabs of at most 64 MiB of voxels (twice: the range, then the histogram),
// so the launcher never holds more than one slab of a large volume. {"dims", "spacing", "type",
// "range": [min, max], "histogram": {"bins": [counts], "lo": min, "hi": max}}, `bins` equal bins
// over [min, max] (the maximum counted in the last).
nlohmann::json volumeOverview(const VolumeSpec& volume, int bins);

}  // namespace ertvr::cli
