#include "block_assignment.hpp"

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <sstream>
#include <stdexcept>

namespace ertvr {

namespace {

// One family of parallel planes through the block grid: plane = si*i + sj*j + sk*k, shifted to
// start at 0.
struct Family {
    const char* name;
    int si, sj, sk;
};

constexpr Family kFamilies[] = {
    {"x", 1, 0, 0},     {"y", 0, 1, 0},     {"z", 0, 0, 1},      {"i+j+k", 1, 1, 1},
    {"i+j-k", 1, 1, -1}, {"i-j+k", 1, -1, 1}, {"-i+j+k", -1, 1, 1},
};
constexpr int kFamilyCount = static_cast<int>(std::size(kFamilies));

// The planes of every family, each with its blocks, smallest planes first: small planes are the
// hardest to fill, so a poor candidate deal is rejected after looking at a few blocks.
class SpreadMeter {
public:
    SpreadMeter(std::array<int, 3> counts, int renderers) : renderers_(renderers), seen_(static_cast<std::size_t>(renderers), 0) {
        for (int k = 0; k < counts[2]; ++k)
            for (int j = 0; j < counts[1]; ++j)
                for (int i = 0; i < counts[0]; ++i) index_.push_back({i, j, k});
        for (int f = 0; f < kFamilyCount; ++f) {
            const Family& fam = kFamilies[f];
            // The smallest value of si*i + sj*j + sk*k over the grid: each negative term at its maximum.
            const int shift = -(std::min(fam.si, 0) * (counts[0] - 1) + std::min(fam.sj, 0) * (counts[1] - 1) +
                                std::min(fam.sk, 0) * (counts[2] - 1));
            std::vector<Plane> planes;
            for (std::size_t id = 0; id < index_.size(); ++id) {
                const auto& [i, j, k] = index_[id];
                const auto p = static_cast<std::size_t>(fam.si * i + fam.sj * j + fam.sk * k + shift);
                if (p >= planes.size()) planes.resize(p + 1, Plane{f, {}});
                planes[p].blocks.push_back(static_cast<int>(id));
            }
            for (auto& plane : planes) planes_.push_back(std::move(plane));
        }
        std::stable_sort(planes_.begin(), planes_.end(),
                         [](const Plane& x, const Plane& y) { return x.blocks.size() < y.blocks.size(); });
    }

    const std::vector<std::array<int, 3>>& index() const { return index_; }

    // The worst plane's ratio per family with block b dealt to owner(b). Returns false, leaving
    // `worst` partial, as soon as some plane's ratio falls below `floor`.
    template <class Owner>
    bool measure(const Owner& owner, double floor, std::array<double, kFamilyCount>& worst) {
        worst.fill(1.0);
        for (const Plane& plane : planes_) {
            ++epoch_;
            int distinct = 0;
            for (int b : plane.blocks) {
                unsigned& mark = seen_[static_cast<std::size_t>(owner(b))];
                if (mark != epoch_) {
                    mark = epoch_;
                    ++distinct;
                }
            }
            const int possible = std::min(renderers_, static_cast<int>(plane.blocks.size()));
            const double ratio = static_cast<double>(distinct) / possible;
            if (ratio < floor) return false;
            worst[static_cast<std::size_t>(plane.family)] = std::min(worst[static_cast<std::size_t>(plane.family)], ratio);
        }
        return true;
    }

private:
    struct Plane {
        int family;
        std::vector<int> blocks;
    };
    int renderers_;
    unsigned epoch_ = 0;
    std::vector<std::array<int, 3>> index_;
    std::vector<Plane> planes_;
    std::vector<unsigned> seen_;  // per renderer: the epoch of the last plane that saw it
};

int ownerOf(const std::array<int, 3>& index, int r, int a, int b) {
    return static_cast<int>((index[0] + static_cast<long long>(a) * index[1] + static_cast<long long>(b) * index[2]) % r);
}

// max - min of the blocks per renderer.
int imbalanceOf(const std::vector<int>& owners, int r, std::vector<int>& load) {
    load.assign(static_cast<std::size_t>(r), 0);
    for (int o : owners) ++load[static_cast<std::size_t>(o)];
    const auto [lo, hi] = std::minmax_element(load.begin(), load.end());
    return *hi - *lo;
}

std::string fixed2(double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.2f", x);
    return buffer;
}

}  // namespace

BlockAssignment::BlockAssignment(std::array<int, 3> blockCounts, int renderers)
    : counts_(blockCounts), renderers_(renderers) {
    if (renderers < 1)
        throw std::invalid_argument("block assignment: " + std::to_string(renderers) + " renderers; need at least 1");
    for (int a = 0; a < 3; ++a)
        if (blockCounts[a] < 1)
            throw std::invalid_argument("block assignment: " + std::to_string(blockCounts[a]) +
                                        " blocks along an axis; need at least 1");

    SpreadMeter meter(counts_, renderers_);
    const auto& index = meter.index();
    std::vector<int> candidate(index.size()), load;
    std::array<double, kFamilyCount> worstPerFamily{};
    double bestWorst = -1.0, bestSum = -1.0;
    int bestImbalance = 0;
    for (int a = 0; a < renderers_; ++a)
        for (int b = 0; b < renderers_; ++b) {
            const auto owner = [&](int id) { return ownerOf(index[static_cast<std::size_t>(id)], renderers_, a, b); };
            // A candidate with any plane below the best worst so far cannot win.
            if (!meter.measure(owner, bestWorst, worstPerFamily)) continue;
            const double worst = *std::min_element(worstPerFamily.begin(), worstPerFamily.end());
            double sum = 0.0;
            for (double w : worstPerFamily) sum += w;
            for (std::size_t id = 0; id < index.size(); ++id) candidate[id] = owner(static_cast<int>(id));
            // Among equal spreads, the deal that gives the renderers the most even block counts.
            const int imbalance = imbalanceOf(candidate, renderers_, load);
            if (worst > bestWorst ||
                (worst == bestWorst && (sum > bestSum || (sum == bestSum && imbalance < bestImbalance)))) {
                bestWorst = worst;
                bestSum = sum;
                bestImbalance = imbalance;
                a_ = a;
                b_ = b;
            }
        }

    owners_.resize(index.size());
    blocksOf_.assign(static_cast<std::size_t>(renderers_), {});
    for (std::size_t id = 0; id < index.size(); ++id) {
        owners_[id] = ownerOf(index[id], renderers_, a_, b_);
        blocksOf_[static_cast<std::size_t>(owners_[id])].push_back(static_cast<int>(id));
    }
}

BlockAssignment::Spread BlockAssignment::spread() const {
    SpreadMeter meter(counts_, renderers_);
    std::array<double, kFamilyCount> worst{};
    meter.measure([this](int id) { return owners_[static_cast<std::size_t>(id)]; }, 0.0, worst);
    Spread s;
    for (int f = 0; f < kFamilyCount; ++f) {
        s.families.emplace_back(kFamilies[f].name, worst[static_cast<std::size_t>(f)]);
        s.worst = std::min(s.worst, worst[static_cast<std::size_t>(f)]);
    }
    return s;
}

std::string BlockAssignment::describe() const {
    const int v = static_cast<int>(owners_.size());
    std::size_t fewest = owners_.size(), most = 0;
    int idle = 0;
    for (const auto& list : blocksOf_) {
        fewest = std::min(fewest, list.size());
        most = std::max(most, list.size());
        idle += list.empty() ? 1 : 0;
    }
    std::ostringstream out;
    out << "block assignment: " << v << " blocks (" << counts_[0] << " x " << counts_[1] << " x " << counts_[2]
        << ") to " << renderers_ << (renderers_ == 1 ? " renderer" : " renderers") << ", owner(i, j, k) = (i + "
        << a_ << "*j + " << b_ << "*k) mod " << renderers_ << "\n";
    out << "blocks per renderer: " << fewest << " .. " << most << "\n";
    if (idle > 0)
        out << "note: " << (renderers_ > v ? "more renderers than blocks; " : "") << idle
            << (idle == 1 ? " renderer gets" : " renderers get") << " no block\n";
    const Spread s = spread();
    out << "spread (worst plane's distinct renderers / min(r, blocks in it)):";
    for (const auto& [name, value] : s.families) out << " " << name << " " << fixed2(value);
    out << "; worst " << fixed2(s.worst) << "\n";
    return out.str();
}

}  // namespace ertvr
