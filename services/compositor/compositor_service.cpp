#include "compositor_service.hpp"

#include "process_stats.hpp"

#include <algorithm>

namespace ertvr::service {

bool CompositorService::handle(Incoming& in) {
    if (auto* m = std::get_if<proto::Setup>(&in.message)) onSetup(*m);
    else if (auto* f = std::get_if<proto::FrameStart>(&in.message)) onFrameStart(*f);
    else if (auto* o = std::get_if<proto::Occupancy>(&in.message)) onOccupancy(*o);
    else if (auto* restyle = std::get_if<proto::Restyle>(&in.message)) onRestyle(*restyle);
    else if (auto* r = std::get_if<proto::TransparencyRequest>(&in.message)) onTransparencyRequest(in.peer, *r);
    else if (auto* sub = std::get_if<proto::Subimage>(&in.message)) onSubimage(*sub);
    else if (auto* d = std::get_if<proto::RendererFinish>(&in.message)) onRendererFinish(*d);
    else if (std::holds_alternative<proto::Shutdown>(in.message)) return false;
    else ignore(in, "");
    return true;
}

void CompositorService::onSessionEnd() {
    frame_.reset();
    tiles_.clear();
    batches_.clear();
    held_.clear();
    answeredHeld_.clear();
    disconnected_.clear();
    session_.reset();
}

void CompositorService::onSetup(const proto::Setup& setup) {
    if (setup.role != proto::Role::Compositor) throw std::invalid_argument("setup: sent to a compositor for another role");
    log_.setName("ertvr-composite " + std::to_string(setup.rank));
    fault_.onSetup(setup.rank);
    // A setup in the middle of a frame (the launcher lost a service and deals the work again) ends
    // that frame here: whatever still arrives for it is dropped by its frame id.
    if (frame_) {
        log_.warn("frame %u abandoned: a new setup arrived", *frame_);
        abandoned_ = *frame_;
    }
    frame_.reset();
    held_.clear();
    answeredHeld_.clear();
    session_ = std::make_unique<Session>(setup);
    buildTiles();
    log_.info("setup: %d tiles, %d blocks, %u renderers", session_->tiles.count(), session_->blocks.count(), setup.renderers);
    sendToLauncher(proto::Ready{proto::Role::Compositor, setup.rank, peakRssBytes(), 0, {}});
}

void CompositorService::onOccupancy(const proto::Occupancy& o) {
    if (!session_) throw std::runtime_error("occupancy before setup");
    session_->setOccupancy(o);
    sendToLauncher(proto::Ready{proto::Role::Compositor, session_->setup.rank, peakRssBytes(), 0, {}});
}

void CompositorService::onRestyle(const proto::Restyle& restyle) {
    if (!session_) throw std::runtime_error("restyle before setup");
    proto::Setup setup = session_->setup;
    setup.sceneJson = restyle.sceneJson;
    setup.imageWidth = restyle.imageWidth;
    setup.imageHeight = restyle.imageHeight;
    session_ = std::make_unique<Session>(setup);
    frame_.reset();
    buildTiles();
    sendToLauncher(proto::Ready{proto::Role::Compositor, setup.rank, peakRssBytes(), 0, {}});
}

void CompositorService::buildTiles() {
    tiles_.clear();
    batches_.clear();
    batchOf_.clear();
    std::size_t batchBytes = 0;
    for (int t = 0; t < session_->tiles.count(); ++t) {
        if (session_->tileOwner(t) != static_cast<int>(session_->setup.rank)) continue;
        const PixelRect rect = session_->tiles.rect(t);
        tiles_.emplace(t, TileCompositor(t, rect, {})).first->second.onReady([this, t](int block) { answerHeld(t, block); });
        // Tiles go in batches of up to kTileBatchPixelBytes: at 128x128 tiles on 512x512 one message
        // per tile was 16,384 messages a frame from one compositor.
        const std::size_t bytes = 4 * sizeof(float) * static_cast<std::size_t>(std::max<long long>(rect.area(), 0));
        if (batches_.empty() || (batchBytes > 0 && batchBytes + bytes > proto::kTileBatchPixelBytes)) {
            batches_.emplace_back(proto::TileBatch{});
            batchBytes = 0;
        }
        std::get<proto::TileBatch>(batches_.back()).tiles.push_back({static_cast<std::uint32_t>(t), rect, {}});
        batchOf_[t] = batches_.size() - 1;
        batchBytes += bytes;
    }
}

void CompositorService::onFrameStart(const proto::FrameStart& start) {
    if (!session_) throw std::runtime_error("frame start before setup");
    const FramePlan plan = session_->plan(start.view);
    held_.clear();
    answeredHeld_.clear();
    disconnected_.clear();
    batchTilesLeft_.assign(batches_.size(), 0);
    batchSent_.assign(batches_.size(), false);
    for (auto& [t, tile] : tiles_) {
        const std::vector<int> order = plan.blocksOverlapping(session_->tiles, t);
        pieces_.clear();
        for (int block : order) pieces_.push_back(plan.footprints[static_cast<std::size_t>(block)]);
        tile.reset(order, pieces_);
        if (!tile.complete()) ++batchTilesLeft_[batchOf_.at(t)];
    }
    frame_ = start.frameId;
    renderersFinished_ = 0;
    requestsServed_ = 0;
    requestsHeld_ = 0;
    receivedBefore_ = transport_.received();
    cpuBefore_ = transport_.cpuMilliseconds();
    log_.debug("frame %u: %zu tiles", start.frameId, tiles_.size());
    // The launcher starts the renderers only after every compositor has acknowledged the frame, so
    // no request or subimage of this frame can arrive before the frame's lists exist.
    sendToLauncher(proto::Ready{proto::Role::Compositor, session_->setup.rank, peakRssBytes(), 0, {}});
    if (session_->setup.renderers == 0) finishFrame();
}

TileCompositor* CompositorService::tile(std::uint32_t frameId, std::uint32_t tileId, const char* what) {
    if (!frame_ || frameId != *frame_) {
        // The rest of an abandoned frame is expected; anything else is worth a warning.
        if (abandoned_ && frameId == *abandoned_) log_.debug("dropped a %s of abandoned frame %u", what, frameId);
        else log_.warn("dropped a %s for frame %u (current frame %d)", what, frameId, frame_ ? static_cast<int>(*frame_) : -1);
        return nullptr;
    }
    const auto it = tiles_.find(static_cast<int>(tileId));
    if (it == tiles_.end()) {
        log_.warn("dropped a %s for tile %u, which this compositor does not own", what, tileId);
        return nullptr;
    }
    return &it->second;
}

void CompositorService::onTransparencyRequest(const std::string& peer, const proto::TransparencyRequest& request) {
    // A request of another frame is said once, not once a piece (the codec refuses a request without one).
    if (!frame_ || request.frameId != *frame_) {
        (void)tile(request.frameId, request.pieces.front().tileId, "transparency request");
        return;
    }
    for (const proto::TilePiece& piece : request.pieces) onRequestedPiece(peer, request, piece);
    sendReplies();
}

void CompositorService::onRequestedPiece(const std::string& peer, const proto::TransparencyRequest& request,
                                         const proto::TilePiece& piece) {
    TileCompositor* t = tile(request.frameId, piece.tileId, "transparency request");
    if (!t) return;
    const PixelRect clipped = intersect(piece.rect, t->rect());
    if (clipped.x0 != piece.rect.x0 || clipped.y0 != piece.rect.y0 || clipped.x1 != piece.rect.x1 ||
        clipped.y1 != piece.rect.y1) {
        log_.warn("dropped a transparency request whose rectangle leaves tile %u", piece.tileId);
        return;
    }
    const RequestKey key{piece.tileId, request.blockId, peer};
    if (request.holdUntilReady) {
        if (!t->ready(static_cast<int>(request.blockId))) {
            held_[key] = piece;
            return;
        }
        answeredHeld_.insert(key);  // ready already: answered at once, but it was a held request
    } else {
        // A renderer that stopped waiting for a held request: it gets the transparency as it stands,
        // in place of the held reply; if that reply went out meanwhile, it is on its way already.
        if (answeredHeld_.count(key)) return;
        held_.erase(key);
    }
    reply(peer, *t, request.blockId, piece);
}

void CompositorService::reply(const std::string& peer, TileCompositor& t, std::uint32_t block, const proto::TilePiece& piece) {
    std::size_t i = 0;
    while (i < repliesUsed_ &&
           (std::get<proto::TransparencyReply>(replies_[i].message).blockId != block || replies_[i].peer != peer))
        ++i;
    if (i == repliesUsed_) {
        if (repliesUsed_ == replies_.size()) replies_.emplace_back();
        ++repliesUsed_;
        replies_[i].peer = peer;
        auto& fresh = std::get<proto::TransparencyReply>(replies_[i].message);
        fresh.frameId = *frame_;
        fresh.blockId = block;
        fresh.pieces.clear();
        fresh.transparency.clear();
    }
    auto& out = std::get<proto::TransparencyReply>(replies_[i].message);
    const std::size_t offset = out.transparency.size();
    out.transparency.resize(offset + static_cast<std::size_t>(piece.rect.area()));
    const bool exact = t.serve(static_cast<int>(block), piece.rect, out.transparency.data() + offset);
    out.pieces.push_back({piece.tileId, piece.rect, exact});
    ++requestsServed_;
}

void CompositorService::sendReplies() {
    for (std::size_t i = 0; i < repliesUsed_; ++i) {
        const PendingReply& r = replies_[i];
        // A renderer that has gone is the launcher's to notice (its connection watch), which deals its
        // blocks to the others and starts the frame again; the reply itself is worth nothing then.
        if (!transport_.sendTo(router_, r.peer, r.message) && disconnected_.insert(r.peer).second)
            log_.warn("frame %u: a renderer has disconnected; its transparency replies (block %u and any later) "
                      "are not delivered",
                      *frame_, std::get<proto::TransparencyReply>(r.message).blockId);
    }
    repliesUsed_ = 0;
}

void CompositorService::answerHeld(int tileId, int blockId) {
    TileCompositor& t = tiles_.at(tileId);
    const auto tile = static_cast<std::uint32_t>(tileId), block = static_cast<std::uint32_t>(blockId);
    for (auto it = held_.lower_bound({tile, block, std::string()});
         it != held_.end() && std::get<0>(it->first) == tile && std::get<1>(it->first) == block;) {
        reply(std::get<2>(it->first), t, block, it->second);
        ++requestsHeld_;
        answeredHeld_.insert(it->first);
        it = held_.erase(it);
    }
}

void CompositorService::onSubimage(const proto::Subimage& sub) {
    // A subimage of another frame is said once, not once a piece (the codec refuses one without any).
    if (!frame_ || sub.frameId != *frame_) {
        (void)tile(sub.frameId, sub.pieces.front().tileId, "subimage");
        return;
    }
    const float* pixels = sub.pixels.data();
    for (const proto::TilePiece& piece : sub.pieces) {
        const float* piecePixels = pixels;
        pixels += 4 * static_cast<std::size_t>(piece.rect.area());
        TileCompositor* t = tile(sub.frameId, piece.tileId, "subimage");
        if (!t) continue;
        try {
            const bool wasComplete = t->complete();
            t->accept(static_cast<int>(sub.blockId), piece.rect, piecePixels);
            transport_.spent({0, 0, static_cast<std::uint64_t>(piece.rect.area())});
            fault_.countWork();
            const std::size_t b = batchOf_.at(t->tileId());
            if (!wasComplete && t->complete() && --batchTilesLeft_[b] == 0) sendBatch(b);
        } catch (const std::invalid_argument& e) {
            log_.warn("dropped a subimage: %s", e.what());
        }
    }
    // The blocks behind this one that it made ready, in each of its tiles: their held requests'
    // replies, one message per renderer and block.
    sendReplies();
}

void CompositorService::onRendererFinish(const proto::RendererFinish& finish) {
    if (!frame_ || finish.frameId != *frame_) {
        if (!abandoned_ || finish.frameId != *abandoned_) log_.warn("dropped a finish for frame %u", finish.frameId);
        return;
    }
    if (++renderersFinished_ == session_->setup.renderers) finishFrame();
}

void CompositorService::sendBatch(std::size_t b) {
    // The pixels are swapped into the batch, not copied: the frame is done with its complete tiles,
    // and a copy of every tile was a frame's largest transient allocation.
    auto& batch = std::get<proto::TileBatch>(batches_[b]);
    batch.frameId = *frame_;
    for (auto& entry : batch.tiles) tiles_.at(static_cast<int>(entry.tileId)).swapPixels(entry.pixels);
    sendToLauncher(batches_[b]);
    batchSent_[b] = true;
}

void CompositorService::finishFrame() {
    // Every renderer sends its finish after its last subimage on the same connection, so by now every
    // subimage of the frame has arrived: an incomplete tile means one was lost or refused.
    std::uint64_t composited = 0, early = 0;
    for (const auto& [id, t] : tiles_) {
        if (!t.complete())
            throw std::runtime_error("frame " + std::to_string(*frame_) + ": tile " + std::to_string(id) + " has " +
                                     std::to_string(t.composited()) + " subimages composited when all renderers finished");
        composited += t.composited();
        early += t.bufferedEarly();
    }
    for (std::size_t b = 0; b < batches_.size(); ++b)
        if (!batchSent_[b]) sendBatch(b);
    const TrafficByType received = transport_.received().since(receivedBefore_);
    proto::CompositorFinish finish{*frame_, session_->setup.rank, composited, early, requestsServed_,
                                   received.total().messages, received.total().bytes, peakRssBytes(),
                                   received.entries(), transport_.cpuMilliseconds() - cpuBefore_};
    for (const auto& [id, t] : tiles_) {
        finish.stalenessServedSum += t.staleness().servedSum;
        finish.stalenessExactSum += t.staleness().exactSum;
        finish.stalenessCount += t.staleness().count;
    }
    finish.requestsHeld = requestsHeld_;
    sendToLauncher(finish);
    frame_.reset();
}

}  // namespace ertvr::service
