// The cyclic deal of blocks to renderers: complete, consistent, deterministic, and with the best
// spread the rule (i + a*j + b*k) mod r can give, checked against an independent count.
#include "block_assignment.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <map>
#include <set>
#include <stdexcept>
#include <vector>

using namespace ertvr;

namespace {

using Counts = std::array<int, 3>;

int blockId(const Counts& v, int i, int j, int k) { return i + v[0] * (j + v[1] * k); }

// Per family (x, y, z, i+j+k, i+j-k, i-j+k, -i+j+k), the worst plane's distinct owners over
// min(r, plane size), counted with sets.
std::vector<double> familySpread(const Counts& v, int r, const std::vector<int>& owners) {
    const int signs[7][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {1, 1, -1}, {1, -1, 1}, {-1, 1, 1}};
    std::vector<double> worst;
    for (const auto& s : signs) {
        std::map<int, std::pair<std::set<int>, int>> planes;
        for (int k = 0; k < v[2]; ++k)
            for (int j = 0; j < v[1]; ++j)
                for (int i = 0; i < v[0]; ++i) {
                    auto& plane = planes[s[0] * i + s[1] * j + s[2] * k];
                    plane.first.insert(owners[static_cast<std::size_t>(blockId(v, i, j, k))]);
                    ++plane.second;
                }
        double w = 1.0;
        for (const auto& [key, plane] : planes)
            w = std::min(w, static_cast<double>(plane.first.size()) / std::min(r, plane.second));
        worst.push_back(w);
    }
    return worst;
}

std::vector<int> linearDeal(const Counts& v, int r, int a, int b) {
    std::vector<int> owners(static_cast<std::size_t>(v[0] * v[1] * v[2]));
    for (int k = 0; k < v[2]; ++k)
        for (int j = 0; j < v[1]; ++j)
            for (int i = 0; i < v[0]; ++i) owners[static_cast<std::size_t>(blockId(v, i, j, k))] = (i + a * j + b * k) % r;
    return owners;
}

std::vector<Counts> grids() {
    std::vector<Counts> result;
    for (int n = 1; n <= 8; ++n) result.push_back({n, n, n});
    for (Counts c : {Counts{3, 5, 2}, Counts{8, 1, 1}, Counts{1, 1, 8}, Counts{2, 7, 4}, Counts{6, 4, 5}, Counts{1, 8, 3}})
        result.push_back(c);
    return result;
}

}  // namespace

TEST_CASE("every block goes to one renderer in range and blocksOf agrees and the deal is deterministic", "[decomposition]") {
    for (const Counts& v : grids())
        for (int r = 1; r <= 8; ++r) {
            INFO("grid " << v[0] << "x" << v[1] << "x" << v[2] << ", r = " << r);
            const int blocks = v[0] * v[1] * v[2];
            const BlockAssignment deal(v, r);
            REQUIRE(deal.renderers() == r);
            REQUIRE(deal.owners().size() == static_cast<std::size_t>(blocks));
            int problems = 0;
            std::size_t listed = 0;
            for (int id = 0; id < blocks; ++id) {
                const int o = deal.owner(id);
                problems += o < 0 || o >= r || o != deal.owners()[static_cast<std::size_t>(id)];
                const auto& mine = deal.blocksOf(o);
                problems += !std::binary_search(mine.begin(), mine.end(), id);
            }
            for (int q = 0; q < r; ++q) {
                const auto& mine = deal.blocksOf(q);
                listed += mine.size();
                problems += !std::is_sorted(mine.begin(), mine.end());
                for (int id : mine) problems += deal.owner(id) != q;
            }
            CHECK(problems == 0);
            CHECK(listed == static_cast<std::size_t>(blocks));
            CHECK(BlockAssignment(v, r).owners() == deal.owners());
            if (r == 1) CHECK(std::all_of(deal.owners().begin(), deal.owners().end(), [](int o) { return o == 0; }));
        }
}

TEST_CASE("the deal is linear in the block index mod r with the best spread that form allows", "[decomposition]") {
    for (const Counts& v : grids())
        for (int r = 1; r <= 8; ++r) {
            if (v[0] * v[1] * v[2] > 200) continue;  // the brute force below is cubic in the grid
            INFO("grid " << v[0] << "x" << v[1] << "x" << v[2] << ", r = " << r);
            const BlockAssignment deal(v, r);
            // Read a and b back from the blocks (0, 1, 0) and (0, 0, 1).
            const int a = v[1] > 1 ? deal.owner(blockId(v, 0, 1, 0)) : 0;
            const int b = v[2] > 1 ? deal.owner(blockId(v, 0, 0, 1)) : 0;
            CHECK(deal.owners() == linearDeal(v, r, a, b));

            const std::vector<double> mine = familySpread(v, r, deal.owners());
            const BlockAssignment::Spread reported = deal.spread();
            REQUIRE(reported.families.size() == 7);
            for (std::size_t f = 0; f < 7; ++f) CHECK(reported.families[f].second == Approx(mine[f]));
            CHECK(reported.worst == Approx(*std::min_element(mine.begin(), mine.end())));

            double bestWorst = 0, bestSum = 0;
            for (int aa = 0; aa < r; ++aa)
                for (int bb = 0; bb < r; ++bb) {
                    const std::vector<double> s = familySpread(v, r, linearDeal(v, r, aa, bb));
                    const double worst = *std::min_element(s.begin(), s.end());
                    double sum = 0;
                    for (double x : s) sum += x;
                    if (worst > bestWorst + 1e-12 || (std::abs(worst - bestWorst) <= 1e-12 && sum > bestSum)) {
                        bestWorst = worst;
                        bestSum = sum;
                    }
                }
            double sum = 0;
            for (double x : mine) sum += x;
            CHECK(reported.worst == Approx(bestWorst));
            CHECK(sum == Approx(bestSum));
        }
}

TEST_CASE("axis planes hold every renderer when each axis has at least r blocks", "[decomposition]") {
    for (const Counts& v : grids())
        for (int r = 1; r <= 8; ++r) {
            if (v[0] < r || v[1] < r || v[2] < r) continue;
            INFO("grid " << v[0] << "x" << v[1] << "x" << v[2] << ", r = " << r);
            const BlockAssignment::Spread s = BlockAssignment(v, r).spread();
            for (std::size_t f = 0; f < 3; ++f) CHECK(s.families[f].second == 1.0);
        }
}

TEST_CASE("4x4x4 with r = 4: plain round robin puts each x-plane on one renderer but the deal does not", "[decomposition]") {
    const Counts v{4, 4, 4};
    std::vector<int> roundRobin(64);
    for (int id = 0; id < 64; ++id) roundRobin[static_cast<std::size_t>(id)] = id % 4;
    CHECK(familySpread(v, 4, roundRobin)[0] == Approx(0.25));

    const BlockAssignment deal(v, 4);
    const BlockAssignment::Spread s = deal.spread();
    CHECK(s.families[0].first == "x");
    for (std::size_t f = 0; f < 3; ++f) CHECK(s.families[f].second == 1.0);
    CHECK(s.worst > 0.25);
    for (int q = 0; q < 4; ++q) CHECK(deal.blocksOf(q).size() == 16);
}

TEST_CASE("block counts per renderer are as even as possible when the row offsets are", "[decomposition]") {
    // Every row along x holds floor(vx/r) or ceil(vx/r) blocks of each renderer, the extra ones
    // starting at the row's offset a*j + b*k; when the offsets are spread evenly over the
    // renderers, so are the blocks.
    int evenCases = 0;
    for (int n = 1; n <= 8; ++n)
        for (int r = 1; r <= 8; ++r) {
            const Counts v{n, n, n};
            const BlockAssignment deal(v, r);
            std::vector<int> offsets(static_cast<std::size_t>(r), 0);
            for (int k = 0; k < n; ++k)
                for (int j = 0; j < n; ++j) ++offsets[static_cast<std::size_t>(deal.owner(blockId(v, 0, j, k)))];
            const bool evenOffsets = std::all_of(offsets.begin(), offsets.end(), [&](int c) { return c == offsets[0]; });
            if (!evenOffsets && n % r != 0) continue;
            ++evenCases;
            const int blocks = n * n * n;
            std::size_t fewest = deal.blocksOf(0).size(), most = fewest;
            for (int q = 0; q < r; ++q) {
                fewest = std::min(fewest, deal.blocksOf(q).size());
                most = std::max(most, deal.blocksOf(q).size());
            }
            INFO("grid " << n << "^3, r = " << r);
            CHECK(static_cast<int>(most - fewest) <= (blocks + r - 1) / r - blocks / r);
        }
    CHECK(evenCases >= 20);
}

TEST_CASE("more renderers than blocks leaves some without a block and says so", "[decomposition]") {
    const BlockAssignment deal({2, 1, 1}, 5);
    CHECK(deal.owner(0) != deal.owner(1));
    int idle = 0;
    for (int q = 0; q < 5; ++q) idle += deal.blocksOf(q).empty();
    CHECK(idle == 3);
    CHECK(deal.spread().worst == 1.0);
    const std::string text = deal.describe();
    CHECK_THAT(text, Catch::Contains("more renderers than blocks"));
    CHECK_THAT(text, Catch::Contains("3 renderers get no block"));
}

TEST_CASE("describe names r and the grid and the rule and the per-renderer counts and the spread", "[decomposition]") {
    const std::string text = BlockAssignment({4, 4, 4}, 3).describe();
    CHECK_THAT(text, Catch::Contains("64 blocks (4 x 4 x 4) to 3 renderers"));
    CHECK_THAT(text, Catch::Contains("mod 3"));
    CHECK_THAT(text, Catch::Contains("blocks per renderer:"));
    CHECK_THAT(text, Catch::Contains("i+j+k"));
    CHECK_THAT(text, Catch::Contains("worst"));
    CHECK(std::count(text.begin(), text.end(), '\n') >= 3);
}

TEST_CASE("no renderers or no blocks is an error", "[decomposition]") {
    CHECK_THROWS_AS(BlockAssignment({2, 2, 2}, 0), std::invalid_argument);
    CHECK_THROWS_AS(BlockAssignment({2, 2, 2}, -3), std::invalid_argument);
    CHECK_THROWS_AS(BlockAssignment({2, 0, 2}, 2), std::invalid_argument);
}
