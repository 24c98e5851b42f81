#include "image_file.hpp"
#include "image_reader.hpp"

#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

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
std::string fileBytes(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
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

TEST_CASE("PNG over a transparent background keeps straight alpha; sRGB files are tagged, linear ones not", "[image]") {
    const auto dir = tempDir();
    const Image image = gradientImage();
    const std::array<float, 4> background{0.0f, 0.0f, 0.0f, 0.0f};
    writeImage(image, dir / "t.png", background, PngEncoding::Linear);
    const Image back = readImage(dir / "t.png");
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 7; ++x) {
            const float* p = image.at(x, y);
            CHECK(back.at(x, y)[3] == Approx(p[3]).margin(0.5 / 255 + 1e-6));
            // The file holds straight colour (p / alpha); OpenImageIO multiplies it by alpha as it reads.
            for (int c = 0; c < 3; ++c) CHECK(back.at(x, y)[c] == Approx(p[c]).margin(1.0 / 255));
        }
    writeImage(image, dir / "s.png", {0, 0, 0, 1}, PngEncoding::Srgb);
    CHECK(fileBytes(dir / "s.png").find("sRGB") != std::string::npos);
    CHECK(fileBytes(dir / "t.png").find("sRGB") == std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST_CASE("a PNG encoded in memory holds the pixels of the PNG file", "[image]") {
    const auto dir = tempDir();
    const Image image = gradientImage();
    const std::array<float, 4> background{0.2f, 0.4f, 0.6f, 1.0f};
    const std::vector<unsigned char> png = encodePng(image, background, PngEncoding::Srgb);
    std::ofstream(dir / "memory.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    writeImage(image, dir / "file.png", background, PngEncoding::Srgb);
    const Image fromMemory = readImage(dir / "memory.png"), fromFile = readImage(dir / "file.png");
    REQUIRE(fromMemory.width == 7);
    REQUIRE(fromMemory.height == 5);
    CHECK(fromMemory.rgba == fromFile.rgba);
    std::filesystem::remove_all(dir);
}

TEST_CASE("a write that fails names the file and leaves no file", "[image]") {
    const auto dir = tempDir();
    for (const char* name : {"missing/a.png", "missing/a.exr"})
        CHECK_THROWS_WITH(writeImage(gradientImage(), dir / name, {0, 0, 0, 1}), Catch::Contains(name) && Catch::Contains("write failed"));
    CHECK(std::filesystem::is_empty(dir));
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
