// The HTTP side of `ertvr serve`, on civetweb (Debian's libcivetweb-dev: HTTP/1.1 and WebSocket in
// one small C library with a thread per connection, see docs/serve.md):
//   GET  /               the viewer page (and its script and style), embedded in the binary
//   GET  /api/volume     dims, spacing, value range and histogram
//   GET  /api/session    the scene the session started with, r, c, v, s, ERT mode and schedule
//   POST /api/render     a JSON body of overrides -> image/png, stats in the X-Ertvr-Stats header
//   GET  /api/stream     WebSocket: the viewer's requests in, its frames out
// With a token every request must carry it (Authorization: Bearer TOKEN; ?token=TOKEN in the page's
// address; or the cookie the page is served with, which its script, style and WebSocket requests
// carry); otherwise 401 and no pixel.
#pragma once

#include "live_session.hpp"

#include <nlohmann/json.hpp>

#include <map>
#include <mutex>
#include <string>

struct mg_context;
struct mg_connection;

namespace ertvr::cli {

class ViewerServer {
public:
    // Listens on address:port (port 0: any free port; port() says which). Throws std::runtime_error
    // with civetweb's reason when it cannot listen.
    ViewerServer(LiveSession& session, nlohmann::json volume, nlohmann::json sessionInfo, const std::string& address,
                 int port, std::string token);
    ~ViewerServer();  // closes every connection; a frame being delivered finishes first
    ViewerServer(const ViewerServer&) = delete;
    ViewerServer& operator=(const ViewerServer&) = delete;

    int port() const { return port_; }

private:
    // 401 (and 0: handled) unless the request carries the token.
    static int onAuthorize(mg_connection* conn, void* self);
    static int onRequest(mg_connection* conn, void* self);
    static void onStreamReady(mg_connection* conn, void* self);
    static int onStreamData(mg_connection* conn, int flags, char* data, std::size_t size, void* self);
    static void onStreamClose(const mg_connection* conn, void* self);

    int handle(mg_connection* conn);
    void handleRender(mg_connection* conn);
    bool authorized(const mg_connection* conn) const;
    // Sends viewer `viewer` one binary message: u32 little-endian byte count of the stats JSON, the
    // JSON, then the PNG (none on error: the JSON then has "error"). Nothing if it has gone.
    void sendToViewer(int viewer, const nlohmann::json& stats, const std::vector<unsigned char>* png);

    LiveSession& session_;
    const nlohmann::json volume_, sessionInfo_;
    const std::string token_;
    mg_context* context_ = nullptr;
    int port_ = 0;
    std::mutex viewersMutex_;  // held while writing to a viewer, so its close waits for the write
    std::map<int, mg_connection*> viewers_;
    int nextViewer_ = 1;  // 0: a connection without a viewer (refused before it was ready)
};

}  // namespace ertvr::cli
