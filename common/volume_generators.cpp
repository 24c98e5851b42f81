#include "volume_generators.hpp"

#include "parallel_for.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace ertvr {
namespace {

// Physical position of voxel (i, j, k) relative to the centre of the box of voxel centres.
struct CentredFrame {
    std::array<double, 3> centre{}, spacing{};
    explicit CentredFrame(const GeneratorSpec& spec) : spacing(spec.spacing) {
        for (int a = 0; a < 3; ++a) centre[a] = (spec.dims[a] - 1) * spec.spacing[a] / 2.0;
    }
    std::array<double, 3> at(int i, int j, int k) const {
        return {i * spacing[0] - centre[0], j * spacing[1] - centre[1], k * spacing[2] - centre[2]};
    }
};

// The box spans the voxel centres plus half a voxel on every side.
std::array<double, 3> halfExtents(const GeneratorSpec& spec) {
    return {spec.dims[0] * spec.spacing[0] / 2.0, spec.dims[1] * spec.spacing[1] / 2.0,
            spec.dims[2] * spec.spacing[2] / 2.0};
}

// Generalised Laguerre polynomial L_k^alpha(x) by the three-term recurrence.
double laguerre(int k, double alpha, double x) {
    double prev = 1.0;
    if (k == 0) return prev;
    double cur = 1.0 + alpha - x;
    for (int q = 1; q < k; ++q) {
        const double next = ((2.0 * q + 1.0 + alpha - x) * cur - (q + alpha) * prev) / (q + 1.0);
        prev = cur;
        cur = next;
    }
    return cur;
}

// Associated Legendre function P_l^m(x), m >= 0, by the standard upward recurrence in l.
double legendre(int l, int m, double x) {
    double pmm = 1.0;
    const double root = std::sqrt(std::max(0.0, 1.0 - x * x));
    for (int q = 1; q <= m; ++q) pmm *= -(2.0 * q - 1.0) * root;
    if (l == m) return pmm;
    double pm1 = x * (2.0 * m + 1.0) * pmm;
    for (int q = m + 2; q <= l; ++q) {
        const double next = (x * (2.0 * q - 1.0) * pm1 - (q + m - 1.0) * pmm) / (q - m);
        pmm = pm1;
        pm1 = next;
    }
    return pm1;
}

// Evaluates field(i, j, k) at the global index of every voxel of `box`, in parallel over its slices.
template <class Field>
Volume sampleBox(const GeneratorSpec& spec, const VoxelBox& box, const Field& field) {
    Volume volume(box.dims(), spec.spacing);
    volume.sourceType = VoxelType::Float32;
    parallelFor(box.hi[2] - box.lo[2], [&](int z) {
        for (int y = 0; y < box.hi[1] - box.lo[1]; ++y) {
            float* row = &volume.at(0, y, z);
            for (int i = box.lo[0]; i < box.hi[0]; ++i) *row++ = field(i, box.lo[1] + y, box.lo[2] + z);
        }
    });
    return volume;
}

// |psi_nlm|^2 up to a constant factor (the result is rescaled to a maximum of 1, so the
// normalisation constants of R_nl and Y_lm would cancel anyway). |e^{im phi}| = 1, so the density
// does not depend on the azimuth and only |m| matters.
class HydrogenDensity {
public:
    explicit HydrogenDensity(const GeneratorSpec& spec) : n_(spec.n), l_(spec.l), m_(std::abs(spec.m)), frame_(spec) {
        const double extent = spec.extent > 0 ? spec.extent : 3.0 * n_ * n_;
        const auto half = halfExtents(spec);
        bohrPerUnit_ = extent / *std::max_element(half.begin(), half.end());
    }

    float operator()(int i, int j, int k) const {
        const auto p = frame_.at(i, j, k);
        const double x = p[0] * bohrPerUnit_, y = p[1] * bohrPerUnit_, z = p[2] * bohrPerUnit_;
        const double r = std::sqrt(x * x + y * y + z * z);
        const double cosTheta = r > 0 ? z / r : 1.0;
        const double rho = 2.0 * r / n_;
        const double radial = std::exp(-rho / 2.0) * std::pow(rho, l_) * laguerre(n_ - l_ - 1, 2.0 * l_ + 1.0, rho);
        const double angular = legendre(l_, m_, cosTheta);
        return static_cast<float>(radial * radial * angular * angular);
    }

private:
    int n_, l_, m_;
    CentredFrame frame_;
    double bohrPerUnit_ = 1.0;
};

// The largest density over the whole grid, evaluated voxel by voxel so no grid is ever stored: a
// region is normalised exactly as the whole volume would be. Remembered per grid for the life of
// the process: `ertvr simulate` runs hundreds of renderers in one process, each asking for it.
float gridPeak(const GeneratorSpec& spec, const HydrogenDensity& density) {
    using Key = std::tuple<std::array<int, 3>, std::array<double, 3>, int, int, int, double>;
    static std::mutex mutex;
    static std::map<Key, float> known;
    const Key key{spec.dims, spec.spacing, spec.n, spec.l, std::abs(spec.m), spec.extent};
    {
        const std::lock_guard lock(mutex);
        if (const auto found = known.find(key); found != known.end()) return found->second;
    }
    std::vector<float> slicePeak(static_cast<std::size_t>(spec.dims[2]));
    parallelFor(spec.dims[2], [&](int k) {
        float peak = -std::numeric_limits<float>::infinity();
        for (int j = 0; j < spec.dims[1]; ++j)
            for (int i = 0; i < spec.dims[0]; ++i) peak = std::max(peak, density(i, j, k));
        slicePeak[static_cast<std::size_t>(k)] = peak;
    });
    const float peak = *std::max_element(slicePeak.begin(), slicePeak.end());
    const std::lock_guard lock(mutex);
    known[key] = peak;
    return peak;
}

// Every region of the hydrogen density, normalised by the peak of the whole grid, which is
// evaluated once for all of them.
std::vector<Volume> hydrogenRegions(const GeneratorSpec& spec, const std::vector<VoxelBox>& boxes) {
    const HydrogenDensity density(spec);
    std::vector<Volume> volumes;
    for (const VoxelBox& box : boxes) volumes.push_back(sampleBox(spec, box, density));
    // A box of the whole grid holds every density already, which saves evaluating them twice.
    const bool wholeGrid = boxes.size() == 1 && boxes[0].lo == std::array<int, 3>{0, 0, 0} && boxes[0].hi == spec.dims;
    const float peak = wholeGrid ? *std::max_element(volumes[0].values.begin(), volumes[0].values.end())
                                 : gridPeak(spec, density);
    // Dividing by the largest value makes that voxel exactly 1.
    if (peak > 0)
        for (Volume& volume : volumes)
            for (float& v : volume.values) v /= peak;
    return volumes;
}

Volume slabRegion(const GeneratorSpec& spec, const VoxelBox& box) {
    const auto value = static_cast<float>(spec.value);
    const double centre = (spec.dims[spec.axis] - 1) / 2.0;  // in voxels
    return sampleBox(spec, box, [&](int i, int j, int k) {
        const std::array<int, 3> ijk{i, j, k};
        return spec.thickness <= 0 || std::abs(ijk[spec.axis] - centre) <= spec.thickness / 2.0 ? value : 0.0f;
    });
}

Volume sphereRegion(const GeneratorSpec& spec, const VoxelBox& box) {
    const auto half = halfExtents(spec);
    const double radius = spec.radius * *std::min_element(half.begin(), half.end());
    const auto value = static_cast<float>(spec.value);
    const CentredFrame frame(spec);
    return sampleBox(spec, box, [&](int i, int j, int k) {
        const auto p = frame.at(i, j, k);
        return p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= radius * radius ? value : 0.0f;
    });
}

// A lattice value in [0, 1) from the point and the seed (splitmix64 finaliser: cheap and well mixed).
double latticeValue(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
    std::uint64_t h = seed * 0x9E3779B97F4A7C15ull;
    for (const std::int64_t c : {x, y, z}) {
        h ^= static_cast<std::uint64_t>(c) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
        h ^= h >> 30;
        h *= 0xBF58476D1CE4E5B9ull;
        h ^= h >> 27;
        h *= 0x94D049BB133111EBull;
        h ^= h >> 31;
    }
    return static_cast<double>(h >> 11) * 0x1.0p-53;
}

double smoothstep(double t) { return t * t * (3.0 - 2.0 * t); }

// Value noise of one octave at a point given in lattice units.
double valueNoise(double x, double y, double z, std::uint64_t seed) {
    const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
    const double tx = smoothstep(x - fx), ty = smoothstep(y - fy), tz = smoothstep(z - fz);
    auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
    double plane[2];
    for (int dz = 0; dz < 2; ++dz) {
        const double c00 = latticeValue(ix, iy, iz + dz, seed), c10 = latticeValue(ix + 1, iy, iz + dz, seed);
        const double c01 = latticeValue(ix, iy + 1, iz + dz, seed), c11 = latticeValue(ix + 1, iy + 1, iz + dz, seed);
        plane[dz] = lerp(lerp(c00, c10, tx), lerp(c01, c11, tx), ty);
    }
    return lerp(plane[0], plane[1], tz);
}

Volume noiseRegion(const GeneratorSpec& spec, const VoxelBox& box) {
    constexpr int kOctaves = 4;
    const double feature = spec.feature > 0 ? spec.feature : 1.0;
    return sampleBox(spec, box, [&](int i, int j, int k) {
        double sum = 0, weight = 0, amplitude = 1, frequency = 1 / feature;
        for (int octave = 0; octave < kOctaves; ++octave) {
            // Each octave gets its own seed so the octaves do not line up.
            sum += amplitude * valueNoise(i * frequency, j * frequency, k * frequency, spec.seed + octave);
            weight += amplitude;
            amplitude *= 0.5;
            frequency *= 2;
        }
        return static_cast<float>(std::clamp(sum / weight, 0.0, 1.0));
    });
}

}  // namespace

Volume generateVolume(const GeneratorSpec& spec) { return generateVolumeRegion(spec, {{0, 0, 0}, spec.dims}); }

Volume generateVolumeRegion(const GeneratorSpec& spec, const VoxelBox& box) {
    return std::move(generateVolumeRegions(spec, {box}).front());
}

std::vector<Volume> generateVolumeRegions(const GeneratorSpec& spec, const std::vector<VoxelBox>& boxes) {
    for (const VoxelBox& box : boxes)
        if (const std::string problem = boxProblem(box, spec.dims); !problem.empty())
            throw std::invalid_argument("generator region " + toString(box) + ": " + problem);
    if (spec.kind == GeneratorKind::Hydrogen) return hydrogenRegions(spec, boxes);
    std::vector<Volume> volumes;
    for (const VoxelBox& box : boxes) {
        switch (spec.kind) {
            case GeneratorKind::Slab: volumes.push_back(slabRegion(spec, box)); break;
            case GeneratorKind::Sphere: volumes.push_back(sphereRegion(spec, box)); break;
            case GeneratorKind::Noise: volumes.push_back(noiseRegion(spec, box)); break;
            case GeneratorKind::Hydrogen: break;
        }
    }
    return volumes;
}

}  // namespace ertvr
