// The frame options on the command line (services/ertvr/frame_options_cli.hpp): one registration
// that every command shares, so its spellings, defaults and checks are tested once here.
#include "frame_options_cli.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <vector>

using namespace ertvr;

namespace {

// Parses `args` (after the program name) into FrameOptions registered with `set`.
proto::FrameOptions parse(std::vector<std::string> args, cli::FrameOptionSet set) {
    CLI::App app("test");
    proto::FrameOptions options;
    cli::addFrameOptions(app, options, set);
    std::vector<const char*> argv{"test"};
    for (const std::string& a : args) argv.push_back(a.c_str());
    app.parse(static_cast<int>(argv.size()), argv.data());
    return options;
}

}  // namespace

TEST_CASE("frame options: the defaults are the documented ones") {
    const proto::FrameOptions o = parse({}, cli::FrameOptionSet::ModesAndKnobs);
    CHECK(o.method == proto::Method::Cyclic);
    CHECK(o.ert == proto::ErtMode::Global);
    CHECK(o.schedule == proto::Schedule::Ready);
    CHECK(o.readyWaitMs == 20);
    CHECK_FALSE(o.prefetch);
}

TEST_CASE("frame options: every option reaches its field") {
    const proto::FrameOptions o = parse({"--ert", "local", "--schedule", "paper", "--ready-wait", "35", "--prefetch"},
                                        cli::FrameOptionSet::ModesAndKnobs);
    CHECK(o.ert == proto::ErtMode::Local);
    CHECK(o.schedule == proto::Schedule::Paper);
    CHECK(o.readyWaitMs == 35);
    CHECK(o.prefetch);
    CHECK(parse({"--ert", "none"}, cli::FrameOptionSet::ModesAndKnobs).ert == proto::ErtMode::None);
}

TEST_CASE("frame options: names and ranges outside the table are refused") {
    CHECK_THROWS_AS(parse({"--ert", "partial"}, cli::FrameOptionSet::ModesAndKnobs), CLI::ValidationError);
    CHECK_THROWS_AS(parse({"--schedule", "Ready"}, cli::FrameOptionSet::ModesAndKnobs), CLI::ValidationError);
    CHECK_THROWS_AS(parse({"--ready-wait", "600001"}, cli::FrameOptionSet::ModesAndKnobs), CLI::ValidationError);
    CHECK_THROWS_AS(parse({"--ready-wait", "-1"}, cli::FrameOptionSet::ModesAndKnobs), CLI::ValidationError);
}

TEST_CASE("frame options: the knobs alone leave the mode and schedule to the command") {
    const proto::FrameOptions o = parse({"--ready-wait", "0", "--prefetch"}, cli::FrameOptionSet::Knobs);
    CHECK(o.readyWaitMs == 0);
    CHECK(o.prefetch);
    CHECK_THROWS_AS(parse({"--ert", "local"}, cli::FrameOptionSet::Knobs), CLI::ExtrasError);
    CHECK_THROWS_AS(parse({"--schedule", "paper"}, cli::FrameOptionSet::Knobs), CLI::ExtrasError);
}

TEST_CASE("frame options: a name option takes every name of its enum") {
    for (const std::string& name : proto::allNames<proto::Method>()) {
        CLI::App app("test");
        proto::Method method = proto::Method::Cyclic;
        cli::addNameOption(app, "--method", method, "");
        std::vector<const char*> argv{"test", "--method", name.c_str()};
        app.parse(static_cast<int>(argv.size()), argv.data());
        CHECK(proto::nameOf(method) == name);
    }
}
