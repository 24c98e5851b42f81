// Which renderer holds which block (paper 3.1, docs/design-notes.md §5): the blocks dealt cyclically so that
// every cross-section of the block grid, whatever the view direction, holds blocks of as many
// renderers as it can. Global ERT serialises work along a ray, so the parallelism left is the one
// across each plane perpendicular to the view.
//
// owner(i, j, k) = (i + a*j + b*k) mod r, with a and b in [0, r) found by exhaustive search for the
// best spread (worst family first, then the sum over families), then the most even block counts
// per renderer, remaining ties to the smallest (a, b) in lexicographic order. Plain
// round robin over the linear id is the case a = vx, b = vx*vy, which lines up badly when r divides
// vx. The search is deterministic, so every process that computes it gets the same deal.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace ertvr {

class BlockAssignment {
public:
    // Throws std::invalid_argument when renderers < 1 or a block count is < 1. More renderers than
    // blocks is allowed: some get none (describe() says so).
    BlockAssignment(std::array<int, 3> blockCounts, int renderers);

    int owner(int blockId) const { return owners_.at(static_cast<std::size_t>(blockId)); }
    const std::vector<int>& blocksOf(int renderer) const { return blocksOf_.at(static_cast<std::size_t>(renderer)); }
    int renderers() const { return renderers_; }
    const std::vector<int>& owners() const { return owners_; }  // owner per block id

    // For each family of planes (x, y, z = const and the diagonal families i+j+k, i+j-k, i-j+k,
    // -i+j+k = const), the worst plane's ratio of distinct renderers to min(r, blocks in the plane);
    // worst is the minimum over the families.
    struct Spread {
        std::vector<std::pair<std::string, double>> families;
        double worst = 1.0;
    };
    Spread spread() const;

    // Several lines for people: r, v, the rule, blocks per renderer (min/max), the spread.
    std::string describe() const;

private:
    std::array<int, 3> counts_;
    int renderers_;
    int a_ = 0, b_ = 0;
    std::vector<int> owners_;
    std::vector<std::vector<int>> blocksOf_;
};

}  // namespace ertvr
