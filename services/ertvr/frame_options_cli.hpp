// The frame options (proto::FrameOptions) on the command line: one registration for `ertvr render`,
// `ertvr serve` and the ertvr-lab harnesses, so every command spells, checks and defaults a knob
// alike and a new knob is one line here.
#pragma once

#include "strategy_names.hpp"

#include <CLI/CLI.hpp>

#include <string>

namespace ertvr::cli {

// Which of the frame options a command takes: the ERT mode, the schedule and the knobs (render,
// serve, simulate), or the knobs alone where the command sets the mode and schedule per pipeline
// itself (bench).
enum class FrameOptionSet { ModesAndKnobs, Knobs };

// Registers --ert and --schedule (ModesAndKnobs), --ready-wait and --prefetch on `cmd`, bound to
// `options`. --method is each command's own: render's also takes "sequential", serve's is fixed.
void addFrameOptions(CLI::App& cmd, proto::FrameOptions& options, FrameOptionSet set);

// An option that takes one of E's names (strategy_names.hpp) into `value`; CLI11 refuses other text.
template <class E>
CLI::Option* addNameOption(CLI::App& cmd, const std::string& name, E& value, const std::string& help) {
    return cmd
        .add_option_function<std::string>(
            name, [&value](const std::string& text) { value = proto::parseName<E>(text).value(); }, help)
        ->check(CLI::IsMember(proto::allNames<E>()));
}

}  // namespace ertvr::cli
