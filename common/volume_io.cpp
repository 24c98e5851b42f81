#include "volume_io.hpp"

#include "volume_hdf5.hpp"

#include <zlib.h>

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace ertvr {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<unsigned char>;

// Every message reads "<file>: <field>: <what is wrong>", so a user can find the line to fix.
[[noreturn]] void fail(const fs::path& file, std::string_view field, const std::string& what) {
    throw VolumeError(file.string() + ": " + std::string(field) + ": " + what);
}

[[noreturn]] void failErrno(const fs::path& file, std::string_view field) {
    fail(file, field, std::strerror(errno));
}

std::string lowercase(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

bool endsWith(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

std::string_view trim(std::string_view s) {
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first == std::string_view::npos) return {};
    const auto last = s.find_last_not_of(" \t\r\n");
    return s.substr(first, last - first + 1);
}

std::vector<std::string_view> splitWords(std::string_view s) {
    std::vector<std::string_view> words;
    std::size_t pos = 0;
    while (true) {
        pos = s.find_first_not_of(" \t", pos);
        if (pos == std::string_view::npos) break;
        const auto end = std::min(s.find_first_of(" \t", pos), s.size());
        words.push_back(s.substr(pos, end - pos));
        pos = end;
    }
    return words;
}

template <class T>
bool parseNumber(std::string_view s, T& out) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
    return ec == std::errc() && end == s.data() + s.size() && !s.empty();
}

std::string shown(std::string_view s) {
    std::string out = "\"";
    for (const char c : s.substr(0, 40)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
    if (s.size() > 40) out += "...";
    return out + "\"";
}

std::uint64_t sizeOfFile(const fs::path& file, std::string_view field = "cannot open") {
    std::error_code ec;
    const auto size = fs::file_size(file, ec);
    if (ec) fail(file, field, ec.message());
    return size;
}

std::ifstream openInput(const fs::path& file, std::string_view field = "cannot open") {
    errno = 0;
    std::ifstream in(file, std::ios::binary);
    if (!in) fail(file, field, errno ? std::strerror(errno) : "unreadable");
    return in;
}

void readExactly(std::istream& in, unsigned char* out, std::uint64_t n, const fs::path& file) {
    in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(in.gcount()) != n) fail(file, "read", "the file ended early or could not be read");
}

// The data size a header describes. Three dims up to 2^31 can multiply past 2^64, and a product that
// wrapped around could match a small file (found by tests/fuzz), so that is refused, as is a skip
// that adds up past 2^64.
std::uint64_t voxelBytes(const fs::path& file, std::string_view field, const std::array<int, 3>& dims, VoxelType type) {
    std::uint64_t bytes = voxelSize(type);
    for (const int d : dims)
        if (__builtin_mul_overflow(bytes, static_cast<std::uint64_t>(d), &bytes))
            fail(file, field, std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                                  " voxels make more than 2^64 bytes");
    return bytes;
}

std::uint64_t skipPlusData(const fs::path& file, std::string_view field, std::uint64_t skip, std::uint64_t data) {
    std::uint64_t sum = 0;
    if (__builtin_add_overflow(skip, data, &sum))
        fail(file, field, std::to_string(skip) + " skipped bytes and " + std::to_string(data) +
                              " data bytes make more than 2^64 bytes");
    return sum;
}

std::string describeData(const std::array<int, 3>& dims, VoxelType type) {
    return std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " " +
           std::string(toString(type));
}

// ---- samples -----------------------------------------------------------------------------------

template <class T>
T byteSwapped(T v) {
    std::array<unsigned char, sizeof(T)> b;
    std::memcpy(b.data(), &v, sizeof(T));
    std::reverse(b.begin(), b.end());
    std::memcpy(&v, b.data(), sizeof(T));
    return v;
}

bool needsSwap(bool bigEndian) { return bigEndian != (std::endian::native == std::endian::big); }

template <class T, class Out>
void decodeAs(const unsigned char* in, std::size_t count, bool swap, Out* out) {
    for (std::size_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, in + i * sizeof(T), sizeof(T));
        if (swap) v = byteSwapped(v);
        out[i] = static_cast<Out>(v);
    }
}

// What turns stored samples into values besides their type: byte order and the rescale a file asks for.
struct SampleCoding {
    bool bigEndian = false;
    std::optional<std::array<float, 2>> rescale;  // value = stored * slope + intercept (NIfTI scl_slope, scl_inter)
};

void decodeSamples(const unsigned char* in, std::size_t count, VoxelType type, const SampleCoding& coding, float* out) {
    const bool swap = needsSwap(coding.bigEndian);
    switch (type) {
        case VoxelType::UInt8: decodeAs<std::uint8_t>(in, count, false, out); break;
        case VoxelType::Int16: decodeAs<std::int16_t>(in, count, swap, out); break;
        case VoxelType::UInt16: decodeAs<std::uint16_t>(in, count, swap, out); break;
        case VoxelType::Float32: decodeAs<float>(in, count, swap, out); break;
    }
    if (!coding.rescale) return;
    const auto [slope, intercept] = *coding.rescale;
    for (std::size_t i = 0; i < count; ++i) out[i] = out[i] * slope + intercept;
}

// Decodes into a region's voxels from `at` on. A region starts in the file's type. Without a rescale
// the samples are copied in that type; with one (NIfTI's scl_slope, scl_inter: a CT's -1024 intercept)
// the values are computed as floats and kept in the file's type while every one is exactly a value of
// it, so the region turns to floats only when a value is not (then it is converted once). That is the
// test Brick::fromRegion makes of float voxels, so the bricks are the same either way.
void decodeInto(const unsigned char* in, std::size_t count, VoxelType type, const SampleCoding& coding,
                VoxelRegion& region, std::size_t at) {
    thread_local std::vector<float> decoded;
    if (coding.rescale && region.storedType() != VoxelType::Float32) {
        decoded.resize(count);
        decodeSamples(in, count, type, coding, decoded.data());
        const bool exact = std::visit(
            [&](auto& values) {
                using T = typename std::decay_t<decltype(values)>::value_type;
                for (const float v : decoded) {
                    // Written so that NaN fails too.
                    if (!(v >= static_cast<float>(std::numeric_limits<T>::lowest()) &&
                          v <= static_cast<float>(std::numeric_limits<T>::max())) ||
                        static_cast<float>(static_cast<T>(v)) != v)
                        return false;
                }
                std::transform(decoded.begin(), decoded.end(), values.begin() + static_cast<std::ptrdiff_t>(at),
                               [](float v) { return static_cast<T>(v); });
                return true;
            },
            region.values);
        if (exact) return;
        region = VoxelRegion(toVolume(std::move(region)));
    }
    std::visit(
        [&](auto& values) {
            using T = typename std::decay_t<decltype(values)>::value_type;
            if constexpr (std::is_same_v<T, float>) decodeSamples(in, count, type, coding, values.data() + at);
            else decodeAs<T>(in, count, needsSwap(coding.bigEndian), values.data() + at);
        },
        region.values);
}

template <class T>
T toStored(float v) {
    if constexpr (std::is_floating_point_v<T>) {
        return v;
    } else {
        if (std::isnan(v)) return 0;
        const double clamped = std::clamp(static_cast<double>(v), static_cast<double>(std::numeric_limits<T>::min()),
                                          static_cast<double>(std::numeric_limits<T>::max()));
        return static_cast<T>(std::lround(clamped));
    }
}

template <class T>
void encodeAs(const std::vector<float>& in, bool swap, unsigned char* out) {
    for (std::size_t i = 0; i < in.size(); ++i) {
        T v = toStored<T>(in[i]);
        if (swap) v = byteSwapped(v);
        std::memcpy(out + i * sizeof(T), &v, sizeof(T));
    }
}

Bytes encodeSamples(const std::vector<float>& values, VoxelType type, bool bigEndian) {
    Bytes out(values.size() * voxelSize(type));
    const bool swap = needsSwap(bigEndian);
    switch (type) {
        case VoxelType::UInt8: encodeAs<std::uint8_t>(values, false, out.data()); break;
        case VoxelType::Int16: encodeAs<std::int16_t>(values, swap, out.data()); break;
        case VoxelType::UInt16: encodeAs<std::uint16_t>(values, swap, out.data()); break;
        case VoxelType::Float32: encodeAs<float>(values, swap, out.data()); break;
    }
    return out;
}

// ---- gzip --------------------------------------------------------------------------------------

// Deflate cannot expand data by more than about 1032:1; a header that asks for more than this from a
// stream is wrong, and saying so beats trying to allocate the impossible amount.
constexpr std::uint64_t kMaxInflateRatio = 1100;
constexpr std::size_t kZChunk = std::size_t{1} << 30;  // zlib counts in unsigned int

[[noreturn]] void failLength(const fs::path& file, std::string_view field, std::uint64_t expected, std::uint64_t got) {
    fail(file, field, "expected " + std::to_string(expected) + " bytes got " + std::to_string(got));
}

struct GzCloser {
    void operator()(gzFile_s* gz) const { gzclose(gz); }
};
using GzHandle = std::unique_ptr<gzFile_s, GzCloser>;

// Reads up to n bytes; fewer means the stream ended. A damaged stream throws.
std::uint64_t gzReadUpTo(gzFile gz, unsigned char* out, std::uint64_t n, const fs::path& file, std::string_view field) {
    std::uint64_t done = 0;
    while (done < n) {
        const auto chunk = static_cast<unsigned>(std::min<std::uint64_t>(n - done, kZChunk));
        const int got = gzread(gz, out + done, chunk);
        if (got < 0) {
            int code = 0;
            const char* msg = gzerror(gz, &code);
            fail(file, field, std::string("gzip stream corrupted (") + (msg ? msg : "zlib error") + ")");
        }
        if (got == 0) break;
        done += static_cast<unsigned>(got);
    }
    int code = Z_OK;
    const char* msg = gzerror(gz, &code);
    // Z_BUF_ERROR is zlib's word for a stream cut short: the caller reports the missing length.
    if (code != Z_OK && code != Z_BUF_ERROR)
        fail(file, field, std::string("gzip stream corrupted (") + (msg ? msg : "zlib error") + ")");
    return done;
}

// ---- sample sources ----------------------------------------------------------------------------

// Samples that can only be read in file order: a gzip stream, or a NIfTI file through gzread.
class SampleStream {
public:
    virtual ~SampleStream() = default;
    // The next n bytes; a stream that ends first is an error.
    virtual void read(unsigned char* out, std::uint64_t n) = 0;
    // Checks that the stream ends here, since data beyond the volume means the header is wrong.
    virtual void finish() = 0;
};

// A gzip stream (or several concatenated members, which form one valid stream) inflated from the file
// chunk by chunk, so neither the compressed nor the decompressed data is ever held whole. It must
// yield exactly `expected` bytes.
class InflateStream final : public SampleStream {
public:
    InflateStream(std::ifstream in, fs::path dataPath, std::uint64_t compressedBytes, std::uint64_t expected,
                  fs::path file, std::string field)
        : in_(std::move(in)), dataPath_(std::move(dataPath)), file_(std::move(file)), field_(std::move(field)),
          unread_(compressedBytes), expected_(expected) {
        if (expected > compressedBytes * kMaxInflateRatio + 1024)
            fail(file_, field_, std::to_string(compressedBytes) + " compressed bytes cannot hold the expected " +
                                    std::to_string(expected) + " bytes");
        if (inflateInit2(&zs_, 16 + MAX_WBITS) != Z_OK) fail(file_, field_, "zlib could not start");
    }
    ~InflateStream() override { inflateEnd(&zs_); }
    InflateStream(const InflateStream&) = delete;
    InflateStream& operator=(const InflateStream&) = delete;

    void read(unsigned char* out, std::uint64_t n) override {
        if (inflateInto(out, n) != n) failLength(file_, field_, expected_, produced_);
    }

    void finish() override {
        std::array<unsigned char, 65536> overflow;  // counts what the stream produces beyond `expected`
        while (!ended_) inflateInto(overflow.data(), overflow.size());
        if (produced_ != expected_) failLength(file_, field_, expected_, produced_);
    }

private:
    // Inflates up to n bytes; fewer only when the stream has ended.
    std::uint64_t inflateInto(unsigned char* out, std::uint64_t n) {
        std::uint64_t done = 0;
        while (done < n && !ended_) {
            if (zs_.avail_in == 0 && unread_ > 0) refill();
            const std::uint64_t room = std::min<std::uint64_t>(n - done, kZChunk);
            zs_.next_out = out + done;
            zs_.avail_out = static_cast<uInt>(room);
            const int ret = inflate(&zs_, Z_NO_FLUSH);
            done += room - zs_.avail_out;
            produced_ += room - zs_.avail_out;
            if (ret == Z_STREAM_END) {
                ended_ = zs_.avail_in == 0 && unread_ == 0;
                // Concatenated gzip members form one valid stream; anything else after the end is corruption.
                if (!ended_ && inflateReset(&zs_) != Z_OK) fail(file_, field_, "gzip stream corrupted");
                continue;
            }
            if (ret == Z_DATA_ERROR || ret == Z_NEED_DICT || ret == Z_STREAM_ERROR)
                fail(file_, field_, std::string("gzip stream corrupted (") + (zs_.msg ? zs_.msg : "invalid data") + ")");
            if (ret == Z_MEM_ERROR) fail(file_, field_, "out of memory while decompressing");
            if (ret == Z_BUF_ERROR && zs_.avail_in == 0 && unread_ == 0)
                fail(file_, field_, "gzip stream truncated after " + std::to_string(produced_) + " of " +
                                        std::to_string(expected_) + " bytes");
        }
        return done;
    }

    void refill() {
        const std::uint64_t chunk = std::min<std::uint64_t>(unread_, input_.size());
        readExactly(in_, input_.data(), chunk, dataPath_);
        unread_ -= chunk;
        zs_.next_in = input_.data();
        zs_.avail_in = static_cast<uInt>(chunk);
    }

    std::ifstream in_;
    fs::path dataPath_, file_;
    std::string field_;
    std::uint64_t unread_;  // compressed bytes not yet read from the file
    std::uint64_t expected_, produced_ = 0;
    bool ended_ = false;
    z_stream zs_{};
    Bytes input_ = Bytes(std::size_t{1} << 18);
};

// Uncompressed samples at a known offset, so each run of a box is read where it lies.
struct SeekableSamples {
    std::ifstream in;
    fs::path path;
    std::uint64_t offset = 0;  // of the first sample
};

// Samples read in file order, z slice after z slice.
struct StreamedSamples {
    std::unique_ptr<SampleStream> stream;
    std::uint64_t skip = 0;  // stream bytes before the first sample (a gzip NRRD's byte skip)
};

// A volume file whose header has been read and checked, ready to give its samples.
struct OpenVolume {
    VolumeHeader header;
    SampleCoding coding;
    std::variant<SeekableSamples, StreamedSamples, Hdf5Dataset> samples;
};

// ---- writing -----------------------------------------------------------------------------------

// Writes to a temporary file beside the target and renames it into place only once complete, so an
// error never leaves a half-written volume behind. Output may switch to gzip part way, which is how
// an attached NRRD header (text) precedes its compressed data in one file.
class OutputFile {
public:
    explicit OutputFile(fs::path target)
        : target_(std::move(target)), temp_(target_.string() + ".tmp" + std::to_string(::getpid())) {
        file_ = std::fopen(temp_.c_str(), "wb");
        if (!file_) failErrno(target_, "cannot create");
    }
    OutputFile(const OutputFile&) = delete;
    OutputFile& operator=(const OutputFile&) = delete;
    ~OutputFile() {
        if (gz_) gzclose(gz_);
        if (file_) std::fclose(file_);
        if (!published_) {
            std::error_code ec;
            fs::remove(temp_, ec);
        }
    }

    // Everything written from now on is one gzip stream.
    void beginGzip() {
        if (std::fflush(file_) != 0) failErrno(target_, "write");
        const int fd = ::dup(::fileno(file_));
        if (fd < 0) failErrno(target_, "write");
        gz_ = gzdopen(fd, "wb6");
        if (!gz_) {
            ::close(fd);
            fail(target_, "write", "zlib could not start a gzip stream");
        }
    }

    void write(const void* data, std::size_t n) {
        const auto* p = static_cast<const unsigned char*>(data);
        if (!gz_) {
            if (std::fwrite(p, 1, n, file_) != n) failErrno(target_, "write");
            return;
        }
        while (n > 0) {
            const auto chunk = static_cast<unsigned>(std::min(n, kZChunk));
            if (gzwrite(gz_, p, chunk) != static_cast<int>(chunk)) {
                int code = 0;
                fail(target_, "write", gzerror(gz_, &code));
            }
            p += chunk;
            n -= chunk;
        }
    }
    void write(std::string_view s) { write(s.data(), s.size()); }

    void close() {
        if (gz_) {
            const int rc = gzclose(gz_);
            gz_ = nullptr;
            if (rc != Z_OK) fail(target_, "write", "zlib could not finish the gzip stream (code " + std::to_string(rc) + ")");
        }
        const int rc = std::fclose(file_);
        file_ = nullptr;
        if (rc != 0) failErrno(target_, "write");
    }

    void publish() {
        std::error_code ec;
        fs::rename(temp_, target_, ec);
        if (ec) fail(target_, "rename", ec.message());
        published_ = true;
    }

private:
    fs::path target_, temp_;
    std::FILE* file_ = nullptr;
    gzFile gz_ = nullptr;
    bool published_ = false;
};

void checkWritable(const Volume& volume, const fs::path& file) {
    for (const int d : volume.dims)
        if (d < 1) fail(file, "sizes", "every dimension must be at least 1");
    if (volume.values.size() != volume.voxelCount())
        fail(file, "data", "holds " + std::to_string(volume.values.size()) + " values for " +
                               std::to_string(volume.voxelCount()) + " voxels");
}

std::string formatDouble(double v) {
    std::array<char, 32> buf;
    const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);  // shortest exact form
    return std::string(buf.data(), ec == std::errc() ? end : buf.data());
}

// ---- raw ---------------------------------------------------------------------------------------

OpenVolume openRaw(const fs::path& file, const RawLayout& layout) {
    for (const int d : layout.dims)
        if (d < 1) fail(file, "raw layout", "dims must all be at least 1");
    const std::uint64_t needed = voxelBytes(file, "raw layout", layout.dims, layout.type);
    const std::uint64_t expected = skipPlusData(file, "raw layout", layout.headerBytes, needed);
    const std::uint64_t actual = sizeOfFile(file);
    if (actual != expected)
        fail(file, "size", "expected " + std::to_string(expected) + " bytes (" + std::to_string(layout.headerBytes) +
                               " header bytes + " + describeData(layout.dims, layout.type) + "), actual size " +
                               std::to_string(actual) + " bytes");
    return {{layout.dims, layout.spacing, layout.type},
            {layout.bigEndian, std::nullopt},
            SeekableSamples{openInput(file), file, layout.headerBytes}};
}

// ---- NRRD --------------------------------------------------------------------------------------

bool isNrrdMagic(std::string_view line) {
    return line.size() == 8 && line.substr(0, 7) == "NRRD000" && line[7] >= '1' && line[7] <= '5';
}

VoxelType parseNrrdType(const fs::path& file, std::string_view name) {
    static const std::map<std::string_view, VoxelType> types = {
        {"uchar", VoxelType::UInt8},          {"unsigned char", VoxelType::UInt8},
        {"uint8", VoxelType::UInt8},          {"uint8_t", VoxelType::UInt8},
        {"short", VoxelType::Int16},          {"short int", VoxelType::Int16},
        {"signed short", VoxelType::Int16},   {"signed short int", VoxelType::Int16},
        {"int16", VoxelType::Int16},          {"int16_t", VoxelType::Int16},
        {"ushort", VoxelType::UInt16},        {"unsigned short", VoxelType::UInt16},
        {"unsigned short int", VoxelType::UInt16}, {"uint16", VoxelType::UInt16},
        {"uint16_t", VoxelType::UInt16},      {"float", VoxelType::Float32},
    };
    const auto it = types.find(name);
    if (it == types.end())
        fail(file, "type", "unsupported type " + shown(name) + " (supported: uint8, int16, uint16, float)");
    return it->second;
}

// The NRRD header's fields by name, with the older one-word spellings folded into the current ones.
struct NrrdHeader {
    std::map<std::string, std::string, std::less<>> fields;
    bool blankLine = false;      // the header ended with an empty line, so attached data may follow
    std::uint64_t dataStart = 0;  // offset of the byte after that empty line

    const std::string* find(std::string_view name) const {
        const auto it = fields.find(name);
        return it == fields.end() ? nullptr : &it->second;
    }
};

NrrdHeader parseNrrdHeader(const fs::path& file) {
    std::ifstream in = openInput(file);
    std::string line;
    if (!std::getline(in, line)) fail(file, "magic", "the file is empty; expected an NRRD0001..NRRD0005 line");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!isNrrdMagic(line)) fail(file, "magic", "expected NRRD0001..NRRD0005, got " + shown(line));

    static const std::map<std::string_view, std::string_view> aliases = {
        {"datafile", "data file"}, {"lineskip", "line skip"}, {"byteskip", "byte skip"}};
    NrrdHeader header;
    int lineNumber = 1;
    while (std::getline(in, line)) {
        ++lineNumber;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) {
            header.blankLine = true;
            header.dataStart = static_cast<std::uint64_t>(in.tellg());
            break;
        }
        if (line.front() == '#') continue;
        const auto colon = line.find(':');
        if (colon == std::string::npos || colon == 0)
            fail(file, "line " + std::to_string(lineNumber), "expected \"field: value\", got " + shown(line));
        if (colon + 1 < line.size() && line[colon + 1] == '=') continue;  // key:=value pairs carry no geometry
        std::string name = lowercase(std::string(trim(std::string_view(line).substr(0, colon))));
        if (const auto alias = aliases.find(name); alias != aliases.end()) name = alias->second;
        std::string value(trim(std::string_view(line).substr(colon + 1)));
        // "data file: LIST" is followed by file names, not fields; the reader refuses it later.
        const auto words = splitWords(value);
        const bool list = name == "data file" && !words.empty() && words.front() == "LIST";
        header.fields[name] = std::move(value);
        if (list) break;
    }
    return header;
}

const std::string& requireField(const NrrdHeader& header, const fs::path& file, std::string_view name) {
    const std::string* value = header.find(name);
    if (!value) fail(file, name, "missing (required)");
    return *value;
}

std::array<int, 3> parseNrrdSizes(const fs::path& file, std::string_view value) {
    const auto words = splitWords(value);
    std::array<int, 3> dims{};
    bool ok = words.size() == 3;
    for (std::size_t a = 0; ok && a < 3; ++a) ok = parseNumber(words[a], dims[a]) && dims[a] >= 1;
    if (!ok) fail(file, "sizes", "expected 3 positive integers, got " + shown(value));
    return dims;
}

std::array<double, 3> parseNrrdSpacings(const fs::path& file, std::string_view value) {
    const auto words = splitWords(value);
    if (words.size() != 3) fail(file, "spacings", "expected 3 numbers, got " + shown(value));
    std::array<double, 3> spacing{};
    for (std::size_t a = 0; a < 3; ++a) {
        double s = 0;
        if (!parseNumber(words[a], s)) fail(file, "spacings", "not a number: " + shown(words[a]));
        // NRRD writes nan for an axis without a known spacing; one voxel is the honest unit then.
        if (std::isnan(s)) s = 1.0;
        if (!std::isfinite(s) || s == 0) fail(file, "spacings", "must be finite and non-zero, got " + shown(words[a]));
        spacing[a] = std::abs(s);
    }
    return spacing;
}

// "space directions: (sx,0,0) (0,sy,0) (0,0,sz)": the spacing of an axis is the length of its vector.
std::array<double, 3> parseNrrdSpaceDirections(const fs::path& file, std::string_view value) {
    constexpr std::string_view field = "space directions";
    std::vector<double> lengths;
    std::size_t pos = 0;
    while ((pos = value.find_first_not_of(" \t", pos)) != std::string_view::npos) {
        if (value.substr(pos, 4) == "none") {
            lengths.push_back(1.0);
            pos += 4;
            continue;
        }
        if (value[pos] != '(') fail(file, field, "expected \"(x,y,z)\" vectors or none, got " + shown(value.substr(pos)));
        const auto close = value.find(')', pos);
        if (close == std::string_view::npos) fail(file, field, "unclosed \"(\" in " + shown(value));
        std::string_view inner = value.substr(pos + 1, close - pos - 1);
        double sum = 0;
        int components = 0;
        while (!inner.empty()) {
            const auto comma = std::min(inner.find(','), inner.size());
            double c = 0;
            if (!parseNumber(inner.substr(0, comma), c)) fail(file, field, "not a number in " + shown(value));
            sum += c * c;
            ++components;
            inner.remove_prefix(std::min(comma + 1, inner.size()));
        }
        const double length = std::sqrt(sum);
        if (components == 0 || !std::isfinite(length) || length == 0)
            fail(file, field, "every vector must be finite and non-zero, got " + shown(value));
        lengths.push_back(length);
        pos = close + 1;
    }
    if (lengths.size() != 3) fail(file, field, "expected 3 vectors, got " + shown(value));
    return {lengths[0], lengths[1], lengths[2]};
}

std::uint64_t parseNrrdSkip(const NrrdHeader& header, const fs::path& file, std::string_view name) {
    const std::string* value = header.find(name);
    if (!value) return 0;
    long long n = 0;
    if (!parseNumber(*value, n)) fail(file, name, "expected a whole number, got " + shown(*value));
    if (n == -1) fail(file, name, "-1 (data at the end of the file) is unsupported; give the exact count");
    if (n < 0) fail(file, name, "must be >= 0, got " + *value);
    return static_cast<std::uint64_t>(n);
}

OpenVolume openNrrd(const fs::path& file) {
    const NrrdHeader header = parseNrrdHeader(file);

    const VoxelType type = parseNrrdType(file, requireField(header, file, "type"));
    const std::string& dimension = requireField(header, file, "dimension");
    int dim = 0;
    if (!parseNumber(dimension, dim) || dim != 3) fail(file, "dimension", "expected 3, got " + shown(dimension));
    const auto dims = parseNrrdSizes(file, requireField(header, file, "sizes"));

    const std::string encoding = lowercase(requireField(header, file, "encoding"));
    const bool gzip = encoding == "gzip" || encoding == "gz";
    if (!gzip && encoding != "raw")
        fail(file, "encoding", "unsupported encoding " + shown(encoding) + " (supported: raw, gzip)");

    bool bigEndian = false;
    if (const std::string* endian = header.find("endian")) {
        const std::string e = lowercase(*endian);
        if (e != "little" && e != "big") fail(file, "endian", "expected little or big, got " + shown(*endian));
        bigEndian = e == "big";
    } else if (voxelSize(type) > 1) {
        fail(file, "endian", "missing; required for " + std::string(toString(type)) + " data");
    }

    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    if (const std::string* directions = header.find("space directions"))
        spacing = parseNrrdSpaceDirections(file, *directions);
    else if (const std::string* spacings = header.find("spacings"))
        spacing = parseNrrdSpacings(file, *spacings);

    const std::uint64_t byteSkip = parseNrrdSkip(header, file, "byte skip");
    const std::uint64_t lineSkip = parseNrrdSkip(header, file, "line skip");

    // Where the data lives: after the header's empty line, or in a detached file beside the header.
    fs::path dataPath = file;
    std::uint64_t start = header.dataStart;
    std::string dataField = "data";
    if (const std::string* dataFile = header.find("data file")) {
        const auto words = splitWords(*dataFile);
        if (words.empty()) fail(file, "data file", "empty; expected the name of the data file");
        if (words.front() == "LIST" || (dataFile->find('%') != std::string::npos && words.size() >= 4))
            fail(file, "data file", "a list of data files is unsupported; join the slices into one file");
        dataPath = fs::path(*dataFile);
        if (dataPath.is_relative()) dataPath = file.parent_path() / dataPath;
        start = 0;
        dataField = "data file";
    } else if (!header.blankLine) {
        fail(file, "header", "no empty line ends the header, so no data follows it, and there is no \"data file\" field");
    }

    std::ifstream in;
    {
        errno = 0;
        in.open(dataPath, std::ios::binary);
        if (!in) fail(file, dataField, "cannot open " + dataPath.string() + ": " + (errno ? std::strerror(errno) : "unreadable"));
    }
    // A device or pipe has no size to check, and "line skip" on /dev/zero would wait for a newline
    // forever (seen while writing the NRRD fuzz harness).
    if (std::error_code ec; !fs::is_regular_file(dataPath, ec))
        fail(file, dataField, dataPath.string() + " is not a regular file");
    in.seekg(static_cast<std::streamoff>(start));
    for (std::uint64_t l = 0; l < lineSkip; ++l) {
        in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
        if (!in) fail(file, "line skip", "the data ends after " + std::to_string(l) + " of " + std::to_string(lineSkip) + " lines");
    }
    const std::uint64_t dataBegin = static_cast<std::uint64_t>(in.tellg());
    const std::uint64_t available = sizeOfFile(dataPath, dataField) - dataBegin;
    const std::uint64_t needed = voxelBytes(file, "sizes", dims, type);
    const std::uint64_t expected = skipPlusData(file, "byte skip", byteSkip, needed);
    const VolumeHeader volumeHeader{dims, spacing, type};

    if (!gzip) {
        if (available != expected)
            fail(file, dataField, dataPath.string() + " holds " + std::to_string(available) +
                                      " data bytes, expected " + std::to_string(expected) + " (" +
                                      std::to_string(byteSkip) + " byte skip + " + describeData(dims, type) + ")");
        return {volumeHeader, {bigEndian, std::nullopt}, SeekableSamples{std::move(in), dataPath, dataBegin + byteSkip}};
    }
    // With a compressed encoding the byte skip counts decompressed bytes (as teem does).
    auto stream = std::make_unique<InflateStream>(std::move(in), dataPath, available, expected, file, dataField);
    return {volumeHeader, {bigEndian, std::nullopt}, StreamedSamples{std::move(stream), byteSkip}};
}

fs::path detachedHeaderPath(const fs::path& file) {
    return lowercase(file.extension().string()) == ".nrrd" ? fs::path(file).replace_extension(".nhdr") : file;
}

// ---- NIfTI-1 -----------------------------------------------------------------------------------

// The NIfTI-1 header as the standard lays it out; every field is naturally aligned, so no packing
// pragma is needed and the static_asserts below hold on every ABI we build for.
struct Nifti1Header {
    std::int32_t sizeof_hdr;
    char data_type[10];
    char db_name[18];
    std::int32_t extents;
    std::int16_t session_error;
    char regular;
    char dim_info;
    std::int16_t dim[8];
    float intent_p1, intent_p2, intent_p3;
    std::int16_t intent_code, datatype, bitpix, slice_start;
    float pixdim[8];
    float vox_offset, scl_slope, scl_inter;
    std::int16_t slice_end;
    char slice_code, xyzt_units;
    float cal_max, cal_min, slice_duration, toffset;
    std::int32_t glmax, glmin;
    char descrip[80];
    char aux_file[24];
    std::int16_t qform_code, sform_code;
    float quatern_b, quatern_c, quatern_d, qoffset_x, qoffset_y, qoffset_z;
    float srow_x[4], srow_y[4], srow_z[4];
    char intent_name[16];
    char magic[4];
};
static_assert(sizeof(Nifti1Header) == 348);
static_assert(offsetof(Nifti1Header, dim) == 40 && offsetof(Nifti1Header, pixdim) == 76 &&
              offsetof(Nifti1Header, vox_offset) == 108 && offsetof(Nifti1Header, qform_code) == 252 &&
              offsetof(Nifti1Header, srow_x) == 280 && offsetof(Nifti1Header, magic) == 344);
constexpr std::int32_t kNiftiHeaderSize = 348;
constexpr std::uint64_t kNiftiDataOffset = 352;  // header plus the 4-byte extension flag

struct NiftiType {
    std::int16_t code, bitpix;
    VoxelType type;
};
constexpr std::array<NiftiType, 4> kNiftiTypes = {{
    {2, 8, VoxelType::UInt8}, {4, 16, VoxelType::Int16}, {512, 16, VoxelType::UInt16}, {16, 32, VoxelType::Float32}}};

bool isNiftiSize(std::int32_t sizeofHdr) {
    return sizeofHdr == kNiftiHeaderSize || byteSwapped(sizeofHdr) == kNiftiHeaderSize;
}

// Only the fields the reader uses are brought to host order.
void swapNiftiHeader(Nifti1Header& h) {
    h.sizeof_hdr = byteSwapped(h.sizeof_hdr);
    for (auto& d : h.dim) d = byteSwapped(d);
    h.datatype = byteSwapped(h.datatype);
    h.bitpix = byteSwapped(h.bitpix);
    for (auto& p : h.pixdim) p = byteSwapped(p);
    h.vox_offset = byteSwapped(h.vox_offset);
    h.scl_slope = byteSwapped(h.scl_slope);
    h.scl_inter = byteSwapped(h.scl_inter);
}

// A NIfTI file's samples through gzread, which reads plain .nii files byte for byte too.
class NiftiStream final : public SampleStream {
public:
    NiftiStream(GzHandle gz, fs::path file, std::uint64_t voxOffset, std::uint64_t needed, std::string described)
        : gz_(std::move(gz)), file_(std::move(file)), voxOffset_(voxOffset), needed_(needed), described_(std::move(described)) {}

    void read(unsigned char* out, std::uint64_t n) override {
        const std::uint64_t got = gzReadUpTo(gz_.get(), out, n, file_, "data");
        got_ += got;
        if (got != n) failSize(got_);
    }

    void finish() override {
        std::array<unsigned char, 4096> extra;
        std::uint64_t excess = 0;
        while (std::uint64_t n = gzReadUpTo(gz_.get(), extra.data(), extra.size(), file_, "data")) excess += n;
        if (excess != 0) failSize(got_ + excess);
    }

private:
    [[noreturn]] void failSize(std::uint64_t got) const {
        fail(file_, "data", "expected " + std::to_string(needed_) + " bytes after vox_offset " + std::to_string(voxOffset_) +
                                " (" + described_ + "), got " + std::to_string(got));
    }

    GzHandle gz_;
    fs::path file_;
    std::uint64_t voxOffset_, needed_, got_ = 0;
    std::string described_;
};

// Reads the header and skips the extensions, so the stream stands at the first sample.
OpenVolume openNifti(const fs::path& file) {
    const std::uint64_t fileSize = sizeOfFile(file);
    errno = 0;
    GzHandle gz(gzopen(file.c_str(), "rb"));  // reads plain .nii files too, byte for byte
    if (!gz) fail(file, "cannot open", errno ? std::strerror(errno) : "zlib could not open");
    gzbuffer(gz.get(), 1 << 20);
    const bool compressed = gzdirect(gz.get()) == 0;

    Nifti1Header h{};
    const auto headerBytes = gzReadUpTo(gz.get(), reinterpret_cast<unsigned char*>(&h), sizeof h, file, "header");
    if (headerBytes != sizeof h)
        fail(file, "sizeof_hdr", "the file holds " + std::to_string(headerBytes) + " bytes, less than a 348-byte NIfTI-1 header");
    if (!isNiftiSize(h.sizeof_hdr))
        fail(file, "sizeof_hdr", "expected 348 in either byte order, got " + std::to_string(h.sizeof_hdr));
    const bool swapped = h.sizeof_hdr != kNiftiHeaderSize;
    if (swapped) swapNiftiHeader(h);
    // The file's byte order is whichever makes sizeof_hdr read 348.
    const bool bigEndian = (std::endian::native == std::endian::big) != swapped;

    const std::string_view magic(h.magic, 4);
    if (magic == std::string_view("ni1\0", 4))
        fail(file, "magic", "\"ni1\" marks a .hdr/.img pair, which is unsupported; convert it to a single .nii file");
    if (magic != std::string_view("n+1\0", 4)) fail(file, "magic", "expected \"n+1\", got " + shown(magic));

    if (h.dim[0] < 3 || h.dim[0] > 4)
        fail(file, "dim", "dim[0] must be 3 or 4 (a single 3D volume), got " + std::to_string(h.dim[0]));
    if (h.dim[0] == 4 && h.dim[4] != 1)
        fail(file, "dim", "dim[4] must be 1 (one volume, not a time series), got " + std::to_string(h.dim[4]));
    std::array<int, 3> dims{};
    for (int a = 0; a < 3; ++a) {
        dims[a] = h.dim[a + 1];
        if (dims[a] < 1) fail(file, "dim", "dim[" + std::to_string(a + 1) + "] must be >= 1, got " + std::to_string(dims[a]));
    }

    const auto nt = std::find_if(kNiftiTypes.begin(), kNiftiTypes.end(), [&](const NiftiType& t) { return t.code == h.datatype; });
    if (nt == kNiftiTypes.end())
        fail(file, "datatype", "unsupported datatype " + std::to_string(h.datatype) +
                                   " (supported: 2 uint8, 4 int16, 512 uint16, 16 float32)");
    if (h.bitpix != nt->bitpix)
        fail(file, "bitpix", "expected " + std::to_string(nt->bitpix) + " for datatype " + std::to_string(h.datatype) +
                                 ", got " + std::to_string(h.bitpix));

    if (!std::isfinite(h.vox_offset) || h.vox_offset < static_cast<float>(kNiftiDataOffset) ||
        h.vox_offset != std::floor(h.vox_offset))
        fail(file, "vox_offset", "must be a whole number >= 352, got " + formatDouble(h.vox_offset));
    const double reach = compressed ? static_cast<double>(fileSize) * kMaxInflateRatio + 1024 : static_cast<double>(fileSize);
    if (h.vox_offset > reach) fail(file, "vox_offset", formatDouble(h.vox_offset) + " lies beyond the end of the file");
    const auto voxOffset = static_cast<std::uint64_t>(h.vox_offset);

    std::array<double, 3> spacing{};
    for (int a = 0; a < 3; ++a) {
        const float p = std::abs(h.pixdim[a + 1]);
        if (!std::isfinite(p) || p == 0)
            fail(file, "pixdim", "pixdim[" + std::to_string(a + 1) + "] must be finite and non-zero, got " + formatDouble(h.pixdim[a + 1]));
        spacing[a] = p;
    }

    const std::uint64_t needed = voxelBytes(file, "dim", dims, nt->type);
    if (!compressed && fileSize != voxOffset + needed)
        fail(file, "data", "expected " + std::to_string(needed) + " bytes after vox_offset " + std::to_string(voxOffset) +
                               " (" + describeData(dims, nt->type) + "), got " +
                               std::to_string(fileSize > voxOffset ? fileSize - voxOffset : 0));
    if (compressed && voxOffset + needed > fileSize * kMaxInflateRatio + 1024)
        fail(file, "data", std::to_string(fileSize) + " compressed bytes cannot hold the " + std::to_string(needed) +
                               " bytes the header describes");

    // Extensions, which the volume does not need, fill the bytes up to vox_offset.
    std::array<unsigned char, 4096> skip;
    for (std::uint64_t left = voxOffset - sizeof h; left > 0;) {
        const std::uint64_t chunk = std::min<std::uint64_t>(left, skip.size());
        if (gzReadUpTo(gz.get(), skip.data(), chunk, file, "vox_offset") != chunk)
            fail(file, "vox_offset", "the file ends before vox_offset " + std::to_string(voxOffset));
        left -= chunk;
    }

    SampleCoding coding{bigEndian, std::nullopt};
    // NIfTI: a zero (or unusable) slope means the stored values are the values; so does slope 1 with
    // intercept 0 (as writers and scanners often write), and then the voxels keep their type.
    const float intercept = std::isfinite(h.scl_inter) ? h.scl_inter : 0.0f;
    if (h.scl_slope != 0 && std::isfinite(h.scl_slope) && !(h.scl_slope == 1.0f && intercept == 0.0f))
        coding.rescale = std::array<float, 2>{h.scl_slope, intercept};
    auto stream = std::make_unique<NiftiStream>(std::move(gz), file, voxOffset, needed, describeData(dims, nt->type));
    return {{dims, spacing, nt->type}, coding, StreamedSamples{std::move(stream), 0}};
}

bool isGzipName(const fs::path& file) { return endsWith(lowercase(file.filename().string()), ".gz"); }

// ---- regions -----------------------------------------------------------------------------------

OpenVolume openHdf5(const fs::path& file, const std::string& dataset) {
    Hdf5Dataset opened(file, dataset);
    const VolumeHeader header = opened.header();
    return {header, {}, std::move(opened)};
}

OpenVolume openVolume(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                      const std::string& dataset) {
    if (format == VolumeFormat::Auto) format = detectVolumeFormat(file);
    switch (format) {
        case VolumeFormat::Raw:
            if (!raw) fail(file, "raw layout", "a raw file needs its layout (dims, type, endianness, header bytes)");
            return openRaw(file, *raw);
        case VolumeFormat::Nrrd: return openNrrd(file);
        case VolumeFormat::Nifti: return openNifti(file);
        case VolumeFormat::Hdf5: return openHdf5(file, dataset);
        case VolumeFormat::Auto: break;
    }
    fail(file, "format", "no format detected");
}

// Offset in samples of voxel (i, j, k) from the first sample.
std::uint64_t sampleIndex(const std::array<int, 3>& dims, int i, int j, int k) {
    return (static_cast<std::uint64_t>(k) * static_cast<std::uint64_t>(dims[1]) + static_cast<std::uint64_t>(j)) *
               static_cast<std::uint64_t>(dims[0]) +
           static_cast<std::uint64_t>(i);
}

// The rule for NaN and infinite voxels: the file is refused. Nothing downstream (interpolation, the
// transfer table, the macrocell ranges) has a meaning for them. Only floats can hold them.
void checkFinite(const fs::path& file, const VoxelBox& box, const VoxelRegion& region) {
    const auto* floats = std::get_if<std::vector<float>>(&region.values);
    if (!floats) return;
    const auto bad = std::find_if(floats->begin(), floats->end(), [](float v) { return !std::isfinite(v); });
    if (bad == floats->end()) return;
    const std::size_t at = static_cast<std::size_t>(bad - floats->begin());
    const std::size_t nx = static_cast<std::size_t>(region.dims[0]), ny = static_cast<std::size_t>(region.dims[1]);
    const std::string voxel = "(" + std::to_string(box.lo[0] + at % nx) + ", " + std::to_string(box.lo[1] + (at / nx) % ny) +
                              ", " + std::to_string(box.lo[2] + at / (nx * ny)) + ")";
    fail(file, "data", "voxel " + voxel + " is " + (std::isnan(*bad) ? "NaN" : "infinite") +
                           "; volumes must hold finite values");
}

// Reads a box run by run where it lies: one row of the box at a time, or all its rows of a slice at
// once when the box spans whole rows, since those rows are contiguous in the file and in the box.
void readRuns(SeekableSamples& samples, const OpenVolume& volume, const VoxelBox& box, VoxelRegion& region) {
    const auto& dims = volume.header.dims;
    const std::size_t sampleBytes = voxelSize(volume.header.type);
    const int rowsPerRun = box.lo[0] == 0 && box.hi[0] == dims[0] ? box.hi[1] - box.lo[1] : 1;
    const auto runSamples = static_cast<std::size_t>(box.hi[0] - box.lo[0]) * static_cast<std::size_t>(rowsPerRun);
    Bytes run(runSamples * sampleBytes);
    for (int k = box.lo[2]; k < box.hi[2]; ++k)
        for (int j = box.lo[1]; j < box.hi[1]; j += rowsPerRun) {
            samples.in.seekg(static_cast<std::streamoff>(samples.offset + sampleIndex(dims, box.lo[0], j, k) * sampleBytes));
            readExactly(samples.in, run.data(), run.size(), samples.path);
            decodeInto(run.data(), runSamples, volume.header.type, volume.coding, region,
                       region.index(0, j - box.lo[1], k - box.lo[2]));
        }
}

// Reads the whole stream z slice by z slice, so its size is checked as readVolume checks it, and copies
// each slice's rows into every box that covers the slice. A box is allocated when the stream reaches
// its first slice and handed on after its last, so only the boxes across the current slice are held.
void readSlices(StreamedSamples& samples, const OpenVolume& volume, const fs::path& file, const std::vector<VoxelBox>& boxes,
                const RegionSink& sink) {
    const auto& dims = volume.header.dims;
    const std::size_t sampleBytes = voxelSize(volume.header.type);
    Bytes slice(static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) * sampleBytes);
    for (std::uint64_t left = samples.skip; left > 0;) {
        const std::uint64_t chunk = std::min<std::uint64_t>(left, slice.size());
        samples.stream->read(slice.data(), chunk);
        left -= chunk;
    }
    std::vector<std::optional<VoxelRegion>> open(boxes.size());
    for (int k = 0; k < dims[2]; ++k) {
        samples.stream->read(slice.data(), slice.size());
        for (std::size_t b = 0; b < boxes.size(); ++b) {
            const VoxelBox& box = boxes[b];
            if (k < box.lo[2] || k >= box.hi[2]) continue;
            if (k == box.lo[2]) open[b].emplace(box.dims(), volume.header.spacing, volume.header.type, volume.header.type);
            for (int j = box.lo[1]; j < box.hi[1]; ++j)
                decodeInto(slice.data() + sampleIndex(dims, box.lo[0], j, 0) * sampleBytes,
                           static_cast<std::size_t>(box.hi[0] - box.lo[0]), volume.header.type, volume.coding, *open[b],
                           open[b]->index(0, j - box.lo[1], k - box.lo[2]));
            if (k + 1 == box.hi[2]) {
                checkFinite(file, box, *open[b]);
                sink(b, std::move(*open[b]));
                open[b].reset();
            }
        }
    }
    samples.stream->finish();
}

void readRegions(OpenVolume& volume, const fs::path& file, const std::vector<VoxelBox>& boxes, const RegionSink& sink) {
    for (const VoxelBox& box : boxes)
        if (const std::string problem = boxProblem(box, volume.header.dims); !problem.empty())
            fail(file, "box " + toString(box), problem);
    if (auto* streamed = std::get_if<StreamedSamples>(&volume.samples)) {
        readSlices(*streamed, volume, file, boxes, sink);
        return;
    }
    // The file's type, while the values (after a rescale) are values of it: see decodeInto.
    const VoxelType stored = volume.header.type;
    for (std::size_t b = 0; b < boxes.size(); ++b) {
        VoxelRegion region(boxes[b].dims(), volume.header.spacing, stored, volume.header.type);
        if (auto* seekable = std::get_if<SeekableSamples>(&volume.samples))
            readRuns(*seekable, volume, boxes[b], region);
        else
            std::visit([&](auto& values) { std::get<Hdf5Dataset>(volume.samples).read(boxes[b], stored, values.data()); },
                       region.values);
        checkFinite(file, boxes[b], region);
        sink(b, std::move(region));
    }
}

std::vector<VoxelRegion> readRegions(OpenVolume& volume, const fs::path& file, const std::vector<VoxelBox>& boxes) {
    std::vector<VoxelRegion> regions(boxes.size());
    readRegions(volume, file, boxes, [&](std::size_t b, VoxelRegion&& region) { regions[b] = std::move(region); });
    return regions;
}

}  // namespace

VolumeFormat detectVolumeFormat(const fs::path& file) {
    errno = 0;
    std::ifstream in(file, std::ios::binary);
    if (!in || fs::is_directory(file)) fail(file, "cannot open", fs::is_directory(file) ? "is a directory" : std::strerror(errno));

    const std::string name = lowercase(file.filename().string());
    if (endsWith(name, ".nrrd") || endsWith(name, ".nhdr")) return VolumeFormat::Nrrd;
    if (endsWith(name, ".nii") || endsWith(name, ".nii.gz")) return VolumeFormat::Nifti;
    if (endsWith(name, ".raw") || endsWith(name, ".dat") || endsWith(name, ".bin")) return VolumeFormat::Raw;
    if (endsWith(name, ".h5") || endsWith(name, ".hdf5")) return VolumeFormat::Hdf5;

    std::array<char, 348> head{};
    in.read(head.data(), head.size());
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got >= 8 && isNrrdMagic(std::string_view(head.data(), 8))) return VolumeFormat::Nrrd;
    auto niftiAt = [](const char* bytes) {
        std::int32_t size = 0;
        std::memcpy(&size, bytes, sizeof size);
        return isNiftiSize(size);
    };
    if (got == head.size() && niftiAt(head.data())) return VolumeFormat::Nifti;
    if (got >= 2 && static_cast<unsigned char>(head[0]) == 0x1f && static_cast<unsigned char>(head[1]) == 0x8b) {
        // Look inside the stream: only a compressed NIfTI file is read as one gzip stream.
        GzHandle gz(gzopen(file.c_str(), "rb"));
        std::array<char, 4> inner{};
        if (gz && gzread(gz.get(), inner.data(), inner.size()) == 4 && niftiAt(inner.data())) return VolumeFormat::Nifti;
    }
    if (isHdf5File(file)) return VolumeFormat::Hdf5;
    fail(file, "format", std::string(got == 0 ? "the file is empty; " : "") +
                             "cannot tell the format from the name or the first bytes (supported: NRRD .nrrd/.nhdr, "
                             "NIfTI-1 .nii/.nii.gz, HDF5 .h5/.hdf5 with a dataset, raw .raw/.dat/.bin with a layout)");
}

Volume readVolume(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                  const std::string& dataset) {
    OpenVolume volume = openVolume(file, format, raw, dataset);
    const VoxelBox whole{{0, 0, 0}, volume.header.dims};
    return toVolume(std::move(readRegions(volume, file, {whole}).front()));
}

VolumeHeader readVolumeHeader(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                              const std::string& dataset) {
    return openVolume(file, format, raw, dataset).header;
}

std::vector<VoxelRegion> readVoxelRegions(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                                          const std::vector<VoxelBox>& boxes, const std::string& dataset) {
    OpenVolume volume = openVolume(file, format, raw, dataset);
    return readRegions(volume, file, boxes);
}

void readVoxelRegions(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                      const std::vector<VoxelBox>& boxes, const std::string& dataset, const RegionSink& sink) {
    OpenVolume volume = openVolume(file, format, raw, dataset);
    readRegions(volume, file, boxes, sink);
}

std::vector<Volume> readVolumeRegions(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                                      const std::vector<VoxelBox>& boxes, const std::string& dataset) {
    std::vector<Volume> volumes;
    for (VoxelRegion& region : readVoxelRegions(file, format, raw, boxes, dataset)) volumes.push_back(toVolume(std::move(region)));
    return volumes;
}

void writeNrrd(const Volume& volume, const fs::path& file, const NrrdWriteOptions& options) {
    checkWritable(volume, file);
    static constexpr std::array<std::string_view, 4> typeNames = {"uint8", "int16", "uint16", "float"};
    std::ostringstream header;
    header << "NRRD0004\n"
           << "# Written by ertvr; format: http://teem.sourceforge.net/nrrd/format.html\n"
           << "type: " << typeNames[static_cast<std::size_t>(options.type)] << "\n"
           << "dimension: 3\n"
           << "sizes: " << volume.dims[0] << " " << volume.dims[1] << " " << volume.dims[2] << "\n"
           << "spacings: " << formatDouble(volume.spacing[0]) << " " << formatDouble(volume.spacing[1]) << " "
           << formatDouble(volume.spacing[2]) << "\n"
           << "endian: little\n"
           << "encoding: " << (options.gzip ? "gzip" : "raw") << "\n";
    const Bytes data = encodeSamples(volume.values, options.type, false);

    if (!options.detached) {
        header << "\n";
        OutputFile out(file);
        out.write(header.str());
        if (options.gzip) out.beginGzip();
        out.write(data.data(), data.size());
        out.close();
        out.publish();
        return;
    }

    const fs::path headerPath = detachedHeaderPath(file);
    const fs::path dataPath = fs::path(headerPath).replace_extension(options.gzip ? ".raw.gz" : ".raw");
    header << "data file: " << dataPath.filename().string() << "\n";
    OutputFile dataOut(dataPath);
    if (options.gzip) dataOut.beginGzip();
    dataOut.write(data.data(), data.size());
    OutputFile headerOut(headerPath);
    headerOut.write(header.str());
    dataOut.close();
    headerOut.close();
    dataOut.publish();
    headerOut.publish();
}

void writeNifti(const Volume& volume, const fs::path& file, VoxelType type) {
    checkWritable(volume, file);
    for (const int d : volume.dims)
        if (d > std::numeric_limits<std::int16_t>::max()) fail(file, "dim", "NIfTI-1 holds at most 32767 voxels per axis");
    const auto nt = std::find_if(kNiftiTypes.begin(), kNiftiTypes.end(), [&](const NiftiType& t) { return t.type == type; });

    // Written in the host's byte order, as NIfTI allows: readers detect it from sizeof_hdr.
    Nifti1Header h{};
    h.sizeof_hdr = kNiftiHeaderSize;
    h.regular = 'r';
    h.dim[0] = 3;
    for (int a = 0; a < 3; ++a) h.dim[a + 1] = static_cast<std::int16_t>(volume.dims[a]);
    for (int a = 4; a < 8; ++a) h.dim[a] = 1;
    h.datatype = nt->code;
    h.bitpix = nt->bitpix;
    h.pixdim[0] = 1.0f;  // qfac: right-handed
    for (int a = 0; a < 3; ++a) h.pixdim[a + 1] = static_cast<float>(volume.spacing[a]);
    for (int a = 4; a < 8; ++a) h.pixdim[a] = 1.0f;
    h.vox_offset = static_cast<float>(kNiftiDataOffset);
    h.scl_slope = 1.0f;
    h.scl_inter = 0.0f;
    std::snprintf(h.descrip, sizeof h.descrip, "ertvr");
    // Both transforms say the same: voxel (i, j, k) sits at (i*sx, j*sy, k*sz), the VTK convention.
    h.qform_code = 1;
    h.sform_code = 1;
    h.srow_x[0] = h.pixdim[1];
    h.srow_y[1] = h.pixdim[2];
    h.srow_z[2] = h.pixdim[3];
    std::memcpy(h.magic, "n+1\0", 4);

    const Bytes data = encodeSamples(volume.values, type, std::endian::native == std::endian::big);
    const std::array<char, 4> extension{};  // no extensions follow the header
    OutputFile out(file);
    if (isGzipName(file)) out.beginGzip();
    out.write(&h, sizeof h);
    out.write(extension.data(), extension.size());
    out.write(data.data(), data.size());
    out.close();
    out.publish();
}

namespace {

// The summary of the values forEach(fn) gives as fn(value, how many voxels hold it), in two passes.
template <class ForEach>
VolumeSummary summarize(const ForEach& forEach) {
    VolumeSummary summary;
    // Non-finite values (possible in float files) would poison the range; they are left out.
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    double sum = 0;
    std::uint64_t count = 0;
    forEach([&](float v, std::uint64_t n) {
        if (!std::isfinite(v)) return;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        sum += static_cast<double>(v) * static_cast<double>(n);
        count += n;
    });
    if (count == 0) return summary;
    summary.min = lo;
    summary.max = hi;
    summary.mean = sum / static_cast<double>(count);
    const std::size_t bins = summary.histogram.size();
    const double scale = hi > lo ? static_cast<double>(bins) / (static_cast<double>(hi) - lo) : 0.0;
    forEach([&](float v, std::uint64_t n) {
        if (!std::isfinite(v)) return;
        const auto bin = hi > lo ? std::min(static_cast<std::size_t>((v - static_cast<double>(lo)) * scale), bins - 1) : bins - 1;
        summary.histogram[bin] += n;
    });
    return summary;
}

}  // namespace

VolumeSummary summarizeVolume(const Volume& volume) {
    return summarize([&](const auto& fn) {
        for (const float v : volume.values) fn(v, 1);
    });
}

VolumeSummary summarizeVolumeFile(const fs::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                                  const std::string& dataset) {
    OpenVolume volume = openVolume(file, format, raw, dataset);
    const VolumeHeader header = volume.header;
    if (header.type == VoxelType::Float32) return summarizeVolume(readVolume(file, format, raw, dataset));
    // Integer voxels: how many hold each stored value, slab by slab; the rescale (if any) is applied to
    // each stored value as decodeSamples applies it to a voxel, so the values are readVolume's.
    const std::optional<std::array<float, 2>> rescale = volume.coding.rescale;
    volume.coding.rescale.reset();
    std::vector<std::uint64_t> counts(std::size_t{1} << (8 * voxelSize(header.type)));
    const std::uint64_t sliceBytes =
        static_cast<std::uint64_t>(header.dims[0]) * static_cast<std::uint64_t>(header.dims[1]) * voxelSize(header.type);
    const int depth = static_cast<int>(std::clamp<std::uint64_t>((std::uint64_t{64} << 20) / sliceBytes, 1, header.dims[2]));
    std::vector<VoxelBox> slabs;
    for (int z = 0; z < header.dims[2]; z += depth)
        slabs.push_back({{0, 0, z}, {header.dims[0], header.dims[1], std::min(z + depth, header.dims[2])}});
    const auto count = [&](const VoxelRegion& region) {
        std::visit(
            [&](const auto& values) {
                using T = typename std::decay_t<decltype(values)>::value_type;
                if constexpr (!std::is_same_v<T, float>)
                    for (const T v : values) ++counts[static_cast<std::size_t>(v - std::numeric_limits<T>::lowest())];
            },
            region.values);
    };
    // A stream (gzip NRRD, NIfTI) can be read only once: all slabs in one pass, which holds the volume in
    // its own type; seekable files and HDF5 datasets one slab at a time.
    if (std::holds_alternative<StreamedSamples>(volume.samples)) {
        for (const VoxelRegion& region : readRegions(volume, file, slabs)) count(region);
    } else {
        for (const VoxelBox& slab : slabs) count(readRegions(volume, file, {slab}).front());
    }
    return withVoxelType(header.type, [&](auto tag) {
        using T = typename decltype(tag)::type;
        return summarize([&](const auto& fn) {
            for (std::size_t i = 0; i < counts.size(); ++i) {
                if (counts[i] == 0) continue;
                float v = static_cast<float>(static_cast<long long>(i) + std::numeric_limits<T>::lowest());
                if (rescale) v = v * (*rescale)[0] + (*rescale)[1];
                fn(v, counts[i]);
            }
        });
    });
}

}  // namespace ertvr
