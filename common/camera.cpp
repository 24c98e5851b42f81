#include "camera.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace ertvr {

Box volumeBox(std::array<int, 3> dims, std::array<double, 3> spacing) {
    Box box;
    for (int a = 0; a < 3; ++a) {
        box.lo[a] = -0.5 * spacing[a];
        box.hi[a] = (dims[a] - 0.5) * spacing[a];
    }
    return box;
}

namespace {

double radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

// The scene's up vector, unless it is (nearly) parallel to the view direction, as it is for an orbit
// view from straight above: then the world axis least aligned with the view direction.
Vec3 usableUp(Vec3 up, Vec3 forward) {
    up = normalize(up);
    if (length(cross(forward, up)) > 1e-6) return up;
    const double ax = std::abs(forward.x), ay = std::abs(forward.y), az = std::abs(forward.z);
    if (ax <= ay && ax <= az) return {1, 0, 0};
    if (ay <= az) return {0, 1, 0};
    return {0, 0, 1};
}

}  // namespace

Camera Camera::fromView(const CameraSpec& spec, const ViewSpec& view, const Box& volume, int width, int height) {
    const Vec3 centre = volume.center();
    const double halfDiagonal = 0.5 * volume.diagonal();
    const double tanHalfFov = std::tan(radians(spec.fovDeg) * 0.5);

    Camera camera;
    camera.projection_ = spec.projection;
    camera.width_ = width;
    camera.height_ = height;

    Vec3 eye, target;
    if (view.kind == ViewSpec::Kind::Orbit) {
        // Orthographic: just outside the bounding sphere. Perspective: the distance at which the
        // bounding sphere fits the field of view.
        const double fit = spec.projection == Projection::Perspective
                               ? halfDiagonal / std::sin(radians(spec.fovDeg) * 0.5)
                               : 2.0 * halfDiagonal;
        const double distance = view.distance.value_or(fit);
        const double az = radians(view.azimuthDeg), el = radians(view.elevationDeg);
        eye = centre + Vec3{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)} * distance;
        target = centre;
    } else {
        eye = view.eye;
        target = view.center;
    }
    const Vec3 toTarget = target - eye;
    if (!isFinite(eye) || !isFinite(toTarget) || length(toTarget) <= 0.0)
        throw SceneError("camera: the eye must differ from the point looked at, and both must be finite");

    camera.eye_ = eye;
    camera.forward_ = normalize(toTarget);
    const Vec3 up = usableUp(spec.up, camera.forward_);
    camera.right_ = normalize(cross(camera.forward_, up));
    camera.up_ = cross(camera.right_, camera.forward_);

    const double aspect = static_cast<double>(width) / height;
    camera.halfHeight_ = spec.projection == Projection::Orthographic ? spec.halfHeight.value_or(halfDiagonal)
                                                                     : tanHalfFov;
    camera.halfWidth_ = camera.halfHeight_ * aspect;
    return camera;
}

bool Camera::project(Vec3 point, double& px, double& py) const {
    const Vec3 d = point - eye_;
    const double depth = dot(d, forward_);
    double u = dot(d, right_), v = dot(d, up_);
    if (projection_ == Projection::Perspective) {
        if (depth <= 0.0) return false;
        u /= depth;
        v /= depth;
    }
    px = (u / halfWidth_ + 1.0) * 0.5 * width_;
    py = (1.0 - v / halfHeight_) * 0.5 * height_;
    return true;
}

PixelRect Camera::footprint(const Box& box) const {
    const PixelRect whole{0, 0, width_, height_};

    // Rays start on the eye plane (t >= 0) and every point of a ray beyond it lies in front of it:
    // a block entirely at or behind the plane takes no sample.
    std::array<Vec3, 8> corners;
    bool anyInFront = false, anyBehind = false;
    for (int c = 0; c < 8; ++c) {
        corners[c] = {(c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y, (c & 4) ? box.hi.z : box.lo.z};
        const double depth = dot(corners[c] - eye_, forward_);
        (depth > 0.0 ? anyInFront : anyBehind) = true;
    }
    if (!anyInFront) return {};
    // Under perspective a box reaching the eye plane projects without bound.
    if (anyBehind && projection_ == Projection::Perspective) return whole;

    // The projection is linear (orthographic) or a perspective map of a box wholly in front, so
    // the box's image lies in the hull of its corners' images.
    constexpr double kInf = std::numeric_limits<double>::infinity();
    double minX = kInf, minY = kInf, maxX = -kInf, maxY = -kInf;
    for (const Vec3& corner : corners) {
        double px = 0, py = 0;
        project(corner, px, py);
        minX = std::min(minX, px);
        maxX = std::max(maxX, px);
        minY = std::min(minY, py);
        maxY = std::max(maxY, py);
    }
    // Pixel x casts through x + 0.5; one pixel of margin each side absorbs rounding. Clamping in
    // double first keeps huge coordinates of near-plane corners from overflowing int.
    const auto clampTo = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
    const PixelRect r{clampTo(std::floor(minX) - 1.0, whole.x1), clampTo(std::floor(minY) - 1.0, whole.y1),
                      clampTo(std::ceil(maxX) + 1.0, whole.x1), clampTo(std::ceil(maxY) + 1.0, whole.y1)};
    return r.isEmpty() ? PixelRect{} : r;
}

}  // namespace ertvr
