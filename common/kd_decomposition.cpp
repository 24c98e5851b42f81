#include "kd_decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ertvr {

namespace {

std::string cellsText(const std::array<int, 3>& c) {
    return std::to_string(c[0]) + " x " + std::to_string(c[1]) + " x " + std::to_string(c[2]);
}

std::array<int, 3> extent(const CellBox& box) {
    return {box.hi[0] - box.lo[0], box.hi[1] - box.lo[1], box.hi[2] - box.lo[2]};
}

int floorLog2(int n) {
    int k = 0;
    while ((2 << k) <= n) ++k;
    return k;
}

}  // namespace

KdDecomposition::KdDecomposition(const CellGeometry& geometry, int processes)
    : geometry_(geometry), processes_(processes) {
    if (processes < 1) throw std::invalid_argument("SRC: " + std::to_string(processes) + " processes; need at least 1");
    const long long cells = geometry.all().cellCount();
    if (cells < processes)
        throw std::invalid_argument("SRC: " + std::to_string(processes) + " processes need at least " +
                                    std::to_string(processes) + " macrocells but the volume has only " +
                                    std::to_string(cells) + " (" + cellsText(geometry.cells()) +
                                    " macrocells of " + std::to_string(geometry.cellSize()) + " voxels)");
    leaf_.resize(static_cast<std::size_t>(processes));
    int nextProcess = 0;
    build(geometry.all(), processes, 1 << floorLog2(processes), nextProcess);
    for (int n : internal_) nominal_.push_back(nodes_[static_cast<std::size_t>(n)].plane);
    for (int n : leaf_) nominalBox_.push_back(nodes_[static_cast<std::size_t>(n)].box);
}

int KdDecomposition::build(const CellBox& box, int q, int groups, int& nextProcess) {
    const int index = static_cast<int>(nodes_.size());
    nodes_.push_back({});
    span_.push_back({nextProcess, nextProcess + q});
    minCells_.push_back({1, 1, 1});
    nodes_.back().box = box;
    if (q == 1) {
        nodes_.back().process = nextProcess;
        leaf_[static_cast<std::size_t>(nextProcess++)] = index;
        return index;
    }
    const std::array<int, 3> size = extent(box);
    if (box.cellCount() < q)
        throw std::invalid_argument("SRC: " + std::to_string(processes_) + " processes over the " +
                                    cellsText(geometry_.cells()) + " macrocells of the volume need a box of " +
                                    cellsText(size) + " macrocells to hold " + std::to_string(q) +
                                    " processes, but it has only " + std::to_string(box.cellCount()));
    int axis = 0;
    for (int a = 1; a < 3; ++a)
        if (size[a] > size[axis]) axis = a;
    // The box holds at least q >= 2 cells, so its longest axis has at least 2.
    const int len = size[axis];
    // Every group of the complete tree gets one or two processes: below a node of `groups` groups
    // there are between groups and 2 * groups processes, and q / 2 keeps both halves in that range.
    const int qLo = q / 2;
    const int lo = box.lo[axis];
    const int plane = std::clamp(lo + (2 * len * qLo + q) / (2 * q), lo + 1, box.hi[axis] - 1);

    internal_.push_back(index);
    CellBox lowerBox = box, upperBox = box;
    lowerBox.hi[axis] = plane;
    upperBox.lo[axis] = plane;
    const int childGroups = std::max(groups / 2, 1);
    const int lower = build(lowerBox, qLo, childGroups, nextProcess);
    const int upper = build(upperBox, q - qLo, childGroups, nextProcess);

    KdNode& node = nodes_[static_cast<std::size_t>(index)];
    node.axis = axis;
    node.plane = plane;
    node.lower = lower;
    node.upper = upper;
    const auto& needLo = minCells_[static_cast<std::size_t>(lower)];
    const auto& needHi = minCells_[static_cast<std::size_t>(upper)];
    auto& need = minCells_[static_cast<std::size_t>(index)];
    for (int a = 0; a < 3; ++a) need[a] = a == axis ? needLo[a] + needHi[a] : std::max(needLo[a], needHi[a]);
    return index;
}

int KdDecomposition::processes() const { return processes_; }

const std::vector<KdNode>& KdDecomposition::nodes() const { return nodes_; }

const std::vector<int>& KdDecomposition::internalNodes() const { return internal_; }

const CellBox& KdDecomposition::box(int process) const {
    return nodes_[static_cast<std::size_t>(leaf_.at(static_cast<std::size_t>(process)))].box;
}

std::vector<int> KdDecomposition::splits() const {
    std::vector<int> planes;
    for (int n : internal_) planes.push_back(nodes_[static_cast<std::size_t>(n)].plane);
    return planes;
}

KdDecomposition KdDecomposition::withSplits(const std::vector<int>& planes) const {
    if (planes.size() != internal_.size())
        throw std::invalid_argument("SRC: " + std::to_string(planes.size()) + " split planes for a tree of " +
                                    std::to_string(internal_.size()) + " splits");
    KdDecomposition moved = *this;
    // Pre-order: a node's box is final before its own plane is checked and cuts it.
    for (std::size_t i = 0; i < internal_.size(); ++i) {
        KdNode& node = moved.nodes_[static_cast<std::size_t>(internal_[i])];
        const int a = node.axis;
        if (planes[i] <= node.box.lo[a] || planes[i] >= node.box.hi[a])
            throw std::invalid_argument("SRC: split " + std::to_string(i) + " at cell " + std::to_string(planes[i]) +
                                        " leaves a side empty: it must lie strictly inside cells [" +
                                        std::to_string(node.box.lo[a]) + ", " + std::to_string(node.box.hi[a]) +
                                        ") along " + "xyz"[a]);
        node.plane = planes[i];
        CellBox& lower = moved.nodes_[static_cast<std::size_t>(node.lower)].box;
        CellBox& upper = moved.nodes_[static_cast<std::size_t>(node.upper)].box;
        lower = upper = node.box;
        lower.hi[a] = planes[i];
        upper.lo[a] = planes[i];
    }
    return moved;
}

double KdDecomposition::subtreeMs(int node, const std::vector<double>& renderMs) const {
    const auto& span = span_[static_cast<std::size_t>(node)];
    double sum = 0;
    for (int p = span[0]; p < span[1]; ++p) sum += renderMs[static_cast<std::size_t>(p)];
    return sum;
}

std::vector<int> KdDecomposition::balancedSplits(const std::vector<double>& renderMs, int marginCells) const {
    if (renderMs.size() != static_cast<std::size_t>(processes_))
        throw std::invalid_argument("SRCLB: " + std::to_string(renderMs.size()) + " render times for " +
                                    std::to_string(processes_) + " processes");
    if (marginCells < 0) throw std::invalid_argument("SRCLB: negative margin " + std::to_string(marginCells));

    std::vector<CellBox> range(nodes_.size());
    range[0] = nodes_[0].box;
    std::vector<int> planes;
    for (std::size_t i = 0; i < internal_.size(); ++i) {
        const int n = internal_[i];
        const KdNode& node = nodes_[static_cast<std::size_t>(n)];
        const int a = node.axis;
        const double lo = range[static_cast<std::size_t>(n)].lo[a], hi = range[static_cast<std::size_t>(n)].hi[a];
        const int current = node.plane;
        const double cellsLo = current - node.box.lo[a], cellsHi = node.box.hi[a] - current;
        const double msLo = subtreeMs(node.lower, renderMs), msHi = subtreeMs(node.upper, renderMs);

        int plane = current;
        if (msLo > 0 && msHi > 0 && cellsLo > 0 && cellsHi > 0) {
            // Time per slab of cells: msLo / cellsLo below the current plane, msHi / cellsHi above
            // it, also where the (moved) range reaches beyond the measured box. The plane goes where
            // the lower side gets its processes' share of the range's total time.
            const double rateLo = msLo / cellsLo, rateHi = msHi / cellsHi;
            const double below = std::max(0.0, std::min<double>(current, hi) - lo) * rateLo;
            const double above = std::max(0.0, hi - std::max<double>(current, lo)) * rateHi;
            const auto& span = span_[static_cast<std::size_t>(node.lower)];
            const double share = static_cast<double>(span[1] - span[0]) /
                                 (span_[static_cast<std::size_t>(n)][1] - span_[static_cast<std::size_t>(n)][0]);
            const double target = share * (below + above);
            const double x = target <= below ? lo + target / rateLo : std::max<double>(current, lo) + (target - below) / rateHi;
            plane = static_cast<int>(std::lround(x));
        }
        const int nominal = nominal_[i];
        plane = std::clamp(plane, nominal - marginCells, nominal + marginCells);
        // Strictly inside the range, and more: each side keeps the cells its own splits need along
        // this axis, so the subtrees below stay splittable. The nominal tree has them, and a parent
        // moved by at most the margin leaves this range compatible with the margin clamp above.
        plane = std::clamp(plane, static_cast<int>(lo) + minCells_[static_cast<std::size_t>(node.lower)][a],
                           static_cast<int>(hi) - minCells_[static_cast<std::size_t>(node.upper)][a]);
        planes.push_back(plane);

        CellBox& lower = range[static_cast<std::size_t>(node.lower)];
        CellBox& upper = range[static_cast<std::size_t>(node.upper)];
        lower = upper = range[static_cast<std::size_t>(n)];
        lower.hi[a] = plane;
        upper.lo[a] = plane;
    }
    return planes;
}

CellBox KdDecomposition::holdings(int process, int marginCells) const {
    CellBox box = nominalBox_.at(static_cast<std::size_t>(process));
    const auto& cells = geometry_.cells();
    // A face inside the grid is some split's plane, which balancing moves by at most the margin.
    for (int a = 0; a < 3; ++a) {
        if (box.lo[a] > 0) box.lo[a] = std::max(0, box.lo[a] - marginCells);
        if (box.hi[a] < cells[a]) box.hi[a] = std::min(cells[a], box.hi[a] + marginCells);
    }
    return box;
}

bool KdDecomposition::lowerIsFront(int node, const Camera& camera, const std::array<double, 3>& spacing) const {
    const KdNode& n = nodes_.at(static_cast<std::size_t>(node));
    if (n.axis < 0) throw std::invalid_argument("SRC: node " + std::to_string(node) + " is a leaf and has no split");
    const int a = n.axis;
    // A ray crossing the plane does so in the direction of its own component along the axis: for
    // orthographic views that is forward's for every ray (0: no ray crosses, any order is right),
    // for perspective views rays leave the eye, so the eye's side comes first.
    if (camera.projection() == Projection::Orthographic) return camera.forward()[a] >= 0.0;
    return camera.eye()[a] <= geometry_.plane(a, n.plane) * spacing[a];
}

namespace {

int firstProcess(const std::vector<KdNode>& nodes, int node) {
    while (nodes[static_cast<std::size_t>(node)].axis >= 0) node = nodes[static_cast<std::size_t>(node)].lower;
    return nodes[static_cast<std::size_t>(node)].process;
}

}  // namespace

SwapSchedule binarySwapSchedule(const KdDecomposition& tree, int process, const Camera& camera,
                                const std::array<double, 3>& spacing, const PixelRect& image) {
    const std::vector<KdNode>& nodes = tree.nodes();
    if (process < 0 || process >= tree.processes())
        throw std::invalid_argument("binary swap: process " + std::to_string(process) + " of " +
                                    std::to_string(tree.processes()));
    const int k = floorLog2(tree.processes());

    // Root-to-leaf path; processes are numbered in order, so the upper child holds the process
    // exactly when the process is at least the upper subtree's first.
    std::vector<int> path{0};
    std::vector<bool> upperSide;  // upperSide[i]: path[i + 1] is path[i]'s upper child
    while (nodes[static_cast<std::size_t>(path.back())].axis >= 0) {
        const KdNode& n = nodes[static_cast<std::size_t>(path.back())];
        const bool up = process >= firstProcess(nodes, n.upper);
        upperSide.push_back(up);
        path.push_back(up ? n.upper : n.lower);
    }

    SwapSchedule schedule;
    PixelRect rect = image;
    if (static_cast<int>(path.size()) == k + 2) {
        // A fold pair: the pair's node sits at depth k, its two leaves below it.
        const int pair = path[static_cast<std::size_t>(k)];
        const KdNode& n = nodes[static_cast<std::size_t>(pair)];
        const bool lowerFront = tree.lowerIsFront(pair, camera, spacing);
        SwapStep step;
        step.round = -1;
        if (upperSide[static_cast<std::size_t>(k)]) {
            step.kind = SwapStep::Kind::SendAll;
            step.partner = nodes[static_cast<std::size_t>(n.lower)].process;
            step.send = image;
            // Nothing is composited here; the flag still tells where the partner lies, the mirror of
            // the partner's ReceiveAll.
            step.partnerInFront = lowerFront;
            schedule.steps.push_back(step);
            schedule.finalPiece = PixelRect{};
            return schedule;
        }
        step.kind = SwapStep::Kind::ReceiveAll;
        step.partner = nodes[static_cast<std::size_t>(n.upper)].process;
        step.keep = image;
        step.partnerInFront = !lowerFront;
        schedule.steps.push_back(step);
    }

    for (int j = 0; j < k; ++j) {
        const int depth = k - 1 - j;
        const int split = path[static_cast<std::size_t>(depth)];
        const KdNode& n = nodes[static_cast<std::size_t>(split)];
        const bool up = upperSide[static_cast<std::size_t>(depth)];
        // The partner group is the mirror of this one across `split`: same turns below it.
        int other = up ? n.lower : n.upper;
        for (int d = depth + 1; d < k; ++d) {
            const KdNode& o = nodes[static_cast<std::size_t>(other)];
            other = upperSide[static_cast<std::size_t>(d)] ? o.upper : o.lower;
        }

        PixelRect first = rect, second = rect;
        if (rect.width() > rect.height()) {
            first.x1 = second.x0 = rect.x0 + rect.width() / 2;
        } else {
            first.y1 = second.y0 = rect.y0 + rect.height() / 2;
        }
        const bool lowerFront = tree.lowerIsFront(split, camera, spacing);
        SwapStep step;
        step.kind = SwapStep::Kind::Exchange;
        step.partner = firstProcess(nodes, other);
        step.round = j;
        step.keep = up ? second : first;
        step.send = up ? first : second;
        step.partnerInFront = up ? lowerFront : !lowerFront;
        schedule.steps.push_back(step);
        rect = step.keep;
    }
    schedule.finalPiece = rect;
    return schedule;
}

}  // namespace ertvr
