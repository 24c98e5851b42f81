// The names of ertvr-lab's subcommands, which `ertvr` hands on to ertvr-lab beside it.
#pragma once

#include <array>
#include <string_view>

namespace ertvr::cli {

inline constexpr std::array<std::string_view, 8> kLabCommands{"bench",    "bench-kernel", "bench-blocks", "bench-effects",
                                                               "accuracy", "soak",         "simulate",     "tune"};

}  // namespace ertvr::cli
