// proto/README.md's message table is the protocol's documentation: its fields and sizes must be the
// ones the codec walks (message_fields.hpp), so a field added, removed or retyped there fails here
// until the table says so too.
#include "message_fields.hpp"

#include <catch2/catch.hpp>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace ertvr::proto;

struct TableRow {
    std::string name, fields;
    std::size_t bytes = 0;
};

std::string trim(const std::string& text) {
    const auto first = text.find_first_not_of(' ');
    if (first == std::string::npos) return "";
    return text.substr(first, text.find_last_not_of(' ') - first + 1);
}

// The rows of the "## Messages" table, by type number: | type | name | direction | fields | bytes |.
std::map<int, TableRow> messageTable() {
    std::ifstream in(std::string(ERTVR_SOURCE_DIR) + "/proto/README.md");
    REQUIRE(in);
    std::map<int, TableRow> rows;
    bool inMessages = false;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("## ", 0) == 0) inMessages = line == "## Messages";
        if (!inMessages || line.size() < 2 || line[0] != '|' || !std::isdigit(static_cast<unsigned char>(line[2]))) continue;
        std::vector<std::string> cells;
        std::stringstream cellsIn(line.substr(1));
        for (std::string cell; std::getline(cellsIn, cell, '|');) cells.push_back(trim(cell));
        REQUIRE(cells.size() == 5);
        std::string fields = cells[3];
        if (fields == "no fields") fields.clear();
        else if (fields.size() >= 2 && fields.front() == '`' && fields.back() == '`') fields = fields.substr(1, fields.size() - 2);
        const int type = std::stoi(cells[0]);
        CHECK(rows.count(type) == 0);
        rows[type] = {cells[1], fields, static_cast<std::size_t>(std::stoul(cells[4]))};
    }
    return rows;
}

}  // namespace

TEST_CASE("proto/README.md lists every message with the fields and sizes the codec walks") {
    const auto rows = messageTable();
    const int types = static_cast<int>(std::variant_size_v<Message>);
    CHECK(static_cast<int>(rows.size()) == types);
    for (int t = 1; t <= types; ++t) {
        const auto type = static_cast<MessageType>(t);
        INFO("message type " << t << " (" << typeName(type) << ")");
        const auto row = rows.find(t);
        REQUIRE(row != rows.end());
        CHECK(row->second.name == typeName(type));
        CHECK(row->second.fields == describeFields(type));
        CHECK(row->second.bytes == minBodyBytes(type));
    }
}

TEST_CASE("The least size of a message is what an encoding with every vector and string empty takes") {
    // Messages whose rules allow every vector and string empty: the encoder's size must be the walk's.
    // (A reply and a subimage need a piece: with one empty piece they are the least size plus it.)
    const std::vector<Message> emptyOnes = {Ready{}, FrameStart{}, RendererFinish{}, TileResult{}, CompositorFinish{}, Error{}, Shutdown{},
                                            SwapPiece{}, Heartbeat{}, Release{}, Occupancy{}, SetupProgress{}};
    constexpr std::size_t kHeaderBytes = 8;
    for (const Message& m : emptyOnes) {
        INFO(typeName(typeOf(m)));
        CHECK(encode(m).size() == kHeaderBytes + minBodyBytes(typeOf(m)));
    }
    constexpr std::size_t kTilePieceBytes = 4 + 16, kExactBytes = 1;
    CHECK(encode(TransparencyReply{0, 0, {{}}, {}}).size() ==
          kHeaderBytes + minBodyBytes(MessageType::TransparencyReply) + kTilePieceBytes + kExactBytes);
    CHECK(encode(Subimage{0, 0, false, PixelEncoding::Float32, {{}}, {}}).size() ==
          kHeaderBytes + minBodyBytes(MessageType::Subimage) + kTilePieceBytes);
    CHECK(minBodyBytes(static_cast<MessageType>(0)) == 0);
    CHECK(describeFields(static_cast<MessageType>(99)).empty());
}
