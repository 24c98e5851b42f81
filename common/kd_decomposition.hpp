// The block-block decomposition of SRC and SRCLB (Hsu's segmented ray casting, as the paper runs
// it): the macrocell grid cut by recursive bisection into p contiguous boxes, one per process, and
// the binary-swap compositing schedule that goes with it.
//
// The tree: with p = 2^k + e (0 <= e < 2^k), a complete binary tree of depth k whose 2^k leaves are
// "groups"; e of the groups are split once more into two processes (a fold pair). Every internal
// node splits its box along its longest axis (in cells) at a cell plane, in proportion to the number
// of processes under each child, so boxes are as even as possible. Processes are numbered by an
// in-order walk of the leaves (lower side first). Because every split is a plane, the front-to-back
// order of any two subtrees is known from the camera alone, for orthographic and perspective views.
#pragma once

#include "camera.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"

#include <vector>

namespace ertvr {

struct KdNode {
    CellBox box;
    int axis = -1;        // split axis; -1 for a leaf
    int plane = 0;        // split at this cell index: lower child gets [box.lo, plane), upper [plane, box.hi)
    int lower = -1, upper = -1;  // child node indices
    int process = -1;     // for leaves
};

class KdDecomposition {
public:
    // Throws std::invalid_argument when processes < 1 or the grid has fewer cells than processes
    // along the axes the splits need ("SRC: 8 processes need ... but the volume has only ... macrocells").
    KdDecomposition(const CellGeometry& geometry, int processes);

    int processes() const;
    const std::vector<KdNode>& nodes() const;  // nodes()[0] is the root
    // Indices of the internal nodes in a fixed order (pre-order): the order of split planes in
    // splits() / withSplits().
    const std::vector<int>& internalNodes() const;
    const CellBox& box(int process) const;  // the process's box with the current splits

    // SRCLB: the current split planes, one per internal node in internalNodes() order.
    std::vector<int> splits() const;
    // The same tree with other split planes (each must leave both children non-empty). Throws
    // std::invalid_argument otherwise.
    KdDecomposition withSplits(const std::vector<int>& planes) const;

    // SRCLB: new split planes that balance the measured render time of the two sides of every split
    // (renderMs per process, measured with the current splits), each plane kept within `marginCells`
    // of this decomposition's NOMINAL plane (the one the constructor chose) and strictly inside its
    // (possibly moved) parent range. Top-down: a moved parent plane changes its children's ranges.
    // Cost model: time per cell slab is uniform on each side of a split.
    std::vector<int> balancedSplits(const std::vector<double>& renderMs, int marginCells) const;
    // The box a process must hold so that any balancedSplits() result stays inside it: its nominal box
    // grown by marginCells on every face that is a split plane (clamped to the grid).
    CellBox holdings(int process, int marginCells) const;

    // True when, along rays of this camera, the subtree `lower` of `node` comes before `upper`.
    bool lowerIsFront(int node, const Camera& camera, const std::array<double, 3>& spacing) const;

private:
    // Appends the subtree of q processes under `groups` groups of the complete tree (pre-order) and
    // returns its node index; leaves take process ids from nextProcess on.
    int build(const CellBox& box, int q, int groups, int& nextProcess);
    double subtreeMs(int node, const std::vector<double>& renderMs) const;

    CellGeometry geometry_;
    int processes_;
    std::vector<KdNode> nodes_;
    std::vector<int> internal_;                 // pre-order
    std::vector<int> leaf_;                     // leaf node of each process
    std::vector<std::array<int, 2>> span_;      // per node: its processes [first, end)
    // Per node: the fewest cells along each axis its box can have with every split below it
    // leaving both sides non-empty.
    std::vector<std::array<int, 3>> minCells_;
    std::vector<int> nominal_;                  // the constructor's planes, internal_ order
    std::vector<CellBox> nominalBox_;           // the constructor's box of each process
};

// One process's part in binary-swap compositing (Ma et al.), with the extra processes of a
// non-power-of-two p folded into their partners first.
struct SwapStep {
    enum class Kind { SendAll, ReceiveAll, Exchange } kind;
    int partner = -1;
    int round = 0;            // -1 for the fold step, 0..k-1 for exchanges
    PixelRect send;           // Exchange: the half this process gives away; SendAll: the whole image
    PixelRect keep;           // Exchange/ReceiveAll: the part this process keeps and receives into
    bool partnerInFront = false;  // composite partner's pixels in front of this process's own
};

struct SwapSchedule {
    std::vector<SwapStep> steps;  // in order
    PixelRect finalPiece;         // the part of the image this process holds at the end (empty for a folded-away process)
};

// The schedule of `process` for one frame: the fold step if its group has two processes (the upper one
// of a fold pair sends everything to the lower one), then k exchange rounds between groups, round j
// pairing groups that differ in bit j (the deepest split first); each round halves the kept rectangle
// along its longer side, the group with bit j = 0 keeping the first (top or left) half.
// Over all processes the final pieces tile `image` exactly.
SwapSchedule binarySwapSchedule(const KdDecomposition& tree, int process, const Camera& camera,
                                const std::array<double, 3>& spacing, const PixelRect& image);

}  // namespace ertvr
