// Each message's fields in wire order, listed once. The codec's writer and reader (messages.cpp),
// its minimum sizes, the field table of proto/README.md (tests/proto/test_message_table.cpp checks
// it against describe()) and the launcher's stats all walk these lists, so a field added here is
// written, read, sized, documented and reported alike.
//
// fields(v, m) calls v(name, member) for every member in wire order; m is const when walked for
// writing. A member that is itself a struct (a view, a rect's cells, a traffic entry) is walked by its
// own fields(). The one field whose wire form depends on another is a subimage's pixels: the visitor's
// encoded(name, pixels, encoding) takes both.
#pragma once

#include "messages.hpp"

#include <concepts>
#include <cstddef>
#include <string>
#include <type_traits>

namespace ertvr::proto {

// M is T or const T: one list serves the writer (const) and the reader.
template <class M, class T>
concept FieldsOf = std::same_as<std::remove_const_t<M>, T>;

// ---- Parts of messages.

template <class V, FieldsOf<ViewSpec> M>
void fields(V& v, M& m) {
    v("view.kind", m.kind);
    v("view.azimuthDeg", m.azimuthDeg);
    v("view.elevationDeg", m.elevationDeg);
    v("view.distance", m.distance);  // present bool, then the f64 (0 when absent)
    v("view.eye", m.eye);
    v("view.center", m.center);
}

template <class V, FieldsOf<RenderCounters> M>
void fields(V& v, M& m) {
    v("counters.samples", m.samples);
    v("counters.samplesSkippedEmpty", m.samplesSkippedEmpty);
    v("counters.raysCast", m.raysCast);
    v("counters.raysTerminatedEarly", m.raysTerminatedEarly);
    v("counters.pixelsSkippedOpaque", m.pixelsSkippedOpaque);
    v("counters.gradientEvaluations", m.gradientEvaluations);
}

template <class V, FieldsOf<CellBox> M>
void fields(V& v, M& m) {
    v("lo", m.lo);
    v("hi", m.hi);
}

template <class V, FieldsOf<OccupiedBlock> M>
void fields(V& v, M& m) {
    v("block", m.block);
    v("cells", m.cells);
}

template <class V, FieldsOf<TrafficEntry> M>
void fields(V& v, M& m) {
    v("type", m.type);
    v("messages", m.messages);
    v("bytes", m.bytes);
}

template <class V, FieldsOf<TilePiece> M>
void fields(V& v, M& m) {
    v("tileId", m.tileId);
    v("rect", m.rect);
}

template <class V, FieldsOf<TransparencyReply::Piece> M>
void fields(V& v, M& m) {
    v("tileId", m.tileId);
    v("rect", m.rect);
    v("exact", m.exact);
}

template <class V, FieldsOf<TileBatch::Tile> M>
void fields(V& v, M& m) {
    v("tileId", m.tileId);
    v("rect", m.rect);
    v("pixels", m.pixels);
}

// ---- Messages, in MessageType order.

template <class V, FieldsOf<Setup> M>
void fields(V& v, M& m) {
    v("role", m.role);
    v("rank", m.rank);
    v("sceneJson", m.sceneJson);
    v("sceneDir", m.sceneDir);
    v("volumeDims", m.volumeDims);
    v("spacing", m.spacing);
    v("cellSize", m.cellSize);
    v("blockCounts", m.blockCounts);
    v("tileCounts", m.tileCounts);
    v("imageWidth", m.imageWidth);
    v("imageHeight", m.imageHeight);
    v("renderers", m.renderers);
    v("compositors", m.compositors);
    v("blockOwner", m.blockOwner);
    v("tileOwner", m.tileOwner);
    v("compositorEndpoints", m.compositorEndpoints);
    v("ert", m.frame.ert);
    v("threads", m.threads);
    v("prefetch", m.frame.prefetch);
    v("method", m.frame.method);
    v("peerEndpoints", m.peerEndpoints);
    v("marginCells", m.marginCells);
    v("shipBlocks", m.shipBlocks);
    v("subimageEncoding", m.subimageEncoding);
    v("schedule", m.frame.schedule);
    v("readyWaitMs", m.frame.readyWaitMs);
    v("session", m.session);
}

template <class V, FieldsOf<Ready> M>
void fields(V& v, M& m) {
    v("role", m.role);
    v("rank", m.rank);
    v("peakRssBytes", m.peakRssBytes);
    v("blocksLoaded", m.blocksLoaded);
    v("occupied", m.occupied);
}

template <class V, FieldsOf<FrameStart> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("view", m.view);
    v("splits", m.splits);
}

template <class V, FieldsOf<TransparencyRequest> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("blockId", m.blockId);
    v("holdUntilReady", m.holdUntilReady);
    v("pieces", m.pieces);
}

template <class V, FieldsOf<TransparencyReply> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("blockId", m.blockId);
    v("pieces", m.pieces);
    v("transparency", m.transparency);
}

template <class V, FieldsOf<Subimage> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("blockId", m.blockId);
    v("culled", m.culled);
    v("encoding", m.encoding);
    v("pieces", m.pieces);
    v.encoded("pixels", m.pixels, m.encoding);
}

template <class V, FieldsOf<RendererFinish> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("rank", m.rank);
    v("counters", m.counters);
    v("renderMs", m.renderMs);
    v("blocksRendered", m.blocksRendered);
    v("blocksCulled", m.blocksCulled);
    v("transparencyRequests", m.transparencyRequests);
    v("messagesSent", m.messagesSent);
    v("bytesSent", m.bytesSent);
    v("peakRssBytes", m.peakRssBytes);
    v("traffic", m.traffic);
    v("cpuMs", m.cpuMs);
    v("blocksExact", m.blocksExact);
    v("blocksStale", m.blocksStale);
    v("idleMs", m.idleMs);
}

template <class V, FieldsOf<TileResult> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("tileId", m.tileId);
    v("rect", m.rect);
    v("pixels", m.pixels);
}

template <class V, FieldsOf<CompositorFinish> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("rank", m.rank);
    v("subimagesComposited", m.subimagesComposited);
    v("subimagesBufferedEarly", m.subimagesBufferedEarly);
    v("transparencyRequestsServed", m.transparencyRequestsServed);
    v("messagesReceived", m.messagesReceived);
    v("bytesReceived", m.bytesReceived);
    v("peakRssBytes", m.peakRssBytes);
    v("traffic", m.traffic);
    v("cpuMs", m.cpuMs);
    v("stalenessServedSum", m.stalenessServedSum);
    v("stalenessExactSum", m.stalenessExactSum);
    v("stalenessCount", m.stalenessCount);
    v("requestsHeld", m.requestsHeld);
}

template <class V, FieldsOf<Error> M>
void fields(V& v, M& m) {
    v("code", m.code);
    v("text", m.text);
}

template <class V, FieldsOf<Shutdown> M>
void fields(V&, M&) {}

template <class V, FieldsOf<SwapPiece> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("round", m.round);
    v("rect", m.rect);
    v("pixels", m.pixels);
}

template <class V, FieldsOf<BlockData> M>
void fields(V& v, M& m) {
    v("holding", m.holding);
    v("lo", m.lo);
    v("hi", m.hi);
    v("sourceType", m.sourceType);
    v("values", m.values);  // their own type u8, then the count and the values in that type
}

template <class V, FieldsOf<Heartbeat> M>
void fields(V& v, M& m) {
    v("session", m.session);
}

template <class V, FieldsOf<Release> M>
void fields(V& v, M& m) {
    v("session", m.session);
}

template <class V, FieldsOf<Occupancy> M>
void fields(V& v, M& m) {
    v("cells", m.cells);
}

template <class V, FieldsOf<Restyle> M>
void fields(V& v, M& m) {
    v("sceneJson", m.sceneJson);
    v("imageWidth", m.imageWidth);
    v("imageHeight", m.imageHeight);
}

template <class V, FieldsOf<SetupProgress> M>
void fields(V& v, M& m) {
    v("rank", m.rank);
    v("blocksReady", m.blocksReady);
    v("blocksTotal", m.blocksTotal);
}

template <class V, FieldsOf<TileBatch> M>
void fields(V& v, M& m) {
    v("frameId", m.frameId);
    v("tiles", m.tiles);
}

// The wire form of a message type's fields, in order, as proto/README.md's table lists them:
// "frameId u32, view {view.kind u8, ...}, splits vec<i32>" (a struct's fields in braces).
std::string describeFields(MessageType type);
// The fewest bytes a message of this type takes on the wire (every vector and string empty), the
// header not included.
std::size_t minBodyBytes(MessageType type);

}  // namespace ertvr::proto
