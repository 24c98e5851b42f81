#include "strategy_names.hpp"
#include "live_session.hpp"

#include "image_file.hpp"

#include <algorithm>
#include <future>
#include <stdexcept>

namespace ertvr::cli {

namespace {
using Ms = std::chrono::duration<double, std::milli>;

}  // namespace

LiveSession::LiveSession(launcher::Launcher& renderer, LiveBase base, std::unique_ptr<SequentialReference> reference)
    : renderer_(renderer), base_(std::move(base)), reference_(std::move(reference)), thread_([this] { loop(); }) {}

LiveSession::~LiveSession() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
    for (Job& job : queue_) job.deliver(nullptr, "the session has ended");
}

LiveFrame LiveSession::render(LiveRequest request, std::chrono::milliseconds timeout) {
    auto result = std::make_shared<std::promise<LiveFrame>>();
    std::future<LiveFrame> done = result->get_future();
    {
        std::lock_guard lock(mutex_);
        if (stopping_) throw std::runtime_error("the session has ended");
        queue_.push_back({-1, std::move(request), [result](const LiveFrame* frame, const std::string& error) {
                              if (frame) result->set_value(*frame);
                              else result->set_exception(std::make_exception_ptr(std::runtime_error(error)));
                          }});
    }
    wake_.notify_all();
    if (done.wait_for(timeout) != std::future_status::ready)
        throw std::runtime_error("no frame within " + std::to_string(timeout.count() / 1000) + " s (the services are slow or stuck)");
    return done.get();
}

void LiveSession::request(int viewer, LiveRequest request, Delivery deliver) {
    {
        std::lock_guard lock(mutex_);
        if (stopping_) {
            deliver(nullptr, "the session has ended");
            return;
        }
        const auto waiting = std::find_if(queue_.begin(), queue_.end(), [&](const Job& j) { return j.viewer == viewer; });
        if (waiting != queue_.end()) {
            waiting->request = std::move(request);  // the newest camera wins, in the older one's place
            waiting->deliver = std::move(deliver);
        } else {
            queue_.push_back({viewer, std::move(request), std::move(deliver)});
        }
    }
    wake_.notify_all();
}

void LiveSession::forget(int viewer) {
    std::lock_guard lock(mutex_);
    queue_.erase(std::remove_if(queue_.begin(), queue_.end(), [&](const Job& j) { return j.viewer == viewer; }), queue_.end());
}

void LiveSession::loop() {
    for (;;) {
        Job job;
        {
            std::unique_lock lock(mutex_);
            wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
            if (stopping_) return;
            job = std::move(queue_.front());
            queue_.pop_front();
            busy_ = true;
        }
        try {
            const LiveFrame frame = renderJob(job.request);
            job.deliver(&frame, "");
        } catch (const std::exception& e) {
            job.deliver(nullptr, e.what());
        }
        {
            std::lock_guard lock(mutex_);
            busy_ = false;
        }
        idle_.notify_all();
    }
}

void LiveSession::waitIdle(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    idle_.wait_for(lock, timeout, [&] { return !busy_; });
}

LiveFrame LiveSession::renderJob(const LiveRequest& request) {
    if (!failed_.empty()) throw std::runtime_error("the session cannot go on after " + failed_ + "; start a new one");
    const auto begin = std::chrono::steady_clock::now();
    std::uint64_t blocksLoaded = 0;
    bool restyled = false, newSetup = false;
    try {
        if (request.ert != renderer_.ert() || request.schedule != renderer_.schedule()) {
            blocksLoaded += renderer_.changeModes(request.ert, request.schedule);
            newSetup = true;
        }
        if (styleOf(request.scene) != styleOf(renderer_.scene())) {
            blocksLoaded += renderer_.restyle(request.scene);
            restyled = true;
        }
    } catch (const std::invalid_argument&) {
        throw;  // refused before anything was sent: the services are as they were
    } catch (const std::exception& e) {
        failed_ = std::string("a failed change of the services' scene (") + e.what() + ")";
        throw;
    }
    const auto rendered = std::chrono::steady_clock::now();
    launcher::Frame frame = renderer_.render(request.view);
    const auto encoded = std::chrono::steady_clock::now();
    LiveFrame live;
    live.png = encodePng(frame.image, request.scene.image.background);
    const auto end = std::chrono::steady_clock::now();

    nlohmann::json renderers = nlohmann::json::array();
    for (const proto::RendererFinish& r : frame.report.renderers)
        renderers.push_back({{"rank", r.rank}, {"samples", r.counters.samples}, {"render_ms", r.renderMs},
                             {"blocks_rendered", r.blocksRendered}, {"blocks_culled", r.blocksCulled}});
    live.stats = {{"frame", frames_++},
                  {"samples", frame.samples},
                  // N_s needs the sequential renderer over the whole volume: only with --compare-sequential.
                  {"samples_ratio_to_sequential", nullptr},
                  {"frame_ms", frame.wallMs},
                  {"restyle_ms", Ms(rendered - begin).count()},
                  {"encode_ms", Ms(end - encoded).count()},
                  {"server_ms", Ms(end - begin).count()},
                  {"restyled", restyled},
                  {"new_setup", newSetup},
                  {"blocks_loaded", blocksLoaded},
                  {"ert", proto::nameOf(renderer_.ert())},
                  {"schedule", proto::nameOf(renderer_.schedule())},
                  {"width", request.scene.image.width},
                  {"height", request.scene.image.height},
                  {"renderers", renderers}};
    if (!frame.report.recoveries.empty()) live.stats["recoveries"] = frame.report.recoveries.size();
    if (reference_) {
        const nlohmann::json sequential = reference_->compare(request, frame.image);
        live.stats["sequential"] = sequential;
        live.stats["samples_ratio_to_sequential"] =
            static_cast<double>(frame.samples) / static_cast<double>(std::max<std::uint64_t>(sequential["samples"].get<std::uint64_t>(), 1));
    }
    return live;
}

}  // namespace ertvr::cli
