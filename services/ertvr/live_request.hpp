// What one request to a live session (`ertvr serve`) asks for: the session's scene with the
// request's overrides, the view to render and the ERT mode and schedule. Every request is relative
// to the scene the session was started with, never to an earlier request, so clients do not change
// each other's meaning.
#pragma once

#include "messages.hpp"
#include "scene.hpp"

#include <nlohmann/json.hpp>

namespace ertvr::cli {

struct LiveRequest {
    Scene scene;
    ViewSpec view;  // the scene's view `view` (default 0)
    proto::ErtMode ert = proto::ErtMode::Global;
    proto::Schedule schedule = proto::Schedule::Ready;
};

// The session's base and what cannot change without a new setup.
struct LiveBase {
    Scene scene;
    proto::ErtMode ert = proto::ErtMode::Global;
    proto::Schedule schedule = proto::Schedule::Ready;
    std::array<int, 2> tiles{8, 8};
};

// `overrides` is a JSON object with any of the scene file's camera, transfer_function, render and
// image (merged into the scene's as JSON merge patch: objects key by key, arrays replaced; a camera
// view given (orbit, look_at, views or ring) replaces the scene's, a projection given drops the
// other projection's fov or half_height), view (an index into the resulting views), ert (global,
// local, none) and schedule (ready, paper). Throws SceneError whose message names the field as the
// scene parser does for a scene file, prefixed "request: ".
LiveRequest parseLiveRequest(const LiveBase& base, const nlohmann::json& overrides);

// The scene without its views: what the services must be told about (Restyle) before a frame,
// whereas a view travels in every FrameStart.
nlohmann::json styleOf(const Scene& scene);

}  // namespace ertvr::cli
