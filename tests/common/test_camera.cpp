#include "camera.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

using namespace ertvr;

namespace {
CameraSpec orthographic() {
    CameraSpec spec;
    spec.views = {test::orbitView(0, 0)};
    return spec;
}
}  // namespace

TEST_CASE("the volume box spans the voxel centres plus half a voxel", "[camera]") {
    const Box box = volumeBox({4, 2, 1}, {1, 2, 3});
    CHECK(box.lo.x == -0.5);
    CHECK(box.hi.x == 3.5);
    CHECK(box.lo.y == -1.0);
    CHECK(box.hi.y == 3.0);
    CHECK(box.lo.z == -1.5);
    CHECK(box.hi.z == 1.5);
}

TEST_CASE("orbit azimuth 0 looks from +x with +z up and the centre ray hits the volume's centre", "[camera]") {
    const Box box = volumeBox({10, 10, 10}, {1, 1, 1});
    const Camera camera = Camera::fromView(orthographic(), test::orbitView(0, 0), box, 11, 11);
    CHECK(camera.forward().x == Approx(-1.0));
    const Ray centre = camera.ray(5.5, 5.5);
    CHECK(centre.origin.y == Approx(box.center().y));
    CHECK(centre.origin.z == Approx(box.center().z));
    // Row 0 is the top: a ray through the top row is higher in z than the centre.
    CHECK(camera.ray(5.5, 0.5).origin.z > centre.origin.z);
}

TEST_CASE("project inverts ray for both projections", "[camera]") {
    const Box box = volumeBox({20, 12, 8}, {1, 1, 2});
    for (Projection projection : {Projection::Orthographic, Projection::Perspective}) {
        CameraSpec spec = orthographic();
        spec.projection = projection;
        const Camera camera = Camera::fromView(spec, test::orbitView(37, 22), box, 64, 48);
        const Ray r = camera.ray(13.25, 40.5);
        double px = 0, py = 0;
        REQUIRE(camera.project(r.origin + r.direction * 30.0, px, py));
        CHECK(px == Approx(13.25));
        CHECK(py == Approx(40.5));
    }
}

TEST_CASE("looking straight down the up vector falls back to another up", "[camera]") {
    const Box box = volumeBox({8, 8, 8}, {1, 1, 1});
    const Camera camera = Camera::fromView(orthographic(), test::orbitView(0, 90), box, 8, 8);
    CHECK(camera.forward().z == Approx(-1.0));
    const Ray r = camera.ray(4, 4);
    CHECK(std::isfinite(r.origin.x));
    CHECK(std::isfinite(r.direction.z));
}

TEST_CASE("a look-at view with the eye at the target is rejected", "[camera]") {
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = view.center = {1, 2, 3};
    CHECK_THROWS_AS(Camera::fromView(orthographic(), view, volumeBox({4, 4, 4}, {1, 1, 1}), 4, 4), SceneError);
}
