// A rectangle of pixels, half-open: row 0 is the top of the image.
#pragma once

namespace ertvr {

// Pixels [x0, x1) x [y0, y1).
struct PixelRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    int width() const { return x1 - x0; }
    int height() const { return y1 - y0; }
    long long area() const { return static_cast<long long>(width()) * height(); }
    bool isEmpty() const { return x1 <= x0 || y1 <= y0; }
};

}  // namespace ertvr
