// Scene parsing. Every value is read through a Field that knows its key path, so each check is one
// line and every message has the same shape: "<source>: <path>: expected <what>, got <value>".
// The schema is documented in deploy/scenes/README.md.
#include "scene.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace ertvr {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr int kMaxGeneratorSize = 4096;
constexpr int kMaxRawDim = 65536;
constexpr int kMaxImageSize = 16384;
constexpr int kMaxRingCount = 3600;
constexpr int kMaxMacrocell = 256;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Bounds written with enough digits that "expected a number > 0.1" never rounds to a misleading text.
std::string formatNumber(double value) {
    std::ostringstream text;
    text.precision(15);
    text << value;
    return text.str();
}

// The value as a message shows it. Non-finite numbers can only come from JSON built in memory (the
// parser rejects 1e400) and nlohmann would dump them as "null"; long values are cut short.
std::string show(const json& value) {
    if (value.is_number_float() && !std::isfinite(value.get<double>())) {
        const double v = value.get<double>();
        return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
    }
    constexpr std::size_t kMaxShown = 80;
    std::string text = value.dump();
    if (text.size() > kMaxShown) text = text.substr(0, kMaxShown) + "...";
    return text;
}

// "'a', 'b' or 'c'"
std::string quotedList(const std::vector<std::string_view>& keys, std::string_view conjunction) {
    // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) about "'" + std::string(...) at -O3.
    std::string text;
    for (std::size_t i = 0; i < keys.size(); ++i) {
        if (i > 0) {
            const bool last = i + 1 == keys.size();
            text.append(last ? " " : ", ");
            if (last) text.append(conjunction).append(" ");
        }
        text.append("'").append(keys[i]).append("'");
    }
    return text;
}

// The allowed range of a number; also writes the "expected" part of the message.
struct Interval {
    double lo = -kInf, hi = kInf;
    bool loOpen = false, hiOpen = false;

    bool contains(double v) const {
        return (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
    }
    std::string describe(bool plural) const {
        if (lo == -kInf) return plural ? "finite numbers" : "a finite number";
        const std::string noun = plural ? "numbers" : "a number";
        if (hi == kInf) return noun + (loOpen ? " > " : " >= ") + formatNumber(lo);
        return noun + " in " + (loOpen ? "(" : "[") + formatNumber(lo) + ", " + formatNumber(hi) +
               (hiOpen ? ")" : "]");
    }
};

Interval anyFinite() { return {}; }
Interval closed(double lo, double hi) { return {lo, hi, false, false}; }
Interval leftOpen(double lo, double hi) { return {lo, hi, true, false}; }
Interval open(double lo, double hi) { return {lo, hi, true, true}; }
Interval above(double lo) { return {lo, kInf, true, false}; }
Interval atLeast(double lo) { return {lo, kInf, false, false}; }

std::string countText(std::size_t minCount, std::size_t maxCount) {
    if (minCount == maxCount) return std::to_string(minCount);
    if (maxCount == minCount + 1) return std::to_string(minCount) + " or " + std::to_string(maxCount);
    return std::to_string(minCount) + " to " + std::to_string(maxCount);
}

// One JSON value and where it sits in the scene. Every reader either returns a valid value or throws
// a SceneError naming the source and the path.
class Field {
public:
    Field(const json& value, std::string path, const std::string& source)
        : value_(&value), path_(std::move(path)), source_(&source) {}

    const json& value() const { return *value_; }

    [[noreturn]] void fail(std::string_view expected) const {
        failWith("expected " + std::string(expected) + ", got " + show(*value_));
    }
    [[noreturn]] void failWith(const std::string& message) const {
        throw SceneError(*source_ + ": " + (path_.empty() ? "(top level)" : path_) + ": " + message);
    }

    // Objects: the type and the key set are checked first, so a typo is reported as such.
    void expectObject(std::initializer_list<std::string_view> allowed) const {
        if (!value_->is_object()) fail("an object");
        for (const auto& item : value_->items())
            if (std::find(allowed.begin(), allowed.end(), item.key()) == allowed.end())
                failWith("unknown key '" + item.key() + "'");
    }
    bool has(std::string_view key) const { return value_->contains(std::string(key)); }
    Field child(std::string_view key) const {
        return {value_->at(std::string(key)), path_.empty() ? std::string(key) : path_ + "." + std::string(key),
                *source_};
    }
    std::optional<Field> optional(std::string_view key) const {
        if (!has(key)) return std::nullopt;
        return child(key);
    }
    Field require(std::string_view key) const {
        if (!has(key)) failWith("missing required key '" + std::string(key) + "'");
        return child(key);
    }
    // The one key of `keys` that is present.
    std::string_view exactlyOne(std::initializer_list<std::string_view> keys) const {
        std::vector<std::string_view> present;
        for (std::string_view key : keys)
            if (has(key)) present.push_back(key);
        const std::string alternatives = quotedList(std::vector<std::string_view>(keys), "or");
        if (present.empty()) failWith("missing required key " + alternatives);
        if (present.size() > 1)
            failWith("expected exactly one of " + alternatives + ", got " + quotedList(present, "and"));
        return present.front();
    }
    // Rejects those of `keys` that are present, for keys that belong to another mode of the object.
    void rejectKeys(std::initializer_list<std::string_view> keys, const std::string& onlyWith) const {
        for (std::string_view key : keys)
            if (has(key)) child(key).failWith("only allowed with " + onlyWith);
    }

    // Arrays: the entries, each with its index in the path.
    std::vector<Field> elements(std::size_t minCount, std::size_t maxCount, std::string_view what) const {
        if (!value_->is_array() || value_->size() < minCount || value_->size() > maxCount) fail(what);
        std::vector<Field> items;
        for (std::size_t i = 0; i < value_->size(); ++i)
            items.emplace_back((*value_)[i], path_ + "[" + std::to_string(i) + "]", *source_);
        return items;
    }

    double number(const Interval& allowed = anyFinite()) const {
        if (!value_->is_number()) fail(allowed.describe(false));
        const double v = value_->get<double>();
        if (!std::isfinite(v) || !allowed.contains(v)) fail(allowed.describe(false));
        return v;
    }
    std::vector<double> numbers(std::size_t minCount, std::size_t maxCount, const Interval& each) const {
        std::vector<double> values;
        for (const Field& item :
             elements(minCount, maxCount, "an array of " + countText(minCount, maxCount) + " " + each.describe(true)))
            values.push_back(item.number(each));
        return values;
    }
    std::array<double, 3> triple(const Interval& each = anyFinite()) const {
        const std::vector<double> v = numbers(3, 3, each);
        return {v[0], v[1], v[2]};
    }
    Vec3 vec3() const {
        const std::array<double, 3> v = triple();
        return {v[0], v[1], v[2]};
    }

    // Integers must be JSON integers: 5.0 is rejected like 5.5, so a typo never truncates silently.
    int integer(int lo, int hi, std::string_view note = {}) const {
        return checkedInteger(lo, hi,
                              "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
                                  std::string(note));
    }
    int integerAtLeast(int lo) const {
        return checkedInteger(lo, std::numeric_limits<int>::max(), "an integer >= " + std::to_string(lo));
    }
    std::uint64_t nonNegativeInteger() const {
        const bool ok = value_->is_number_unsigned() ||
                        (value_->is_number_integer() && value_->get<std::int64_t>() >= 0);
        if (!ok) fail("an integer >= 0");
        return value_->get<std::uint64_t>();
    }
    bool boolean() const {
        if (!value_->is_boolean()) fail("true or false");
        return value_->get<bool>();
    }
    std::string string() const {
        if (!value_->is_string()) fail("a string");
        return value_->get<std::string>();
    }
    template <class E>
    E choice(std::initializer_list<std::pair<std::string_view, E>> options) const {
        if (value_->is_string())
            for (const auto& [name, option] : options)
                if (name == value_->get_ref<const std::string&>()) return option;
        std::string what = "one of ";
        std::string_view separator;
        for (const auto& [name, option] : options) {
            what += std::string(separator) + "\"" + std::string(name) + "\"";
            separator = ", ";
        }
        fail(what);
    }

private:
    int checkedInteger(int lo, int hi, const std::string& what) const {
        if (!value_->is_number_integer()) fail(what);
        // Unsigned values above the signed range would wrap in get<int64_t>().
        constexpr auto kSignedMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
        if (value_->is_number_unsigned() && value_->get<std::uint64_t>() > kSignedMax) fail(what);
        const std::int64_t v = value_->get<std::int64_t>();
        if (v < lo || v > hi) fail(what);
        return static_cast<int>(v);
    }

    const json* value_;
    std::string path_;
    const std::string* source_;
};

// ---- volume ----

constexpr unsigned kindBit(GeneratorKind kind) { return 1u << static_cast<unsigned>(kind); }

// The keys only some generators take: giving one to another generator is almost certainly a mistake.
struct GeneratorKey {
    std::string_view key;
    unsigned kinds;
    std::string_view kindsText;
};
constexpr GeneratorKey kGeneratorKeys[] = {
    {"n", kindBit(GeneratorKind::Hydrogen), "generator \"hydrogen\""},
    {"l", kindBit(GeneratorKind::Hydrogen), "generator \"hydrogen\""},
    {"m", kindBit(GeneratorKind::Hydrogen), "generator \"hydrogen\""},
    {"extent", kindBit(GeneratorKind::Hydrogen), "generator \"hydrogen\""},
    {"value", kindBit(GeneratorKind::Slab) | kindBit(GeneratorKind::Sphere), "generator \"slab\" or \"sphere\""},
    {"thickness", kindBit(GeneratorKind::Slab), "generator \"slab\""},
    {"axis", kindBit(GeneratorKind::Slab), "generator \"slab\""},
    {"radius", kindBit(GeneratorKind::Sphere), "generator \"sphere\""},
    {"seed", kindBit(GeneratorKind::Noise), "generator \"noise\""},
    {"feature", kindBit(GeneratorKind::Noise), "generator \"noise\""},
};

void rejectForeignGeneratorKeys(const Field& volume, GeneratorKind kind) {
    for (const GeneratorKey& entry : kGeneratorKeys)
        if ((entry.kinds & kindBit(kind)) == 0) volume.rejectKeys({entry.key}, std::string(entry.kindsText));
}

std::array<int, 3> parseSize(const Field& size) {
    if (!size.value().is_array()) {
        const int n = size.integer(1, kMaxGeneratorSize, " or an array of 3 such integers");
        return {n, n, n};
    }
    std::array<int, 3> dims{};
    const std::vector<Field> items =
        size.elements(3, 3, "an array of 3 integers in [1, " + std::to_string(kMaxGeneratorSize) + "]");
    for (int a = 0; a < 3; ++a) dims[a] = items[a].integer(1, kMaxGeneratorSize);
    return dims;
}

void parseHydrogen(const Field& volume, GeneratorSpec& spec) {
    if (auto f = volume.optional("n")) spec.n = f->integerAtLeast(1);
    if (auto f = volume.optional("l")) {
        spec.l = f->integer(0, spec.n - 1, " (0 <= l < n)");
    } else if (spec.l >= spec.n) {
        volume.failWith("missing required key 'l': the default l = " + std::to_string(spec.l) + " needs n > " +
                        std::to_string(spec.l));
    }
    if (auto f = volume.optional("m")) spec.m = f->integer(-spec.l, spec.l, " (|m| <= l)");
    if (auto f = volume.optional("extent")) spec.extent = f->number(above(0));
}

GeneratorSpec parseGenerator(const Field& volume) {
    GeneratorSpec spec;
    spec.kind = volume.child("generator").choice<GeneratorKind>({{"hydrogen", GeneratorKind::Hydrogen},
                                                                  {"slab", GeneratorKind::Slab},
                                                                  {"sphere", GeneratorKind::Sphere},
                                                                  {"noise", GeneratorKind::Noise}});
    volume.rejectKeys({"format", "raw", "dataset"}, "a \"file\" volume");
    rejectForeignGeneratorKeys(volume, spec.kind);
    if (auto f = volume.optional("size")) spec.dims = parseSize(*f);
    if (spec.kind == GeneratorKind::Hydrogen) parseHydrogen(volume, spec);
    if (auto f = volume.optional("value")) spec.value = f->number();
    if (auto f = volume.optional("thickness")) spec.thickness = f->number(atLeast(0));
    if (auto f = volume.optional("axis")) spec.axis = f->choice<int>({{"x", 0}, {"y", 1}, {"z", 2}});
    if (auto f = volume.optional("radius")) spec.radius = f->number(leftOpen(0, 1));
    if (auto f = volume.optional("seed")) spec.seed = f->nonNegativeInteger();
    if (auto f = volume.optional("feature")) spec.feature = f->number(above(0));
    return spec;
}

RawLayout parseRaw(const Field& raw) {
    raw.expectObject({"dims", "type", "endian", "header_bytes"});
    RawLayout layout;
    const std::vector<Field> dims =
        raw.require("dims").elements(3, 3, "an array of 3 integers in [1, " + std::to_string(kMaxRawDim) + "]");
    for (int a = 0; a < 3; ++a) layout.dims[a] = dims[a].integer(1, kMaxRawDim);
    layout.type = raw.require("type").choice<VoxelType>({{"uint8", VoxelType::UInt8},
                                                          {"int16", VoxelType::Int16},
                                                          {"uint16", VoxelType::UInt16},
                                                          {"float32", VoxelType::Float32}});
    if (auto f = raw.optional("endian")) layout.bigEndian = f->choice<bool>({{"little", false}, {"big", true}});
    if (auto f = raw.optional("header_bytes")) layout.headerBytes = f->nonNegativeInteger();
    return layout;
}

std::string lowercaseExtension(const fs::path& file) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

bool hasRawExtension(const fs::path& file) {
    const std::string ext = lowercaseExtension(file);
    return ext == ".raw" || ext == ".dat" || ext == ".bin";
}

bool hasHdf5Extension(const fs::path& file) {
    const std::string ext = lowercaseExtension(file);
    return ext == ".h5" || ext == ".hdf5";
}

void parseFile(const Field& volume, const fs::path& baseDir, VolumeSpec& spec) {
    volume.rejectKeys({"size"}, "a \"generator\" volume");
    for (const GeneratorKey& entry : kGeneratorKeys) volume.rejectKeys({entry.key}, std::string(entry.kindsText));

    const Field fileField = volume.child("file");
    const fs::path file = fileField.string();
    if (file.empty()) fileField.fail("a non-empty path");
    spec.file = file.is_relative() ? baseDir / file : file;

    if (auto f = volume.optional("format"))
        spec.format = f->choice<VolumeFormat>({{"auto", VolumeFormat::Auto},
                                               {"raw", VolumeFormat::Raw},
                                               {"nrrd", VolumeFormat::Nrrd},
                                               {"nifti", VolumeFormat::Nifti},
                                               {"hdf5", VolumeFormat::Hdf5}});
    // The reader ignores a layout unless told the format is raw, and detects only .raw by extension:
    // a .dat or .bin file with a layout is raw by this rule, so say so explicitly.
    const bool isRaw = spec.format == VolumeFormat::Raw || (spec.format == VolumeFormat::Auto && hasRawExtension(file));
    if (isRaw) spec.format = VolumeFormat::Raw;

    const std::optional<Field> raw = volume.optional("raw");
    if (isRaw && !raw) volume.failWith("missing required key 'raw' (the layout of a headerless raw file)");
    if (!isRaw && raw) raw->failWith("only allowed with \"format\": \"raw\" or a .raw, .dat or .bin file");
    if (raw) spec.raw = parseRaw(*raw);

    // An HDF5 file holds many datasets: the scene names the one to render. Told by the format or by
    // the extension (the reader detects .h5 and .hdf5 so), as for raw.
    const bool isHdf5 = spec.format == VolumeFormat::Hdf5 || (spec.format == VolumeFormat::Auto && hasHdf5Extension(file));
    if (isHdf5) spec.format = VolumeFormat::Hdf5;
    const std::optional<Field> dataset = volume.optional("dataset");
    if (isHdf5 && !dataset) volume.failWith("missing required key 'dataset' (the path of the volume in the HDF5 file, such as \"/group/name\")");
    if (!isHdf5 && dataset) dataset->failWith("only allowed with \"format\": \"hdf5\" or a .h5 or .hdf5 file");
    if (dataset) {
        spec.dataset = dataset->string();
        if (spec.dataset.empty()) dataset->fail("a non-empty dataset path");
    }
}

VolumeSpec parseVolume(const Field& volume, const fs::path& baseDir) {
    volume.expectObject({"file", "format", "raw", "dataset", "generator", "size", "n", "l", "m", "extent", "value", "thickness",
                         "axis", "radius", "seed", "feature", "spacing", "range"});
    VolumeSpec spec;
    if (volume.exactlyOne({"file", "generator"}) == "file") {
        parseFile(volume, baseDir, spec);
    } else {
        spec.generator = parseGenerator(volume);
    }
    if (auto f = volume.optional("spacing")) {
        const std::array<double, 3> spacing = f->triple(above(0));
        if (spec.generator) {
            spec.generator->spacing = spacing;
        } else {
            spec.spacing = spacing;
            if (spec.raw) spec.raw->spacing = spacing;
        }
    }
    if (auto f = volume.optional("range")) {
        const std::vector<double> range = f->numbers(2, 2, anyFinite());
        if (!(range[0] < range[1])) f->fail("[lo, hi] with lo < hi");
        spec.range = std::array<double, 2>{range[0], range[1]};
    }
    return spec;
}

// ---- transfer function ----

TransferFunctionSpec parseTransfer(const Field& transfer) {
    transfer.expectObject({"points"});
    TransferFunctionSpec spec;
    const auto points = transfer.require("points").elements(1, std::numeric_limits<std::size_t>::max(),
                                                            "a non-empty array of control points");
    for (const Field& point : points) {
        point.expectObject({"value", "color", "opacity"});
        const Field valueField = point.require("value");
        const double value = valueField.number();
        if (!spec.points.empty() && !(value > spec.points.back().value))
            valueField.fail("a number > " + formatNumber(spec.points.back().value) + " (values strictly increasing)");
        const std::array<double, 3> color = point.require("color").triple(closed(0, 1));
        const double opacity = point.require("opacity").number(closed(0, 1));
        spec.points.push_back({value, {static_cast<float>(color[0]), static_cast<float>(color[1]),
                                       static_cast<float>(color[2]), static_cast<float>(opacity)}});
    }
    return spec;
}

// ---- camera ----

std::optional<double> optionalDistance(const Field& view) {
    if (auto f = view.optional("distance")) return f->number(above(0));
    return std::nullopt;
}

ViewSpec parseOrbit(const Field& orbit) {
    orbit.expectObject({"azimuth", "elevation", "distance"});
    ViewSpec view;
    view.kind = ViewSpec::Kind::Orbit;
    if (auto f = orbit.optional("azimuth")) view.azimuthDeg = f->number();
    if (auto f = orbit.optional("elevation")) view.elevationDeg = f->number(closed(-90, 90));
    view.distance = optionalDistance(orbit);
    return view;
}

ViewSpec parseLookAt(const Field& lookAt) {
    lookAt.expectObject({"eye", "center"});
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = lookAt.require("eye").vec3();
    const Field centerField = lookAt.require("center");
    view.center = centerField.vec3();
    if (view.eye.x == view.center.x && view.eye.y == view.center.y && view.eye.z == view.center.z)
        centerField.fail("a point different from eye");
    return view;
}

// `kind` is "orbit" or "look_at", a key of `parent`.
ViewSpec parseView(const Field& parent, std::string_view kind) {
    return kind == "orbit" ? parseOrbit(parent.child(kind)) : parseLookAt(parent.child(kind));
}

std::vector<ViewSpec> parseRing(const Field& ring) {
    ring.expectObject({"count", "elevation", "azimuth_start", "distance"});
    int count = 24;
    double elevation = 0, azimuthStart = 0;
    if (auto f = ring.optional("count")) count = f->integer(1, kMaxRingCount);
    if (auto f = ring.optional("elevation")) elevation = f->number(closed(-90, 90));
    if (auto f = ring.optional("azimuth_start")) azimuthStart = f->number();
    const std::optional<double> distance = optionalDistance(ring);
    std::vector<ViewSpec> views(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) {
        views[i].azimuthDeg = azimuthStart + i * 360.0 / count;
        views[i].elevationDeg = elevation;
        views[i].distance = distance;
    }
    return views;
}

Vec3 parseUp(const Field& up) {
    const Vec3 v = up.vec3();
    // Underflow or overflow of the length would make the camera's normalised up vector meaningless.
    const double len = length(v);
    if (!(len > 0) || !std::isfinite(len)) up.fail("a non-zero vector of finite length");
    return v;
}

CameraSpec parseCamera(const Field& camera) {
    camera.expectObject({"projection", "fov", "half_height", "up", "orbit", "look_at", "views", "ring"});
    CameraSpec spec;
    if (auto f = camera.optional("projection"))
        spec.projection = f->choice<Projection>(
            {{"orthographic", Projection::Orthographic}, {"perspective", Projection::Perspective}});
    const bool perspective = spec.projection == Projection::Perspective;
    if (auto f = camera.optional("fov")) {
        if (!perspective) f->failWith("only allowed with \"projection\": \"perspective\"");
        spec.fovDeg = f->number(open(0, 180));
    }
    if (auto f = camera.optional("half_height")) {
        if (perspective) f->failWith("only allowed with \"projection\": \"orthographic\"");
        spec.halfHeight = f->number(above(0));
    }
    if (auto f = camera.optional("up")) spec.up = parseUp(*f);

    const std::string_view kind = camera.exactlyOne({"orbit", "look_at", "views", "ring"});
    if (kind == "views") {
        const auto entries = camera.child("views").elements(1, std::numeric_limits<std::size_t>::max(),
                                                            "a non-empty array of views");
        for (const Field& entry : entries) {
            entry.expectObject({"orbit", "look_at"});
            spec.views.push_back(parseView(entry, entry.exactlyOne({"orbit", "look_at"})));
        }
    } else if (kind == "ring") {
        spec.views = parseRing(camera.child("ring"));
    } else {
        spec.views.push_back(parseView(camera, kind));
    }
    return spec;
}

// ---- image and render ----

ImageSpec parseImage(const Field& image) {
    image.expectObject({"width", "height", "background"});
    ImageSpec spec;
    if (auto f = image.optional("width")) spec.width = f->integer(1, kMaxImageSize);
    if (auto f = image.optional("height")) spec.height = f->integer(1, kMaxImageSize);
    if (auto f = image.optional("background")) {
        const std::vector<double> rgba = f->numbers(3, 4, closed(0, 1));
        for (std::size_t c = 0; c < rgba.size(); ++c) spec.background[c] = static_cast<float>(rgba[c]);
        if (rgba.size() == 3) spec.background[3] = 1.0f;
    }
    return spec;
}

ShadingSpec parseShading(const Field& shading) {
    ShadingSpec spec;
    if (shading.value().is_boolean()) {
        spec.enabled = shading.boolean();
        return spec;
    }
    if (!shading.value().is_object()) shading.fail("true, false or an object of shading parameters");
    shading.expectObject({"ambient", "diffuse", "specular", "shininess"});
    spec.enabled = true;
    if (auto f = shading.optional("ambient")) spec.ambient = static_cast<float>(f->number(closed(0, 1)));
    if (auto f = shading.optional("diffuse")) spec.diffuse = static_cast<float>(f->number(closed(0, 1)));
    if (auto f = shading.optional("specular")) spec.specular = static_cast<float>(f->number(closed(0, 1)));
    if (auto f = shading.optional("shininess")) spec.shininess = static_cast<float>(f->number(closed(1, 1024)));
    return spec;
}

RenderSpec parseRender(const Field& render) {
    render.expectObject(
        {"step", "ert_threshold", "interpolation", "precision", "macrocell", "empty_space_skipping", "effects"});
    RenderSpec spec;
    if (auto f = render.optional("step")) spec.step = f->number(leftOpen(0, 64));
    if (auto f = render.optional("ert_threshold")) spec.ertThreshold = f->number(leftOpen(0, 1));
    if (auto f = render.optional("interpolation"))
        spec.interpolation = f->choice<Interpolation>(
            {{"trilinear", Interpolation::Trilinear}, {"nearest", Interpolation::Nearest}});
    if (auto f = render.optional("precision"))
        spec.precision = f->choice<Precision>({{"float32", Precision::Float32}, {"float64", Precision::Float64}});
    if (auto f = render.optional("macrocell")) spec.macrocellSize = f->integer(1, kMaxMacrocell);
    if (auto f = render.optional("empty_space_skipping")) spec.emptySpaceSkipping = f->boolean();
    if (auto effects = render.optional("effects")) {
        effects->expectObject({"shading"});
        if (auto f = effects->optional("shading")) spec.shading = parseShading(*f);
    }
    return spec;
}

}  // namespace

Scene parseScene(const nlohmann::json& json, const std::filesystem::path& baseDir, const std::string& sourceName) {
    const Field root(json, "", sourceName);
    root.expectObject({"description", "volume", "transfer_function", "camera", "image", "render"});
    if (auto f = root.optional("description")) f->string();

    Scene scene;
    scene.echo = json;
    scene.volume = parseVolume(root.require("volume"), baseDir);
    scene.transfer = parseTransfer(root.require("transfer_function"));
    scene.camera = parseCamera(root.require("camera"));
    if (auto f = root.optional("image")) scene.image = parseImage(*f);
    if (auto f = root.optional("render")) scene.render = parseRender(*f);
    return scene;
}

Scene loadScene(const std::filesystem::path& file) {
    const std::string name = file.string();
    std::error_code error;
    // A folder opens as a stream on Linux and would then be reported as invalid JSON.
    std::ifstream in;
    if (!std::filesystem::is_directory(file, error)) in.open(file, std::ios::binary);
    if (!in.is_open()) throw SceneError(name + ": cannot open scene file");

    nlohmann::json parsed;
    try {
        parsed = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        // parse_error for bad syntax, out_of_range for numbers such as 1e400 that overflow a double.
        throw SceneError(name + ": invalid JSON: " + e.what());
    }
    Scene scene = parseScene(parsed, file.parent_path(), name);
    scene.source = file;
    return scene;
}

}  // namespace ertvr
