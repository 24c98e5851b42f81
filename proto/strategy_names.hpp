// The one table of names per strategy enum (Method, ErtMode, Schedule): what the command line, the
// scene-override JSON of `ertvr serve`, the stats files and the logs call each value. Every parse and
// every printed name goes through here, so a new value is named in one place.
#pragma once

#include "messages.hpp"

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ertvr::proto {

template <class E>
struct StrategyNames;

template <>
struct StrategyNames<Method> {
    static constexpr std::array<std::pair<Method, std::string_view>, 3> table{
        {{Method::Cyclic, "cyclic"}, {Method::Src, "src"}, {Method::Srclb, "srclb"}}};
};

template <>
struct StrategyNames<ErtMode> {
    static constexpr std::array<std::pair<ErtMode, std::string_view>, 3> table{
        {{ErtMode::Global, "global"}, {ErtMode::Local, "local"}, {ErtMode::None, "none"}}};
};

template <>
struct StrategyNames<Schedule> {
    static constexpr std::array<std::pair<Schedule, std::string_view>, 2> table{
        {{Schedule::Paper, "paper"}, {Schedule::Ready, "ready"}}};
};

// The name of a value ("?" for a value outside the enum, which validated messages never carry).
template <class E>
constexpr std::string_view nameOf(E value) {
    for (const auto& [v, name] : StrategyNames<E>::table)
        if (v == value) return name;
    return "?";
}

// The value a name stands for; nullopt for any other text.
template <class E>
std::optional<E> parseName(std::string_view text) {
    for (const auto& [v, name] : StrategyNames<E>::table)
        if (name == text) return v;
    return std::nullopt;
}

// Every name, in the table's order: for CLI11's IsMember and for error messages.
template <class E>
std::vector<std::string> allNames() {
    std::vector<std::string> names;
    for (const auto& entry : StrategyNames<E>::table) names.emplace_back(entry.second);
    return names;
}

// The names as the error messages list them: "a", "b" or "c" (each quoted).
template <class E>
std::string quotedNames() {
    std::string text;
    const auto names = allNames<E>();
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i > 0) text += i + 1 == names.size() ? " or " : ", ";
        text += '"' + names[i] + '"';
    }
    return text;
}

}  // namespace ertvr::proto
