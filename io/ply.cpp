// PLY reading and writing. Greg Turk, "The PLY Polygon File Format" (1994).
// The body is decoded in one sequential pass into raw host-order records; binary files in
// host byte order without list properties are a single memcpy per element.
#include "ply.h"

#include "files.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>

#include <sys/stat.h>
#include <unistd.h>

namespace gls {
namespace {

constexpr std::size_t max_header_line = 1u << 20;

bool host_is_little_endian() {
    const std::uint16_t one = 1;
    std::uint8_t first;
    std::memcpy(&first, &one, 1);
    return first == 1;
}

struct TypeName {
    const char* name;
    PlyType type;
};
constexpr std::array<TypeName, 16> type_names{{
    {"char", PlyType::int8},
    {"uchar", PlyType::uint8},
    {"short", PlyType::int16},
    {"ushort", PlyType::uint16},
    {"int", PlyType::int32},
    {"uint", PlyType::uint32},
    {"float", PlyType::float32},
    {"double", PlyType::float64},
    {"int8", PlyType::int8},
    {"uint8", PlyType::uint8},
    {"int16", PlyType::int16},
    {"uint16", PlyType::uint16},
    {"int32", PlyType::int32},
    {"uint32", PlyType::uint32},
    {"float32", PlyType::float32},
    {"float64", PlyType::float64},
}};

bool parse_type(const std::string& word, PlyType& type) {
    for (const auto& entry : type_names)
        if (word == entry.name) {
            type = entry.type;
            return true;
        }
    return false;
}

const char* default_spelling(PlyType type) { return type_names[static_cast<std::size_t>(type)].name; }

bool is_integer(PlyType type) { return type != PlyType::float32 && type != PlyType::float64; }

// A value of type T from unaligned bytes, and back.
template <typename T>
T load_as(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
template <typename T>
void store_as(std::uint8_t* p, T v) {
    std::memcpy(p, &v, sizeof v);
}

double load_value(const std::uint8_t* p, PlyType type) {
    switch (type) {
    case PlyType::int8: return load_as<std::int8_t>(p);
    case PlyType::uint8: return *p;
    case PlyType::int16: return load_as<std::int16_t>(p);
    case PlyType::uint16: return load_as<std::uint16_t>(p);
    case PlyType::int32: return load_as<std::int32_t>(p);
    case PlyType::uint32: return load_as<std::uint32_t>(p);
    case PlyType::float32: return load_as<float>(p);
    case PlyType::float64: return load_as<double>(p);
    }
    return 0;
}

// Integer-valued load for list counts and indices (exact for all 32-bit types).
std::int64_t load_integer(const std::uint8_t* p, PlyType type) {
    switch (type) {
    case PlyType::int8: return load_as<std::int8_t>(p);
    case PlyType::uint8: return *p;
    case PlyType::int16: return load_as<std::int16_t>(p);
    case PlyType::uint16: return load_as<std::uint16_t>(p);
    case PlyType::int32: return load_as<std::int32_t>(p);
    case PlyType::uint32: return load_as<std::uint32_t>(p);
    case PlyType::float32: {
        const float v = load_as<float>(p);
        return std::isfinite(v) ? static_cast<std::int64_t>(v) : -1;
    }
    case PlyType::float64: {
        const double v = load_as<double>(p);
        return std::isfinite(v) ? static_cast<std::int64_t>(v) : -1;
    }
    }
    return -1;
}

void store_value(std::uint8_t* p, PlyType type, double value) {
    // Rounded and clamped to the type's range (NaN as 0), so the cast below is defined.
    auto integer = [&](double lo, double hi) {
        return std::isnan(value) ? 0.0 : std::min(std::max(std::round(value), lo), hi);
    };
    switch (type) {
    case PlyType::int8: store_as(p, static_cast<std::int8_t>(integer(-128, 127))); break;
    case PlyType::uint8: store_as(p, static_cast<std::uint8_t>(integer(0, 255))); break;
    case PlyType::int16: store_as(p, static_cast<std::int16_t>(integer(-32768, 32767))); break;
    case PlyType::uint16: store_as(p, static_cast<std::uint16_t>(integer(0, 65535))); break;
    case PlyType::int32: store_as(p, static_cast<std::int32_t>(integer(-2147483648.0, 2147483647.0))); break;
    case PlyType::uint32: store_as(p, static_cast<std::uint32_t>(integer(0, 4294967295.0))); break;
    case PlyType::float32: store_as(p, static_cast<float>(value)); break;
    case PlyType::float64: store_as(p, value); break;
    }
}

void byteswap(std::uint8_t* p, std::size_t size) { std::reverse(p, p + size); }

std::string where(const std::string& name, const PlyElement& element, std::uint64_t record) {
    return name + ": element '" + element.name + "' record " + std::to_string(record) + ": ";
}

// ---------------------------------------------------------------------------------------
// Header

struct HeaderResult {
    PlyFile ply;
    std::size_t body_offset = 0;
};

std::vector<std::string> split_words(const std::string& line) {
    std::vector<std::string> words;
    for (std::size_t i = 0; i < line.size();) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        if (j > i) words.emplace_back(line.substr(i, j - i));
        i = j;
    }
    return words;
}

// One header's parse, line by line; fail() names the file and the line.
class HeaderParser {
public:
    HeaderParser(const std::uint8_t* bytes, std::size_t size, const std::string& name, bool at_end)
        : bytes_(bytes), size_(size), name_(name), at_end_(at_end) {}

    // Parses the header at the start of the bytes. If they end before end_header and more
    // may follow (not at_end), returns body_offset 0: the caller retries with more bytes.
    HeaderResult parse() {
        HeaderResult result;
        std::string line;
        for (;;) {
            if (!next_line(line)) return HeaderResult{};
            if (line_number_ == 1) {
                if (line != "ply") throw InputError(name_ + ": not a PLY file (first line is not 'ply')");
                continue;
            }
            const std::vector<std::string> words = split_words(line);
            if (words.empty()) continue;
            const std::string& key = words[0];
            if (key == "comment" || key == "obj_info")
                result.ply.header_lines.push_back({result.ply.elements.size(), line});
            else if (key == "format") format_line(words, result.ply);
            else if (key == "element") element_line(words, result.ply);
            else if (key == "property") property_line(words, result.ply);
            else if (key == "end_header") {
                if (!have_format_) fail("end_header before a format line");
                result.body_offset = pos_;
                return result;
            } else {
                fail("unknown keyword '" + key + "'");
            }
        }
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(name_ + ": header line " + std::to_string(line_number_) + ": " + what);
    }

    // The next line without its end; false if the bytes end first and more may follow.
    bool next_line(std::string& line) {
        ++line_number_;
        if (pos_ >= size_) {
            if (!at_end_) return false;
            if (line_number_ == 1) throw InputError(name_ + ": empty file, not a PLY file");
            throw InputError(name_ + ": header has no end_header line");
        }
        const std::size_t limit = std::min(size_, pos_ + max_header_line + 2);
        const auto* eol = static_cast<const std::uint8_t*>(std::memchr(bytes_ + pos_, '\n', limit - pos_));
        if (!eol) {
            if (limit - pos_ > max_header_line) fail("line longer than 1 MB");
            if (!at_end_) return false;
            throw InputError(name_ + ": header has no end_header line");
        }
        line.assign(reinterpret_cast<const char*>(bytes_ + pos_), eol - (bytes_ + pos_));
        pos_ = static_cast<std::size_t>(eol - bytes_) + 1;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.size() > max_header_line) fail("line longer than 1 MB");
        return true;
    }

    void format_line(const std::vector<std::string>& words, PlyFile& ply) {
        if (words.size() != 3) fail("expected 'format <encoding> 1.0'");
        if (words[1] == "ascii") ply.format = PlyFormat::ascii;
        else if (words[1] == "binary_little_endian") ply.format = PlyFormat::binary_little_endian;
        else if (words[1] == "binary_big_endian") ply.format = PlyFormat::binary_big_endian;
        else fail("unknown format '" + words[1] + "'");
        if (words[2] != "1.0") fail("unsupported PLY version '" + words[2] + "'");
        have_format_ = true;
    }

    void element_line(const std::vector<std::string>& words, PlyFile& ply) const {
        if (words.size() != 3) fail("expected 'element <name> <count>'");
        PlyElement element;
        element.name = words[1];
        const char* first = words[2].data();
        const char* last = first + words[2].size();
        auto [end, ec] = std::from_chars(first, last, element.count);
        if (ec == std::errc::result_out_of_range) fail("element count '" + words[2] + "' overflows 64 bits");
        if (ec != std::errc() || end != last) fail("bad element count '" + words[2] + "'");
        for (const auto& other : ply.elements)
            if (other.name == element.name) fail("element '" + element.name + "' declared twice");
        ply.elements.push_back(std::move(element));
    }

    void property_line(const std::vector<std::string>& words, PlyFile& ply) const {
        if (ply.elements.empty()) fail("property before any element");
        PlyProperty property;
        if (words.size() >= 2 && words[1] == "list") {
            if (words.size() != 5) fail("expected 'property list <count type> <item type> <name>'");
            property.is_list = true;
            if (!parse_type(words[2], property.count_type)) fail("unknown type '" + words[2] + "'");
            if (!is_integer(property.count_type)) fail("list count type '" + words[2] + "' is not an integer type");
            if (!parse_type(words[3], property.type)) fail("unknown type '" + words[3] + "'");
            property.count_type_spelling = words[2];
            property.type_spelling = words[3];
            property.name = words[4];
        } else {
            if (words.size() != 3) fail("expected 'property <type> <name>'");
            if (!parse_type(words[1], property.type)) fail("unknown type '" + words[1] + "'");
            property.type_spelling = words[1];
            property.name = words[2];
        }
        auto& element = ply.elements.back();
        if (element.find(property.name) >= 0)
            fail("property '" + property.name + "' declared twice in element '" + element.name + "'");
        element.properties.push_back(std::move(property));
    }

    const std::uint8_t* bytes_;
    std::size_t size_;
    const std::string& name_;
    bool at_end_;
    std::size_t pos_ = 0, line_number_ = 0;
    bool have_format_ = false;
};

HeaderResult parse_header(const std::uint8_t* bytes, std::size_t size, const std::string& name, bool at_end) {
    return HeaderParser(bytes, size, name, at_end).parse();
}

// ---------------------------------------------------------------------------------------
// Body

// Sequential input bytes: all in memory, or a window over a file that is refilled on demand,
// so a reader never needs more than its largest request in memory.
class ByteInput {
public:
    ByteInput(const std::uint8_t* bytes, std::size_t size) : data_(bytes), size_(size), known_(size) {}
    ByteInput(std::FILE* file, std::uint64_t known_size) : file_(file), known_(known_size) {}

    /// Makes at least `n` bytes readable at data() unless the input ends first; returns how
    /// many are readable (< n only at the end). Pointers into data() are invalidated.
    std::size_t want(std::size_t n) {
        if (size_ - pos_ >= n || !file_ || at_end_) return std::min(n, size_ - pos_);
        const std::size_t kept = size_ - pos_;
        if (buffer_.size() < std::max(n, min_window)) buffer_.resize(std::max(n, min_window));
        std::memmove(buffer_.data(), buffer_.data() + pos_, kept);
        size_ = kept;
        pos_ = 0;
        while (size_ < n && !at_end_) {
            const std::size_t got = std::fread(buffer_.data() + size_, 1, buffer_.size() - size_, file_);
            size_ += got;
            if (got == 0) at_end_ = true;
        }
        if (std::ferror(file_)) throw IoError("read error: " + std::string(std::strerror(errno)));
        data_ = buffer_.data();
        return std::min(n, size_);
    }
    const std::uint8_t* data() const { return data_ + pos_; }
    void advance(std::size_t n) {
        pos_ += n;
        consumed_ += n;
    }
    /// Copies the next `n` bytes to `out`, straight from the file past the window; returns
    /// how many there were.
    std::size_t read(std::uint8_t* out, std::size_t n) {
        std::size_t done = std::min(n, size_ - pos_);
        if (done > 0) std::memcpy(out, data(), done);  // `out` may be null when n is 0
        advance(done);
        if (done < n && file_ && !at_end_) {
            const std::size_t got = std::fread(out + done, 1, n - done, file_);
            if (std::ferror(file_)) throw IoError("read error: " + std::string(std::strerror(errno)));
            if (got < n - done) at_end_ = true;
            consumed_ += got;
            done += got;
        }
        return done;
    }
    /// Bytes left if the total size is known, else the largest value.
    std::uint64_t remaining() const {
        return known_ == std::numeric_limits<std::uint64_t>::max() ? known_ : known_ - std::min(known_, consumed_);
    }

private:
    static constexpr std::size_t min_window = 4u << 20;
    std::FILE* file_ = nullptr;
    std::vector<std::uint8_t> buffer_;
    const std::uint8_t* data_ = nullptr;
    std::size_t size_ = 0, pos_ = 0;
    std::uint64_t consumed_ = 0, known_;
    bool at_end_ = false;
};

bool swapped(PlyFormat format) {
    return format != PlyFormat::ascii && (format == PlyFormat::binary_big_endian) == host_is_little_endian();
}

std::string declares(const std::string& name, const PlyElement& element) {
    return name + ": element '" + element.name + "' declares " + std::to_string(element.count) + " records";
}

// Appends records [first, first + count) of `element` to `out`.
void decode_binary(const PlyElement& element, std::uint64_t first, std::uint64_t count, bool swap, ByteInput& in,
                   std::vector<std::uint8_t>& out, const std::string& name) {
    if (!element.has_lists()) {
        const std::size_t record = element.record_size();
        const std::uint64_t remaining = in.remaining();
        if (first == 0 && record > 0 && element.count > remaining / record)
            throw InputError(declares(name, element) + " but the file holds only " +
                             std::to_string(remaining / record) + " (truncated body or count larger than the file)");
        const std::size_t old = out.size();
        out.resize(old + record * count);
        const std::size_t got = in.read(out.data() + old, record * count);
        if (got < record * count)
            throw InputError(where(name, element, first + got / std::max<std::size_t>(1, record)) + "truncated body");
        if (swap)
            for (std::uint8_t* p = out.data() + old; p < out.data() + out.size();)
                for (const auto& property : element.properties) {
                    const std::size_t s = ply_type_size(property.type);
                    byteswap(p, s);
                    p += s;
                }
        return;
    }
    if (first == 0) {
        std::size_t minimum = 0;
        for (const auto& property : element.properties)
            minimum += ply_type_size(property.is_list ? property.count_type : property.type);
        if (minimum > 0 && element.count > in.remaining() / minimum)
            throw InputError(declares(name, element) +
                             ", more than the file can hold (truncated body or count larger than the file)");
    }
    for (std::uint64_t r = first; r < first + count; ++r) {
        for (const auto& property : element.properties) {
            auto take = [&](std::size_t size) {
                if (in.want(size) < size) throw InputError(where(name, element, r) + "truncated body");
                const std::size_t old = out.size();
                out.insert(out.end(), in.data(), in.data() + size);
                in.advance(size);
                return out.data() + old;
            };
            if (!property.is_list) {
                std::uint8_t* value = take(ply_type_size(property.type));
                if (swap) byteswap(value, ply_type_size(property.type));
                continue;
            }
            const std::size_t cs = ply_type_size(property.count_type);
            std::uint8_t* length = take(cs);
            if (swap) byteswap(length, cs);
            const std::int64_t n = load_integer(length, property.count_type);
            if (n < 0) throw InputError(where(name, element, r) + "negative list length " + std::to_string(n));
            const std::size_t is = ply_type_size(property.type);
            if (static_cast<std::uint64_t>(n) > in.remaining() / is)
                throw InputError(where(name, element, r) + "truncated body");
            std::uint8_t* items = take(n * is);
            if (swap)
                for (std::int64_t k = 0; k < n; ++k) byteswap(items + k * is, is);
        }
    }
}

class AsciiTokens {
public:
    explicit AsciiTokens(ByteInput& in) : in_(in) {}
    // Next whitespace-separated token, valid until the next call; false at end of input.
    bool next(const char*& first, const char*& last) {
        for (;;) {
            const std::size_t available = in_.want(window);
            if (available == 0) return false;
            const char* p = reinterpret_cast<const char*>(in_.data());
            std::size_t i = 0;
            while (i < available && space(p[i])) ++i;
            in_.advance(i);
            if (i < available) break;
        }
        for (std::size_t size = window;; size *= 2) {
            const std::size_t available = in_.want(size);
            const char* p = reinterpret_cast<const char*>(in_.data());
            std::size_t i = 0;
            while (i < available && !space(p[i])) ++i;
            if (i == available && available == size) continue;  // the token may go on
            first = p;
            last = p + i;
            in_.advance(i);
            return true;
        }
    }
    std::uint64_t remaining() const { return in_.remaining(); }

private:
    static constexpr std::size_t window = 256;
    static bool space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }
    ByteInput& in_;
};

template <typename T>
bool parse_number(const char* first, const char* last, T& value) {
    auto [end, ec] = std::from_chars(first, last, value);
    return ec == std::errc() && end == last;
}

// Parses one ASCII token as `type` into `out`; returns false if it is not such a number.
bool parse_ascii_value(const char* first, const char* last, PlyType type, std::uint8_t* out) {
    if (!is_integer(type)) {
        if (type == PlyType::float32) {
            float v;
            if (!parse_number(first, last, v)) return false;
            std::memcpy(out, &v, 4);
        } else {
            double v;
            if (!parse_number(first, last, v)) return false;
            std::memcpy(out, &v, 8);
        }
        return true;
    }
    if (first < last && *first == '+') ++first;
    std::int64_t v;
    if (!parse_number(first, last, v)) return false;
    static const std::int64_t lo[] = {-128, 0, -32768, 0, -2147483648LL, 0};
    static const std::int64_t hi[] = {127, 255, 32767, 65535, 2147483647LL, 4294967295LL};
    const auto t = static_cast<std::size_t>(type);
    if (v < lo[t] || v > hi[t]) return false;
    store_value(out, type, static_cast<double>(v));
    return true;
}

// Appends records [first, first + count) of `element` to `out`.
void decode_ascii(const PlyElement& element, std::uint64_t first_record, std::uint64_t count, AsciiTokens& tokens,
                  std::vector<std::uint8_t>& out, const std::string& name) {
    // Every record needs at least two bytes per property (a digit and a separator):
    // refuse impossible counts before allocating for them.
    const std::size_t per_record = std::max<std::size_t>(1, 2 * element.properties.size());
    if (first_record == 0 && element.count > tokens.remaining() / per_record + 1)
        throw InputError(declares(name, element) +
                         ", more than the file can hold (truncated body or count larger than the file)");
    if (!element.has_lists()) out.reserve(out.size() + element.record_size() * count);
    std::uint8_t buffer[8];
    const char* first;
    const char* last;
    for (std::uint64_t r = first_record; r < first_record + count; ++r) {
        for (const auto& property : element.properties) {
            auto value = [&](PlyType type, const char* what) {
                if (!tokens.next(first, last))
                    throw InputError(where(name, element, r) + "file ends early (expected " + what + ")");
                if (!parse_ascii_value(first, last, type, buffer))
                    throw InputError(where(name, element, r) + "cannot read '" +
                                     std::string(first, std::min<std::size_t>(last - first, 40)) + "' as " +
                                     default_spelling(type) + " (property '" + property.name + "')");
                out.insert(out.end(), buffer, buffer + ply_type_size(type));
            };
            if (!property.is_list) {
                value(property.type, "a value");
                continue;
            }
            value(property.count_type, "a list length");
            const std::int64_t n =
                load_integer(out.data() + out.size() - ply_type_size(property.count_type), property.count_type);
            if (n < 0) throw InputError(where(name, element, r) + "negative list length");
            for (std::int64_t k = 0; k < n; ++k) value(property.type, "a list item");
        }
    }
}

// Reads the header from `in` and leaves `in` at the first body byte.
PlyFile read_header(ByteInput& in, const std::string& name) {
    for (std::size_t size = 64u << 10;; size *= 2) {
        const std::size_t available = in.want(size);
        HeaderResult header = parse_header(in.data(), available, name, available < size);
        if (header.body_offset == 0) continue;  // the header goes on past what was read
        in.advance(header.body_offset);
        return std::move(header.ply);
    }
}

// ---------------------------------------------------------------------------------------
// Output

class Sink {
public:
    explicit Sink(std::function<void(const std::uint8_t*, std::size_t)> flush) : flush_(std::move(flush)) {
        buffer_.reserve(chunk);
    }
    void put(const void* data, std::size_t size) {
        const auto* p = static_cast<const std::uint8_t*>(data);
        if (buffer_.size() + size > chunk) drain();
        if (size >= chunk) {
            flush_(p, size);
            return;
        }
        buffer_.insert(buffer_.end(), p, p + size);
    }
    void put(const std::string& text) { put(text.data(), text.size()); }
    void drain() {
        if (!buffer_.empty()) flush_(buffer_.data(), buffer_.size());
        buffer_.clear();
    }

private:
    static constexpr std::size_t chunk = 8u << 20;
    std::function<void(const std::uint8_t*, std::size_t)> flush_;
    std::vector<std::uint8_t> buffer_;
};

}  // namespace

std::string ply_header(const PlyFile& ply, PlyFormat format) {
    static const char* format_names[] = {"ascii", "binary_little_endian", "binary_big_endian"};
    std::string text = "ply\nformat ";
    text += format_names[static_cast<int>(format)];
    text += " 1.0\n";
    auto lines_before = [&](std::size_t index) {
        for (const auto& line : ply.header_lines)
            if (line.before_element == index) text += line.text + "\n";
    };
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
        lines_before(e);
        const auto& element = ply.elements[e];
        text += "element " + element.name + " " + std::to_string(element.count) + "\n";
        for (const auto& property : element.properties) {
            auto spelling = [](const std::string& kept, PlyType type) {
                return kept.empty() ? std::string(default_spelling(type)) : kept;
            };
            if (property.is_list)
                text += "property list " + spelling(property.count_type_spelling, property.count_type) + " " +
                        spelling(property.type_spelling, property.type) + " " + property.name + "\n";
            else text += "property " + spelling(property.type_spelling, property.type) + " " + property.name + "\n";
        }
    }
    for (const auto& line : ply.header_lines)
        if (line.before_element >= ply.elements.size()) text += line.text + "\n";
    text += "end_header\n";
    return text;
}

namespace {

// Appends `value` of `type` at `p` as the shortest text that reads back to the same bits.
char* format_ascii(char* out, char* end, const std::uint8_t* p, PlyType type) {
    switch (type) {
    case PlyType::float32: {
        float v;
        std::memcpy(&v, p, 4);
        return std::to_chars(out, end, v).ptr;
    }
    case PlyType::float64: {
        double v;
        std::memcpy(&v, p, 8);
        return std::to_chars(out, end, v).ptr;
    }
    default: return std::to_chars(out, end, load_integer(p, type)).ptr;
    }
}

void write_element(const PlyElement& element, PlyFormat format, Sink& sink) {
    const bool swap = format != PlyFormat::ascii && (format == PlyFormat::binary_big_endian) == host_is_little_endian();
    if (format != PlyFormat::ascii && !swap) {
        sink.put(element.data.data(), element.data.size());
        return;
    }
    const std::uint8_t* p = element.data.data();
    char line[64];
    std::string text;
    for (std::uint64_t r = 0; r < element.count; ++r) {
        text.clear();
        auto emit = [&](PlyType type) {
            const std::size_t s = ply_type_size(type);
            if (format == PlyFormat::ascii) {
                if (!text.empty()) text += ' ';
                text.append(line, format_ascii(line, line + sizeof line, p, type));
            } else {
                std::uint8_t swapped[8];
                std::memcpy(swapped, p, s);
                byteswap(swapped, s);
                text.append(reinterpret_cast<const char*>(swapped), s);
            }
            p += s;
        };
        for (const auto& property : element.properties) {
            if (!property.is_list) {
                emit(property.type);
                continue;
            }
            const std::int64_t n = load_integer(p, property.count_type);
            emit(property.count_type);
            for (std::int64_t k = 0; k < n; ++k) emit(property.type);
        }
        if (format == PlyFormat::ascii) text += '\n';
        sink.put(text);
    }
}

void write_to(const PlyFile& ply, PlyFormat format, Sink& sink) {
    sink.put(ply_header(ply, format));
    for (const auto& element : ply.elements) write_element(element, format, sink);
    sink.drain();
}

// Record start offsets of an element whose records have lists.
std::vector<std::uint64_t> record_starts(const PlyElement& element) {
    std::vector<std::uint64_t> starts(element.count + 1);
    std::uint64_t offset = 0;
    for (std::uint64_t r = 0; r < element.count; ++r) {
        starts[r] = offset;
        for (const auto& property : element.properties) {
            if (!property.is_list) {
                offset += ply_type_size(property.type);
                continue;
            }
            const std::int64_t n = load_integer(element.data.data() + offset, property.count_type);
            offset += ply_type_size(property.count_type) + n * ply_type_size(property.type);
        }
    }
    starts[element.count] = offset;
    return starts;
}

// Byte offset of each property within a record with no lists.
std::vector<std::size_t> property_offsets(const PlyElement& element) {
    std::vector<std::size_t> offsets;
    std::size_t offset = 0;
    for (const auto& property : element.properties) {
        offsets.push_back(offset);
        offset += ply_type_size(property.type);
    }
    return offsets;
}

// Calls visit(record, byte offset of the record) for every record of `element`.
template <typename Visit>
void for_each_record(const PlyElement& element, Visit visit) {
    if (!element.has_lists()) {
        const std::size_t size = element.record_size();
        for (std::uint64_t r = 0; r < element.count; ++r) visit(r, r * size);
        return;
    }
    const auto starts = record_starts(element);
    for (std::uint64_t r = 0; r < element.count; ++r) visit(r, starts[r]);
}

const PlyElement& vertex_element(const PlyFile& ply, const std::string& name) {
    const auto index = ply.find("vertex");
    if (index < 0) throw InputError(name + ": no 'vertex' element");
    return ply.elements[static_cast<std::size_t>(index)];
}

// Offset of scalar property `property` within a record starting at `start`.
std::size_t scalar_offset(const PlyElement& element, std::size_t property, std::uint64_t start) {
    std::uint64_t offset = start;
    for (std::size_t k = 0; k < property; ++k) {
        const auto& p = element.properties[k];
        if (!p.is_list) {
            offset += ply_type_size(p.type);
            continue;
        }
        const std::int64_t n = load_integer(element.data.data() + offset, p.count_type);
        offset += ply_type_size(p.count_type) + n * ply_type_size(p.type);
    }
    return offset;
}

}  // namespace

std::size_t ply_type_size(PlyType type) {
    static const std::size_t sizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
    const auto index = static_cast<std::size_t>(type);
    return index < 8 ? sizes[index] : 0;
}

bool PlyElement::has_lists() const {
    return std::any_of(properties.begin(), properties.end(), [](const PlyProperty& p) { return p.is_list; });
}

std::int64_t PlyElement::find(const std::string& property_name) const {
    for (std::size_t i = 0; i < properties.size(); ++i)
        if (properties[i].name == property_name) return static_cast<std::int64_t>(i);
    return -1;
}

std::size_t PlyElement::record_size() const {
    std::size_t size = 0;
    for (const auto& property : properties) size += ply_type_size(property.type);
    return size;
}

std::int64_t PlyFile::find(const std::string& element_name) const {
    for (std::size_t i = 0; i < elements.size(); ++i)
        if (elements[i].name == element_name) return static_cast<std::int64_t>(i);
    return -1;
}

namespace {

// Decodes the next `count` records of element `e` of `ply` from `in`, appending to `out`.
void decode_records(const PlyFile& ply, std::size_t e, std::uint64_t first, std::uint64_t count, ByteInput& in,
                    std::vector<std::uint8_t>& out, const std::string& name) {
    // Records of no properties take no bytes in binary, so any count would pass, and every
    // copy of them would cost: refused in every encoding, so that encodings convert freely.
    if (first == 0 && count > 0 && ply.elements[e].properties.empty())
        throw InputError(declares(name, ply.elements[e]) + " but declares no properties for them");
    if (ply.format == PlyFormat::ascii) {
        AsciiTokens tokens(in);
        decode_ascii(ply.elements[e], first, count, tokens, out, name);
    } else {
        decode_binary(ply.elements[e], first, count, swapped(ply.format), in, out, name);
    }
}

PlyFile decode_all(ByteInput& in, const std::string& name) {
    PlyFile ply = read_header(in, name);
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
        std::vector<std::uint8_t> data;
        decode_records(ply, e, 0, ply.elements[e].count, in, data, name);
        ply.elements[e].data = std::move(data);
    }
    return ply;
}

std::FILE* open_input(const std::string& path, const std::string& name, std::uint64_t& size) {
    size = std::numeric_limits<std::uint64_t>::max();
    if (path == "-") return stdin;
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) throw IoError(name + ": cannot open: " + std::strerror(errno));
    struct stat info {};
    if (::fstat(::fileno(file), &info) == 0 && S_ISREG(info.st_mode)) size = static_cast<std::uint64_t>(info.st_size);
    return file;
}

std::string input_name(const std::string& path) { return path == "-" ? std::string("<stdin>") : path; }

}  // namespace

PlyFile parse_ply(const std::uint8_t* bytes, std::size_t size, const std::string& name) {
    ByteInput in(bytes, size);
    return decode_all(in, name);
}

PlyFile read_ply(const std::string& path) {
    PlyReader reader(path);
    PlyFile ply = reader.header();
    PlyElement chunk;
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
        reader.read(chunk, ply.elements[e].count);
        ply.elements[e].data = std::move(chunk.data);
    }
    return ply;
}

struct PlyReader::State {
    std::string name;
    std::FILE* file = nullptr;
    std::unique_ptr<ByteInput> in;
    PlyFile header;
    std::size_t element = 0;
    std::uint64_t record = 0;
};

PlyReader::PlyReader(const std::string& path) : state_(std::make_unique<State>()) {
    state_->name = input_name(path);
    std::uint64_t size;
    state_->file = open_input(path, state_->name, size);
    try {
        state_->in = std::make_unique<ByteInput>(state_->file, size);
        state_->header = read_header(*state_->in, state_->name);
    } catch (const IoError& e) {
        if (state_->file != stdin) std::fclose(state_->file);
        throw IoError(state_->name + ": " + e.what());
    } catch (const Error&) {
        if (state_->file != stdin) std::fclose(state_->file);
        throw;
    }
    skip_empty();
}

PlyReader::~PlyReader() {
    if (state_ && state_->file && state_->file != stdin) std::fclose(state_->file);
}

const PlyFile& PlyReader::header() const { return state_->header; }
const std::string& PlyReader::name() const { return state_->name; }

void PlyReader::skip_empty() {
    while (state_->element < state_->header.elements.size() &&
           state_->record == state_->header.elements[state_->element].count) {
        ++state_->element;
        state_->record = 0;
    }
}

std::int64_t PlyReader::read(PlyElement& chunk, std::uint64_t max_records) {
    State& s = *state_;
    if (s.element >= s.header.elements.size()) return -1;
    const std::size_t e = s.element;
    const PlyElement& element = s.header.elements[e];
    const std::uint64_t count = std::min(std::max<std::uint64_t>(max_records, 1), element.count - s.record);
    chunk.name = element.name;
    chunk.properties = element.properties;
    chunk.data.clear();
    try {
        decode_records(s.header, e, s.record, count, *s.in, chunk.data, s.name);
    } catch (const IoError& error) {
        throw IoError(s.name + ": " + error.what());
    }
    chunk.count = count;
    s.record += count;
    skip_empty();
    return static_cast<std::int64_t>(e);
}

std::vector<std::uint8_t> encode_element(const PlyElement& element, PlyFormat format) {
    std::vector<std::uint8_t> out;
    Sink sink([&](const std::uint8_t* p, std::size_t n) { out.insert(out.end(), p, p + n); });
    write_element(element, format, sink);
    sink.drain();
    return out;
}

std::vector<std::uint8_t> serialize_ply(const PlyFile& ply, PlyFormat format) {
    std::vector<std::uint8_t> out;
    Sink sink([&](const std::uint8_t* p, std::size_t n) { out.insert(out.end(), p, p + n); });
    write_to(ply, format, sink);
    return out;
}

void write_ply(const PlyFile& ply, const std::string& path, PlyFormat format) {
    OutputFile out(path);
    Sink sink([&](const std::uint8_t* p, std::size_t n) { out.write(p, n); });
    write_to(ply, format, sink);
    out.commit();
}

void append_positions(const PlyElement& vertices, const std::string& name, std::uint64_t first,
                      std::vector<double>& positions) {
    std::int64_t xyz[3] = {vertices.find("x"), vertices.find("y"), vertices.find("z")};
    for (int c = 0; c < 3; ++c) {
        if (xyz[c] < 0) throw InputError(name + ": vertex element has no '" + std::string(1, "xyz"[c]) + "' property");
        if (vertices.properties[xyz[c]].is_list)
            throw InputError(name + ": vertex property '" + std::string(1, "xyz"[c]) + "' is a list");
    }
    const std::uint64_t n = vertices.count;
    const std::size_t old = positions.size();
    positions.resize(old + 3 * n);
    double* out = positions.data() + old;
    if (!vertices.has_lists()) {
        const auto offsets = property_offsets(vertices);
        const std::size_t stride = vertices.record_size();
        const std::uint8_t* data = vertices.data.data();
        PlyType types[3];
        std::size_t at[3];
        for (int c = 0; c < 3; ++c) {
            types[c] = vertices.properties[xyz[c]].type;
            at[c] = offsets[xyz[c]];
        }
        for (std::uint64_t v = 0; v < n; ++v)
            for (int c = 0; c < 3; ++c) out[3 * v + c] = load_value(data + v * stride + at[c], types[c]);
    } else {
        for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
            for (int c = 0; c < 3; ++c)
                out[3 * v + c] = load_value(vertices.data.data() + scalar_offset(vertices, xyz[c], start),
                                            vertices.properties[xyz[c]].type);
        });
    }
    for (std::uint64_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(out[3 * v + c]))
                throw InputError(name + ": vertex " + std::to_string(first + v) + " has a " +
                                 (std::isnan(out[3 * v + c]) ? "NaN" : "infinite") + " coordinate");
}

namespace {

// The index list of a face-like element: "vertex_indices", "vertex_index", or its first list.
std::size_t index_list(const PlyElement& faces, const std::string& name) {
    std::int64_t list = faces.find("vertex_indices");
    if (list < 0) list = faces.find("vertex_index");
    if (list < 0)
        for (std::size_t k = 0; k < faces.properties.size() && list < 0; ++k)
            if (faces.properties[k].is_list) list = static_cast<std::int64_t>(k);
    if (list < 0 || !faces.properties[list].is_list)
        throw InputError(name + ": " + faces.name + " element has no vertex index list");
    if (!is_integer(faces.properties[list].type))
        throw InputError(name + ": " + faces.name + " vertex indices are not of an integer type");
    return static_cast<std::size_t>(list);
}

// Calls visit(record, items, count) with each record's index list (items in the declared type).
template <typename Visit>
void for_each_index_list(const PlyElement& faces, std::size_t list, Visit visit) {
    std::uint64_t offset = 0;
    const std::uint8_t* data = faces.data.data();
    for (std::uint64_t f = 0; f < faces.count; ++f) {
        for (std::size_t k = 0; k < faces.properties.size(); ++k) {
            const auto& p = faces.properties[k];
            if (!p.is_list) {
                offset += ply_type_size(p.type);
                continue;
            }
            const std::int64_t items = load_integer(data + offset, p.count_type);
            offset += ply_type_size(p.count_type);
            if (k == list) visit(f, data + offset, items);
            offset += items * ply_type_size(p.type);
        }
    }
}

std::uint32_t checked_index(std::int64_t index, std::uint64_t vertex_count, const std::string& name, const char* what,
                            std::uint64_t record) {
    if (index < 0 || static_cast<std::uint64_t>(index) >= vertex_count)
        throw InputError(name + ": " + what + " " + std::to_string(record) + " refers to vertex " +
                         std::to_string(index) + ", outside 0.." + std::to_string(vertex_count ? vertex_count - 1 : 0));
    return static_cast<std::uint32_t>(index);
}

void push_triangle(Mesh& mesh, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    mesh.face_indices.insert(mesh.face_indices.end(), {a, b, c});
    mesh.face_offsets.push_back(mesh.face_indices.size());
}

// Triangle strips (Cyberware and Stanford files): -1 restarts a strip, the winding alternates
// along it, and triangles with a repeated corner (the strips' stitches) are dropped.
void append_strips(const PlyElement& strips, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                   Mesh& mesh) {
    const std::size_t list = index_list(strips, name);
    const PlyType type = strips.properties[list].type;
    const std::size_t item_size = ply_type_size(type);
    const std::int64_t restart = type == PlyType::uint8    ? 0xff
                                 : type == PlyType::uint16 ? 0xffff
                                 : type == PlyType::uint32 ? 0xffffffffll
                                                           : -1;
    for_each_index_list(strips, list, [&](std::uint64_t f, const std::uint8_t* items, std::int64_t count) {
        std::uint32_t window[2] = {0, 0};
        std::int64_t in_strip = 0;
        for (std::int64_t c = 0; c < count; ++c) {
            const std::int64_t index = load_integer(items + c * item_size, type);
            // -1 restarts a strip; written into an unsigned list it reads as the type's maximum.
            if (index == -1 || index == restart) {
                in_strip = 0;
                continue;
            }
            const std::uint32_t v = checked_index(index, vertex_count, name, "triangle strip", first + f);
            if (in_strip >= 2 && window[0] != window[1] && window[1] != v && window[0] != v) {
                if (in_strip % 2 == 0) push_triangle(mesh, window[0], window[1], v);
                else push_triangle(mesh, window[1], window[0], v);
            }
            window[0] = window[1];
            window[1] = v;
            ++in_strip;
        }
    });
}

}  // namespace

FaceSource face_source(const PlyFile& ply) {
    // The first of these with records, else the first present.
    FaceSource found;
    for (const auto& [kind, element] :
         {std::pair{FaceSource::Kind::polygons, "face"}, std::pair{FaceSource::Kind::triangle_strips, "tristrips"},
          std::pair{FaceSource::Kind::range_grid, "range_grid"}}) {
        const std::int64_t index = ply.find(element);
        if (index < 0) continue;
        if (ply.elements[static_cast<std::size_t>(index)].count > 0) return {kind, index};
        if (found.element < 0) found = {kind, index};
    }
    return found;
}

const char* face_source_name(FaceSource::Kind kind) {
    switch (kind) {
    case FaceSource::Kind::polygons: return "face";
    case FaceSource::Kind::triangle_strips: return "tristrips";
    case FaceSource::Kind::range_grid: return "range_grid";
    case FaceSource::Kind::none: break;
    }
    return "none";
}

void append_faces(const PlyElement& faces, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                  Mesh& mesh) {
    if (mesh.face_offsets.empty()) mesh.face_offsets.push_back(0);
    if (faces.name == "tristrips") return append_strips(faces, name, first, vertex_count, mesh);
    const std::size_t list = index_list(faces, name);
    const PlyType type = faces.properties[list].type;
    const std::size_t item_size = ply_type_size(type);
    mesh.face_offsets.reserve(mesh.face_offsets.size() + faces.count);
    mesh.face_indices.reserve(mesh.face_indices.size() + 3 * faces.count);
    for_each_index_list(faces, list, [&](std::uint64_t f, const std::uint8_t* items, std::int64_t corners) {
        if (corners < 3)
            throw InputError(name + ": face " + std::to_string(first + f) + " has " + std::to_string(corners) +
                             " corners (at least 3 needed)");
        for (std::int64_t c = 0; c < corners; ++c)
            mesh.face_indices.push_back(
                checked_index(load_integer(items + c * item_size, type), vertex_count, name, "face", first + f));
        mesh.face_offsets.push_back(mesh.face_indices.size());
    });
}

namespace {

// "obj_info num_cols 640": the value of a range grid's size, or 0 when absent.
std::uint64_t grid_size(const PlyFile& ply, const std::string& key, const std::string& name) {
    for (const auto& line : ply.header_lines) {
        std::istringstream words(line.text);
        std::string keyword, field, value;
        words >> keyword >> field >> value;
        if (keyword != "obj_info" || field != key) continue;
        char* end = nullptr;
        const unsigned long long number = std::strtoull(value.c_str(), &end, 10);
        if (value.empty() || *end != '\0' || number == 0 || number >= (1ull << 32))
            throw InputError(name + ": obj_info " + key + " '" + value + "' is not a grid size");
        return number;
    }
    return 0;
}

double distance(const std::vector<double>& p, std::size_t a, std::size_t b) {
    const double dx = p[3 * a] - p[3 * b], dy = p[3 * a + 1] - p[3 * b + 1], dz = p[3 * a + 2] - p[3 * b + 2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

void append_range_grid(const PlyFile& ply, const PlyElement& grid, const std::string& name, Mesh& mesh) {
    const std::uint64_t columns = grid_size(ply, "num_cols", name), rows = grid_size(ply, "num_rows", name);
    if (columns == 0 || rows == 0) throw InputError(name + ": range_grid without 'obj_info num_cols' and 'num_rows'");
    std::uint64_t cells = 0;
    if (__builtin_mul_overflow(columns, rows, &cells) || cells != grid.count)
        throw InputError(name + ": range_grid has " + std::to_string(grid.count) +
                         " cells, not num_cols x num_rows = " + std::to_string(columns) + " x " + std::to_string(rows));
    const std::uint64_t n = mesh.vertex_count();
    constexpr std::uint32_t empty = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> cell(grid.count, empty);
    const std::size_t list = index_list(grid, name);
    const PlyType type = grid.properties[list].type;
    for_each_index_list(grid, list, [&](std::uint64_t c, const std::uint8_t* items, std::int64_t count) {
        if (count > 1)
            throw InputError(name + ": range_grid cell " + std::to_string(c) + " lists " + std::to_string(count) +
                             " vertices (0 or 1 expected)");
        if (count == 1) cell[c] = checked_index(load_integer(items, type), n, name, "range_grid cell", c);
    });
    // Edges longer than range_grid_edge_factor x the median grid edge span depth jumps
    // (silhouettes, occlusions), not surface: no triangle across them.
    std::vector<double> edges;
    for (std::uint64_t r = 0; r < rows; ++r)
        for (std::uint64_t c = 0; c < columns; ++c) {
            const std::uint32_t v = cell[r * columns + c];
            if (v == empty) continue;
            if (c + 1 < columns && cell[r * columns + c + 1] != empty)
                edges.push_back(distance(mesh.positions, v, cell[r * columns + c + 1]));
            if (r + 1 < rows && cell[(r + 1) * columns + c] != empty)
                edges.push_back(distance(mesh.positions, v, cell[(r + 1) * columns + c]));
        }
    if (edges.empty()) return;
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    // Duplicate samples can make the median 0; then only depth jumps of the largest edges are
    // unknowable, and nothing is dropped.
    const double median = edges[edges.size() / 2];
    const double longest = median > 0 ? range_grid_edge_factor * median : std::numeric_limits<double>::infinity();
    const std::size_t first_face = mesh.face_offsets.size() - 1;
    auto add = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        const auto& p = mesh.positions;
        if (distance(p, a, b) <= longest && distance(p, b, c) <= longest && distance(p, c, a) <= longest)
            push_triangle(mesh, a, b, c);
    };
    for (std::uint64_t r = 0; r + 1 < rows; ++r)
        for (std::uint64_t c = 0; c + 1 < columns; ++c) {
            // The square's corners in cyclic order.
            const std::uint32_t corner[4] = {cell[r * columns + c], cell[(r + 1) * columns + c],
                                             cell[(r + 1) * columns + c + 1], cell[r * columns + c + 1]};
            const int present =
                (corner[0] != empty) + (corner[1] != empty) + (corner[2] != empty) + (corner[3] != empty);
            if (present == 4) {
                // Split along the shorter diagonal.
                if (distance(mesh.positions, corner[0], corner[2]) <= distance(mesh.positions, corner[1], corner[3])) {
                    add(corner[0], corner[1], corner[2]);
                    add(corner[0], corner[2], corner[3]);
                } else {
                    add(corner[0], corner[1], corner[3]);
                    add(corner[1], corner[2], corner[3]);
                }
            } else if (present == 3) {
                std::uint32_t three[3];
                int k = 0;
                for (std::uint32_t v : corner)
                    if (v != empty) three[k++] = v;
                add(three[0], three[1], three[2]);
            }
        }
    // Orient the faces towards the scanner, at the origin of the grid's coordinates.
    double facing = 0;
    for (std::size_t f = first_face; f + 1 < mesh.face_offsets.size(); ++f) {
        const double* corners[3];
        for (int k = 0; k < 3; ++k)
            corners[k] = &mesh.positions[3 * std::size_t{mesh.face_indices[mesh.face_offsets[f] + k]}];
        double normal[3] = {0, 0, 0};
        add_face_normal(corners, 3, normal);
        for (int k = 0; k < 3; ++k) facing -= normal[k] * corners[0][k];
    }
    if (facing < 0)
        for (std::size_t f = first_face; f + 1 < mesh.face_offsets.size(); ++f)
            std::swap(mesh.face_indices[mesh.face_offsets[f] + 1], mesh.face_indices[mesh.face_offsets[f] + 2]);
}

Mesh extract_mesh(const PlyFile& ply, const std::string& name) {
    Mesh mesh;
    const PlyElement& vertices = vertex_element(ply, name);
    const std::uint64_t n = vertices.count;
    if (n >= std::numeric_limits<std::uint32_t>::max())
        throw InputError(name + ": " + std::to_string(n) + " vertices do not fit one in-core mesh (limit 2^32 - 1)");
    append_positions(vertices, name, 0, mesh.positions);
    mesh.face_offsets.push_back(0);
    const FaceSource faces = face_source(ply);
    if (faces.kind == FaceSource::Kind::range_grid)
        append_range_grid(ply, ply.elements[static_cast<std::size_t>(faces.element)], name, mesh);
    else if (faces.element >= 0) append_faces(ply.elements[static_cast<std::size_t>(faces.element)], name, 0, n, mesh);
    return mesh;
}

bool has_normals(const PlyElement& vertices) {
    return vertices.find("nx") >= 0 && vertices.find("ny") >= 0 && vertices.find("nz") >= 0;
}

void store_chunk_positions(PlyElement& vertices, const double* positions, const double* normals) {
    const std::int64_t xyz[3] = {vertices.find("x"), vertices.find("y"), vertices.find("z")};
    const std::int64_t normal[3] = {vertices.find("nx"), vertices.find("ny"), vertices.find("nz")};
    for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
        for (int c = 0; c < 3; ++c) {
            store_value(vertices.data.data() + scalar_offset(vertices, xyz[c], start), vertices.properties[xyz[c]].type,
                        positions[3 * v + c]);
            // A zero normal (a vertex in no face, or only in degenerate ones) keeps the input's.
            if (normals && (normals[3 * v] != 0 || normals[3 * v + 1] != 0 || normals[3 * v + 2] != 0))
                store_value(vertices.data.data() + scalar_offset(vertices, normal[c], start),
                            vertices.properties[normal[c]].type, normals[3 * v + c]);
        }
    });
}

void store_positions(PlyFile& ply, const Mesh& mesh, const std::vector<double>& positions) {
    const auto index = ply.find("vertex");
    if (index < 0) throw InputError("store_positions: no vertex element");
    PlyElement& vertices = ply.elements[static_cast<std::size_t>(index)];
    if (positions.size() != 3 * vertices.count) throw InputError("store_positions: position count does not match");
    std::vector<double> normals;
    if (has_normals(vertices)) {
        normals.assign(positions.size(), 0.0);
        std::vector<const double*> corners;
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
            const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
            corners.clear();
            for (std::uint64_t c = begin; c < end; ++c)
                corners.push_back(&positions[3 * std::size_t{mesh.face_indices[c]}]);
            double nf[3] = {0, 0, 0};
            add_face_normal(corners.data(), corners.size(), nf);
            for (std::uint64_t c = begin; c < end; ++c)
                for (int k = 0; k < 3; ++k) normals[3 * std::size_t{mesh.face_indices[c]} + k] += nf[k];
        }
        normalize_normals(normals.data(), vertices.count);
    }
    store_chunk_positions(vertices, positions.data(), normals.empty() ? nullptr : normals.data());
}

std::vector<double> element_property(const PlyElement& vertices, const std::string& property_name,
                                     const std::string& name) {
    const std::int64_t k = vertices.find(property_name);
    if (k < 0) throw InputError(name + ": vertex element has no property '" + property_name + "'");
    if (vertices.properties[k].is_list) throw InputError(name + ": vertex property '" + property_name + "' is a list");
    std::vector<double> values(vertices.count);
    for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
        values[v] = load_value(vertices.data.data() + scalar_offset(vertices, k, start), vertices.properties[k].type);
    });
    return values;
}

std::vector<double> vertex_property(const PlyFile& ply, const std::string& property_name, const std::string& name) {
    return element_property(vertex_element(ply, name), property_name, name);
}

}  // namespace gls
