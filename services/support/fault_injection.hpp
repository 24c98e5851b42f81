// A test hook for the fault tests: ERTVR_FAULT="ROLE:RANK:N" (ROLE renderer or compositor) makes the
// service that gets rank RANK in its first setup kill itself with SIGKILL at its N-th unit of work
// (a block rendered, a subimage composited), so a death mid-frame is real and reproducible. Unset,
// it costs one integer comparison per block or subimage.
#pragma once

#include "messages.hpp"

#include <cstdint>
#include <string>

namespace ertvr::service {

class FaultInjection {
public:
    // Reads ERTVR_FAULT; throws std::invalid_argument naming the variable if it is malformed.
    explicit FaultInjection(proto::Role role);
    // Called on every setup: only the first one decides whether this process is the one to kill.
    void onSetup(std::uint32_t rank);
    // One unit of work done: SIGKILL when it is the N-th.
    void countWork();

private:
    proto::Role role_;
    bool configured_ = false, decided_ = false, armed_ = false;
    std::uint32_t rank_ = 0;
    std::uint64_t after_ = 0, done_ = 0;
};

}  // namespace ertvr::service
