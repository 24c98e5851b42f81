// Scenes and volumes built in code for the renderer tests, so they depend on neither the scene
// parser nor any file.
#pragma once

#include "camera.hpp"
#include "scene.hpp"
#include "volume.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <limits>

namespace ertvr::test {

// A fresh folder under the system's temporary directory; the test removes it.
inline std::filesystem::path tempDir(const std::string& prefix) {
    auto dir = std::filesystem::temp_directory_path() / (prefix + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(dir);
    return dir;
}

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

// Slab intersection of a ray with a world box for t >= 0; an axis the ray runs parallel to keeps it
// only inside the half-open slab [lo, hi), as the ray caster does.
inline bool hitBox(const Ray& ray, const Box& box, double& tIn, double& tOut) {
    tIn = 0.0;
    tOut = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (ray.direction[a] == 0.0) {
            if (ray.origin[a] < box.lo[a] || ray.origin[a] >= box.hi[a]) return false;
            continue;
        }
        const double t1 = (box.lo[a] - ray.origin[a]) / ray.direction[a];
        const double t2 = (box.hi[a] - ray.origin[a]) / ray.direction[a];
        tIn = std::max(tIn, std::min(t1, t2));
        tOut = std::min(tOut, std::max(t1, t2));
    }
    return tIn < tOut;
}

}  // namespace ertvr::test
