#include "ray_caster.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace ertvr {

void SubImage::reset(const PixelRect& r) {
    rect = r;
    pixels.resize(4 * static_cast<std::size_t>(std::max<long long>(r.area(), 0)));
    for (std::size_t i = 0; i < pixels.size(); i += 4) {
        pixels[i] = pixels[i + 1] = pixels[i + 2] = 0.0f;
        pixels[i + 3] = 1.0f;
    }
}

RenderCounters& RenderCounters::operator+=(const RenderCounters& o) {
    samples += o.samples;
    samplesSkippedEmpty += o.samplesSkippedEmpty;
    raysCast += o.raysCast;
    raysTerminatedEarly += o.raysTerminatedEarly;
    pixelsSkippedOpaque += o.pixelsSkippedOpaque;
    gradientEvaluations += o.gradientEvaluations;
    return *this;
}

RayCaster::RayCaster(const MacrocellGrid& grid, const TransferTable& table, const RenderSpec& spec,
                     std::array<double, 3> spacing)
    : grid_(grid), table_(table), spec_(spec), spacing_(spacing) {
    const double unit = std::min({spacing[0], spacing[1], spacing[2]});
    dt_ = spec.step * unit;
    epsilon_ = static_cast<float>(1.0 - spec.ertThreshold);
}

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Everything a kernel needs for one render() call.
struct KernelContext {
    const MacrocellGrid* grid;
    const TransferTable* table;
    const Camera* camera;
    const float* data;
    // Sample positions are global voxel coordinates plus kPositionOffset (so that every read, the
    // gradient's neighbours included, has a positive coordinate and int() is floor()); a position's
    // brick-local voxel is its integer part minus `shift` (the brick's origin plus the offset).
    std::array<int, 3> shift;
    std::size_t strideY, strideZ;
    CellBox region;
    PixelRect rect;
    const float* transparencyIn;
    SubImage* out;
    std::array<double, 3> spacing;
    double dt;
    float epsilon;
    ShadingSpec shading;
};

constexpr double kPositionOffset = 8;

// Sampling at offset global voxel coordinates (KernelContext::shift); the ghost layer keeps every
// read in bounds.
template <Interpolation kInterp>
inline float sampleAt(const KernelContext& c, float x, float y, float z) {
    if constexpr (kInterp == Interpolation::Nearest) {
        const std::size_t i = static_cast<std::size_t>(static_cast<int>(x + 0.5f) - c.shift[0]),
                          j = static_cast<std::size_t>(static_cast<int>(y + 0.5f) - c.shift[1]),
                          k = static_cast<std::size_t>(static_cast<int>(z + 0.5f) - c.shift[2]);
        return c.data[i + c.strideY * j + c.strideZ * k];
    } else {
        const int ix = static_cast<int>(x), iy = static_cast<int>(y), iz = static_cast<int>(z);
        const float fx = x - static_cast<float>(ix), fy = y - static_cast<float>(iy), fz = z - static_cast<float>(iz);
        const float* p = c.data + static_cast<std::size_t>(ix - c.shift[0]) + c.strideY * static_cast<std::size_t>(iy - c.shift[1]) +
                         c.strideZ * static_cast<std::size_t>(iz - c.shift[2]);
        const std::size_t sy = c.strideY, sz = c.strideZ;
        const float c00 = p[0] + fx * (p[1] - p[0]);
        const float c10 = p[sy] + fx * (p[sy + 1] - p[sy]);
        const float c01 = p[sz] + fx * (p[sz + 1] - p[sz]);
        const float c11 = p[sz + sy] + fx * (p[sz + sy + 1] - p[sz + sy]);
        const float c0 = c00 + fy * (c10 - c00);
        const float c1 = c01 + fy * (c11 - c01);
        return c0 + fz * (c1 - c0);
    }
}

// The ray in the grid's voxel coordinates, and the t of any grid plane along it. t stays in world
// units; every plane's t comes from this one formula, so two regions sharing a face agree exactly
// on where a ray crosses it.
struct GridRay {
    double o[3], d[3], inv[3];

    double tAt(const MacrocellGrid& g, int axis, int c) const { return (g.plane(axis, c) - o[axis]) * inv[axis]; }

    // Clips the ray to the cell box [lo, hi) on every axis; false when it misses.
    bool clip(const MacrocellGrid& g, const CellBox& box, double& tIn, double& tOut) const {
        tIn = 0.0;
        tOut = kInfinity;
        for (int a = 0; a < 3; ++a) {
            if (d[a] == 0.0) {
                if (o[a] < g.plane(a, box.lo[a]) || o[a] >= g.plane(a, box.hi[a])) return false;
                continue;
            }
            const double tl = tAt(g, a, box.lo[a]), th = tAt(g, a, box.hi[a]);
            tIn = std::max(tIn, d[a] > 0 ? tl : th);
            tOut = std::min(tOut, d[a] > 0 ? th : tl);
        }
        return tIn < tOut;
    }
};

// kSkipping: walk the macrocells and step over empty ones. Without it the ray takes its samples over
// [ta, tb) in one run: the same samples (the per-cell ranges add up to the whole), no cell walk.
template <bool kShaded, Interpolation kInterp, class Accum, bool kSkipping>
void castPixel(const KernelContext& c, int px, int py, float tInFront, float* outPixel, RenderCounters& n) {
    const MacrocellGrid& g = *c.grid;
    const Ray ray = c.camera->ray(px + 0.5, py + 0.5);
    GridRay r;
    for (int a = 0; a < 3; ++a) {
        r.o[a] = ray.origin[a] / c.spacing[a];
        r.d[a] = ray.direction[a] / c.spacing[a];
        r.inv[a] = r.d[a] != 0.0 ? 1.0 / r.d[a] : kInfinity;
    }
    double t0, tVolumeOut, ta, tb;
    if (!r.clip(g, g.all(), t0, tVolumeOut)) return;
    if (!r.clip(g, c.region, ta, tb)) return;
    ta = std::max(ta, t0);
    if (ta >= tb) return;
    ++n.raysCast;

    const auto sampleIndex = [&](double t) { return static_cast<long long>(std::ceil((t - t0) / c.dt)); };
    // Sample k sits at first + k * step (offset global coordinates), a function of k alone: the same
    // position, to the bit, whichever region or run of cells it is taken in, so a decomposition into
    // blocks samples exactly what the sequential renderer samples. (Float arithmetic: k < 2^24 is
    // exact as a float, and the position's error stays within a few ulp of the coordinate.)
    float first[3], step[3];
    for (int a = 0; a < 3; ++a) {
        first[a] = static_cast<float>(r.o[a] + kPositionOffset + t0 * r.d[a]);
        step[a] = static_cast<float>(c.dt * r.d[a]);
    }
    // Headlight: the light comes from the eye, so the half vector of Blinn-Phong is the light itself.
    const float lx = static_cast<float>(-ray.direction.x), ly = static_cast<float>(-ray.direction.y),
                lz = static_cast<float>(-ray.direction.z);
    const float gradScaleX = static_cast<float>(0.5 / c.spacing[0]), gradScaleY = static_cast<float>(0.5 / c.spacing[1]),
                gradScaleZ = static_cast<float>(0.5 / c.spacing[2]);

    const Accum stopBelow = static_cast<Accum>(c.epsilon) / static_cast<Accum>(tInFront);
    Accum cr = 0, cg = 0, cb = 0, T = 1;
    bool terminated = false;
    // Samples kBegin..kEnd-1 of a run through non-empty space; sets `terminated` at the threshold.
    const auto march = [&](long long kBegin, long long kEnd) {
        const long long count = kEnd - kBegin;
        long long k = 0;
        for (; k < count; ++k) {
            const float fk = static_cast<float>(kBegin + k);
            const float x = first[0] + fk * step[0], y = first[1] + fk * step[1], z = first[2] + fk * step[2];
            Rgba s = c.table->lookup(sampleAt<kInterp>(c, x, y, z));
            if constexpr (kShaded) {
                if (s.a > 0.0f) {
                    const float gx = (sampleAt<kInterp>(c, x + 1, y, z) - sampleAt<kInterp>(c, x - 1, y, z)) * gradScaleX;
                    const float gy = (sampleAt<kInterp>(c, x, y + 1, z) - sampleAt<kInterp>(c, x, y - 1, z)) * gradScaleY;
                    const float gz = (sampleAt<kInterp>(c, x, y, z + 1) - sampleAt<kInterp>(c, x, y, z - 1)) * gradScaleZ;
                    ++n.gradientEvaluations;
                    const float g2 = gx * gx + gy * gy + gz * gz;
                    // A flat neighbourhood has no normal: leave the sample unlit rather than dark.
                    float shade = 1.0f, highlight = 0.0f;
                    if (g2 > 1e-20f) {
                        const float ndotl = std::abs(gx * lx + gy * ly + gz * lz) / std::sqrt(g2);
                        shade = c.shading.ambient + c.shading.diffuse * ndotl;
                        highlight = c.shading.specular * std::pow(ndotl, c.shading.shininess) * s.a;
                    }
                    s.r = s.r * shade + highlight;
                    s.g = s.g * shade + highlight;
                    s.b = s.b * shade + highlight;
                }
            }
            cr += T * static_cast<Accum>(s.r);
            cg += T * static_cast<Accum>(s.g);
            cb += T * static_cast<Accum>(s.b);
            T *= Accum(1) - static_cast<Accum>(s.a);
            if (T < stopBelow) {
                terminated = true;
                ++k;
                break;
            }
        }
        n.samples += static_cast<std::uint64_t>(k);
    };
    if constexpr (!kSkipping) {
        march(sampleIndex(ta), sampleIndex(tb));
    } else {
        // The macrocell the ray is in at ta, per axis: the last cell whose front plane it has passed.
        int cell[3], stepDir[3];
        double tNext[3];
        for (int a = 0; a < 3; ++a) {
            if (r.d[a] > 0) {
                int ci = c.region.lo[a];
                while (ci + 1 < c.region.hi[a] && r.tAt(g, a, ci + 1) <= ta) ++ci;
                cell[a] = ci;
                stepDir[a] = 1;
                tNext[a] = r.tAt(g, a, ci + 1);
            } else if (r.d[a] < 0) {
                int ci = c.region.hi[a] - 1;
                while (ci - 1 >= c.region.lo[a] && r.tAt(g, a, ci) <= ta) --ci;
                cell[a] = ci;
                stepDir[a] = -1;
                tNext[a] = r.tAt(g, a, ci);
            } else {
                int ci = c.region.lo[a];
                while (ci + 1 < c.region.hi[a] && g.plane(a, ci + 1) <= r.o[a]) ++ci;
                cell[a] = ci;
                stepDir[a] = 0;
                tNext[a] = kInfinity;
            }
        }

        const std::uint8_t* empty = g.emptyFlags();
        long long kBegin = sampleIndex(ta);
        while (!terminated) {
            const double tCellEnd = std::min({tNext[0], tNext[1], tNext[2], tb});
            const long long kEnd = sampleIndex(tCellEnd);
            if (kEnd > kBegin) {
                if (empty[g.cellIndex(cell[0], cell[1], cell[2])]) n.samplesSkippedEmpty += static_cast<std::uint64_t>(kEnd - kBegin);
                else march(kBegin, kEnd);
            }
            if (terminated || tCellEnd >= tb) break;
            // Step into the next cell on every axis whose plane the ray crosses at tCellEnd.
            bool left = false;
            for (int a = 0; a < 3; ++a) {
                if (tNext[a] != tCellEnd) continue;
                cell[a] += stepDir[a];
                if (cell[a] < c.region.lo[a] || cell[a] >= c.region.hi[a]) left = true;
                else tNext[a] = r.tAt(g, a, stepDir[a] > 0 ? cell[a] + 1 : cell[a]);
            }
            if (left) break;
            kBegin = kEnd;
        }
    }
    if (terminated) ++n.raysTerminatedEarly;
    outPixel[0] = static_cast<float>(cr);
    outPixel[1] = static_cast<float>(cg);
    outPixel[2] = static_cast<float>(cb);
    outPixel[3] = static_cast<float>(T);
}

template <bool kShaded, Interpolation kInterp, class Accum, bool kSkipping>
void renderRows(const KernelContext& c, std::atomic<int>& nextRow, RenderCounters& n) {
    for (int y = nextRow.fetch_add(1); y < c.rect.y1; y = nextRow.fetch_add(1)) {
        for (int x = c.rect.x0; x < c.rect.x1; ++x) {
            const float tIn = c.transparencyIn
                                  ? c.transparencyIn[static_cast<std::size_t>(y - c.rect.y0) * c.rect.width() + (x - c.rect.x0)]
                                  : 1.0f;
            if (tIn < c.epsilon) {
                ++n.pixelsSkippedOpaque;
                continue;
            }
            castPixel<kShaded, kInterp, Accum, kSkipping>(c, x, y, tIn, c.out->at(x, y), n);
        }
    }
}

using RowKernel = void (*)(const KernelContext&, std::atomic<int>&, RenderCounters&);

// Denormal floats (a transparency decaying below 1e-38 when ERT is off) cost x86 cores about ten
// times a normal operation; they change nothing visible, so the kernel flushes them to zero (FTZ and
// DAZ) for as long as it runs, and restores the thread's previous mode afterwards.
class FlushDenormals {
public:
#if defined(__SSE2__)
    FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }
    ~FlushDenormals() { _mm_setcsr(saved_); }

private:
    unsigned saved_;
#endif
};

void runKernel(RowKernel kernel, const KernelContext& c, std::atomic<int>& nextRow, RenderCounters& n) {
    const FlushDenormals flush;
    kernel(c, nextRow, n);
}

template <class Accum, bool kSkipping>
RowKernel selectKernel(bool shaded, Interpolation interp) {
    if (shaded)
        return interp == Interpolation::Nearest ? &renderRows<true, Interpolation::Nearest, Accum, kSkipping>
                                                : &renderRows<true, Interpolation::Trilinear, Accum, kSkipping>;
    return interp == Interpolation::Nearest ? &renderRows<false, Interpolation::Nearest, Accum, kSkipping>
                                            : &renderRows<false, Interpolation::Trilinear, Accum, kSkipping>;
}

template <class Accum>
RowKernel selectKernel(bool shaded, Interpolation interp, bool skipping) {
    return skipping ? selectKernel<Accum, true>(shaded, interp) : selectKernel<Accum, false>(shaded, interp);
}

}  // namespace

RenderCounters RayCaster::render(const Brick& brick, const CellBox& region, const Camera& camera, const PixelRect& rect,
                                 const float* transparencyIn, SubImage& out, int threads) const {
    out.reset(rect);
    RenderCounters total;
    if (rect.isEmpty() || region.cellCount() <= 0) return total;

    KernelContext c{};
    c.grid = &grid_;
    c.table = &table_;
    c.camera = &camera;
    c.data = brick.data();
    for (int a = 0; a < 3; ++a) c.shift[a] = brick.origin()[a] + static_cast<int>(kPositionOffset);
    c.strideY = static_cast<std::size_t>(brick.dims()[0]);
    c.strideZ = static_cast<std::size_t>(brick.dims()[0]) * brick.dims()[1];
    c.region = region;
    c.rect = rect;
    c.transparencyIn = transparencyIn;
    c.out = &out;
    c.spacing = spacing_;
    c.dt = dt_;
    c.epsilon = epsilon_;
    c.shading = spec_.shading;

    const RowKernel kernel = spec_.precision == Precision::Float64
                                 ? selectKernel<double>(spec_.shading.enabled, spec_.interpolation, spec_.emptySpaceSkipping)
                                 : selectKernel<float>(spec_.shading.enabled, spec_.interpolation, spec_.emptySpaceSkipping);
    std::atomic<int> nextRow{rect.y0};
    threads = std::clamp(threads, 1, std::max(1, rect.height()));
    std::vector<RenderCounters> counters(static_cast<std::size_t>(threads));
    std::vector<std::thread> workers;
    for (int i = 1; i < threads; ++i)
        workers.emplace_back(runKernel, kernel, std::cref(c), std::ref(nextRow), std::ref(counters[i]));
    runKernel(kernel, c, nextRow, counters[0]);
    for (auto& w : workers) w.join();
    for (const auto& n : counters) total += n;
    return total;
}

}  // namespace ertvr
