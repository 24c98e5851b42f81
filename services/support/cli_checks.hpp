// Option checks that say what is expected. CLI::PositiveNumber and CLI::Range print their range up to
// 1.8e308; these say "--renderers: expected an integer >= 1, got '0'".
#pragma once

#include <CLI/CLI.hpp>

#include <charconv>
#include <string>

namespace ertvr::service {

inline CLI::Validator integerAtLeast(int lo) {
    return CLI::Validator(
        [lo](std::string& text) {
            int value = 0;
            const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
            if (error != std::errc() || end != text.data() + text.size() || value < lo)
                return "expected an integer >= " + std::to_string(lo) + ", got '" + text + "'";
            return std::string();
        },
        "INT >= " + std::to_string(lo));
}

}  // namespace ertvr::service
