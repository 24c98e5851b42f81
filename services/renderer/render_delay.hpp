// A test hook for the scheduling tests: ERTVR_TEST_DELAY_MS="RANK:MS" makes the renderer that gets
// rank RANK in its first setup sleep MS milliseconds before each block it renders (not those it culls), so one
// slow renderer is real and reproducible. Unset, it costs one comparison per block.
#pragma once

#include <chrono>
#include <cstdint>

namespace ertvr::service {

class RenderDelay {
public:
    // Reads ERTVR_TEST_DELAY_MS; throws std::invalid_argument naming the variable if it is malformed.
    RenderDelay();
    // Called on every setup: only the first one decides whether this renderer is the slow one.
    void onSetup(std::uint32_t rank);
    void beforeBlock() const;

private:
    bool configured_ = false, decided_ = false, armed_ = false;
    std::uint32_t rank_ = 0;
    std::chrono::milliseconds delay_{0};
};

}  // namespace ertvr::service
