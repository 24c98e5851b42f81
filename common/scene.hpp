// The scene file: what to render and how. Parsed from JSON (schema in deploy/scenes/README.md),
// every field validated: an unknown key, a wrong type or an out-of-range value throws SceneError
// whose message names the file and the key path (for example "render.step").
#pragma once

#include "vec3.hpp"
#include "volume_generators.hpp"
#include "volume_io.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr {

class SceneError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct VolumeSpec {
    // Exactly one of file and generator is set.
    std::optional<std::filesystem::path> file;  // resolved against the scene file's folder
    VolumeFormat format = VolumeFormat::Auto;
    std::optional<RawLayout> raw;  // required when format is Raw
    std::string dataset;           // the dataset's path in the file; required when format is Hdf5
    std::optional<GeneratorSpec> generator;
    std::optional<std::array<double, 3>> spacing;  // overrides the file's spacing
    std::optional<std::array<double, 2>> range;    // maps [lo, hi] linearly onto [0, 1] (clamped)
};

// One control point of the piecewise-linear transfer function. Colour is linear RGB in [0, 1];
// opacity is that of a slab one unit thick, the unit being one voxel of the smallest spacing.
struct ControlPoint {
    double value = 0;
    std::array<float, 4> rgba{0, 0, 0, 0};
};

struct TransferFunctionSpec {
    std::vector<ControlPoint> points;  // at least one, sorted by value, strictly increasing
};

enum class Projection { Orthographic, Perspective };

struct ViewSpec {
    enum class Kind { Orbit, LookAt } kind = Kind::Orbit;
    // Orbit: looks at the volume's centre from azimuth/elevation (degrees; azimuth 0 looks from +x,
    // elevation 90 from +z) at `distance` (world units; unset fits the volume).
    double azimuthDeg = 0, elevationDeg = 0;
    std::optional<double> distance;
    // LookAt: world coordinates.
    Vec3 eye{}, center{};
};

struct CameraSpec {
    Projection projection = Projection::Orthographic;
    double fovDeg = 30.0;               // perspective: vertical field of view
    std::optional<double> halfHeight;   // orthographic: half the view height (unset: half the box diagonal)
    Vec3 up{0, 0, 1};
    std::vector<ViewSpec> views;        // at least one
};

struct ImageSpec {
    int width = 512, height = 512;
    std::array<float, 4> background{0, 0, 0, 1};  // linear RGBA the PNG is composited over
};

enum class Interpolation { Nearest, Trilinear };

// The type the ray's colour and transparency accumulate in (images are float either way).
enum class Precision { Float32, Float64 };

struct ShadingSpec {
    bool enabled = false;
    float ambient = 0.3f, diffuse = 0.7f, specular = 0.2f, shininess = 32.0f;
};

struct RenderSpec {
    double step = 1.0;           // sample spacing in voxels of the smallest spacing
    double ertThreshold = 0.99;  // stop a ray when its opacity reaches this; 1.0 turns ERT off
    Interpolation interpolation = Interpolation::Trilinear;
    Precision precision = Precision::Float32;
    int macrocellSize = 8;       // voxels per side of an empty-space-skipping cell
    bool emptySpaceSkipping = true;
    ShadingSpec shading;
};

struct Scene {
    std::filesystem::path source;  // the file it came from (empty when parsed from memory)
    nlohmann::json echo;           // the JSON as given, for the stats file
    VolumeSpec volume;
    TransferFunctionSpec transfer;
    CameraSpec camera;
    ImageSpec image;
    RenderSpec render;
};

// Reads and validates a scene file.
Scene loadScene(const std::filesystem::path& file);

// Validates a scene already parsed as JSON; relative volume paths resolve against baseDir and
// messages name `sourceName`.
Scene parseScene(const nlohmann::json& json, const std::filesystem::path& baseDir, const std::string& sourceName);

}  // namespace ertvr
