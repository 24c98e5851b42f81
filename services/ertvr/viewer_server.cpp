#include "viewer_server.hpp"

#include "viewer_assets.hpp"

#include <civetweb.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string_view>

namespace ertvr::cli {

namespace {

constexpr const char* kTokenCookie = "ertvr_token";
constexpr long long kMaxBodyBytes = 1 << 20;  // overrides are a few KiB; more is a mistake
// A program's request may wait for the frames queued before it.
constexpr std::chrono::seconds kRenderTimeout{120};

void sendText(mg_connection* conn, int status, const char* reason, std::string_view type, const std::string& body,
              const std::string& extraHeaders = "") {
    mg_printf(conn,
              "HTTP/1.1 %d %s\r\nContent-Type: %.*s\r\nContent-Length: %zu\r\nCache-Control: no-store\r\n%s\r\n", status,
              reason, static_cast<int>(type.size()), type.data(), body.size(), extraHeaders.c_str());
    mg_write(conn, body.data(), body.size());
}

void sendJson(mg_connection* conn, int status, const char* reason, const nlohmann::json& body,
              const std::string& extraHeaders = "") {
    sendText(conn, status, reason, "application/json", body.dump() + "\n", extraHeaders);
}

void sendError(mg_connection* conn, int status, const char* reason, const std::string& message) {
    sendJson(conn, status, reason, {{"error", message}});
}

// Equal length and bytes, in time that does not depend on where they differ.
bool sameSecret(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    unsigned char diff = 0;
    for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
    return diff == 0;
}

}  // namespace

ViewerServer::ViewerServer(LiveSession& session, nlohmann::json volume, nlohmann::json sessionInfo,
                           const std::string& address, int port, std::string token)
    : session_(session), volume_(std::move(volume)), sessionInfo_(std::move(sessionInfo)), token_(std::move(token)) {
    mg_init_library(MG_FEATURES_WEBSOCKET);
    if (!mg_check_feature(MG_FEATURES_WEBSOCKET)) throw std::runtime_error("--http: this civetweb has no WebSocket support");
    const std::string listen = address + ":" + std::to_string(port);
    // A thread per connection: every open viewer holds one for its WebSocket, the rest serve requests.
    const char* options[] = {"listening_ports", listen.c_str(), "num_threads", "32", "enable_keep_alive", "yes",
                             "request_timeout_ms", "30000", "websocket_timeout_ms", "10000",
                             "enable_websocket_ping_pong", "yes", nullptr};
    mg_callbacks callbacks{};
    mg_init_data init{&callbacks, this, options};
    unsigned code = 0;
    char text[256] = {};
    mg_error_data error{&code, text, sizeof text};
    context_ = mg_start2(&init, &error);
    if (!context_) {
        mg_exit_library();
        throw std::runtime_error("--http: cannot listen on " + listen + ": " + text);
    }
    mg_server_port ports[4] = {};
    if (mg_get_server_ports(context_, 4, ports) > 0) port_ = ports[0].port;
    // Checked before any handler, a WebSocket upgrade's included.
    mg_set_auth_handler(context_, "/", onAuthorize, this);
    mg_set_websocket_handler(context_, "/api/stream", nullptr, onStreamReady, onStreamData, onStreamClose, this);
    mg_set_request_handler(context_, "/", onRequest, this);
}

ViewerServer::~ViewerServer() {
    mg_stop(context_);  // every handler has returned, every viewer is closed and forgotten
    // A viewer's frame taken before it closed may still be on its way here (sendToViewer, which
    // then finds it gone): wait for it, bounded by the launcher's own waits for the frame.
    session_.waitIdle(std::chrono::minutes(5));
    mg_exit_library();
}

bool ViewerServer::authorized(const mg_connection* conn) const {
    if (token_.empty()) return true;
    if (const char* header = mg_get_header(conn, "Authorization")) {
        const std::string_view value(header);
        if (value.rfind("Bearer ", 0) == 0 && sameSecret(value.substr(7), token_)) return true;
    }
    char given[512];
    const mg_request_info* info = mg_get_request_info(conn);
    if (info->query_string) {
        const int n = mg_get_var(info->query_string, std::strlen(info->query_string), "token", given, sizeof given);
        if (n >= 0 && sameSecret(std::string_view(given, static_cast<std::size_t>(n)), token_)) return true;
    }
    // The page's own requests (its script, style, WebSocket) carry the cookie set with the page.
    if (const char* cookies = mg_get_header(conn, "Cookie")) {
        const int n = mg_get_cookie(cookies, kTokenCookie, given, sizeof given);
        if (n >= 0 && sameSecret(std::string_view(given, static_cast<std::size_t>(n)), token_)) return true;
    }
    return false;
}

int ViewerServer::onAuthorize(mg_connection* conn, void* self) {
    if (static_cast<ViewerServer*>(self)->authorized(conn)) return 1;
    sendError(conn, 401, "Unauthorized",
              "this session needs its token: Authorization: Bearer TOKEN, or ?token=TOKEN in the page's address");
    return 0;
}

int ViewerServer::onRequest(mg_connection* conn, void* self) { return static_cast<ViewerServer*>(self)->handle(conn); }

int ViewerServer::handle(mg_connection* conn) {
    const mg_request_info* info = mg_get_request_info(conn);
    const std::string_view method(info->request_method), uri(info->local_uri);
    const bool get = method == "GET";
    if (uri == "/api/render") {
        if (method != "POST") sendError(conn, 405, "Method Not Allowed", "/api/render: POST a JSON object of overrides");
        else handleRender(conn);
    } else if (uri == "/api/volume" || uri == "/api/session") {
        if (!get) sendError(conn, 405, "Method Not Allowed", std::string(uri) + ": GET only");
        else sendJson(conn, 200, "OK", uri == "/api/volume" ? volume_ : sessionInfo_);
    } else if (const ViewerAsset* asset = findViewerAsset(uri)) {
        if (!get) {
            sendError(conn, 405, "Method Not Allowed", std::string(uri) + ": GET only");
        } else {
            // A browser cannot put the token on the page's script and WebSocket requests: a cookie
            // does, for this server only (SameSite=Strict, not readable by scripts).
            const std::string cookie = token_.empty() ? ""
                                       : "Set-Cookie: " + std::string(kTokenCookie) + "=" + token_ +
                                             "; Path=/; HttpOnly; SameSite=Strict\r\n";
            sendText(conn, 200, "OK", asset->contentType,
                     std::string(reinterpret_cast<const char*>(asset->data), asset->size), cookie);
        }
    } else {
        sendError(conn, 404, "Not Found", std::string(uri) + ": no such page (try /, /api/render, /api/volume, /api/session)");
    }
    return 1;
}

void ViewerServer::handleRender(mg_connection* conn) {
    const mg_request_info* info = mg_get_request_info(conn);
    if (info->content_length > kMaxBodyBytes) {
        sendError(conn, 413, "Payload Too Large", "request: body of " + std::to_string(info->content_length) +
                                                      " bytes; at most " + std::to_string(kMaxBodyBytes));
        return;
    }
    std::string body;
    char buffer[8192];
    for (int n; (n = mg_read(conn, buffer, sizeof buffer)) > 0;) {
        body.append(buffer, static_cast<std::size_t>(n));
        if (static_cast<long long>(body.size()) > kMaxBodyBytes) {
            sendError(conn, 413, "Payload Too Large", "request: body over " + std::to_string(kMaxBodyBytes) + " bytes");
            return;
        }
    }
    LiveRequest request;
    try {
        const nlohmann::json overrides = body.empty() ? nlohmann::json::object() : nlohmann::json::parse(body);
        request = session_.parse(overrides);
    } catch (const nlohmann::json::exception& e) {
        sendError(conn, 400, "Bad Request", std::string("request: invalid JSON: ") + e.what());
        return;
    } catch (const std::exception& e) {
        sendError(conn, 400, "Bad Request", e.what());
        return;
    }
    try {
        const LiveFrame frame = session_.render(std::move(request), kRenderTimeout);
        mg_printf(conn,
                  "HTTP/1.1 200 OK\r\nContent-Type: image/png\r\nContent-Length: %zu\r\nCache-Control: no-store\r\n"
                  "X-Ertvr-Stats: %s\r\n\r\n",
                  frame.png.size(), frame.stats.dump().c_str());
        mg_write(conn, frame.png.data(), frame.png.size());
    } catch (const std::exception& e) {
        sendError(conn, 503, "Service Unavailable", std::string("render failed: ") + e.what());
    }
}

void ViewerServer::onStreamReady(mg_connection* conn, void* self) {
    auto* server = static_cast<ViewerServer*>(self);
    std::lock_guard lock(server->viewersMutex_);
    const int viewer = server->nextViewer_++;
    server->viewers_[viewer] = conn;
    mg_set_user_connection_data(conn, reinterpret_cast<void*>(static_cast<std::intptr_t>(viewer)));
}

int ViewerServer::onStreamData(mg_connection* conn, int flags, char* data, std::size_t size, void* self) {
    auto* server = static_cast<ViewerServer*>(self);
    if ((flags & 0xf) != MG_WEBSOCKET_OPCODE_TEXT) return (flags & 0xf) != MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE;
    const int viewer = static_cast<int>(reinterpret_cast<std::intptr_t>(mg_get_user_connection_data(conn)));
    // {"id": n, "overrides": {...}}: the page's request number comes back with its frame.
    nlohmann::json id = nullptr;
    try {
        const nlohmann::json message = nlohmann::json::parse(std::string_view(data, size));
        if (!message.is_object()) throw SceneError("request: expected {\"id\": N, \"overrides\": {...}}");
        id = message.value("id", nlohmann::json(nullptr));
        LiveRequest request = server->session_.parse(message.value("overrides", nlohmann::json::object()));
        server->session_.request(viewer, std::move(request), [server, viewer, id](const LiveFrame* frame, const std::string& error) {
            if (frame) {
                nlohmann::json stats = frame->stats;
                stats["id"] = id;
                server->sendToViewer(viewer, stats, &frame->png);
            } else {
                server->sendToViewer(viewer, {{"id", id}, {"error", "render failed: " + error}}, nullptr);
            }
        });
    } catch (const nlohmann::json::exception& e) {
        server->sendToViewer(viewer, {{"id", id}, {"error", std::string("request: invalid JSON: ") + e.what()}}, nullptr);
    } catch (const std::exception& e) {
        server->sendToViewer(viewer, {{"id", id}, {"error", e.what()}}, nullptr);
    }
    return 1;
}

void ViewerServer::onStreamClose(const mg_connection* conn, void* self) {
    auto* server = static_cast<ViewerServer*>(self);
    const int viewer = static_cast<int>(reinterpret_cast<std::intptr_t>(mg_get_user_connection_data(conn)));
    if (viewer == 0) return;
    {
        std::lock_guard lock(server->viewersMutex_);
        server->viewers_.erase(viewer);
    }
    server->session_.forget(viewer);
}

void ViewerServer::sendToViewer(int viewer, const nlohmann::json& stats, const std::vector<unsigned char>* png) {
    const std::string json = stats.dump();
    std::vector<char> message(4 + json.size() + (png ? png->size() : 0));
    const auto length = static_cast<std::uint32_t>(json.size());
    for (int b = 0; b < 4; ++b) message[static_cast<std::size_t>(b)] = static_cast<char>((length >> (8 * b)) & 0xff);
    std::memcpy(message.data() + 4, json.data(), json.size());
    if (png) std::memcpy(message.data() + 4 + json.size(), png->data(), png->size());
    std::lock_guard lock(viewersMutex_);
    const auto it = viewers_.find(viewer);
    if (it != viewers_.end()) mg_websocket_write(it->second, MG_WEBSOCKET_OPCODE_BINARY, message.data(), message.size());
}

}  // namespace ertvr::cli
