#include "frame_report.hpp"

#include "message_json.hpp"
#include "render_stats.hpp"

#include <algorithm>

namespace ertvr::launcher {

namespace {

template <class Total, class Finish, class Field>
Total sum(const std::vector<Finish>& finishes, Field Finish::*field) {
    Total total{};
    for (const Finish& f : finishes) total += f.*field;
    return total;
}

nlohmann::json recoveryJson(const Recovery& r) {
    nlohmann::json alsoLost = nlohmann::json::array();
    for (const Recovery& again : r.alsoLost) alsoLost.push_back(recoveryJson(again));
    nlohmann::json out{{"lost", r.lost},         {"rank", r.rank},           {"endpoint", r.endpoint},
                       {"moved", r.moved},       {"survivors", r.survivors}, {"also_lost", alsoLost},
                       {"blocks_loaded", r.blocksLoaded}, {"setup_ms", r.setupMs}};
    if (r.detectedAfterMs) out["detected_after_ms"] = *r.detectedAfterMs;
    return out;
}

nlohmann::json rejoinJson(const Rejoin& r) {
    nlohmann::json services = nlohmann::json::array(), loaded = nlohmann::json::object();
    for (const Rejoin::Service& s : r.services) services.push_back({{"role", s.role}, {"rank", s.rank}, {"endpoint", s.endpoint}});
    for (const auto& [rank, blocks] : r.blocksLoaded) loaded[std::to_string(rank)] = blocks;
    return {{"services", services}, {"blocks_loaded", loaded}, {"setup_ms", r.setupMs}};
}

}  // namespace

std::uint64_t FrameReport::blocksCulled() const { return sum<std::uint64_t>(renderers, &proto::RendererFinish::blocksCulled); }
std::uint64_t FrameReport::blocksExact() const { return sum<std::uint64_t>(renderers, &proto::RendererFinish::blocksExact); }
std::uint64_t FrameReport::blocksStale() const { return sum<std::uint64_t>(renderers, &proto::RendererFinish::blocksStale); }

double FrameReport::idleMsMax() const {
    double idle = 0;
    for (const proto::RendererFinish& f : renderers) idle = std::max(idle, f.idleMs);
    return idle;
}

std::uint64_t FrameReport::transparencyRepliesMeasured() const {
    return sum<std::uint64_t>(compositors, &proto::CompositorFinish::stalenessCount);
}

double FrameReport::stalenessMean() const {
    const std::uint64_t served = transparencyRepliesMeasured();
    if (served == 0) return 0.0;
    const double servedSum = sum<double>(compositors, &proto::CompositorFinish::stalenessServedSum);
    const double exactSum = sum<double>(compositors, &proto::CompositorFinish::stalenessExactSum);
    return (servedSum - exactSum) / static_cast<double>(served);
}

double FrameReport::cpuMs() const {
    return sum<double>(renderers, &proto::RendererFinish::cpuMs) + sum<double>(compositors, &proto::CompositorFinish::cpuMs);
}

nlohmann::json toJson(const FrameReport& report) {
    nlohmann::json stats = countersJson(report.counters);
    stats["wall_ms"] = report.wallMs;
    stats["blocks_culled"] = report.blocksCulled();
    stats["blocks_exact"] = report.blocksExact();
    stats["blocks_stale"] = report.blocksStale();
    stats["idle_ms_max"] = report.idleMsMax();
    stats["transparency_replies_measured"] = report.transparencyRepliesMeasured();
    stats["staleness_mean"] = report.stalenessMean();
    stats["renderers"] = nlohmann::json::array();
    for (const proto::RendererFinish& f : report.renderers) stats["renderers"].push_back(proto::statsJson(f));
    stats["compositors"] = nlohmann::json::array();
    for (const proto::CompositorFinish& d : report.compositors) stats["compositors"].push_back(proto::statsJson(d));
    if (report.nextSplits) stats["next_splits"] = *report.nextSplits;
    if (report.view) stats["view"] = *report.view;
    if (report.rejoined) stats["rejoined"] = rejoinJson(*report.rejoined);
    if (!report.recoveries.empty()) {
        stats["recoveries"] = nlohmann::json::array();
        for (const Recovery& r : report.recoveries) stats["recoveries"].push_back(recoveryJson(r));
        stats["wall_ms_including_recoveries"] = report.wallMsIncludingRecoveries;
    }
    return stats;
}

}  // namespace ertvr::launcher
