// Runs a function over an index range on one thread per core: the volume generators and resampling
// deal z slices this way.
#pragma once

#include <algorithm>
#include <thread>
#include <vector>

namespace ertvr {

// Calls fn(i) for every i in [0, count), indices dealt round-robin to the threads.
template <class Fn>
void parallelFor(int count, const Fn& fn) {
    const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, std::max(count, 1));
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(threads));
    for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
            for (int i = t; i < count; i += threads) fn(i);
        });
    for (auto& thread : pool) thread.join();
}

}  // namespace ertvr
