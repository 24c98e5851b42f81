#include "volume_overview.hpp"

#include "volume_source.hpp"

#include <algorithm>
#include <limits>
#include <variant>
#include <vector>

namespace ertvr::cli {

nlohmann::json volumeOverview(const VolumeSpec& volume, int bins) {
    const VolumeHeader header = describeVolume(volume);
    const auto& d = header.dims;
    constexpr std::size_t kSlabBytes = std::size_t(64) << 20;
    const std::size_t slice = static_cast<std::size_t>(d[0]) * d[1] * voxelSize(header.type);
    const int slabDepth = static_cast<int>(std::clamp<std::size_t>(kSlabBytes / std::max<std::size_t>(slice, 1), 1, d[2]));
    std::vector<VoxelBox> slabs;
    for (int z = 0; z < d[2]; z += slabDepth) slabs.push_back({{0, 0, z}, {d[0], d[1], std::min(z + slabDepth, d[2])}});
    // One slab: read once and kept for both passes.
    std::vector<VoxelRegion> kept;
    if (slabs.size() == 1) kept = loadVoxelRegions(volume, slabs);
    const auto eachSlab = [&](const auto& visit) {
        for (std::size_t i = 0; i < slabs.size(); ++i) {
            if (!kept.empty()) {
                std::visit(visit, kept[0].values);
                continue;
            }
            const std::vector<VoxelRegion> region = loadVoxelRegions(volume, {slabs[i]});
            std::visit(visit, region[0].values);
        }
    };
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    eachSlab([&](const auto& values) {
        for (const auto v : values) {
            lo = std::min(lo, static_cast<double>(v));
            hi = std::max(hi, static_cast<double>(v));
        }
    });
    std::vector<std::uint64_t> counts(static_cast<std::size_t>(bins), 0);
    const double width = hi > lo ? (hi - lo) / bins : 1.0;
    eachSlab([&](const auto& values) {
        for (const auto v : values) {
            const auto bin = static_cast<std::size_t>((static_cast<double>(v) - lo) / width);
            ++counts[std::min(bin, counts.size() - 1)];
        }
    });
    return {{"dims", header.dims},
            {"spacing", header.spacing},
            {"type", std::string(toString(header.type))},
            {"range", {lo, hi}},
            {"histogram", {{"bins", counts}, {"lo", lo}, {"hi", hi}}}};
}

}  // namespace ertvr::cli
