#include "transfer_function.hpp"

#include <algorithm>
#include <cmath>

namespace ertvr {

TransferFunction::TransferFunction(const TransferFunctionSpec& spec) : points_(spec.points) {}

std::array<float, 4> TransferFunction::evaluate(double value) const {
    if (value <= points_.front().value) return points_.front().rgba;
    if (value >= points_.back().value) return points_.back().rgba;
    const auto upper = std::upper_bound(points_.begin(), points_.end(), value,
                                        [](double v, const ControlPoint& p) { return v < p.value; });
    const ControlPoint& b = *upper;
    const ControlPoint& a = *(upper - 1);
    const double f = (value - a.value) / (b.value - a.value);
    std::array<float, 4> out{};
    for (int c = 0; c < 4; ++c) out[c] = static_cast<float>(a.rgba[c] + f * (b.rgba[c] - a.rgba[c]));
    return out;
}

double correctOpacity(double a0, double step) {
    if (a0 <= 0.0) return 0.0;
    if (a0 >= 1.0) return 1.0;
    return std::clamp(-std::expm1(step * std::log1p(-a0)), 0.0, 1.0);
}

TransferTable::TransferTable(const TransferFunction& function, double step, int nodes) : step_(step) {
    nodes = std::max(nodes, 2);
    const double lo = function.domainMin(), hi = function.domainMax();
    const double width = hi - lo;
    entries_.resize(static_cast<std::size_t>(nodes) + 1);
    for (int i = 0; i < nodes; ++i) {
        const double value = width > 0 ? lo + width * i / (nodes - 1) : lo;
        const auto rgba = function.evaluate(value);
        const float a = static_cast<float>(correctOpacity(rgba[3], step));
        entries_[i] = {rgba[0] * a, rgba[1] * a, rgba[2] * a, a};
    }
    entries_[nodes] = entries_[nodes - 1];
    mapping_.offset = static_cast<float>(lo);
    // A single control point (or a zero-width domain) is a constant function: every value maps to node 0.
    mapping_.scale = width > 0 ? static_cast<float>((nodes - 1) / width) : 0.0f;
    mapping_.maxIndex = static_cast<float>(nodes - 1);

    opaqueBefore_.assign(entries_.size() + 1, 0);
    for (std::size_t i = 0; i < entries_.size(); ++i)
        opaqueBefore_[i + 1] = opaqueBefore_[i] + (entries_[i].a > 0.0f ? 1u : 0u);
}

bool TransferTable::transparentOver(float lo, float hi) const {
    // lookup() at position x reads nodes floor(x) and floor(x)+1, the latter with weight x - floor(x):
    // values in [lo, hi] reach nodes floor(x(lo)) .. ceil(x(hi)) with non-zero weight.
    const int first = static_cast<int>(nodePosition(lo));
    const int last = static_cast<int>(std::ceil(nodePosition(hi)));
    return opaqueBefore_[last + 1] - opaqueBefore_[first] == 0;
}

}  // namespace ertvr
