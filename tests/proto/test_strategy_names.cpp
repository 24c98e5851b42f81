// The strategy name tables: every value has one name that parses back to it, no two values share a
// name, and any other text is refused.
#include "strategy_names.hpp"

#include <catch2/catch.hpp>

#include <set>

using namespace ertvr::proto;

namespace {

template <class E>
void checkTable() {
    std::set<std::string> seen;
    for (const auto& [value, name] : StrategyNames<E>::table) {
        INFO(name);
        CHECK(nameOf(value) == name);
        CHECK(parseName<E>(name) == value);
        CHECK(seen.insert(std::string(name)).second);
    }
    CHECK(allNames<E>().size() == StrategyNames<E>::table.size());
    CHECK_FALSE(parseName<E>("").has_value());
    CHECK_FALSE(parseName<E>("Ready").has_value());  // names are exact, case included
    CHECK_FALSE(parseName<E>("sequential").has_value());
}

}  // namespace

TEST_CASE("each strategy value has one name that parses back to it", "[proto][names]") {
    checkTable<Method>();
    checkTable<ErtMode>();
    checkTable<Schedule>();
    CHECK(nameOf(Method::Srclb) == "srclb");
    CHECK(nameOf(ErtMode::None) == "none");
    CHECK(nameOf(Schedule::Paper) == "paper");
}

TEST_CASE("error messages list the names as quoted alternatives", "[proto][names]") {
    CHECK(quotedNames<ErtMode>() == "\"global\", \"local\" or \"none\"");
    CHECK(quotedNames<Schedule>() == "\"paper\" or \"ready\"");
}
