// What the launcher learns of one distributed frame, typed: the renderers' summed counters, every
// renderer's and compositor's finish message as it came, the recoveries and rejoins the frame went
// through, and SRCLB's next split planes. toJson writes it as the stats files carry it (the only
// place that names its keys); the commands read the fields.
#pragma once

#include "messages.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ertvr::launcher {

// A service lost during a frame (or its setup): its share went to the survivors, who were set up again.
struct Recovery {
    std::string lost;  // "renderer" or "compositor"
    int rank = 0;
    std::string endpoint;
    int moved = 0;      // blocks, tiles or (SRC) the box dealt to the others
    int survivors = 0;  // of its role
    std::vector<Recovery> alsoLost;  // lost meanwhile, while setting up the survivors
    std::uint64_t blocksLoaded = 0;  // read by the renderers of the new setup
    double setupMs = 0;
    std::optional<double> detectedAfterMs;  // from the start of the failed attempt (a frame's own recoveries)
};

// Services lost before that were back at a frame boundary and took their first share again.
struct Rejoin {
    struct Service {
        std::string role;  // "renderer" or "compositor"
        int rank = 0;      // in the first assignment
        std::string endpoint;
    };
    std::vector<Service> services;
    std::map<int, std::uint64_t> blocksLoaded;  // by renderer rank, for the new setup
    double setupMs = 0;
};

struct FrameReport {
    RenderCounters counters;  // summed over the renderers
    double wallMs = 0;        // from the frame start to the last tile, on the transport's clock
    std::vector<proto::RendererFinish> renderers;      // in the order they finished
    std::vector<proto::CompositorFinish> compositors;  // likewise
    std::optional<int> view;                           // the scene's view index, when it was one
    std::vector<Recovery> recoveries;
    double wallMsIncludingRecoveries = 0;  // with recoveries only
    std::optional<Rejoin> rejoined;
    std::optional<std::vector<int>> nextSplits;  // SRCLB: the planes balanced for the next frame

    std::uint64_t blocksCulled() const;
    // Global ERT: blocks whose transparency was all exact, or not; the longest wait for it.
    std::uint64_t blocksExact() const;
    std::uint64_t blocksStale() const;
    double idleMsMax() const;
    // The compositors' transparency replies measured, and how much too high the served T was on average.
    std::uint64_t transparencyRepliesMeasured() const;
    double stalenessMean() const;
    // The sum of every renderer's and every compositor's CPU time.
    double cpuMs() const;
};

// The frame as the stats files carry it: the counters, wall_ms, the derived sums, "renderers" and
// "compositors" (each finish message as proto::statsJson writes it), and "view", "rejoined", "recoveries", "next_splits" when there are any.
nlohmann::json toJson(const FrameReport& report);

}  // namespace ertvr::launcher
