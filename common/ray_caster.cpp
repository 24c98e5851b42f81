#include "ray_caster.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <tuple>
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
    CellBox region;  // the occupied cells of the region render() was given: where rays walk
    PixelRect rect;  // the pixels of `out`
    PixelRect cast;  // those of them whose rays can reach the region: the only ones walked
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
    double volumePlanes[3][2], regionPlanes[3][2], occupiedPlanes[3][2];
    double inverseSpacing[3], inverseCellSize;
    std::ptrdiff_t cellStride[3];  // from a cell's index to its neighbours' along each axis
    const double* planes[3];  // MacrocellGrid::planes(axis): a load, not a computation, in the cell walk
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

// SIMD across the samples of one ray (Google Highway): a packet of up to 8 consecutive samples
// (8 lanes with AVX2, 4 with SSE4) has its positions, voxel fetches, trilinear weights and
// transfer-table positions computed lane-parallel; the voxels come in lane by lane (gatherWords), one
// 32-bit word per pair of neighbours along x (two floats for float voxels). Only the compositing
// stays a scalar chain, sample by sample in order, so that the ray stops at exactly the sample the
// threshold is crossed at and counts exactly the samples it takes. Each lane's arithmetic depends on
// its sample index alone, never on where the packet starts, so a sample has the same bits whichever
// region or run takes it (docs/design-notes.md §1).
namespace simd {
namespace hn = hwy::HWY_NAMESPACE;
using D4 = hn::FixedTag<float, 4>;
using V4 = hn::Vec<D4>;
using DF = hn::CappedTag<float, 8>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
constexpr std::size_t kMaxLanes = 8;

// Each lane's 32-bit word at byte offset `offset` from base, read lane by lane with scalar loads
// rather than a hardware gather: AMD's Zen 2 microcodes VPGATHERDD, and Intel cores patched against
// Gather Data Sampling run it several times slower than before, while two scalar loads a cycle go
// through the load ports of any core. Measured on a Zen 2 EPYC beside the gathers, one thread:
// 10-14 % faster unshaded, 20 % shaded on the float hydrogen scene, 5-9 % on the int16 CT head.
template <class D, class T>
HWY_INLINE hn::Vec<D> gatherWords(D d, const T* base, VI offset) {
    HWY_ALIGN std::int32_t at[kMaxLanes];
    HWY_ALIGN T words[kMaxLanes];
    hn::Store(offset, DI(), at);
    const char* bytes = reinterpret_cast<const char*>(base);
    for (std::size_t i = 0; i < hn::Lanes(d); ++i) std::memcpy(&words[i], bytes + at[i], sizeof(T));
    return hn::Load(d, words);
}

// The values at byte offsets `offset` and at the next voxel along x, as floats. Voxels of type V
// convert to float exactly, so a sample does not depend on the type a brick stores.
template <class V>
HWY_INLINE void pairAt(const V* base, VI offset, VF& v0, VF& v1) {
    const DF df;
    const DI di;
    if constexpr (std::is_same_v<V, float>) {
        v0 = gatherWords(df, base, offset);
        v1 = gatherWords(df, base + 1, offset);
    } else {
        const VI word = gatherWords(di, reinterpret_cast<const std::int32_t*>(base), offset);  // little-endian
        if constexpr (std::is_same_v<V, std::uint8_t>) {
            v0 = hn::ConvertTo(df, hn::And(word, hn::Set(di, 0xFF)));
            v1 = hn::ConvertTo(df, hn::And(hn::ShiftRight<8>(word), hn::Set(di, 0xFF)));
        } else if constexpr (std::is_same_v<V, std::uint16_t>) {
            v0 = hn::ConvertTo(df, hn::And(word, hn::Set(di, 0xFFFF)));
            v1 = hn::ConvertTo(df, hn::And(hn::ShiftRight<16>(word), hn::Set(di, 0xFFFF)));
        } else {
            static_assert(std::is_same_v<V, std::int16_t>);
            v0 = hn::ConvertTo(df, hn::ShiftRight<16>(hn::ShiftLeft<16>(word)));
            v1 = hn::ConvertTo(df, hn::ShiftRight<16>(word));
        }
    }
}

// The value at byte offsets `offset` alone (one word a lane, where pairAt() reads two for floats).
template <class V>
HWY_INLINE VF valueAt(const V* base, VI offset) {
    if constexpr (std::is_same_v<V, float>) {
        return gatherWords(DF(), base, offset);
    } else {
        VF v0, v1;
        pairAt(base, offset, v0, v1);  // the second value costs one shift, and no read
        return v0;
    }
}

// Where a packet's lanes read: the voxel each lane's position (offset global voxel coordinates)
// falls in, as byte offsets from lane 0's voxel, so that they fit 32 bits in a brick of any size.
template <class V>
struct PacketVoxels {
    const V* base;
    VI offset, row, slice;  // each lane's voxel; one step along y and along z, in bytes
    VI ix, iy, iz;          // each lane's voxel, global coordinates plus kPositionOffset

    PacketVoxels(const VoxelAccess<V>& voxels, VF x, VF y, VF z) {
        const DI di;
        ix = hn::ConvertTo(di, x);
        iy = hn::ConvertTo(di, y);
        iz = hn::ConvertTo(di, z);
        const int ix0 = hn::GetLane(ix), iy0 = hn::GetLane(iy), iz0 = hn::GetLane(iz);
        base = voxels.at(ix0, iy0, iz0);
        row = hn::Set(di, static_cast<int>(voxels.strideY * static_cast<std::ptrdiff_t>(sizeof(V))));
        slice = hn::Set(di, static_cast<int>(voxels.strideZ * static_cast<std::ptrdiff_t>(sizeof(V))));
        offset = (ix - hn::Set(di, ix0)) * hn::Set(di, static_cast<int>(sizeof(V))) + (iy - hn::Set(di, iy0)) * row +
                 (iz - hn::Set(di, iz0)) * slice;
    }
    VI step() const { return hn::Set(DI(), static_cast<int>(sizeof(V))); }  // one voxel along x
};

// The nearest voxel to each lane's position; with shading, the central differences of the nearest
// voxels one voxel either side along each axis.
template <class V>
struct NearestPacket {
    const VoxelAccess<V>& voxels;
    VF x, y, z, value;

    static VF at(const VoxelAccess<V>& voxels, VF x, VF y, VF z) {
        const DF df;
        const PacketVoxels<V> voxel(voxels, x + hn::Set(df, 0.5f), y + hn::Set(df, 0.5f), z + hn::Set(df, 0.5f));
        return valueAt(voxel.base, voxel.offset);
    }
    NearestPacket(const VoxelAccess<V>& access, VF px, VF py, VF pz)
        : voxels(access), x(px), y(py), z(pz), value(at(access, px, py, pz)) {}

    void gradient(VF& gx, VF& gy, VF& gz) const {
        const VF one = hn::Set(DF(), 1.0f);
        gx = at(voxels, x + one, y, z) - at(voxels, x - one, y, z);
        gy = at(voxels, x, y + one, z) - at(voxels, x, y - one, z);
        gz = at(voxels, x, y, z + one) - at(voxels, x, y, z - one);
    }
};

// Trilinear interpolation at each lane's position, of the eight voxels around it along z, y and x
// in turn; with shading, the gradient from the same voxels and sixteen more.
template <class V>
struct TrilinearPacket {
    PacketVoxels<V> at;
    VF fx, fy, fz;
    VF a0, a1, b0, b1, c0, c1, d0, d1;  // pairs along x at (y, z), (y + 1, z), (y, z + 1), (y + 1, z + 1)
    VF z00, z10, z01, z11;              // along z at (x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)
    VF y0, y1;                          // along z and y at x and x + 1
    VF value;

    TrilinearPacket(const VoxelAccess<V>& voxels, VF x, VF y, VF z) : at(voxels, x, y, z) {
        const DF df;
        fx = x - hn::ConvertTo(df, at.ix);
        fy = y - hn::ConvertTo(df, at.iy);
        fz = z - hn::ConvertTo(df, at.iz);
        pairAt(at.base, at.offset, a0, a1);
        pairAt(at.base, at.offset + at.row, b0, b1);
        pairAt(at.base, at.offset + at.slice, c0, c1);
        pairAt(at.base, at.offset + at.slice + at.row, d0, d1);
        z00 = hn::MulAdd(fz, c0 - a0, a0);
        z10 = hn::MulAdd(fz, c1 - a1, a1);
        z01 = hn::MulAdd(fz, d0 - b0, b0);
        z11 = hn::MulAdd(fz, d1 - b1, b1);
        y0 = hn::MulAdd(fy, z01 - z00, z00);
        y1 = hn::MulAdd(fy, z11 - z10, z10);
        value = hn::MulAdd(fx, y1 - y0, y0);
    }

    // Central differences of the interpolated field one voxel either side along each axis, per unit
    // of the voxel grid: the samples one voxel away share this sample's weights, and all but the
    // outer layer of their voxels, so only the voxels one past the eight are read (ghost 2 holds
    // them), and the shared interpolations are not redone.
    void gradient(VF& gx, VF& gy, VF& gz) const {
        const VI x1 = at.step(), y1r = at.row, z1s = at.slice;
        // Along x: the columns at x - 1 and x + 2, interpolated along z and y like y0 and y1.
        const auto column = [&](VI o) {
            const VF v00 = valueAt(at.base, o), v10 = valueAt(at.base, o + y1r);
            const VF v01 = valueAt(at.base, o + z1s), v11 = valueAt(at.base, o + z1s + y1r);
            const VF lo = hn::MulAdd(fz, v01 - v00, v00), hi = hn::MulAdd(fz, v11 - v10, v10);
            return hn::MulAdd(fy, hi - lo, lo);
        };
        const VF before = column(at.offset - x1), after = column(at.offset + x1 + x1);
        gx = hn::MulAdd(fx, after - y1, y1) - hn::MulAdd(fx, y0 - before, before);
        // Along y: the rows at y - 1 and y + 2, interpolated along z and x.
        const auto rowAt = [&](VI o) {
            VF p, q, r, s;
            pairAt(at.base, o, p, q);
            pairAt(at.base, o + z1s, r, s);
            const VF lo = hn::MulAdd(fz, r - p, p), hi = hn::MulAdd(fz, s - q, q);
            return hn::MulAdd(fx, hi - lo, lo);
        };
        const VF rowThis = hn::MulAdd(fx, z10 - z00, z00), rowNext = hn::MulAdd(fx, z11 - z01, z01);
        const VF rowBefore = rowAt(at.offset - y1r), rowAfter = rowAt(at.offset + y1r + y1r);
        gy = hn::MulAdd(fy, rowAfter - rowNext, rowNext) - hn::MulAdd(fy, rowThis - rowBefore, rowBefore);
        // Along z: the slices at z - 1 and z + 2, interpolated along y and x.
        const auto sliceOf = [&](VF v0, VF v1, VF w0, VF w1) {  // pairs at y and y + 1
            const VF lo = hn::MulAdd(fy, w0 - v0, v0), hi = hn::MulAdd(fy, w1 - v1, v1);
            return hn::MulAdd(fx, hi - lo, lo);
        };
        const auto sliceAt = [&](VI o) {
            VF p, q, r, s;
            pairAt(at.base, o, p, q);
            pairAt(at.base, o + y1r, r, s);
            return sliceOf(p, q, r, s);
        };
        const VF sliceThis = sliceOf(a0, a1, b0, b1), sliceNext = sliceOf(c0, c1, d0, d1);
        const VF sliceBefore = sliceAt(at.offset - z1s), sliceAfter = sliceAt(at.offset + z1s + z1s);
        gz = hn::MulAdd(fz, sliceAfter - sliceNext, sliceNext) - hn::MulAdd(fz, sliceThis - sliceBefore, sliceBefore);
    }
};

// A packet's samples (and, with shading, their gradients) with the scene's interpolation.
template <class V, Interpolation kInterp>
using SamplePacket = std::conditional_t<kInterp == Interpolation::Nearest, NearestPacket<V>, TrilinearPacket<V>>;

// TransferTable::NodeMapping::position() for every lane.
HWY_INLINE VF nodePosition(const TransferTable::NodeMapping& mapping, VF value) {
    const DF df;
    const VF x = (value - hn::Set(df, mapping.offset)) * hn::Set(df, mapping.scale);
    return hn::Min(hn::Max(x, hn::Zero(df)), hn::Set(df, mapping.maxIndex));
}

// The transfer table's premultiplied RGBA at node position x (node i and the fraction f toward
// node i + 1), as TransferTable::lookup() computes it.
HWY_INLINE V4 lookup(const float* rgba, int i, float f) {
    const float* node = rgba + 4 * i;
    const V4 p = hn::LoadU(D4(), node), q = hn::LoadU(D4(), node + 4);
    return hn::MulAdd(hn::Set(D4(), f), q - p, p);
}

// x^power for a whole number power >= 0, by repeated squaring: a few multiplies where std::pow is a
// call into libm.
HWY_INLINE VF wholePower(VF x, int power) {
    VF result = hn::Set(DF(), 1.0f);
    for (; power > 0; power >>= 1) {
        if (power & 1) result = result * x;
        x = x * x;
    }
    return result;
}

}  // namespace simd

// The ray in the grid's voxel coordinates, and the t of any grid plane along it. t stays in world
// units; every plane's t comes from this one formula, so two regions sharing a face agree exactly
// on where a ray crosses it.
struct GridRay {
    double o[3], d[3], inv[3];

    double tAt(double plane, int axis) const { return (plane - o[axis]) * inv[axis]; }
    double tAt(const KernelContext& c, int axis, int cell) const { return tAt(c.planes[axis][cell], axis); }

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
    bool begin(const KernelContext& c, int px, int py, float tInFront, RenderCounters& n) {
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
        // Only the region's occupied cells are walked: the region's samples before and after them
        // fall in empty cells, and are counted so.
        double tOccupiedIn, tOccupiedOut;
        const bool crossesOccupied = r_.clip(c.occupiedPlanes, tOccupiedIn, tOccupiedOut);
        const double tc = crossesOccupied ? std::max(ta, tOccupiedIn) : tb_;
        const double td = crossesOccupied ? std::min(tb_, tOccupiedOut) : tb_;
        if (tc >= td) {
            n.samplesSkippedEmpty += static_cast<std::uint64_t>(sampleIndex(tb_) - sampleIndex(ta));
            return false;
        }
        n.samplesSkippedEmpty += static_cast<std::uint64_t>(sampleIndex(tc) - sampleIndex(ta) + sampleIndex(tb_) - sampleIndex(td));
        ta = tc;
        tb_ = td;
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
        for (int a = 0; a < 3; ++a) {
            const int lo = c.region.lo[a], hi = c.region.hi[a];
            const double guess = std::floor((r_.o[a] + t * r_.d[a] + 0.5) * c.inverseCellSize);
            int ci = guess < lo ? lo : guess > hi - 1 ? hi - 1 : static_cast<int>(guess);
            if (stepDir_[a] > 0) {
                while (ci + 1 < hi && r_.tAt(c, a, ci + 1) <= t) ++ci;
                while (ci > lo && r_.tAt(c, a, ci) > t) --ci;
                tNext_[a] = r_.tAt(c, a, ci + 1);
            } else if (stepDir_[a] < 0) {
                while (ci + 1 < hi && r_.tAt(c, a, ci + 1) > t) ++ci;
                while (ci > lo && r_.tAt(c, a, ci) <= t) --ci;
                tNext_[a] = r_.tAt(c, a, ci);
            } else {
                while (ci + 1 < hi && c.planes[a][ci + 1] <= r_.o[a]) ++ci;
                while (ci > lo && c.planes[a][ci] > r_.o[a]) --ci;
                tNext_[a] = kInfinity;
            }
            cell_[a] = ci;
        }
        cellIndex_ = static_cast<std::ptrdiff_t>(c.grid->cellIndex(cell_[0], cell_[1], cell_[2]));
    }

    // Walks the cells to the next one with samples in non-empty space and makes the samples of it
    // and of the non-empty cells right behind it the current run (one run, so that the packets of
    // march() stay full across cell faces); false when the ray leaves the region first (its skipped
    // samples counted). The walk stops at the first empty cell after the run, where the next call
    // resumes.
    bool nextRun(const KernelContext& c, RenderCounters& n) {
        const MacrocellGrid& g = *c.grid;
        const std::uint8_t* reach = g.emptyReach();
        bool found = false;
        for (;;) {
            const int d = reach[cellIndex_];
            if (d >= 1 && found) return true;
            if (d >= 2) {
                // Every cell within d - 1 of this one is empty: leap to where the ray leaves that
                // cube (clipped to the region). Its exit is on a cell plane, at the t the walk would
                // reach it with, so what follows is what the walk would do.
                const double tExit = cubeExit(c, d);
                if (tExit >= tb_) return leave(n);
                locate(c, tExit);
                tEnter_ = tExit;
                continue;
            }
            const double tCellEnd = std::min({tNext_[0], tNext_[1], tNext_[2], tb_});
            if (d == 0) {
                const long long kBegin = sampleIndex(tEnter_), kEnd = sampleIndex(tCellEnd);
                if (kEnd > kBegin) {
                    if (!found) {
                        n.samplesSkippedEmpty += static_cast<std::uint64_t>(kBegin - kDone_);
                        kRun_ = kBegin;
                        found = true;
                    }
                    kRunEnd_ = kDone_ = kEnd;  // a cell's first sample is the one after the previous cell's last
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
                cellIndex_ += stepDir_[a] * c.cellStride[a];
                if (cell_[a] < c.region.lo[a] || cell_[a] >= c.region.hi[a]) left = true;
                else tNext_[a] = r_.tAt(c, a, stepDir_[a] > 0 ? cell_[a] + 1 : cell_[a]);
            }
            tEnter_ = tCellEnd;
            if (left) {
                walkDone_ = true;
                return found || leave(n);
            }
        }
    }

    // Where the ray leaves the cube of cells within d - 1 of its cell, clipped to the region (tb_ at
    // most). The exit is on a cell plane, at the t the walk would reach it with.
    double cubeExit(const KernelContext& c, int d) const {
        double tExit = tb_;
        for (int a = 0; a < 3; ++a) {
            if (stepDir_[a] > 0) tExit = std::min(tExit, r_.tAt(c, a, std::min(cell_[a] + d, c.region.hi[a])));
            else if (stepDir_[a] < 0) tExit = std::min(tExit, r_.tAt(c, a, std::max(cell_[a] - d + 1, c.region.lo[a])));
        }
        return tExit;
    }

    // The ray leaves the region: the samples between the last run and the exit were skipped.
    bool leave(RenderCounters& n) {
        walkDone_ = true;
        n.samplesSkippedEmpty += static_cast<std::uint64_t>(std::max(sampleIndex(tb_) - kDone_, 0LL));
        return false;
    }

    // Samples kBegin..kEnd-1 of a run through non-empty space, a packet of consecutive samples at a
    // time; sets terminated_ at the threshold. With float accumulation the colour is one vector
    // (lane 3 unused); with double, scalars.
    void march(const KernelContext& c, long long kBegin, long long kEnd) {
        using namespace simd;
        const DF df;
        const std::size_t lanes = hn::Lanes(df);
        V4 colour = colour_;
        Accum T = T_;
        // Everything the loop reads but never changes, in locals the compiler can keep in registers
        // (reached through `c`, it reloaded them from memory every sample).
        const VoxelAccess<V> voxels{static_cast<const V*>(c.voxels), c.strideY, c.strideZ, c.originIndex};
        const TransferTable::NodeMapping mapping = c.table->mapping();
        const float* nodes = c.table->rgba();
        const VF firstX = hn::Set(df, first_[0]), firstY = hn::Set(df, first_[1]), firstZ = hn::Set(df, first_[2]);
        const VF stepX = hn::Set(df, step_[0]), stepY = hn::Set(df, step_[1]), stepZ = hn::Set(df, step_[2]);
        const VF lastSample = hn::Set(df, static_cast<float>(kEnd - 1));
        const Accum stopBelow = stopBelow_;
        HWY_ALIGN int nodeIndex[kMaxLanes];
        HWY_ALIGN float nodeFraction[kMaxLanes];
        // Shading: each lane's looked-up RGBA and alpha (zero past the run), shade and highlight.
        HWY_ALIGN float looked[4 * kMaxLanes], alphas[kMaxLanes] = {}, shade[kMaxLanes], highlight[kMaxLanes];
        long long k = kBegin;
        while (k < kEnd) {
            // Lanes past the run's last sample repeat it, so that every read stays in the brick;
            // they are never composited.
            const VF fk = hn::Min(hn::Iota(df, static_cast<float>(k)), lastSample);
            const VF x = hn::MulAdd(fk, stepX, firstX), y = hn::MulAdd(fk, stepY, firstY), z = hn::MulAdd(fk, stepZ, firstZ);
            const SamplePacket<V, kInterp> samples(voxels, x, y, z);
            const VF position = nodePosition(mapping, samples.value);
            const VI node = hn::ConvertTo(DI(), position);
            hn::Store(node, DI(), nodeIndex);
            hn::Store(position - hn::ConvertTo(df, node), df, nodeFraction);
            const std::size_t taken = static_cast<std::size_t>(std::min<long long>(kEnd - k, static_cast<long long>(lanes)));
            if constexpr (kShaded) {
                for (std::size_t i = 0; i < taken; ++i) {
                    const V4 s = lookup(nodes, nodeIndex[i], nodeFraction[i]);
                    hn::Store(s, D4(), looked + 4 * i);
                    alphas[i] = hn::ExtractLane(s, 3);
                }
                for (std::size_t i = taken; i < lanes; ++i) alphas[i] = 0.0f;
                shadePacket(c, samples, alphas, shade, highlight);
            }
            // One lane into colour and T, in sample order.
            const auto composite = [&](std::size_t i) {
                V4 s;
                float alpha;
                if constexpr (kShaded) {
                    s = hn::Load(D4(), looked + 4 * i);
                    alpha = alphas[i];
                    gradients_ += alpha > 0.0f;
                    s = hn::MulAdd(s, hn::Set(D4(), shade[i]), hn::Set(D4(), highlight[i] * alpha));
                } else {
                    s = lookup(nodes, nodeIndex[i], nodeFraction[i]);
                    alpha = hn::ExtractLane(s, 3);
                }
                if constexpr (std::is_same_v<Accum, float>) {
                    colour = hn::MulAdd(hn::Set(D4(), T), s, colour);
                } else {
                    HWY_ALIGN float rgba[4];
                    hn::Store(s, D4(), rgba);
                    cr_ += T * static_cast<Accum>(rgba[0]);
                    cg_ += T * static_cast<Accum>(rgba[1]);
                    cb_ += T * static_cast<Accum>(rgba[2]);
                }
                T *= Accum(1) - static_cast<Accum>(alpha);
            };
            // T never grows (every factor 1 - alpha is in [0, 1]), so it fell below the threshold
            // within the packet exactly when it is below it after the packet's last lane: the lanes
            // go unchecked, and only the packet where the ray terminates is composited again from
            // its start, checking each lane, to stop at the same sample with the same bits.
            const V4 colourBefore = colour;
            const Accum TBefore = T;
            const std::array<Accum, 3> rgbBefore{cr_, cg_, cb_};
            const std::uint64_t gradientsBefore = gradients_;
            std::size_t i = 0;
            for (; i < taken; ++i) composite(i);
            if (T < stopBelow) {
                colour = colourBefore;
                T = TBefore;
                if constexpr (!std::is_same_v<Accum, float>) std::tie(cr_, cg_, cb_) = std::tuple(rgbBefore[0], rgbBefore[1], rgbBefore[2]);
                if constexpr (kShaded) gradients_ = gradientsBefore;
                for (i = 0; i < taken;) {
                    composite(i++);
                    if (T < stopBelow) break;
                }
                terminated_ = true;
            }
            k += static_cast<long long>(i);
            if (terminated_) break;
        }
        colour_ = colour;
        T_ = T;
        samples_ += static_cast<std::uint64_t>(k - kBegin);
    }

    // Blinn-Phong with the headlight for a packet: each lane's colour becomes colour * shade +
    // highlight * alpha (shade 1 and highlight 0 where the sample is transparent or its neighbourhood
    // flat). The gradient, central differences one voxel either side, is evaluated only for a packet
    // with a sample of non-zero alpha.
    void shadePacket(const KernelContext& c, const simd::SamplePacket<V, kInterp>& samples, const float* alphas, float* shade,
                     float* highlight) const {
        using namespace simd;
        const DF df;
        const VF one = hn::Set(df, 1.0f);
        const auto opaque = hn::Gt(hn::Load(df, alphas), hn::Zero(df));
        if (hn::AllFalse(df, opaque)) {
            hn::Store(one, df, shade);
            hn::Store(hn::Zero(df), df, highlight);
            return;
        }
        VF gx, gy, gz;
        samples.gradient(gx, gy, gz);
        gx = gx * hn::Set(df, c.gradientScale[0]);
        gy = gy * hn::Set(df, c.gradientScale[1]);
        gz = gz * hn::Set(df, c.gradientScale[2]);
        const VF g2 = hn::MulAdd(gx, gx, hn::MulAdd(gy, gy, gz * gz));
        // Where g2 is too small to light, any finite divisor will do: the lane is left unlit.
        const VF ndotl = hn::Abs(hn::MulAdd(gx, hn::Set(df, light_[0]), hn::MulAdd(gy, hn::Set(df, light_[1]), gz * hn::Set(df, light_[2])))) /
                         hn::Sqrt(hn::Max(g2, hn::Set(df, 1e-30f)));
        VF power;
        if (c.shininessPower >= 0) {
            power = wholePower(ndotl, c.shininessPower);
        } else {
            HWY_ALIGN float lanes[kMaxLanes];
            hn::Store(ndotl, df, lanes);
            for (std::size_t i = 0; i < hn::Lanes(df); ++i) lanes[i] = std::pow(lanes[i], c.shading.shininess);
            power = hn::Load(df, lanes);
        }
        // A flat neighbourhood has no normal: leave the sample unlit rather than dark.
        const auto lit = hn::And(opaque, hn::Gt(g2, hn::Set(df, 1e-20f)));
        hn::Store(hn::IfThenElse(lit, hn::MulAdd(ndotl, hn::Set(df, c.shading.diffuse), hn::Set(df, c.shading.ambient)), one), df, shade);
        hn::Store(hn::IfThenElseZero(lit, hn::Set(df, c.shading.specular) * power), df, highlight);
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
    std::ptrdiff_t cellIndex_ = 0;  // cell_'s index in the grid
    double tNext_[3] = {0, 0, 0}, tEnter_ = 0;
    long long kDone_ = 0;
};

template <class V, bool kShaded, Interpolation kInterp, class Accum, bool kSkipping>
void renderRows(const KernelContext& c, std::atomic<int>& nextRow, RenderCounters& n) {
    for (int y = nextRow.fetch_add(1); y < c.cast.y1; y = nextRow.fetch_add(1)) {
        const std::size_t row = static_cast<std::size_t>(y - c.rect.y0) * c.rect.width();
        for (int x = c.cast.x0; x < c.cast.x1; ++x) {
            const std::size_t at = row + (x - c.rect.x0);
            const float tIn = c.transparencyIn ? c.transparencyIn[at] : 1.0f;
            if (tIn < c.epsilon) {
                ++n.pixelsSkippedOpaque;
                continue;
            }
            RayMarch<V, kShaded, kInterp, Accum, kSkipping> ray;
            if (!ray.begin(c, x, y, tIn, n)) continue;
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
    c.region = grid_.occupiedBox(region);
    c.rect = rect;
    // A pixel outside the region's footprint has a ray that misses the region: begin() would reject
    // it after the camera ray and a clip, counting nothing, so it is not visited at all (it keeps
    // the transparent pixel reset() wrote). In a sequential frame most of the image is such pixels.
    c.cast = intersect(rect, camera.footprint(grid_.worldBox(region, spacing_)));
    // The pixels left out still count as skipped when they were opaque already, as in the walk.
    if (transparencyIn) {
        for (int y = rect.y0; y < rect.y1; ++y)
            for (int x = rect.x0; x < rect.x1; ++x) {
                const std::size_t at = static_cast<std::size_t>(y - rect.y0) * rect.width() + (x - rect.x0);
                if (!c.cast.contains(x, y) && transparencyIn[at] < epsilon_) ++total.pixelsSkippedOpaque;
            }
    }
    if (c.cast.isEmpty()) return total;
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
        c.occupiedPlanes[a][0] = grid_.plane(a, c.region.lo[a]);
        c.occupiedPlanes[a][1] = grid_.plane(a, c.region.hi[a]);
    }
    for (int a = 0; a < 3; ++a) c.planes[a] = grid_.planes(a);
    c.cellStride[0] = 1;
    c.cellStride[1] = all.hi[0];
    c.cellStride[2] = static_cast<std::ptrdiff_t>(all.hi[0]) * all.hi[1];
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
    std::atomic<int> nextRow{c.cast.y0};
    threads = std::clamp(threads, 1, std::max(1, c.cast.height()));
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
