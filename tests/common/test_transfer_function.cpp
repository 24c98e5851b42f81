#include "transfer_function.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace ertvr;
using ertvr::test::point;

TEST_CASE("opacity correction matches 1 - (1 - a0)^dt and stays in [0, 1]", "[transfer_function]") {
    for (double a0 : {0.0, 1e-7, 0.01, 0.3, 0.999999, 1.0})
        for (double dt : {1e-3, 0.25, 1.0, 2.0, 16.0}) {
            const double a = correctOpacity(a0, dt);
            INFO("a0 " << a0 << " dt " << dt);
            REQUIRE(std::isfinite(a));
            CHECK(a >= 0.0);
            CHECK(a <= 1.0);
            CHECK(a == Approx(1.0 - std::pow(1.0 - a0, dt)).epsilon(1e-9).margin(1e-15));
        }
    // Tiny opacities and steps keep their relative accuracy (a naive pow loses it).
    CHECK(correctOpacity(1e-9, 1e-3) == Approx(1e-12).epsilon(1e-6));
    CHECK(correctOpacity(1.0, 1e-3) == 1.0);
}

TEST_CASE("the transfer function is piecewise linear and clamped outside its points", "[transfer_function]") {
    TransferFunctionSpec spec;
    spec.points = {point(10, 0, 0, 0, 0), point(20, 1, 0.5f, 0, 0.5f), point(40, 0, 1, 1, 1)};
    const TransferFunction f(spec);
    CHECK(f.evaluate(0)[3] == 0.0f);
    CHECK(f.evaluate(15)[3] == Approx(0.25));
    CHECK(f.evaluate(30)[1] == Approx(0.75));
    CHECK(f.evaluate(100)[2] == 1.0f);
}

TEST_CASE("the table holds premultiplied corrected values and interpolates between nodes", "[transfer_function]") {
    TransferFunctionSpec spec;
    spec.points = {point(0, 1, 0, 0, 0.0f), point(1, 1, 1, 1, 0.5f)};
    const TransferFunction f(spec);
    const TransferTable table(f, 0.5, 5);  // nodes at 0, 0.25, 0.5, 0.75, 1
    const Rgba atNode = table.lookup(0.5f);
    const double a = correctOpacity(0.25, 0.5);
    CHECK(atNode.a == Approx(a));
    CHECK(atNode.g == Approx(0.5 * a));  // green 0.5 premultiplied
    const Rgba between = table.lookup(0.625f);
    CHECK(between.a == Approx(0.5 * (correctOpacity(0.25, 0.5) + correctOpacity(0.375, 0.5))));
    CHECK(table.lookup(-5.0f).a == 0.0f);
    CHECK(table.lookup(7.0f).a == Approx(correctOpacity(0.5, 0.5)));
}

TEST_CASE("a range is transparent only if no node interpolation reaches from it is opaque", "[transfer_function]") {
    TransferFunctionSpec spec;
    spec.points = {point(0, 0, 0, 0, 0.0f), point(0.5, 0, 0, 0, 0.0f), point(1, 1, 1, 1, 1.0f)};
    const TransferFunction f(spec);
    const TransferTable table(f, 1.0, 11);  // nodes every 0.1; opacity > 0 from node 6 (0.6) on
    CHECK(table.transparentOver(0.0f, 0.45f));
    CHECK_FALSE(table.transparentOver(0.0f, 0.55f));  // interpolates towards node 0.6
    CHECK_FALSE(table.transparentOver(0.7f, 0.8f));
    // Consistency with lookup(): wherever the range is called transparent, lookup gives 0.
    for (float v = 0.0f; v <= 0.5f; v += 0.01f) {
        if (table.transparentOver(v, v)) CHECK(table.lookup(v).a == 0.0f);
    }
}

TEST_CASE("stability: the table never indexes outside itself, even for NaN and infinite values",
          "[transfer_function][stability]") {
    TransferFunctionSpec spec;
    spec.points = {point(0, 1, 0, 0, 0.2f), point(1, 0, 1, 0, 0.8f)};
    const TransferFunction f(spec);
    const TransferTable table(f, 1.0);
    for (float v : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity(), -1e30f, 1e30f}) {
        const Rgba s = table.lookup(v);
        INFO("value " << v);
        CHECK(std::isfinite(s.a));
        CHECK(s.a >= 0.0f);
        CHECK(s.a <= 1.0f);
    }
    CHECK(table.lookup(std::numeric_limits<float>::quiet_NaN()).a == table.lookup(0.0f).a);  // NaN lands on node 0
}
