#include "ray_caster.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <type_traits>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

#include <hwy/highway.h>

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
namespace hn = hwy::HWY_NAMESPACE;

// Everything a kernel needs for one render() call.
struct KernelContext {
    const MacrocellGrid* grid;
    const TransferTable* table;
    const Camera* camera;
    const void* voxels;  // the brick's voxels, of the type the kernel is instantiated for
    // Sample positions are global voxel coordinates plus kPositionOffset (so that every read, the
    // gradient's neighbours included, has a positive coordinate and int() is floor()); VoxelAccess
    // finds a position's voxel in the brick.
    std::ptrdiff_t strideY, strideZ, originIndex;
    CellBox region;
    PixelRect rect;
    const float* transparencyIn;
    SubImage* out;
    std::array<double, 3> spacing;
    double dt, invDt;
    float epsilon;
    ShadingSpec shading;
    int shininessPower;  // shading.shininess when it is a whole number in [0, 1024], else -1
    // What is the same for every ray of the call, computed once rather than per pixel: the planes
    // of the whole volume's box and of the region (voxel coordinates, [axis][lo, hi]) and, for an
    // orthographic camera, the rays' direction in voxel coordinates and its inverse.
    double volumePlanes[3][2], regionPlanes[3][2];
    double inverseSpacing[3], inverseCellSize;
    float gradientScale[3];  // 1 / (2 spacing): a central difference per world unit
    bool orthographic;
    double direction[3], inverse[3];
};

constexpr double kPositionOffset = 8;

// A brick's voxels as the kernel reads them: sample positions are global voxel coordinates plus
// kPositionOffset, and the voxel at integer position (i, j, k) is at i + strideY j + strideZ k minus
// `origin` (the brick's origin and the offset folded into one index), so a read takes one
// subtraction. The ghost layer keeps every read in bounds. Copied into the per-sample loop, so that
// its four values stay in registers.
template <class V>
struct VoxelAccess {
    const V* data;
    std::ptrdiff_t strideY, strideZ, origin;
    const V* at(int i, int j, int k) const { return data + (i + strideY * j + strideZ * k - origin); }
};

// SIMD inside one sample (Google Highway, 4-lane vectors): the 8 voxels of a trilinear sample as
// two vectors of 4, interpolated along z, y and x in turn; a transfer-table node as one RGBA vector;
// the colour accumulated as one vector. Half the instructions of the scalar code, and no gathers,
// which on some cores (AMD Zen 2) cost more than the scalar loads they replace: a kernel that
// batches samples across SIMD lanes with gathers measured 1.4x slower there.
namespace simd {
namespace hn = hwy::HWY_NAMESPACE;
using D4 = hn::FixedTag<float, 4>;
using D2 = hn::FixedTag<float, 2>;
using V4 = hn::Vec<D4>;
using V2 = hn::Vec<D2>;

// [p[0], p[1], p[row], p[row + 1]] as floats: two pairs of neighbours along x.
template <class V>
HWY_INLINE V4 twoPairs(const V* p, std::size_t row) {
    const D4 d4;
    if constexpr (std::is_same_v<V, float>) {
        return hn::Combine(d4, hn::LoadU(D2(), p + row), hn::LoadU(D2(), p));
    } else {
        // The four values as one integer word (little-endian), widened to int32 lanes.
        using Pair = std::conditional_t<sizeof(V) == 1, std::uint16_t, std::uint32_t>;
        Pair first, second;
        std::memcpy(&first, p, sizeof first);
        std::memcpy(&second, p + row, sizeof second);
        using Word = std::conditional_t<sizeof(V) == 1, std::uint32_t, std::uint64_t>;
        const Word word = static_cast<Word>(first) | static_cast<Word>(second) << (8 * sizeof(Pair));
        const hn::FixedTag<V, 4> dv;
        const hn::FixedTag<Word, 1> dw;
        const hn::FixedTag<std::int32_t, 4> di;
        return hn::ConvertTo(d4, hn::PromoteTo(di, hn::BitCast(dv, hn::Set(dw, word))));
    }
}

// The value at (x, y, z), offset global voxel coordinates: the nearest voxel, or trilinear
// interpolation of the eight around it along z, y and x in turn. Voxels of type V convert to float
// exactly, so the sample does not depend on the type a brick stores.
template <class V, Interpolation kInterp>
HWY_INLINE float sample(const VoxelAccess<V>& voxels, float x, float y, float z) {
    if constexpr (kInterp == Interpolation::Nearest) {
        return static_cast<float>(*voxels.at(static_cast<int>(x + 0.5f), static_cast<int>(y + 0.5f), static_cast<int>(z + 0.5f)));
    } else {
        const int ix = static_cast<int>(x), iy = static_cast<int>(y), iz = static_cast<int>(z);
        const float fx = x - static_cast<float>(ix), fy = y - static_cast<float>(iy), fz = z - static_cast<float>(iz);
        const V* p = voxels.at(ix, iy, iz);
        const std::size_t row = static_cast<std::size_t>(voxels.strideY);
        const V4 front = twoPairs(p, row), back = twoPairs(p + voxels.strideZ, row);
        const V4 alongZ = hn::MulAdd(hn::Set(D4(), fz), back - front, front);  // [x0y0, x1y0, x0y1, x1y1]
        const V2 low = hn::LowerHalf(alongZ), high = hn::UpperHalf(D2(), alongZ);
        const V2 alongY = hn::MulAdd(hn::Set(D2(), fy), high - low, low);  // [x0, x1]
        const V2 alongX = hn::MulAdd(hn::Set(D2(), fx), hn::Reverse2(D2(), alongY) - alongY, alongY);
        return hn::GetLane(alongX);
    }
}

// The transfer table's premultiplied RGBA at `value`, as TransferTable::lookup() computes it
// (`rgba` and `mapping` are the table's).
HWY_INLINE V4 lookup(const float* rgba, const TransferTable::NodeMapping& mapping, float value) {
    const float x = mapping.position(value);
    const int i = static_cast<int>(x);
    const float f = x - static_cast<float>(i);
    const float* node = rgba + 4 * i;
    const V4 p = hn::LoadU(D4(), node), q = hn::LoadU(D4(), node + 4);
    return hn::MulAdd(hn::Set(D4(), f), q - p, p);
}

}  // namespace simd

// The ray in the grid's voxel coordinates, and the t of any grid plane along it. t stays in world
// units; every plane's t comes from this one formula, so two regions sharing a face agree exactly
// on where a ray crosses it.
struct GridRay {
    double o[3], d[3], inv[3];

    double tAt(double plane, int axis) const { return (plane - o[axis]) * inv[axis]; }
    double tAt(const MacrocellGrid& g, int axis, int c) const { return tAt(g.plane(axis, c), axis); }

    // Clips the ray to the box between `planes` ([axis][lo, hi], half-open); false when it misses.
    bool clip(const double (&planes)[3][2], double& tIn, double& tOut) const {
        tIn = 0.0;
        tOut = kInfinity;
        for (int a = 0; a < 3; ++a) {
            if (d[a] == 0.0) {
                if (o[a] < planes[a][0] || o[a] >= planes[a][1]) return false;
                continue;
            }
            const double tl = tAt(planes[a][0], a), th = tAt(planes[a][1], a);
            tIn = std::max(tIn, d[a] > 0 ? tl : th);
            tOut = std::min(tOut, d[a] > 0 ? th : tl);
        }
        return tIn < tOut;
    }
};

// One ray through the region: begin() sets it up, run() takes its samples, end() writes the pixel.
// (Marching the rays of 4x4-pixel tiles in turns of 16 samples, for the cache's sake, measured no
// faster than one ray after the other: the kernel is bound by each sample's chain of dependent
// operations, not by memory.)
//
// kSkipping: walk the macrocells and step (or leap) over empty ones. Without it the ray takes its
// samples over [ta, tb) in one run: the same samples (the per-cell ranges add up to the whole), no
// cell walk.
template <class V, bool kShaded, Interpolation kInterp, class Accum, bool kSkipping>
class RayMarch {
public:
    // False when the ray takes no sample in the region (nothing to write).
    bool begin(const KernelContext& c, int px, int py, float tInFront) {
        const Ray ray = c.camera->ray(px + 0.5, py + 0.5);
        for (int a = 0; a < 3; ++a) {
            r_.o[a] = ray.origin[a] * c.inverseSpacing[a];
            if (c.orthographic) {
                r_.d[a] = c.direction[a];
                r_.inv[a] = c.inverse[a];
            } else {
                r_.d[a] = ray.direction[a] * c.inverseSpacing[a];
                r_.inv[a] = r_.d[a] != 0.0 ? 1.0 / r_.d[a] : kInfinity;
            }
        }
        double tVolumeOut, ta;
        if (!r_.clip(c.regionPlanes, ta, tb_)) return false;
        if (!r_.clip(c.volumePlanes, t0_, tVolumeOut)) return false;
        ta = std::max(ta, t0_);
        if (ta >= tb_) return false;
        invDt_ = c.invDt;
        // Sample k sits at first + k * step (offset global coordinates), a function of k alone: the
        // same position, to the bit, whichever region or run of cells it is taken in, so a
        // decomposition into blocks samples exactly what the sequential renderer samples. (Float
        // arithmetic: k < 2^24 is exact as a float, and the position's error stays within a few ulp
        // of the coordinate.)
        for (int a = 0; a < 3; ++a) {
            first_[a] = static_cast<float>(r_.o[a] + kPositionOffset + t0_ * r_.d[a]);
            step_[a] = static_cast<float>(c.dt * r_.d[a]);
        }
        // Headlight: the light comes from the eye, so the half vector of Blinn-Phong is the light itself.
        light_[0] = static_cast<float>(-ray.direction.x);
        light_[1] = static_cast<float>(-ray.direction.y);
        light_[2] = static_cast<float>(-ray.direction.z);
        stopBelow_ = static_cast<Accum>(c.epsilon) / static_cast<Accum>(tInFront);
        if constexpr (kSkipping) {
            for (int a = 0; a < 3; ++a) stepDir_[a] = r_.d[a] > 0 ? 1 : r_.d[a] < 0 ? -1 : 0;
            locate(c, ta);
            tEnter_ = ta;
            kDone_ = sampleIndex(ta);
        } else {
            kRun_ = sampleIndex(ta);
            kRunEnd_ = sampleIndex(tb_);
            walkDone_ = true;
        }
        return true;
    }

    // Takes the ray's samples, run by run, until it terminates or leaves the region.
    void run(const KernelContext& c, RenderCounters& n) {
        do {
            march(c, kRun_, kRunEnd_);
            if (terminated_) return;
        } while (!walkDone_ && nextRun(c, n));
    }

    void end(float* outPixel, RenderCounters& n) {
        ++n.raysCast;
        n.samples += samples_;
        n.gradientEvaluations += gradients_;
        if (terminated_) ++n.raysTerminatedEarly;
        if constexpr (std::is_same_v<Accum, float>) {
            HWY_ALIGN float rgba[4];
            hn::Store(colour_, simd::D4(), rgba);
            cr_ = rgba[0];
            cg_ = rgba[1];
            cb_ = rgba[2];
        }
        outPixel[0] = static_cast<float>(cr_);
        outPixel[1] = static_cast<float>(cg_);
        outPixel[2] = static_cast<float>(cb_);
        outPixel[3] = static_cast<float>(T_);
    }

private:
    long long sampleIndex(double t) const { return static_cast<long long>(std::ceil((t - t0_) * invDt_)); }

    // The macrocell the ray is in at t, per axis: the last cell whose front plane it has passed,
    // and the t of the plane it leaves that cell by. The cell of the position at t is a guess
    // (rounding may put it one cell off); the loops then settle on the cell that definition gives,
    // comparing t exactly as the walk does.
    void locate(const KernelContext& c, double t) {
        const MacrocellGrid& g = *c.grid;
        for (int a = 0; a < 3; ++a) {
            const int lo = c.region.lo[a], hi = c.region.hi[a];
            const double guess = std::floor((r_.o[a] + t * r_.d[a] + 0.5) * c.inverseCellSize);
            int ci = guess < lo ? lo : guess > hi - 1 ? hi - 1 : static_cast<int>(guess);
            if (stepDir_[a] > 0) {
                while (ci + 1 < hi && r_.tAt(g, a, ci + 1) <= t) ++ci;
                while (ci > lo && r_.tAt(g, a, ci) > t) --ci;
                tNext_[a] = r_.tAt(g, a, ci + 1);
            } else if (stepDir_[a] < 0) {
                while (ci + 1 < hi && r_.tAt(g, a, ci + 1) > t) ++ci;
                while (ci > lo && r_.tAt(g, a, ci) <= t) --ci;
                tNext_[a] = r_.tAt(g, a, ci);
            } else {
                while (ci + 1 < hi && g.plane(a, ci + 1) <= r_.o[a]) ++ci;
                while (ci > lo && g.plane(a, ci) > r_.o[a]) --ci;
                tNext_[a] = kInfinity;
            }
            cell_[a] = ci;
        }
    }

    // Walks the cells to the next one with samples in non-empty space and makes its samples the
    // current run; false when the ray leaves the region first (its skipped samples counted).
    bool nextRun(const KernelContext& c, RenderCounters& n) {
        const MacrocellGrid& g = *c.grid;
        const std::uint8_t* reach = g.emptyReach();
        for (;;) {
            const int d = reach[g.cellIndex(cell_[0], cell_[1], cell_[2])];
            if (d >= 2) {
                // Every cell within d - 1 of this one is empty: leap to where the ray leaves that
                // cube (clipped to the region). Its exit is on a cell plane, at the t the walk would
                // reach it with, so what follows is what the walk would do.
                double tExit = tb_;
                for (int a = 0; a < 3; ++a) {
                    if (stepDir_[a] > 0) tExit = std::min(tExit, r_.tAt(g, a, std::min(cell_[a] + d, c.region.hi[a])));
                    else if (stepDir_[a] < 0) tExit = std::min(tExit, r_.tAt(g, a, std::max(cell_[a] - d + 1, c.region.lo[a])));
                }
                if (tExit >= tb_) return leave(n);
                locate(c, tExit);
                tEnter_ = tExit;
                continue;
            }
            const double tCellEnd = std::min({tNext_[0], tNext_[1], tNext_[2], tb_});
            bool found = false;
            if (d == 0) {
                const long long kBegin = sampleIndex(tEnter_), kEnd = sampleIndex(tCellEnd);
                if (kEnd > kBegin) {
                    n.samplesSkippedEmpty += static_cast<std::uint64_t>(kBegin - kDone_);
                    kRun_ = kBegin;
                    kRunEnd_ = kDone_ = kEnd;
                    found = true;
                }
            }
            if (tCellEnd >= tb_) {
                walkDone_ = true;
                return found || leave(n);
            }
            // Step into the next cell on every axis whose plane the ray crosses at tCellEnd.
            bool left = false;
            for (int a = 0; a < 3; ++a) {
                if (tNext_[a] != tCellEnd) continue;
                cell_[a] += stepDir_[a];
                if (cell_[a] < c.region.lo[a] || cell_[a] >= c.region.hi[a]) left = true;
                else tNext_[a] = r_.tAt(g, a, stepDir_[a] > 0 ? cell_[a] + 1 : cell_[a]);
            }
            tEnter_ = tCellEnd;
            if (left) {
                walkDone_ = true;
                return found || leave(n);
            }
            if (found) return true;
        }
    }

    // The ray leaves the region: the samples between the last run and the exit were skipped.
    bool leave(RenderCounters& n) {
        walkDone_ = true;
        n.samplesSkippedEmpty += static_cast<std::uint64_t>(std::max(sampleIndex(tb_) - kDone_, 0LL));
        return false;
    }

    // Samples kBegin..kEnd-1 of a run through non-empty space; sets terminated_ at the threshold.
    // With float accumulation the colour is one vector (lane 3 unused); with double, scalars.
    void march(const KernelContext& c, long long kBegin, long long kEnd) {
        simd::V4 colour = colour_;
        Accum T = T_;
        // Everything the loop reads but never changes, in locals the compiler can keep in registers
        // (reached through `c`, it reloaded them from memory every sample).
        const VoxelAccess<V> voxels{static_cast<const V*>(c.voxels), c.strideY, c.strideZ, c.originIndex};
        const TransferTable::NodeMapping mapping = c.table->mapping();
        const float* nodes = c.table->rgba();
        const float firstX = first_[0], firstY = first_[1], firstZ = first_[2];
        const float stepX = step_[0], stepY = step_[1], stepZ = step_[2];
        const Accum stopBelow = stopBelow_;
        const long long count = kEnd - kBegin;
        long long k = 0;
        for (; k < count; ++k) {
            const float fk = static_cast<float>(kBegin + k);
            const float x = firstX + fk * stepX, y = firstY + fk * stepY, z = firstZ + fk * stepZ;
            simd::V4 s = simd::lookup(nodes, mapping, simd::sample<V, kInterp>(voxels, x, y, z));
            const float alpha = hn::ExtractLane(s, 3);
            if constexpr (kShaded) {
                if (alpha > 0.0f) {
                    const float gx = (simd::sample<V, kInterp>(voxels, x + 1, y, z) - simd::sample<V, kInterp>(voxels, x - 1, y, z)) * c.gradientScale[0];
                    const float gy = (simd::sample<V, kInterp>(voxels, x, y + 1, z) - simd::sample<V, kInterp>(voxels, x, y - 1, z)) * c.gradientScale[1];
                    const float gz = (simd::sample<V, kInterp>(voxels, x, y, z + 1) - simd::sample<V, kInterp>(voxels, x, y, z - 1)) * c.gradientScale[2];
                    ++gradients_;
                    const float g2 = gx * gx + gy * gy + gz * gz;
                    // A flat neighbourhood has no normal: leave the sample unlit rather than dark.
                    if (g2 > 1e-20f) {
                        const float ndotl = std::abs(gx * light_[0] + gy * light_[1] + gz * light_[2]) / std::sqrt(g2);
                        const float shade = c.shading.ambient + c.shading.diffuse * ndotl;
                        // x^shininess: an integer exponent (the usual case) by repeated squaring,
                        // a few multiplies where std::pow is a call into libm.
                        const float power = c.shininessPower >= 0 ? __builtin_powi(ndotl, c.shininessPower)
                                                                  : std::pow(ndotl, c.shading.shininess);
                        const float highlight = c.shading.specular * power * alpha;
                        s = hn::MulAdd(s, hn::Set(simd::D4(), shade), hn::Set(simd::D4(), highlight));
                    }
                }
            }
            if constexpr (std::is_same_v<Accum, float>) {
                colour = hn::MulAdd(hn::Set(simd::D4(), T), s, colour);
            } else {
                HWY_ALIGN float rgba[4];
                hn::Store(s, simd::D4(), rgba);
                cr_ += T * static_cast<Accum>(rgba[0]);
                cg_ += T * static_cast<Accum>(rgba[1]);
                cb_ += T * static_cast<Accum>(rgba[2]);
            }
            T *= Accum(1) - static_cast<Accum>(alpha);
            if (T < stopBelow) {
                terminated_ = true;
                ++k;
                break;
            }
        }
        colour_ = colour;
        T_ = T;
        samples_ += static_cast<std::uint64_t>(k);
    }

    GridRay r_;
    double t0_ = 0, tb_ = 0, invDt_ = 1;
    float first_[3], step_[3], light_[3];
    Accum stopBelow_ = 0, cr_ = 0, cg_ = 0, cb_ = 0, T_ = 1;
    simd::V4 colour_ = hn::Zero(simd::D4());
    bool terminated_ = false, walkDone_ = false;
    std::uint64_t samples_ = 0, gradients_ = 0;
    long long kRun_ = 0, kRunEnd_ = 0;  // the current run of samples
    // The cell walk (kSkipping): the current cell, the t of each axis's next plane, where the ray
    // entered the cell, and the sample index up to which samples are rendered or counted skipped.
    int cell_[3] = {0, 0, 0}, stepDir_[3] = {0, 0, 0};
    double tNext_[3] = {0, 0, 0}, tEnter_ = 0;
    long long kDone_ = 0;
};

template <class V, bool kShaded, Interpolation kInterp, class Accum, bool kSkipping>
void renderRows(const KernelContext& c, std::atomic<int>& nextRow, RenderCounters& n) {
    for (int y = nextRow.fetch_add(1); y < c.rect.y1; y = nextRow.fetch_add(1)) {
        const std::size_t row = static_cast<std::size_t>(y - c.rect.y0) * c.rect.width();
        for (int x = c.rect.x0; x < c.rect.x1; ++x) {
            const std::size_t at = row + (x - c.rect.x0);
            const float tIn = c.transparencyIn ? c.transparencyIn[at] : 1.0f;
            if (tIn < c.epsilon) {
                ++n.pixelsSkippedOpaque;
                continue;
            }
            RayMarch<V, kShaded, kInterp, Accum, kSkipping> ray;
            if (!ray.begin(c, x, y, tIn)) continue;
            ray.run(c, n);
            ray.end(c.out->pixels.data() + 4 * at, n);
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

// The kernel for the scene's effects and the brick's voxel type, chosen once per render() call: one
// instantiation per combination, so the per-sample loop tests none of them.
template <class V, class Accum, bool kSkipping>
RowKernel selectKernel(bool shaded, Interpolation interp) {
    if (shaded)
        return interp == Interpolation::Nearest ? &renderRows<V, true, Interpolation::Nearest, Accum, kSkipping>
                                                : &renderRows<V, true, Interpolation::Trilinear, Accum, kSkipping>;
    return interp == Interpolation::Nearest ? &renderRows<V, false, Interpolation::Nearest, Accum, kSkipping>
                                            : &renderRows<V, false, Interpolation::Trilinear, Accum, kSkipping>;
}

template <class V>
RowKernel selectKernel(const RenderSpec& spec) {
    const bool shaded = spec.shading.enabled;
    if (spec.precision == Precision::Float64)
        return spec.emptySpaceSkipping ? selectKernel<V, double, true>(shaded, spec.interpolation)
                                       : selectKernel<V, double, false>(shaded, spec.interpolation);
    return spec.emptySpaceSkipping ? selectKernel<V, float, true>(shaded, spec.interpolation)
                                   : selectKernel<V, float, false>(shaded, spec.interpolation);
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
    c.voxels = withVoxelType(brick.type(), [&](auto tag) -> const void* {
        return brick.values<typename decltype(tag)::type>();
    });
    c.strideY = brick.dims()[0];
    c.strideZ = static_cast<std::ptrdiff_t>(brick.dims()[0]) * brick.dims()[1];
    const auto shift = [&](int a) { return static_cast<std::ptrdiff_t>(brick.origin()[a]) + static_cast<std::ptrdiff_t>(kPositionOffset); };
    c.originIndex = shift(0) + c.strideY * shift(1) + c.strideZ * shift(2);
    c.region = region;
    c.rect = rect;
    c.transparencyIn = transparencyIn;
    c.out = &out;
    c.spacing = spacing_;
    c.dt = dt_;
    c.invDt = 1.0 / dt_;
    c.epsilon = epsilon_;
    c.shading = spec_.shading;
    const float shininess = spec_.shading.shininess;
    c.shininessPower = shininess >= 0 && shininess <= 1024 && std::floor(shininess) == shininess ? static_cast<int>(shininess) : -1;
    const CellBox all = grid_.all();
    for (int a = 0; a < 3; ++a) {
        c.volumePlanes[a][0] = grid_.plane(a, all.lo[a]);
        c.volumePlanes[a][1] = grid_.plane(a, all.hi[a]);
        c.regionPlanes[a][0] = grid_.plane(a, region.lo[a]);
        c.regionPlanes[a][1] = grid_.plane(a, region.hi[a]);
    }
    for (int a = 0; a < 3; ++a) {
        c.inverseSpacing[a] = 1.0 / spacing_[a];
        c.gradientScale[a] = static_cast<float>(0.5 / spacing_[a]);
    }
    c.inverseCellSize = 1.0 / grid_.cellSize();
    c.orthographic = camera.projection() == Projection::Orthographic;
    const Vec3 forward = camera.forward();
    for (int a = 0; a < 3; ++a) {
        c.direction[a] = forward[a] * c.inverseSpacing[a];
        c.inverse[a] = c.direction[a] != 0.0 ? 1.0 / c.direction[a] : kInfinity;
    }

    const RowKernel kernel = withVoxelType(brick.type(), [&](auto tag) {
        return selectKernel<typename decltype(tag)::type>(spec_);
    });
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
