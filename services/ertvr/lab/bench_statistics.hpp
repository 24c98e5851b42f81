// What the measurement harnesses (bench-kernel, bench-blocks, bench-effects, accuracy) report of
// repeated timings.
#pragma once

#include <algorithm>
#include <vector>

namespace ertvr::cli {

// The median; of an even count, the mean of the middle two.
inline double median(std::vector<double> values) {
    std::sort(values.begin(), values.end());
    const std::size_t n = values.size();
    return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace ertvr::cli
