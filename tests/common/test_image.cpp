#include "image_file.hpp"

#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <filesystem>
#include <random>

using namespace ertvr;

namespace {
std::filesystem::path tempDir() { return test::tempDir("ertvr-image-"); }
Image gradientImage() {
    Image image(7, 5);
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 7; ++x) {
            float* p = image.at(x, y);
            const float a = (x + 1) / 8.0f;
            p[0] = a * x / 6.0f;
            p[1] = a * y / 4.0f;
            p[2] = a * 0.5f;
            p[3] = a;
        }
    return image;
}
}  // namespace

TEST_CASE("EXR round-trips premultiplied linear RGBA exactly", "[image]") {
    const auto dir = tempDir();
    const Image image = gradientImage();
    writeImage(image, dir / "a.exr", {0, 0, 0, 1});
    const Image back = readImage(dir / "a.exr");
    REQUIRE(back.width == 7);
    REQUIRE(back.height == 5);
    for (std::size_t i = 0; i < image.rgba.size(); ++i) CHECK(back.rgba[i] == image.rgba[i]);
    std::filesystem::remove_all(dir);
}

TEST_CASE("PNG holds the frame over the background, sRGB or linear encoded", "[image]") {
    const auto dir = tempDir();
    const Image image = gradientImage();
    const std::array<float, 4> background{0.2f, 0.4f, 0.6f, 1.0f};
    writeImage(image, dir / "s.png", background, PngEncoding::Srgb);
    writeImage(image, dir / "l.png", background, PngEncoding::Linear);
    const Image srgb = readImage(dir / "s.png"), linear = readImage(dir / "l.png");
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 7; ++x) {
            const float* p = image.at(x, y);
            for (int c = 0; c < 3; ++c) {
                const float over = p[c] + (1 - p[3]) * background[c];
                CHECK(linear.at(x, y)[c] == Approx(over).margin(0.5 / 255 + 1e-6));
                CHECK(srgb.at(x, y)[c] == Approx(encodeSrgb(over)).margin(0.5 / 255 + 1e-6));
            }
        }
    std::filesystem::remove_all(dir);
}

TEST_CASE("an unsupported extension is an error and leaves no file", "[image]") {
    const auto dir = tempDir();
    CHECK_THROWS_WITH(writeImage(gradientImage(), dir / "a.bmpx", {0, 0, 0, 1}), Catch::Contains("a.bmpx"));
    CHECK(std::filesystem::is_empty(dir));
    std::filesystem::remove_all(dir);
}

TEST_CASE("sRGB encoding follows the standard curve", "[image]") {
    CHECK(encodeSrgb(0.0f) == 0.0f);
    CHECK(encodeSrgb(1.0f) == Approx(1.0f));
    CHECK(encodeSrgb(0.0031308f) == Approx(0.04045f).margin(1e-5));
    CHECK(encodeSrgb(0.5f) == Approx(0.735357f).margin(1e-5));
}
