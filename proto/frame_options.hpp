// How the services render a frame: the parallel method, its ERT mode and schedule, and each
// strategy's knobs. Declared once and carried whole: by the launcher's Options, the Setup message
// (its fields in message_fields.hpp), the simulation's configuration and the command line
// (services/ertvr/frame_options_cli.hpp), so a new knob is a field here, its line on the command
// line, its wire field, and the code that uses it.
#pragma once

#include <cstdint>

namespace ertvr::proto {

// Which parallel method the services run: the paper's block-cyclic decomposition with compositors,
// or the baselines SRC (block-block decomposition, binary-swap compositing among the renderers) and
// SRCLB (SRC whose block boundaries move within a margin to balance the render times).
enum class Method : std::uint8_t { Cyclic = 0, Src = 1, Srclb = 2 };
enum class ErtMode : std::uint8_t { Global = 0, Local = 1, None = 2 };
// In which order a renderer renders its blocks with global ERT. Paper: list L (its blocks front to
// back), each block's transparency fetched at its turn and answered at once, exact or not. Ready:
// every block's transparency is requested at the frame's start, held by the compositors until it is
// exact, and the renderer renders the first block (in list L) whose transparency is all in; after
// readyWaitMs with none complete it fetches its front-most block's transparency as it stands.
enum class Schedule : std::uint8_t { Paper = 0, Ready = 1 };

// The defaults are the command line's. Ready is the default schedule: N / N_s <= 1.004 against up
// to 1.28 with paper, at the same frame time here (bench/results/2026-12-14/schedule.md).
struct FrameOptions {
    Method method = Method::Cyclic;
    ErtMode ert = ErtMode::Global;
    Schedule schedule = Schedule::Ready;
    std::uint32_t readyWaitMs = 20;  // Schedule::Ready: how long a renderer waits for exact transparency
    // Renderers ask for the next block's transparency before rendering the current one: the request
    // overlaps the rendering, at the price of transparency that misses the current block.
    bool prefetch = false;
};

}  // namespace ertvr::proto
