#include "setup_progress.hpp"

#include <cstdio>
#include <numeric>

namespace ertvr::launcher {

SetupProgress::SetupProgress(int renderers, Clock::time_point start, std::chrono::milliseconds every)
    : start_(start), last_(start), every_(every), ready_(static_cast<std::size_t>(renderers), 0),
      total_(static_cast<std::size_t>(renderers), 0) {}

void SetupProgress::take(std::size_t renderer, const proto::SetupProgress& progress) {
    ready_.at(renderer) = progress.blocksReady;
    total_.at(renderer) = progress.blocksTotal;
}

std::optional<std::string> SetupProgress::line(Clock::time_point now) {
    if (now - last_ < every_) return std::nullopt;
    return record(now);
}

std::string SetupProgress::summary(Clock::time_point now) { return record(now); }

std::string SetupProgress::record(Clock::time_point now) {
    last_ = now;
    const std::uint64_t ready = std::accumulate(ready_.begin(), ready_.end(), std::uint64_t{0});
    const std::uint64_t total = std::accumulate(total_.begin(), total_.end(), std::uint64_t{0});
    const double ms = std::chrono::duration<double, std::milli>(now - start_).count();
    shown_.push_back({{"ms", ms}, {"ready", ready}, {"total", total}});
    char text[96];
    std::snprintf(text, sizeof text, "blocks ready %llu/%llu after %.1f s", static_cast<unsigned long long>(ready),
                  static_cast<unsigned long long>(total), ms / 1000.0);
    return text;
}

}  // namespace ertvr::launcher
