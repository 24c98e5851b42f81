#include "render_delay.hpp"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace ertvr::service {

RenderDelay::RenderDelay() {
    const char* text = std::getenv("ERTVR_TEST_DELAY_MS");
    if (!text || !*text) return;
    unsigned rank = 0;
    unsigned long long ms = 0;
    int used = 0;
    if (std::sscanf(text, "%u:%llu%n", &rank, &ms, &used) != 2 || text[used] != '\0')
        throw std::invalid_argument("ERTVR_TEST_DELAY_MS: expected RANK:MS (two integers), got '" + std::string(text) + "'");
    configured_ = true;
    rank_ = rank;
    delay_ = std::chrono::milliseconds(ms);
}

void RenderDelay::onSetup(std::uint32_t rank) {
    if (!configured_ || decided_) return;
    decided_ = true;
    armed_ = rank == rank_;
}

void RenderDelay::beforeBlock() const {
    if (armed_) std::this_thread::sleep_for(delay_);
}

}  // namespace ertvr::service
