#include "strategy_names.hpp"
#include "live_request.hpp"

#include <string>

namespace ertvr::cli {

namespace {

constexpr const char* kSource = "request";
constexpr const char* kViewKeys[] = {"orbit", "look_at", "views", "ring"};

[[noreturn]] void fail(const std::string& field, const std::string& what) {
    throw SceneError(std::string(kSource) + ": " + field + ": " + what);
}

}  // namespace

LiveRequest parseLiveRequest(const LiveBase& base, const nlohmann::json& overrides) {
    if (!overrides.is_object()) throw SceneError(std::string(kSource) + ": expected a JSON object, got " + std::string(overrides.type_name()));
    nlohmann::json scene = base.scene.echo;
    LiveRequest request;
    request.ert = base.ert;
    request.schedule = base.schedule;
    int view = 0;
    for (const auto& [key, value] : overrides.items()) {
        if (key == "camera" || key == "transfer_function" || key == "render" || key == "image") {
            if (!value.is_object()) fail(key, "expected an object, got " + std::string(value.type_name()));
            nlohmann::json& into = scene[key];
            if (key == "camera") {
                bool givesView = false;
                for (const char* k : kViewKeys) givesView = givesView || value.contains(k);
                if (givesView)
                    for (const char* k : kViewKeys) into.erase(k);
                if (value.contains("projection")) {
                    if (!value.contains("fov")) into.erase("fov");
                    if (!value.contains("half_height")) into.erase("half_height");
                }
            }
            if (!into.is_object()) into = nlohmann::json::object();
            into.merge_patch(value);
        } else if (key == "view") {
            if (!value.is_number_integer() || value.get<long long>() < 0) fail("view", "expected an integer >= 0, got " + value.dump());
            view = static_cast<int>(std::min<long long>(value.get<long long>(), 1 << 30));
        } else if (key == "ert") {
            const auto mode = proto::parseName<proto::ErtMode>(value.is_string() ? value.get<std::string>() : "");
            if (!mode) fail("ert", "expected " + proto::quotedNames<proto::ErtMode>() + ", got " + value.dump());
            request.ert = *mode;
        } else if (key == "schedule") {
            const auto schedule = proto::parseName<proto::Schedule>(value.is_string() ? value.get<std::string>() : "");
            if (!schedule) fail("schedule", "expected " + proto::quotedNames<proto::Schedule>() + ", got " + value.dump());
            request.schedule = *schedule;
        } else if (key == "volume") {
            fail("volume", "cannot change in a live session (its blocks are loaded); start a new one");
        } else {
            throw SceneError(std::string(kSource) + ": unknown key '" + key +
                             "' (expected camera, transfer_function, render, image, view, ert or schedule)");
        }
    }
    request.scene = parseScene(scene, base.scene.source.parent_path(), kSource);
    request.scene.source = base.scene.source;
    if (request.scene.render.macrocellSize != base.scene.render.macrocellSize)
        fail("render.macrocell", "cannot change in a live session (the blocks are cut on its planes); start a new one");
    const int pixels[2] = {request.scene.image.width, request.scene.image.height};
    for (int a = 0; a < 2; ++a)
        if (pixels[a] < base.tiles[a])
            fail(a == 0 ? "image.width" : "image.height",
                 std::to_string(pixels[a]) + " pixels for " + std::to_string(base.tiles[a]) + " tiles (--tiles " +
                     std::to_string(base.tiles[0]) + "x" + std::to_string(base.tiles[1]) + "); need at least one pixel per tile");
    const auto& views = request.scene.camera.views;
    if (view >= static_cast<int>(views.size()))
        fail("view", "expected an index below the scene's " + std::to_string(views.size()) + " views, got " + std::to_string(view));
    request.view = views[static_cast<std::size_t>(view)];
    return request;
}

nlohmann::json styleOf(const Scene& scene) {
    nlohmann::json style = scene.echo;
    for (const char* k : kViewKeys) style["camera"].erase(k);
    style.erase("description");
    return style;
}

}  // namespace ertvr::cli
