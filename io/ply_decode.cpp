// PLY bodies decoded in one sequential pass into raw host-order records; binary files in host
// byte order without list properties are a single read per element. PlyReader streams them
// in chunks.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <memory>

#include "detail/ply_detail.h"
#include "files.h"

namespace gls {

using namespace ply_detail;

namespace {

// Copies to `out` the records of `element` (host byte order, with lists) that lie whole in
// the input's window, at most `limit`; returns how many. 0 where the next one does not fit or
// has a negative length: the caller then decodes it with its errors.
std::uint64_t copy_whole_records(const PlyElement& element, std::uint64_t limit, ByteInput& in,
                                 std::vector<std::uint8_t>& out) {
    constexpr std::size_t window = std::size_t{1} << 20;
    const std::size_t available = in.want(window);
    const std::uint8_t* data = in.data();
    // The end of the record starting at `at`, or 0 where it does not fit or is malformed.
    auto record_end = [&](std::size_t at) -> std::size_t {
        for (const auto& property : element.properties) {
            if (!property.is_list) {
                at += ply_type_size(property.type);
                continue;
            }
            const std::size_t cs = ply_type_size(property.count_type);
            if (at + cs > available) return 0;
            const std::int64_t n = load_integer(data + at, property.count_type);
            if (n < 0 || static_cast<std::uint64_t>(n) > available) return 0;
            at += cs + static_cast<std::size_t>(n) * ply_type_size(property.type);
        }
        return at <= available ? at : 0;
    };
    std::size_t used = 0;
    std::uint64_t records = 0;
    for (; records < limit; ++records) {
        const std::size_t end = record_end(used);
        if (end == 0) break;
        used = end;
    }
    out.insert(out.end(), data, data + used);
    in.advance(used);
    return records;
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
    std::size_t minimum = 0, triangles = 0;
    for (const auto& property : element.properties) {
        minimum += ply_type_size(property.is_list ? property.count_type : property.type);
        triangles += property.is_list ? ply_type_size(property.count_type) + 3 * ply_type_size(property.type)
                                      : ply_type_size(property.type);
    }
    if (first == 0 && minimum > 0 && element.count > in.remaining() / minimum)
        throw InputError(declares(name, element) +
                         ", more than the file can hold (truncated body or count larger than the file)");
    // Room for records of triangles, as much as the file holds, so that the data does not grow
    // by doubling (each copy touching fresh memory).
    if (in.remaining() != std::numeric_limits<std::uint64_t>::max())
        out.reserve(out.size() + static_cast<std::size_t>(std::min<std::uint64_t>(count * triangles, in.remaining())));
    for (std::uint64_t r = first; r < first + count;) {
        // Host order: the whole records that lie in the window, copied at once.
        if (!swap) {
            const std::uint64_t copied = copy_whole_records(element, first + count - r, in, out);
            r += copied;
            if (copied > 0) continue;
        }
        // One record property by property, with its errors.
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
        ++r;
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
    // gzip (by its magic bytes, whatever the name): decompressed as it is read, size unknown.
    unsigned char magic[2] = {0, 0};
    const bool gzip =
        S_ISREG(info.st_mode) && std::fread(magic, 1, 2, file) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    if (!gzip) {
        if (S_ISREG(info.st_mode)) std::rewind(file);
        return file;
    }
    const int copy = ::fcntl(::fileno(file), F_DUPFD_CLOEXEC, 0);
    std::fclose(file);
    // The descriptor's offset is where stdio's buffer stopped: back to the start for zlib.
    if (copy < 0 || ::lseek(copy, 0, SEEK_SET) != 0) {
        if (copy >= 0) ::close(copy);
        throw IoError(name + ": cannot open: " + std::strerror(errno));
    }
    size = std::numeric_limits<std::uint64_t>::max();
    return gzip_file(copy, "rb", name);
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

}  // namespace gls
