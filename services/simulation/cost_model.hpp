// What the simulation charges for work: the CPU time of a block render is a cost per sample plus
// a cost per ray set up, a compositor's is a cost per subimage pixel composited, and every process
// pays a cost per message it sends and per message it receives (encoding or decoding, the socket
// call). Every other step of the flows (planning a frame, copying transparency) is charged nothing.
// The coefficients are fitted on this machine by timing real block renders and real ZeroMQ messages
// (calibrate, calibrateMessageNs), or given, which makes a simulation repeatable bit for bit.
#pragma once

#include "scene.hpp"
#include "transport.hpp"

#include <array>
#include <cstdint>
#include <string>

namespace ertvr::sim {

struct CostModel {
    double sampleNs = 20;  // one ray-casting sample (interpolation, classification, shading if on)
    double rayNs = 0;      // one ray entering a block (setup, box intersection, writing its pixel)
    double pixelNs = 2;    // one subimage pixel composited (over operator, and the copy into the tile)
    double messageNs = 0;  // one message sent, or one received: at each end

    // Nanoseconds `work` takes, rounded to a whole nanosecond.
    std::int64_t chargeNs(const service::WorkDone& work) const;

    // "SAMPLE_NS,RAY_NS,PIXEL_NS[,MESSAGE_NS]", each >= 0 (MESSAGE_NS left out: 0, as before it was
    // modelled); throws std::invalid_argument naming `option`.
    static CostModel parse(const std::string& text, const std::string& option);
    std::string describe() const;
};

// How calibrate() fitted the model, for the stats.
struct Calibration {
    CostModel model;
    int blockRenders = 0;         // timed block renders in the fit
    double fitErrorTotal = 0;     // relative error of the fitted total time of those renders
    double fitErrorWeighted = 0;  // RMS of each render's relative error, weighted by its time
    double measuredMs = 0;        // their total thread CPU time
};

// Times every block of a `blocks` decomposition of `scene`'s volume rendered at view 0 (each from
// T = 1, on one thread, in thread CPU time; the best of `repeats`), fits time = a * samples + b * rays
// by least squares (b >= 0), and times the compositing of those subimages per pixel. Ordinary least
// squares, because a frame's time is the sum of its renders: small, nearly empty blocks (whose time
// goes to skipping empty macrocells) fit worst, and weigh least.
Calibration calibrate(const Scene& scene, std::array<int, 3> blocks, int repeats = 3);

// The CPU a message costs at one end: `messages` protocol messages (in turn a transparency request,
// a reply of 16x16 values and a subimage of 16x16 pixels, the three of a piece) sent from a DEALER
// to a ROUTER over TCP on loopback between two threads of this process, the process's CPU time
// (both ends and ZeroMQ's I/O threads) over 2 x messages. The best of `repeats`.
double calibrateMessageNs(int messages = 20000, int repeats = 3);

}  // namespace ertvr::sim
