// The wire protocol between the launcher, the renderer processes (RP) and the compositor processes
// (CP): one struct per message, and encode/decode to and from the bytes of one ZeroMQ frame.
//
// Every message is little-endian on the wire whatever the host: an 8-byte header (magic, version,
// type) and then the struct's fields in declaration order (README.md has the table). decode trusts
// nothing: every count, enum, rectangle and cross-field constraint is checked and a violation throws
// ProtocolError naming the message type and the field. encode applies the same checks, so a sender
// finds its own mistake and whatever encode produces, decode accepts.
#pragma once

#include "frame_options.hpp"
#include "pixel_encoding.hpp"
#include "macrocell_grid.hpp"   // CellBox
#include "pixel_rect.hpp"
#include "render_counters.hpp"
#include "scene.hpp"            // ViewSpec
#include "volume.hpp"           // VoxelRegion, VoxelType

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ertvr::proto {

inline constexpr std::uint16_t kVersion = 10;
inline constexpr std::uint32_t kMagic = 0x56545245;  // "ERTV" little-endian
inline constexpr std::size_t kMaxMessageBytes = std::size_t(512) << 20;

enum class MessageType : std::uint16_t {
    Setup = 1,
    Ready,
    FrameStart,
    TransparencyRequest,
    TransparencyReply,
    Subimage,
    RendererFinish,
    TileResult,
    CompositorFinish,
    Error,
    Shutdown,
    SwapPiece,
    BlockData,
    Heartbeat,
    Release,
    Occupancy,
    Restyle,
    SetupProgress,
    TileBatch
};
enum class Role : std::uint8_t { Renderer = 0, Compositor = 1 };

// Launcher -> every RP and CP, once before the first frame.
struct Setup {
    static constexpr MessageType kType = MessageType::Setup;
    static constexpr std::string_view kName = "setup";
    Role role = Role::Renderer;
    std::uint32_t rank = 0;
    std::string sceneJson;
    std::string sceneDir;
    std::array<std::int32_t, 3> volumeDims{};
    std::array<double, 3> spacing{};
    std::int32_t cellSize = 0;
    std::array<std::int32_t, 3> blockCounts{};
    std::array<std::int32_t, 2> tileCounts{};
    std::int32_t imageWidth = 0, imageHeight = 0;
    std::uint32_t renderers = 0, compositors = 0;
    std::vector<std::int32_t> blockOwner, tileOwner;
    std::vector<std::string> compositorEndpoints;
    // The method, ERT mode, schedule and knobs (on the wire among the fields below, in the order
    // message_fields.hpp lists them).
    FrameOptions frame;
    std::uint32_t threads = 1;
    // SRC and SRCLB (then compositors is 0 and the tile and block owner lists are empty): every
    // renderer's endpoint, for binary swap, and SRCLB's margin in macrocells.
    std::vector<std::string> peerEndpoints;
    std::int32_t marginCells = 0;
    // The launcher ships every renderer the voxels it needs (BlockData) after this setup, so renderers
    // need no access to the volume's file; otherwise each renderer reads its boxes itself.
    bool shipBlocks = false;
    // The precision of the subimages renderers send (the compositors composite in float either way).
    PixelEncoding subimageEncoding = PixelEncoding::Float32;
    // The launcher's session ("ID@HOST"): a service in another launcher's live session refuses this
    // setup (Error kErrorBusy); its heartbeats carry the same id.
    std::string session;
};

// A block's cells that are not empty space (MacrocellGrid::occupiedBox): empty when it has none.
struct OccupiedBlock {
    std::uint32_t block = 0;
    CellBox cells;
};

// Service -> launcher, after Setup.
struct Ready {
    static constexpr MessageType kType = MessageType::Ready;
    static constexpr std::string_view kName = "ready";
    Role role = Role::Renderer;
    std::uint32_t rank = 0;
    std::uint64_t peakRssBytes = 0;
    // Renderer: the blocks it read (or was shipped) for this setup; a new setup of the same session
    // (a recovery, a rejoin) keeps the bricks it still owns.
    std::uint32_t blocksLoaded = 0;
    // Renderer, paper's method: each of its blocks' occupied cells, from its voxels and the transfer
    // function (only a holder of the voxels can tell); the launcher passes them on in Occupancy.
    std::vector<OccupiedBlock> occupied;
};

// Launcher -> all.
struct FrameStart {
    static constexpr MessageType kType = MessageType::FrameStart;
    static constexpr std::string_view kName = "frame_start";
    std::uint32_t frameId = 0;
    ViewSpec view;
    // SRCLB: the split planes of the block-block decomposition for this frame (empty: nominal).
    std::vector<std::int32_t> splits;
};

// A block's footprint cut to one tile, or a rectangle within it: the unit the compositors serve and
// composite. A request, a reply and a subimage each carry the pieces of one block that one compositor
// owns, so that a block costs each compositor one message each way, not one a tile.
struct TilePiece {
    std::uint32_t tileId = 0;
    PixelRect rect;
};

// RP -> CP: the transparency of a block's pieces in this compositor's tiles (at least one).
// holdUntilReady: the compositor answers a piece only once the block is ready for its tile (every block
// in front of it in list M composited), instead of at once; a later request for the same (block, tile)
// without it replaces the held one, so each (block, tile) gets one reply per frame.
struct TransparencyRequest {
    static constexpr MessageType kType = MessageType::TransparencyRequest;
    static constexpr std::string_view kName = "transparency_request";
    std::uint32_t frameId = 0, blockId = 0;
    bool holdUntilReady = false;
    std::vector<TilePiece> pieces;
};

// CP -> RP: the transparency of the pieces of one block answered together (at least one): those
// answered at once, or those that became ready while the compositor handled one message. One float
// per pixel of each piece's rect, row by row, the pieces one after another. exact: every block in
// front of this one in the tile's list M was composited when the reply was made (otherwise the values
// are an upper bound).
struct TransparencyReply {
    static constexpr MessageType kType = MessageType::TransparencyReply;
    static constexpr std::string_view kName = "transparency_reply";
    struct Piece {
        std::uint32_t tileId = 0;
        PixelRect rect;
        bool exact = false;
    };
    std::uint32_t frameId = 0, blockId = 0;
    std::vector<Piece> pieces;
    std::vector<float> transparency;
};

// RP -> CP: a block's subimage in each of this compositor's tiles it covers (at least one). A piece's
// rect is the bounding rectangle of the non-blank pixels of the block's footprint in that tile (may
// be empty); 4 floats per pixel (r, g, b premultiplied, T), row by row, the pieces one after another.
// In memory the pixels are floats; on the wire each channel takes the precision of `encoding`
// (encode rounds, decode widens back to float). culled: the block was not rendered (everything in
// front of it opaque), and every rect is empty.
struct Subimage {
    static constexpr MessageType kType = MessageType::Subimage;
    static constexpr std::string_view kName = "subimage";
    std::uint32_t frameId = 0, blockId = 0;
    bool culled = false;
    PixelEncoding encoding = PixelEncoding::Float32;
    std::vector<TilePiece> pieces;
    std::vector<float> pixels;
};

// RP -> every CP and the launcher.
// Messages and bytes of one message type, in the reporting process's sending (renderer) or
// receiving (compositor) direction.
struct TrafficEntry {
    MessageType type = MessageType::Setup;
    std::uint64_t messages = 0, bytes = 0;
};

struct RendererFinish {
    static constexpr MessageType kType = MessageType::RendererFinish;
    static constexpr std::string_view kName = "renderer_finish";
    std::uint32_t frameId = 0, rank = 0;
    RenderCounters counters;
    double renderMs = 0;
    std::uint32_t blocksRendered = 0, blocksCulled = 0;
    std::uint64_t transparencyRequests = 0, messagesSent = 0, bytesSent = 0, peakRssBytes = 0;
    std::vector<TrafficEntry> traffic;  // sent, per message type
    double cpuMs = 0;                   // CPU time of the renderer process during the frame
    // Global ERT: blocks (rendered or culled) whose transparency replies were all exact, or not all;
    // and the time spent waiting for transparency replies.
    std::uint32_t blocksExact = 0, blocksStale = 0;
    double idleMs = 0;
};

// SRC and SRCLB RP -> launcher, its final binary-swap piece: 4 floats per pixel (r, g, b, T), row by row.
struct TileResult {
    static constexpr MessageType kType = MessageType::TileResult;
    static constexpr std::string_view kName = "tile_result";
    std::uint32_t frameId = 0, tileId = 0;
    PixelRect rect;
    std::vector<float> pixels;
};

// CP -> launcher: finished tiles, as many as fit kTileBatchPixelBytes of pixels (at least one), each
// as a TileResult's rect and pixels. One message for hundreds of small tiles, where a message each
// cost about 11 us.
struct TileBatch {
    static constexpr MessageType kType = MessageType::TileBatch;
    static constexpr std::string_view kName = "tile_batch";
    struct Tile {
        std::uint32_t tileId = 0;
        PixelRect rect;
        std::vector<float> pixels;
    };
    std::uint32_t frameId = 0;
    std::vector<Tile> tiles;
};
// A batch's pixel bytes at most, unless its one tile is larger: bounds the copy each message costs
// the sender and the receiver.
inline constexpr std::size_t kTileBatchPixelBytes = std::size_t(1) << 20;

// CP -> launcher.
struct CompositorFinish {
    static constexpr MessageType kType = MessageType::CompositorFinish;
    static constexpr std::string_view kName = "compositor_finish";
    std::uint32_t frameId = 0, rank = 0;
    std::uint64_t subimagesComposited = 0, subimagesBufferedEarly = 0, transparencyRequestsServed = 0,
                  messagesReceived = 0, bytesReceived = 0, peakRssBytes = 0;
    std::vector<TrafficEntry> traffic;  // received, per message type
    double cpuMs = 0;                   // CPU time of the compositor process during the frame
    // Transparency staleness: over the replies whose block the prefix reached in this frame, the sum
    // of the mean T served over each reply's rect and of the exact mean T there (the prefix's just
    // before that block was composited); mean staleness = (served - exact) / count >= 0.
    double stalenessServedSum = 0, stalenessExactSum = 0;
    std::uint64_t stalenessCount = 0;
    std::uint64_t requestsHeld = 0;  // requests answered only once their block was ready
};

// Error codes: the service failed at what it was asked; or it serves another launcher's session.
inline constexpr std::uint32_t kErrorFailed = 1, kErrorBusy = 2;
struct Error {
    static constexpr MessageType kType = MessageType::Error;
    static constexpr std::string_view kName = "error";
    std::uint32_t code = 0;
    std::string text;
};

struct Shutdown {
    static constexpr MessageType kType = MessageType::Shutdown;
    static constexpr std::string_view kName = "shutdown";
};
// SRC/SRCLB, renderer -> renderer during binary swap: the pixels (r, g, b, T) of `rect` for the
// partner of exchange `round` (-1: the fold of an extra process into its partner).
struct SwapPiece {
    static constexpr MessageType kType = MessageType::SwapPiece;
    static constexpr std::string_view kName = "swap_piece";
    std::uint32_t frameId = 0;
    std::int32_t round = 0;
    PixelRect rect;
    std::vector<float> pixels;
};

// The alternatives are in MessageType order (typeOf relies on it).
// Launcher -> renderer after a setup with shipBlocks: the voxels of the box [lo, hi) (x fastest), a
// z-slab of the renderer's holding number `holding` (in the order both sides compute); the scene's
// value mapping is already applied. The values go as the launcher read them, in the file's type
// unless the mapping made fractions (a uint8 share ships its own size, not 4 bytes a voxel), with the
// file's type, so the renderer's brick is the one it would have built from the file.
struct BlockData {
    static constexpr MessageType kType = MessageType::BlockData;
    static constexpr std::string_view kName = "block_data";
    std::uint32_t holding = 0;
    std::array<std::int32_t, 3> lo{}, hi{};
    VoxelType sourceType = VoxelType::Float32;
    VoxelRegion::Values values;
};

// Launcher -> every service, every second from a thread of its own while a run lasts: a service
// that hears none of its session's for its --launcher-timeout knows the launcher is gone and ends the
// session (a service the launcher started, with --die-with-parent, is gone with it already).
struct Heartbeat {
    static constexpr MessageType kType = MessageType::Heartbeat;
    static constexpr std::string_view kName = "heartbeat";
    std::string session;
};

// Launcher -> every service at the end of its run on a shared cluster: the session ends, the service
// frees what it held for it and waits for the next launcher (Shutdown would end the service).
struct Release {
    static constexpr MessageType kType = MessageType::Release;
    static constexpr std::string_view kName = "release";
    std::string session;
};

// Launcher -> every RP and CP after each setup's readies (paper's method), before its first frame:
// every block's occupied cells, by block id. Every process cuts its frame plans' footprints to them
// (FramePlan::make), so they all agree on which pieces a frame has.
struct Occupancy {
    static constexpr MessageType kType = MessageType::Occupancy;
    static constexpr std::string_view kName = "occupancy";
    std::vector<CellBox> cells;
};

// Launcher -> every renderer and compositor between frames of a live session (`ertvr serve`): the
// scene again with another transfer function, render settings, projection or image size, over the
// same volume and macrocells. The renderer rebuilds its transfer table, macrocell classification and
// ray caster from the bricks it holds (no voxel is read again) and answers Ready with blocksLoaded 0
// and its blocks' occupied cells under the new transfer function; a compositor takes the new tile
// grid and camera and answers Ready. Until the Occupancy the launcher then sends, both plan with
// whole blocks.
struct Restyle {
    static constexpr MessageType kType = MessageType::Restyle;
    static constexpr std::string_view kName = "restyle";
    std::string sceneJson;
    std::int32_t imageWidth = 0, imageHeight = 0;
};

// Renderer -> launcher during a setup, after each block it read (or was shipped) has become a brick,
// before its Ready: how many of the blocksTotal it loads for this setup are ready. The launcher shows
// the setup's progress from them and, with shipBlocks, ships a renderer more blocks only as it reports
// the earlier ones done, so neither side queues more than a few blocks.
struct SetupProgress {
    static constexpr MessageType kType = MessageType::SetupProgress;
    static constexpr std::string_view kName = "setup_progress";
    std::uint32_t rank = 0;
    std::uint32_t blocksReady = 0, blocksTotal = 0;
};

using Message = std::variant<Setup, Ready, FrameStart, TransparencyRequest, TransparencyReply, Subimage,
                             RendererFinish, TileResult, CompositorFinish, Error, Shutdown, SwapPiece, BlockData,
                             Heartbeat, Release, Occupancy, Restyle, SetupProgress, TileBatch>;

class ProtocolError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Throws ProtocolError when the message is inconsistent (a pixel count that is not rect area times
// channels, an inverted or out-of-range rect, an invalid Setup) or too big for the wire.
std::vector<std::uint8_t> encode(const Message& message);
// Throws ProtocolError on anything malformed.
Message decode(const std::uint8_t* data, std::size_t size);

MessageType typeOf(const Message& message);
// "setup", "ready", "frame_start", "transparency_request", ...; "unknown" for any other value.
std::string_view typeName(MessageType type);

}  // namespace ertvr::proto
