// The transfer function: scalar value -> colour and opacity.
//
// TransferFunction evaluates the scene's piecewise-linear control points exactly (clamped outside the
// first and last point). TransferTable is what the per-sample loop reads: the function sampled at
// evenly spaced nodes, with opacity corrected for the sample step and colour premultiplied by it,
// linearly interpolated between nodes.
#pragma once

#include "scene.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace ertvr {

class TransferFunction {
public:
    explicit TransferFunction(const TransferFunctionSpec& spec);

    // Linear RGB and opacity per unit length (one voxel), not corrected, not premultiplied.
    std::array<float, 4> evaluate(double value) const;
    double domainMin() const { return points_.front().value; }
    double domainMax() const { return points_.back().value; }

private:
    std::vector<ControlPoint> points_;
};

// Opacity of a sample `step` units long given the opacity a0 of one unit: 1 - (1 - a0)^step,
// computed through log1p/expm1 so that tiny steps and opacities near 0 or 1 stay accurate; never NaN
// for a0 in [0, 1] and step > 0.
double correctOpacity(double a0, double step);

struct Rgba {
    float r, g, b, a;
};

class TransferTable {
public:
    static constexpr int kDefaultNodes = 4096;

    TransferTable(const TransferFunction& function, double step, int nodes = kDefaultNodes);

    // Where a value falls among the nodes, continuous: node i at i, clamped to [0, last node]. Written
    // so that a NaN lands on node 0 (both comparisons are false for NaN): no index can leave the
    // table, whatever the value. lookup(), the kernel's vectorised lookup and transparentOver() all
    // use it, so classification and sampling agree to the last bit. (A value type the kernel copies
    // into its loop, so that its three constants stay in registers.)
    struct NodeMapping {
        float offset = 0, scale = 0, maxIndex = 0;
        float position(float value) const {
            const float x = (value - offset) * scale;
            const float low = x > 0.0f ? x : 0.0f;
            return low < maxIndex ? low : maxIndex;
        }
    };
    const NodeMapping& mapping() const { return mapping_; }
    float nodePosition(float value) const { return mapping_.position(value); }

    // Premultiplied, opacity-corrected RGBA of one sample: the scalar form of the kernel's lookup.
    Rgba lookup(float value) const {
        const float x = nodePosition(value);
        const int i = static_cast<int>(x);
        const float f = x - static_cast<float>(i);
        const Rgba& p = entries_[i];
        const Rgba& q = entries_[i + 1];  // entries_ has one extra copy of the last node
        return {p.r + f * (q.r - p.r), p.g + f * (q.g - p.g), p.b + f * (q.b - p.b), p.a + f * (q.a - p.a)};
    }

    // Node i's premultiplied RGBA at rgba()[4i .. 4i+3], the extra copy of the last node after them:
    // what a vectorised lookup reads.
    const float* rgba() const { return &entries_.front().r; }

    // True when every sample with a value in [lo, hi] gets opacity 0 from lookup(): the nodes that
    // interpolation can reach from that range are all transparent. Used to classify macrocells.
    bool transparentOver(float lo, float hi) const;

    double step() const { return step_; }

private:
    std::vector<Rgba> entries_;
    std::vector<std::uint32_t> opaqueBefore_;  // opaqueBefore_[i] = nodes with opacity > 0 among [0, i)
    NodeMapping mapping_;
    double step_ = 1;
};

}  // namespace ertvr
