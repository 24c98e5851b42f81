// A pinhole (perspective) or orthographic camera that turns a pixel into a world-space ray.
//
// Pixel (x, y) has x to the right and y down (row 0 is the top of the image); its centre is at
// (x + 0.5, y + 0.5). Rays start on the eye plane (t >= 0): a camera inside the volume sees only
// what lies in front of it.
#pragma once

#include "pixel_rect.hpp"
#include "scene.hpp"
#include "vec3.hpp"

#include <array>

namespace ertvr {

// An axis-aligned box in world units.
struct Box {
    Vec3 lo, hi;
    Vec3 center() const { return (lo + hi) * 0.5; }
    double diagonal() const { return length(hi - lo); }
};

// The world box of a volume: voxel centres at i*spacing, the box spanning them +- half a voxel.
Box volumeBox(std::array<int, 3> dims, std::array<double, 3> spacing);

struct Ray {
    Vec3 origin;
    Vec3 direction;  // unit length
};

class Camera {
public:
    // Builds the camera of one view. Throws SceneError when the view is degenerate (eye at the centre
    // for look-at, non-finite values).
    static Camera fromView(const CameraSpec& spec, const ViewSpec& view, const Box& volume, int width, int height);

    Ray ray(double px, double py) const {
        const double u = (2.0 * px / width_ - 1.0) * halfWidth_;
        const double v = (1.0 - 2.0 * py / height_) * halfHeight_;
        if (projection_ == Projection::Orthographic) return {eye_ + right_ * u + up_ * v, forward_};
        return {eye_, normalize(forward_ + right_ * u + up_ * v)};
    }

    // Pixel coordinates (continuous) of a world point; for perspective the point must be in front.
    // Returns false when it is behind the eye plane.
    bool project(Vec3 point, double& px, double& py) const;

    // The pixels whose rays can take samples in `box`: a rectangle clamped to the image that holds
    // every such pixel (conservative, one pixel of margin); empty when the box lies wholly behind the
    // eye plane, the whole image when a perspective eye plane cuts it.
    PixelRect footprint(const Box& box) const;

    Vec3 eye() const { return eye_; }
    Vec3 forward() const { return forward_; }
    Projection projection() const { return projection_; }
    int width() const { return width_; }
    int height() const { return height_; }

private:
    Projection projection_ = Projection::Orthographic;
    Vec3 eye_{}, forward_{0, 0, -1}, right_{1, 0, 0}, up_{0, 1, 0};
    // Orthographic: half the view extent in world units. Perspective: tangent of half the field of view
    // (times the aspect ratio for the width).
    double halfWidth_ = 1, halfHeight_ = 1;
    int width_ = 1, height_ = 1;
};

}  // namespace ertvr
