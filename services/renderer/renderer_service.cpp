#include "renderer_service.hpp"

#include "process_stats.hpp"
#include "volume_source.hpp"

#include <algorithm>
#include <optional>
#include <stdexcept>

namespace ertvr::service {

bool RendererService::handle(Incoming& in) {
    if (auto* s = std::get_if<proto::Setup>(&in.message)) {
        onSetup(*s);
    } else if (auto* f = std::get_if<proto::FrameStart>(&in.message)) {
        try {
            if (!strategy_) throw std::runtime_error("frame start before setup");
            strategy_->renderFrame(*f);
        } catch (FrameInterrupted& interrupted) {
            log_.warn("frame %u abandoned: a new setup arrived (the launcher lost a service)", f->frameId);
            onSetup(interrupted.setup);
        }
    } else if (auto* restyle = std::get_if<proto::Restyle>(&in.message)) {
        onRestyle(*restyle);
    } else if (auto* piece = std::get_if<proto::SwapPiece>(&in.message)) {
        if (strategy_) strategy_->onSwapPiece(std::move(*piece));  // a partner ahead of us
    } else if (std::holds_alternative<proto::Shutdown>(in.message)) {
        return false;
    } else {
        ignore(in, "");
    }
    return true;
}

void RendererService::unexpectedDuringFrame(Incoming& in, const char* when) {
    if (!admit(in)) return;  // another launcher's: refused, the frame goes on
    if (auto* setup = std::get_if<proto::Setup>(&in.message)) throw FrameInterrupted{std::move(*setup)};
    if (std::holds_alternative<proto::Shutdown>(in.message)) throw std::runtime_error("shutdown during a frame");
    ignore(in, when);
}

void RendererService::onSetup(const proto::Setup& setup) {
    if (setup.role != proto::Role::Renderer) throw std::invalid_argument("setup: sent to a renderer for another role");
    fault_.onSetup(setup.rank);
    delay_.onSetup(setup.rank);
    log_.setName("ertvr-render " + std::to_string(setup.rank));
    // A new setup replaces whatever an earlier one (complete or failed) left, but keeps the bricks of
    // a setup of the same session over the same data (a recovery or a rejoin moves only some blocks):
    // a survivor then reads only the blocks it newly owns. Shipped blocks come whole from the launcher.
    std::vector<OwnedBlock> kept;
    if (session_ && setup.session == session_->setup.session && setup.sceneJson == session_->setup.sceneJson &&
        setup.blockCounts == session_->setup.blockCounts && setup.cellSize == session_->setup.cellSize &&
        setup.frame.method == proto::Method::Cyclic && session_->setup.frame.method == proto::Method::Cyclic && !setup.shipBlocks)
        kept = std::move(owned_);
    onSessionEnd();
    session_ = std::make_unique<Session>(setup);
    RenderSpec render = session_->scene.render;
    if (setup.frame.ert == proto::ErtMode::None) render.ertThreshold = 1.0;
    function_ = std::make_unique<TransferFunction>(session_->scene.transfer);
    table_ = std::make_unique<TransferTable>(*function_, render.step);
    grid_ = std::make_unique<MacrocellGrid>(setup.volumeDims, setup.cellSize);
    const std::uint32_t loaded = loadHoldings(std::move(kept));
    if (setup.frame.method == proto::Method::Cyclic)
        for (const std::string& endpoint : setup.compositorEndpoints)
            compositorSockets_.push_back(dealerTo(endpoint));
    grid_->classify(*table_, render.emptySpaceSkipping);
    caster_ = std::make_unique<RayCaster>(*grid_, *table_, render, setup.spacing);
    strategy_ = makeFrameStrategy(*this, setup);  // SRC's: its decomposition and its peers' sockets
    std::size_t bytes = 0;
    for (const auto& b : owned_) bytes += b.brick.bytes();
    log_.info("setup: %zu blocks (%u read, the rest kept), %.1f MiB of voxels (ghost included)", owned_.size(), loaded,
              bytes / 1048576.0);
    sendToLauncher(readyMessage(loaded));
}

proto::Ready RendererService::readyMessage(std::uint32_t blocksLoaded) {
    proto::Ready ready{proto::Role::Renderer, session_->setup.rank, peakRssBytes(), blocksLoaded, {}};
    if (session_->setup.frame.method == proto::Method::Cyclic)
        for (const OwnedBlock& b : owned_) {
            const CellBox occupied = grid_->occupiedBox(session_->blocks.block(b.id).cells);
            session_->occupied[static_cast<std::size_t>(b.id)] = occupied;
            ready.occupied.push_back({static_cast<std::uint32_t>(b.id), occupied});
        }
    return ready;
}

void RendererService::onSessionEnd() {
    strategy_.reset();
    caster_.reset();
    grid_.reset();
    table_.reset();
    function_.reset();
    owned_.clear();
    compositorSockets_.clear();
    fetches_.clear();
    session_.reset();
}

std::uint32_t RendererService::loadHoldings(std::vector<OwnedBlock> kept) {
    // Only what this renderer holds is read from the source (or shipped by the launcher), each box
    // with the ghost layer its samples and gradients need; the whole volume is never in its memory.
    const std::vector<Session::Holding> holdings = session_->holdings(static_cast<int>(session_->setup.rank));
    std::vector<std::size_t> toRead;  // into holdings
    std::vector<VoxelBox> boxes;
    for (std::size_t i = 0; i < holdings.size(); ++i) {
        const auto same = std::find_if(kept.begin(), kept.end(), [&](const OwnedBlock& b) { return b.id == holdings[i].id; });
        if (same != kept.end()) {
            owned_.push_back(std::move(*same));
            grid_->computeRanges(owned_.back().brick, holdings[i].cells);
            continue;
        }
        toRead.push_back(i);
        boxes.push_back(holdings[i].source);
    }
    kept.clear();  // the blocks it no longer owns go before the new ones are read
    // Each block becomes a brick as soon as its voxels are in (in the file's type: uint8 is a quarter of
    // floats) and its region goes at once, so the peak is the share plus about one block, and the
    // launcher hears of every block as it is ready.
    const auto total = static_cast<std::uint32_t>(toRead.size());
    std::uint32_t ready = 0;
    const RegionSink take = [&](std::size_t k, VoxelRegion&& region) {
        const Session::Holding& h = holdings[toRead[k]];
        const VoxelBox voxels = session_->geometry.voxels(h.cells);
        owned_.push_back({h.id, Brick::fromRegion(region, boxes[k].lo, session_->setup.volumeDims, voxels.lo, voxels.hi,
                                                  session_->ghost())});
        region = VoxelRegion();  // freed before the next block is read: the peak stays near one copy
        grid_->computeRanges(owned_.back().brick, h.cells);
        sendToLauncher(proto::SetupProgress{session_->setup.rank, ++ready, total});
    };
    sendToLauncher(proto::SetupProgress{session_->setup.rank, 0, total});  // the launcher learns v at once
    // Nothing to read when every block is kept: the source is not even opened (a live session's new
    // setup, say for another ERT mode, must not depend on the file still being there).
    if (!boxes.empty()) {
        if (session_->setup.shipBlocks) receiveShippedRegions(boxes, take);
        else loadVoxelRegions(session_->scene.volume, boxes, take);
    }
    return total;
}

void RendererService::receiveShippedRegions(const std::vector<VoxelBox>& boxes, const RegionSink& take) {
    // A holding's region exists from its first slab to its last, then goes to take: the launcher ships a
    // few blocks at a time, so only those are held besides the bricks.
    std::vector<std::optional<VoxelRegion>> open(boxes.size());
    std::vector<std::size_t> missing;
    for (const VoxelBox& box : boxes)
        missing.push_back(static_cast<std::size_t>(box.dims()[0]) * box.dims()[1] * box.dims()[2]);
    for (std::size_t left = boxes.size(); left > 0;) {
        auto in = transport_.receive(options_.replyTimeout);
        if (!in)
            throw std::runtime_error("setup: the launcher shipped no block data for " +
                                     std::to_string(options_.replyTimeout.count() / 1000) + " s (" +
                                     std::to_string(left) + " of " + std::to_string(boxes.size()) + " blocks missing)");
        if (!admit(*in)) continue;
        const auto* piece = std::get_if<proto::BlockData>(&in->message);
        if (!piece) {
            ignore(*in, " while receiving block data");
            continue;
        }
        // A piece is a z-slab of one holding, full in x and y (the launcher cuts them so), its values in
        // the type of the holding's other slabs.
        const std::size_t i = piece->holding;
        const std::size_t values = std::visit([](const auto& v) { return v.size(); }, piece->values);
        const bool used = i < boxes.size() && piece->lo[0] == boxes[i].lo[0] && piece->lo[1] == boxes[i].lo[1] &&
                          piece->hi[0] == boxes[i].hi[0] && piece->hi[1] == boxes[i].hi[1] &&
                          piece->lo[2] >= boxes[i].lo[2] && piece->hi[2] <= boxes[i].hi[2] && values <= missing[i] &&
                          (!open[i] || (open[i]->values.index() == piece->values.index() &&
                                        open[i]->sourceType == piece->sourceType));
        if (!used) {
            log_.warn("ignored block data for a box this renderer does not hold");
            continue;
        }
        if (!open[i])
            open[i].emplace(boxes[i].dims(), session_->setup.spacing, static_cast<VoxelType>(piece->values.index()),
                            piece->sourceType);
        std::visit(
            [&](const auto& v) {
                std::copy(v.begin(), v.end(),
                          std::get<std::decay_t<decltype(v)>>(open[i]->values).begin() +
                              static_cast<std::ptrdiff_t>(open[i]->index(0, 0, piece->lo[2] - boxes[i].lo[2])));
            },
            piece->values);
        missing[i] -= values;
        if (missing[i] == 0) {
            take(i, std::move(*open[i]));
            open[i].reset();
            --left;
        }
    }
}

void RendererService::runCyclicFrame(const proto::FrameStart& start, const CyclicSchedule& schedule) {
    const auto begin = transport_.now();
    const TrafficByType sentBefore = transport_.sent();
    const double cpuBefore = transport_.cpuMilliseconds();
    const FramePlan plan = session_->plan(start.view);

    // List L: this renderer's blocks front to back, those off screen left out (they are in no tile's
    // list M: nothing to render or send).
    std::vector<int> held;
    for (const OwnedBlock& b : owned_) held.push_back(b.id);
    std::vector<Work> work;
    for (int id : plan.renderList(session_->tiles, held)) {
        const OwnedBlock& block = *std::find_if(owned_.begin(), owned_.end(), [id](const OwnedBlock& b) { return b.id == id; });
        work.push_back({&block, plan.footprints[static_cast<std::size_t>(id)], plan.tilesOf(session_->tiles, id)});
    }

    FrameTotals totals;
    fetches_.clear();
    schedule(plan, work, totals);

    const proto::RendererFinish finish = finishMessage(
        start.frameId, totals, std::chrono::duration<double, std::milli>(transport_.now() - begin).count(),
        sentBefore, cpuBefore);
    for (int socket : compositorSockets_) transport_.send(socket, finish);
    sendToLauncher(finish);
}

void RendererService::renderBlock(std::uint32_t frameId, const Work& w, const std::vector<float>& tIn,
                                  const FramePlan& plan, FrameTotals& totals) {
    const float eps = caster_->epsilon();
    if (!tIn.empty() && std::all_of(tIn.begin(), tIn.end(), [eps](float t) { return t < eps; })) {
        // Everything in front is already opaque: the block is culled whole.
        ++totals.blocksCulled;
        totals.counters.pixelsSkippedOpaque += static_cast<std::uint64_t>(w.footprint.area());
        sendPieces(frameId, w.block->id, w.footprint, w.tiles, nullptr);
        return;
    }
    delay_.beforeBlock();
    SubImage sub;
    // Only the block's occupied cells: the rest is empty space, where the walk would find nothing.
    totals.counters += castRays(w.block->brick, session_->occupied[static_cast<std::size_t>(w.block->id)], plan.camera,
                                w.footprint, tIn.empty() ? nullptr : tIn.data(), sub);
    ++totals.blocksRendered;
    fault_.countWork();
    sendPieces(frameId, w.block->id, w.footprint, w.tiles, &sub);
}

RenderCounters RendererService::castRays(const Brick& brick, const CellBox& region, const Camera& camera,
                                         const PixelRect& rect, const float* transparencyIn, SubImage& out) {
    const RenderCounters counters = caster_->render(brick, region, camera, rect, transparencyIn, out,
                                                    static_cast<int>(std::max(1u, session_->setup.threads)));
    transport_.spent({counters.samples, counters.raysCast, 0});
    return counters;
}

proto::RendererFinish RendererService::finishMessage(std::uint32_t frameId, const FrameTotals& totals, double renderMs,
                                                    const TrafficByType& sentBefore, double cpuBefore) const {
    proto::RendererFinish finish;
    finish.frameId = frameId;
    finish.rank = session_->setup.rank;
    finish.counters = totals.counters;
    finish.renderMs = renderMs;
    finish.blocksRendered = totals.blocksRendered;
    finish.blocksCulled = totals.blocksCulled;
    finish.transparencyRequests = totals.transparencyRequests;
    // This frame's traffic; the finish messages themselves are not in it.
    const TrafficByType sent = transport_.sent().since(sentBefore);
    finish.messagesSent = sent.total().messages;
    finish.bytesSent = sent.total().bytes;
    finish.traffic = sent.entries();
    finish.peakRssBytes = peakRssBytes();
    finish.cpuMs = transport_.cpuMilliseconds() - cpuBefore;
    finish.blocksExact = totals.blocksExact;
    finish.blocksStale = totals.blocksStale;
    finish.idleMs = totals.idleMs;
    return finish;
}

void RendererService::requestTransparency(std::uint32_t frameId, const Work& w, bool hold, FrameTotals& totals) {
    TransparencyFetch& fetch = fetches_[w.block->id];
    fetch.footprint = w.footprint;
    fetch.transparency.assign(static_cast<std::size_t>(w.footprint.area()), 1.0f);
    fetch.missing = std::set<int>(w.tiles.begin(), w.tiles.end());
    fetch.arrived.clear();
    sendRequests(frameId, w.block->id, w.footprint, w.tiles, hold, totals);
}

void RendererService::requestNow(std::uint32_t frameId, int block, const std::vector<int>& tiles, FrameTotals& totals) {
    sendRequests(frameId, block, fetches_.at(block).footprint, tiles, false, totals);
}

void RendererService::sendRequests(std::uint32_t frameId, int block, const PixelRect& footprint, const std::vector<int>& tiles,
                                   bool hold, FrameTotals& totals) {
    requests_.resize(compositorSockets_.size(), proto::TransparencyRequest{});
    const auto requestTo = [&](std::size_t c) -> proto::TransparencyRequest& {
        return std::get<proto::TransparencyRequest>(requests_[c]);
    };
    for (std::size_t c = 0; c < requests_.size(); ++c) requestTo(c).pieces.clear();
    for (int t : tiles) {
        const auto owner = static_cast<std::size_t>(session_->tileOwner(t));
        requestTo(owner).pieces.push_back({static_cast<std::uint32_t>(t), intersect(footprint, session_->tiles.rect(t))});
        ++totals.transparencyRequests;
    }
    for (std::size_t c = 0; c < requests_.size(); ++c) {
        proto::TransparencyRequest& request = requestTo(c);
        if (request.pieces.empty()) continue;
        request.frameId = frameId;
        request.blockId = static_cast<std::uint32_t>(block);
        request.holdUntilReady = hold;
        transport_.send(compositorSockets_[c], requests_[c]);
    }
}

bool RendererService::receiveReply(std::uint32_t frameId, std::chrono::milliseconds timeout, FrameTotals& totals,
                                   std::vector<std::pair<int, int>>* arrivals) {
    const auto before = transport_.now();
    auto in = transport_.receive(timeout);
    totals.idleMs += std::chrono::duration<double, std::milli>(transport_.now() - before).count();
    if (!in) return false;
    const auto* reply = std::get_if<proto::TransparencyReply>(&in->message);
    if (!reply) {
        unexpectedDuringFrame(*in, " while waiting for transparency");
        return true;
    }
    const auto found = fetches_.find(static_cast<int>(reply->blockId));
    // Said once a reply, not once a piece.
    const auto ignored = [&](std::uint32_t tileId) {
        if (reply->frameId < frameId)  // from a frame abandoned at a new setup
            log_.debug("ignored a transparency reply of earlier frame %u", reply->frameId);
        else
            log_.warn("ignored a stale or foreign transparency reply (frame %u block %u tile %u)", reply->frameId,
                      reply->blockId, tileId);
    };
    if (reply->frameId != frameId || found == fetches_.end()) {
        ignored(reply->pieces.front().tileId);  // the codec refuses a reply without a piece
        return true;
    }
    TransparencyFetch& fetch = found->second;
    const float* values = reply->transparency.data();
    for (const proto::TransparencyReply::Piece& piece : reply->pieces) {
        const PixelRect& r = piece.rect;
        const float* pieceValues = values;
        values += r.area();
        if (!fetch.missing.count(static_cast<int>(piece.tileId)) || intersect(r, fetch.footprint).area() != r.area()) {
            ignored(piece.tileId);
            continue;
        }
        for (int y = r.y0; y < r.y1; ++y)
            std::copy_n(pieceValues + static_cast<std::size_t>(y - r.y0) * r.width(), r.width(),
                        &fetch.transparency[static_cast<std::size_t>(y - fetch.footprint.y0) * fetch.footprint.width() +
                                            (r.x0 - fetch.footprint.x0)]);
        fetch.missing.erase(static_cast<int>(piece.tileId));
        fetch.arrived[static_cast<int>(piece.tileId)] = piece.exact;
        if (arrivals) arrivals->emplace_back(static_cast<int>(reply->blockId), static_cast<int>(piece.tileId));
    }
    return true;
}

void RendererService::awaitReply(std::uint32_t frameId, int block, FrameTotals& totals,
                                 std::vector<std::pair<int, int>>* arrivals) {
    if (!receiveReply(frameId, options_.replyTimeout, totals, arrivals))
        throw std::runtime_error("frame " + std::to_string(frameId) + ": no transparency reply for block " +
                                 std::to_string(block) + " within " +
                                 std::to_string(options_.replyTimeout.count() / 1000) + " s; a compositor is gone");
}

std::vector<float> RendererService::awaitTransparency(std::uint32_t frameId, int block, FrameTotals& totals) {
    while (!fetches_.at(block).missing.empty()) awaitReply(frameId, block, totals);
    return takeTransparency(block, totals);
}

std::vector<float> RendererService::takeTransparency(int block, FrameTotals& totals) {
    TransparencyFetch& fetch = fetches_.at(block);
    const bool exact = std::all_of(fetch.arrived.begin(), fetch.arrived.end(), [](const auto& a) { return a.second; });
    ++(exact ? totals.blocksExact : totals.blocksStale);
    std::vector<float> transparency = std::move(fetch.transparency);
    fetches_.erase(block);
    return transparency;
}

void RendererService::sendPieces(std::uint32_t frameId, int block, const PixelRect& footprint,
                                 const std::vector<int>& tiles, const SubImage* sub) {
    // One subimage per compositor, with the block's pieces in its tiles.
    subimages_.resize(compositorSockets_.size(), proto::Subimage{});
    const auto subimageTo = [&](std::size_t c) -> proto::Subimage& { return std::get<proto::Subimage>(subimages_[c]); };
    for (std::size_t c = 0; c < subimages_.size(); ++c) {
        subimageTo(c).pieces.clear();
        subimageTo(c).pixels.clear();
    }
    for (int t : tiles) {
        proto::Subimage& out = subimageTo(static_cast<std::size_t>(session_->tileOwner(t)));
        PixelRect box;
        if (sub) {
            // Only the bounding rectangle of the non-blank pixels travels (paper phase 5).
            const PixelRect area = intersect(footprint, session_->tiles.rect(t));
            box = {area.x1, area.y1, area.x0, area.y0};
            for (int y = area.y0; y < area.y1; ++y)
                for (int x = area.x0; x < area.x1; ++x) {
                    const float* p = sub->at(x, y);
                    if (p[0] == 0.0f && p[1] == 0.0f && p[2] == 0.0f && p[3] == 1.0f) continue;
                    box.x0 = std::min(box.x0, x);
                    box.y0 = std::min(box.y0, y);
                    box.x1 = std::max(box.x1, x + 1);
                    box.y1 = std::max(box.y1, y + 1);
                }
            if (box.isEmpty()) box = PixelRect{};
            for (int y = box.y0; y < box.y1; ++y)
                out.pixels.insert(out.pixels.end(), sub->at(box.x0, y), sub->at(box.x0, y) + 4 * box.width());
        }
        out.pieces.push_back({static_cast<std::uint32_t>(t), box});
    }
    for (std::size_t c = 0; c < subimages_.size(); ++c) {
        proto::Subimage& out = subimageTo(c);
        if (out.pieces.empty()) continue;
        out.frameId = frameId;
        out.blockId = static_cast<std::uint32_t>(block);
        out.culled = sub == nullptr;
        out.encoding = session_->setup.subimageEncoding;
        transport_.send(compositorSockets_[c], subimages_[c]);
    }
}

}  // namespace ertvr::service
