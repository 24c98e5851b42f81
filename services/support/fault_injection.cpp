#include "fault_injection.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace ertvr::service {

FaultInjection::FaultInjection(proto::Role role) : role_(role) {
    const char* text = std::getenv("ERTVR_FAULT");
    if (!text || !*text) return;
    char name[16] = {};
    unsigned rank = 0;
    unsigned long long after = 0;
    int used = 0;
    if (std::sscanf(text, "%15[a-z]:%u:%llu%n", name, &rank, &after, &used) != 3 || text[used] != '\0' || after == 0 ||
        (std::string(name) != "renderer" && std::string(name) != "compositor"))
        throw std::invalid_argument("ERTVR_FAULT: expected ROLE:RANK:N with ROLE renderer or compositor and N >= 1, got '" +
                                    std::string(text) + "'");
    configured_ = (std::string(name) == "renderer") == (role == proto::Role::Renderer);
    rank_ = rank;
    after_ = after;
}

void FaultInjection::onSetup(std::uint32_t rank) {
    if (!configured_ || decided_) return;
    decided_ = true;
    armed_ = rank == rank_;
}

void FaultInjection::countWork() {
    if (armed_ && ++done_ == after_) {
        std::fprintf(stderr, "ERTVR_FAULT: %s %u kills itself after %llu units of work\n",
                     role_ == proto::Role::Renderer ? "renderer" : "compositor", rank_,
                     static_cast<unsigned long long>(done_));
        std::fflush(stderr);
        std::raise(SIGKILL);
    }
}

}  // namespace ertvr::service
