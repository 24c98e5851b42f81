// What the renderers' setup_progress messages tell of a setup: how many of the blocks they load are
// bricks already, as a line at a bounded rate ("blocks ready k/v"), and how many each renderer has
// reported (the launcher ships a renderer more blocks only as it reports the earlier ones).
#pragma once

#include "messages.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ertvr::launcher {

class SetupProgress {
public:
    using Clock = std::chrono::steady_clock;
    SetupProgress(int renderers, Clock::time_point start, std::chrono::milliseconds every = std::chrono::seconds(1));

    // Renderer `renderer` (its index among the launcher's renderers) says how far it is.
    void take(std::size_t renderer, const proto::SetupProgress& progress);
    std::uint32_t ready(std::size_t renderer) const { return ready_[renderer]; }

    // "blocks ready k/v after S s" when `every` has passed since the last line (or the start), else
    // nothing: however many blocks there are, the log gets at most one line a period.
    std::optional<std::string> line(Clock::time_point now);
    // The same line at the setup's end, whenever the last one was.
    std::string summary(Clock::time_point now);
    // Every line given, as {ms since the start, ready, total}: how the blocks arrived.
    const nlohmann::json& shown() const { return shown_; }

private:
    std::string record(Clock::time_point now);

    Clock::time_point start_, last_;
    std::chrono::milliseconds every_;
    std::vector<std::uint32_t> ready_, total_;
    nlohmann::json shown_ = nlohmann::json::array();
};

}  // namespace ertvr::launcher
