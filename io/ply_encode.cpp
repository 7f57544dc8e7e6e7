// PLY output: records re-encoded in any of the three encodings (ASCII as the shortest text
// that reads back to the same bits), through a buffered sink, to memory or an OutputFile.
#include <charconv>
#include <functional>

#include "detail/ply_detail.h"
#include "files.h"

namespace gls {

using namespace ply_detail;

namespace {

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

}  // namespace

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

}  // namespace gls
