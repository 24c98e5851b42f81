// Scenes and volumes built in code for the renderer tests, so they depend on neither the scene
// parser nor any file.
#pragma once

#include "scene.hpp"
#include "volume.hpp"

#include <algorithm>
#include <cmath>

namespace ertvr::test {

inline Volume constantVolume(std::array<int, 3> dims, std::array<double, 3> spacing, float value) {
    Volume v(dims, spacing);
    std::fill(v.values.begin(), v.values.end(), value);
    return v;
}

// A ball of value 1 (radius `fraction` of the smallest half extent) in a zero volume, with a soft
// edge so gradients exist: plenty of empty space around it.
inline Volume ballVolume(std::array<int, 3> dims, double fraction) {
    Volume v(dims, {1, 1, 1});
    const double r = fraction * 0.5 * std::min({dims[0], dims[1], dims[2]});
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j)
            for (int i = 0; i < dims[0]; ++i) {
                const double dx = i - 0.5 * (dims[0] - 1), dy = j - 0.5 * (dims[1] - 1), dz = k - 0.5 * (dims[2] - 1);
                const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
                v.at(i, j, k) = static_cast<float>(std::clamp(r - d, 0.0, 1.0));
            }
    return v;
}

inline ViewSpec orbitView(double azimuth, double elevation) {
    ViewSpec view;
    view.azimuthDeg = azimuth;
    view.elevationDeg = elevation;
    return view;
}

// One orthographic orbit view, ERT off, one control point (a constant transfer function) unless
// points are given.
inline Scene makeScene(int width, int height, std::vector<ControlPoint> points, ViewSpec view = orbitView(0, 0)) {
    Scene scene;
    scene.transfer.points = std::move(points);
    scene.camera.views = {view};
    scene.image.width = width;
    scene.image.height = height;
    scene.render.ertThreshold = 1.0;
    return scene;
}

inline ControlPoint point(double value, float r, float g, float b, float a) { return {value, {r, g, b, a}}; }

}  // namespace ertvr::test
