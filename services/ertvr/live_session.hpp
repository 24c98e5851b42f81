// The frame loop of `ertvr serve`: one thread owns the launcher (launcher::Launcher) and renders
// requests in their turn, telling the services about a new transfer function, render settings or
// image size (Restyle) or ERT mode and schedule (a setup of the same blocks) only when a request
// differs from the frame before. A program's request (POST /api/render) is rendered and answered,
// never dropped. A viewer has one slot: its newer request replaces one not yet begun, so a dragging
// user waits for one frame at most, never for a queue (the newest camera wins).
#pragma once

#include "launcher.hpp"
#include "live_request.hpp"
#include "sequential_reference.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace ertvr::cli {

struct LiveFrame {
    std::vector<unsigned char> png;
    nlohmann::json stats;
};

class LiveSession {
public:
    // Called on the session's thread with the frame, or with null and the error's text.
    using Delivery = std::function<void(const LiveFrame* frame, const std::string& error)>;

    // With `reference`, every frame's stats also hold N / N_s and the difference to the sequential frame.
    LiveSession(launcher::Launcher& renderer, LiveBase base, std::unique_ptr<SequentialReference> reference = nullptr);
    ~LiveSession();  // finishes the frame under way; requests still waiting get an error
    LiveSession(const LiveSession&) = delete;
    LiveSession& operator=(const LiveSession&) = delete;

    // Throws SceneError (naming the field) before anything is queued.
    LiveRequest parse(const nlohmann::json& overrides) const { return parseLiveRequest(base_, overrides); }
    // A program's request, in its turn. Throws std::runtime_error when the frame failed, or when it
    // has not been rendered within `timeout`.
    LiveFrame render(LiveRequest request, std::chrono::milliseconds timeout);
    // Viewer `viewer`'s request: replaces its request not yet begun; `deliver` is called once, for
    // the one rendered (or with an error when the session ends first).
    void request(int viewer, LiveRequest request, Delivery deliver);
    // The viewer has gone: its waiting request is dropped without a delivery.
    void forget(int viewer);
    // Waits (at most `timeout`) until no frame is being rendered or delivered: a server that stops
    // calls it before the deliveries' target goes.
    void waitIdle(std::chrono::milliseconds timeout);
    const LiveBase& base() const { return base_; }

private:
    struct Job {
        int viewer;  // -1: a program's request
        LiveRequest request;
        Delivery deliver;
    };
    void loop();
    LiveFrame renderJob(const LiveRequest& request);

    launcher::Launcher& renderer_;
    const LiveBase base_;
    std::unique_ptr<SequentialReference> reference_;
    // Set when telling the services of a change failed (not a lost service, which is recovered from):
    // they may then hold different scenes, so no further frame is rendered.
    std::string failed_;
    std::uint64_t frames_ = 0;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<Job> queue_;  // in arrival order; a viewer's newer request takes its older one's place
    bool stopping_ = false;
    bool busy_ = false;  // a job taken from the queue is being rendered or delivered
    std::condition_variable idle_;
    std::thread thread_;
};

}  // namespace ertvr::cli
