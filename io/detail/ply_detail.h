// gls io, internal: what the PLY reader, writer and mesh extraction share. Greg Turk, "The
// PLY Polygon File Format" (1994).
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "../ply.h"

namespace gls::ply_detail {

/// Longest header line accepted.
constexpr std::size_t max_header_line = 1u << 20;

bool host_is_little_endian();
/// Whether `format` is binary in the other byte order than this machine's.
bool swapped(PlyFormat format);
/// A type name ("uchar", "float32", ...) to its type; false if it is none.
bool parse_type(const std::string& word, PlyType& type);
/// The usual name of `type` ("uchar", "float", ...).
const char* default_spelling(PlyType type);
bool is_integer(PlyType type);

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

/// A scalar of `type` at `p` as a double.
double load_value(const std::uint8_t* p, PlyType type);
/// Integer-valued load for list counts and indices (exact for all 32-bit types); -1 for a
/// float that is not finite.
std::int64_t load_integer(const std::uint8_t* p, PlyType type);
/// `value` stored at `p` as `type`, rounded and clamped for integer types.
void store_value(std::uint8_t* p, PlyType type, double value);
void byteswap(std::uint8_t* p, std::size_t size);

/// "scan.ply: element 'face' record 7: ", for messages.
std::string where(const std::string& name, const PlyElement& element, std::uint64_t record);
/// "scan.ply: element 'face' declares N records", for messages.
std::string declares(const std::string& name, const PlyElement& element);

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
        // No larger than what is left of a file of known size: a small file's reader then
        // touches a few pages, not the whole window.
        const std::size_t window =
            std::max(n, static_cast<std::size_t>(std::min<std::uint64_t>(min_window, remaining())));
        if (buffer_.size() < window) buffer_.resize(window);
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

struct HeaderResult {
    PlyFile ply;
    std::size_t body_offset = 0;
};

/// Parses the header at the start of `bytes`. If they end before end_header and `at_end` is
/// false, returns body_offset 0: the caller should retry with more bytes.
HeaderResult parse_header(const std::uint8_t* bytes, std::size_t size, const std::string& name, bool at_end);
/// Reads the header from `in` and leaves `in` at the first body byte.
PlyFile read_header(ByteInput& in, const std::string& name);

}  // namespace gls::ply_detail
