// What the ray caster counts while it renders, apart from the caster itself: the wire protocol
// carries these counts in renderer_finish without depending on the kernel.
#pragma once

#include <cstdint>

namespace ertvr {

// Work counted while rendering (docs/design-notes.md §4).
struct RenderCounters {
    std::uint64_t samples = 0;               // N: samples interpolated and accumulated
    std::uint64_t samplesSkippedEmpty = 0;   // samples that fell in empty macrocells
    std::uint64_t raysCast = 0;              // rays that crossed the region's occupied cells
    std::uint64_t raysTerminatedEarly = 0;   // rays stopped by ERT inside the region
    std::uint64_t pixelsSkippedOpaque = 0;   // pixels not cast because T_in was already below epsilon
    std::uint64_t gradientEvaluations = 0;   // central-difference gradients (0 unless shading is on)

    RenderCounters& operator+=(const RenderCounters& o) {
        samples += o.samples;
        samplesSkippedEmpty += o.samplesSkippedEmpty;
        raysCast += o.raysCast;
        raysTerminatedEarly += o.raysTerminatedEarly;
        pixelsSkippedOpaque += o.pixelsSkippedOpaque;
        gradientEvaluations += o.gradientEvaluations;
        return *this;
    }
};

}  // namespace ertvr
