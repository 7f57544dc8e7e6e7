// gls stream: spill files (see detail/spill.h).
#include "detail/spill.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <limits>

#include "detail/records.h"

namespace gls::stream_detail {

void file_error(const std::string& path, const char* what) {
    throw IoError(path + ": " + what + ": " + std::strerror(errno));
}

WriteBehind::WriteBehind(std::size_t queued) : queued_(queued) {
    // Copies in circulation: queued, being written, being filled; returning one never allocates.
    emptied_.reserve(queued + 2);
    writer_ = std::thread([this] { write_queued(); });
}

WriteBehind::~WriteBehind() { stop(); }

void WriteBehind::append(int fd, const std::string& path, const void* data, std::size_t size) {
    std::vector<std::uint8_t> copy;
    {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return queue_.size() < queued_ || error_; });
        if (error_) std::rethrow_exception(error_);
        if (!emptied_.empty()) {
            copy.swap(emptied_.back());
            emptied_.pop_back();
        }
    }
    const auto* p = static_cast<const std::uint8_t*>(data);
    copy.assign(p, p + size);
    const std::lock_guard<std::mutex> lock(mutex_);
    // A write may have failed during the copy: nothing is queued after an error.
    if (error_) std::rethrow_exception(error_);
    queue_.push_back({fd, path, std::move(copy)});
    changed_.notify_all();
}

void WriteBehind::finish() {
    std::unique_lock<std::mutex> lock(mutex_);
    // Idle even after an error, so that the caller may close the descriptor.
    changed_.wait(lock, [&] { return queue_.empty() && !writing_; });
    emptied_.clear();
    if (error_) std::rethrow_exception(error_);
}

namespace {

// Appends `bytes` to `fd`, or to `path` opened for it (fd < 0); throws IoError naming `path`.
void append_to(int fd, const std::string& path, const std::vector<std::uint8_t>& bytes) {
    const int out = fd >= 0 ? fd : ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (out < 0) file_error(path, "cannot create");
    const std::uint8_t* p = bytes.data();
    for (std::size_t left = bytes.size(); left > 0;) {
        const ssize_t written = ::write(out, p, left);
        if (written < 0 && errno == EINTR) continue;
        if (written <= 0) {
            const int code = written < 0 ? errno : ENOSPC;
            if (fd < 0) ::close(out);
            errno = code;
            file_error(path, "write error");
        }
        p += written;
        left -= static_cast<std::size_t>(written);
    }
    if (fd < 0 && ::close(out) != 0) file_error(path, "write error");
}

}  // namespace

void WriteBehind::write_queued() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
        changed_.wait(lock, [&] { return !queue_.empty() || closing_; });
        if (queue_.empty()) return;
        Pending pending = std::move(queue_.front());
        queue_.pop_front();
        writing_ = true;
        lock.unlock();
        std::exception_ptr failed;
        try {
            append_to(pending.fd, pending.path, pending.bytes);
        } catch (...) {
            failed = std::current_exception();
        }
        pending.bytes.clear();
        lock.lock();
        if (failed) {
            if (!error_) error_ = failed;
            queue_.clear();
        } else {
            emptied_.push_back(std::move(pending.bytes));
        }
        writing_ = false;
        changed_.notify_all();
    }
}

void WriteBehind::stop() {
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        closing_ = true;
    }
    changed_.notify_all();
    if (writer_.joinable()) writer_.join();
}

FileWriter::FileWriter(std::string path) : path_(std::move(path)) {
    block_.reserve(block_bytes);
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) file_error(path_, "cannot create");
}

FileWriter::~FileWriter() {
    if (fd_ < 0) return;
    try {
        writes_.finish();
    } catch (...) {
        // Failing already: close() was not reached.
    }
    ::close(fd_);
}

void FileWriter::write(const void* data, std::size_t size) {
    if (fd_ < 0) throw IoError(path_ + ": internal error: written after it was closed");
    const auto* p = static_cast<const std::uint8_t*>(data);
    while (size > 0) {
        if (block_.size() == block_bytes) {
            writes_.append(fd_, path_, block_.data(), block_.size());
            block_.clear();
        }
        // WriteBehind copies anyway: whole blocks of a large write go to it straight.
        if (block_.empty() && size >= block_bytes) {
            writes_.append(fd_, path_, p, block_bytes);
            p += block_bytes;
            size -= block_bytes;
            continue;
        }
        const std::size_t take = std::min(size, block_bytes - block_.size());
        block_.insert(block_.end(), p, p + take);
        p += take;
        size -= take;
    }
}

void FileWriter::close() {
    if (fd_ < 0) return;
    if (!block_.empty()) writes_.append(fd_, path_, block_.data(), block_.size());
    block_.clear();
    writes_.finish();
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) file_error(path_, "write error");
}

FileReader::FileReader(std::string path) : path_(std::move(path)) {
    file_ = std::fopen(path_.c_str(), "rb");
    if (!file_) file_error(path_, "cannot open");
    std::setvbuf(file_, nullptr, _IOFBF, 1u << 20);
}

FileReader::~FileReader() { std::fclose(file_); }

std::size_t FileReader::read(void* data, std::size_t size) {
    if (size == 0) return 0;
    const std::size_t got = std::fread(data, 1, size, file_);
    if (std::ferror(file_)) file_error(path_, "read error");
    return got;
}

void FileReader::read_exactly(void* data, std::size_t size) {
    if (read(data, size) != size) throw IoError(path_ + ": spill file ends early");
}

void FileReader::seek(std::uint64_t offset) {
    if (::fseeko(file_, static_cast<off_t>(offset), SEEK_SET) != 0) file_error(path_, "seek error");
}

template <typename T>
std::vector<T> read_records(const std::string& path) {
    std::vector<T> records;
    std::error_code error;
    const auto size = std::filesystem::file_size(path, error);
    if (error) return records;
    records.resize(size / sizeof(T));
    FileReader(path).read_exactly(records.data(), records.size() * sizeof(T));
    return records;
}
template std::vector<VertexRecord> read_records(const std::string&);
template std::vector<std::uint32_t> read_records(const std::string&);
template std::vector<double> read_records(const std::string&);

template <typename T, std::size_t K>
BlockCache<T, K>::BlockCache(const std::string& path, std::uint64_t vertices, std::uint64_t bytes)
    : path_(path), vertices_(vertices) {
    fd_ = ::open(path.c_str(), O_RDONLY);
    if (fd_ < 0) file_error(path, "cannot open");
    // No bigger than the file: first touch of fresh memory is slow here.
    slots_ = std::clamp<std::uint64_t>(bytes / (block * K * sizeof(T)), 1, (vertices + block - 1) / block);
    tags_.assign(slots_, std::numeric_limits<std::uint64_t>::max());
    data_.resize(slots_ * block * K);
}

template <typename T, std::size_t K>
BlockCache<T, K>::~BlockCache() {
    ::close(fd_);
}

template <typename T, std::size_t K>
const T* BlockCache<T, K>::get(std::uint64_t v) {
    const std::uint64_t b = v / block, slot = b % slots_;
    T* data = data_.data() + slot * block * K;
    if (tags_[slot] != b) {
        const std::uint64_t first = b * block, count = std::min<std::uint64_t>(block, vertices_ - first);
        const std::size_t size = count * K * sizeof(T);
        if (::pread(fd_, data, size, static_cast<off_t>(first * K * sizeof(T))) != static_cast<ssize_t>(size))
            file_error(path_, "read error");
        tags_[slot] = b;
    }
    return data + (v % block) * K;
}
template class BlockCache<double, 3>;
template class BlockCache<std::uint32_t, 1>;

std::string patch_path(const std::string& directory, std::uint32_t patch, const char* extension) {
    char name[32];
    std::snprintf(name, sizeof name, "%06u.%s", patch, extension);
    return directory + "/" + name;
}

Buckets::Buckets(std::string directory, const char* extension, std::uint32_t count, std::size_t buffer_bytes)
    : directory_(std::move(directory)),
      extension_(extension),
      buffers_(count),
      capacity_(std::max<std::size_t>(4096, buffer_bytes)) {}

void Buckets::add(std::uint32_t bucket, const void* data, std::size_t size) {
    auto& buffer = buffers_[bucket];
    if (buffer.size() + size > capacity_) flush(bucket);
    const auto* p = static_cast<const std::uint8_t*>(data);
    buffer.insert(buffer.end(), p, p + size);
}

void Buckets::finish() {
    for (std::uint32_t b = 0; b < buffers_.size(); ++b) {
        flush(b);
        std::vector<std::uint8_t>().swap(buffers_[b]);
    }
    writes_.finish();
}

void Buckets::flush(std::uint32_t bucket) {
    auto& buffer = buffers_[bucket];
    if (buffer.empty()) return;
    writes_.append(-1, patch_path(directory_, bucket, extension_), buffer.data(), buffer.size());
    buffer.clear();
}

ChunkReader::ChunkReader(const std::string& path, std::size_t face_element, std::uint64_t vertex_count,
                         std::string name)
    : reader_(path), face_element_(face_element), vertex_count_(vertex_count), name_(std::move(name)) {
    reader_thread_ = std::thread([this] { read_ahead(); });
}

ChunkReader::~ChunkReader() {
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        stopping_ = true;
    }
    changed_.notify_all();
    reader_thread_.join();
}

void ChunkReader::read_ahead() {
    std::vector<std::uint64_t> first;
    try {
        first.assign(reader_.header().elements.size(), 0);
    } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        failed_at_ = 0;
        ready_[0] = true;
        changed_.notify_all();
        return;
    }
    for (std::uint64_t k = 0;; ++k) {
        ReadChunk& slot = slots_[k % 2];
        {
            std::unique_lock<std::mutex> lock(mutex_);
            changed_.wait(lock, [&] { return !ready_[k % 2] || stopping_; });
            if (stopping_) return;
        }
        std::exception_ptr failed;
        try {
            slot.element = reader_.read(slot.records, chunk_records);
            if (slot.element >= 0) {
                slot.first = first[static_cast<std::size_t>(slot.element)];
                first[static_cast<std::size_t>(slot.element)] += slot.records.count;
                slot.faces.face_offsets.clear();
                slot.faces.face_indices.clear();
                if (static_cast<std::size_t>(slot.element) == face_element_)
                    append_faces(slot.records, name_, slot.first, vertex_count_, slot.faces);
            }
        } catch (...) {
            failed = std::current_exception();
        }
        const std::lock_guard<std::mutex> lock(mutex_);
        if (failed) {
            error_ = failed;
            failed_at_ = k;
        }
        ready_[k % 2] = true;
        changed_.notify_all();
        if (failed || slot.element < 0) return;
    }
}

const ReadChunk* ChunkReader::next() {
    std::unique_lock<std::mutex> lock(mutex_);
    // The chunk handed out last is the caller's no longer.
    if (taken_ > 0) {
        ready_[(taken_ - 1) % 2] = false;
        changed_.notify_all();
    }
    const std::size_t slot = taken_ % 2;
    changed_.wait(lock, [&] { return ready_[slot]; });
    // In file order: the chunks read before the failure are handed out first.
    if (taken_ == failed_at_) std::rethrow_exception(error_);
    if (slots_[slot].element < 0) return nullptr;
    ++taken_;
    return &slots_[slot];
}

SequentialFlags::SequentialFlags(const std::string& path, bool present) {
    if (present) in_ = std::make_unique<FileReader>(path);
}

const std::uint32_t* SequentialFlags::next(std::uint64_t vertices) {
    buffer_.assign(vertices, 0);
    if (in_) in_->read_exactly(buffer_.data(), vertices * sizeof(std::uint32_t));
    return buffer_.data();
}

SequentialValues::SequentialValues(const std::string& path, std::size_t per_vertex)
    : in_(path), per_vertex_(per_vertex) {}

const double* SequentialValues::next(std::uint64_t vertices) {
    buffer_.resize(per_vertex_ * vertices);
    in_.read_exactly(buffer_.data(), buffer_.size() * sizeof(double));
    return buffer_.data();
}

std::uint64_t file_checksum(const std::string& path) {
    FileReader in(path);
    std::vector<std::uint64_t> words(1u << 17);
    std::uint64_t hash = 0x9e3779b97f4a7c15ull, length = 0;
    for (std::size_t got; (got = in.read(words.data(), words.size() * 8)) > 0;) {
        if (got % 8) std::memset(reinterpret_cast<std::uint8_t*>(words.data()) + got, 0, 8 - got % 8);
        for (std::size_t i = 0; i < (got + 7) / 8; ++i) {
            hash = (hash ^ words[i]) * 0xff51afd7ed558ccdull;
            hash ^= hash >> 32;
        }
        length += got;
    }
    return hash ^ length;
}

}  // namespace gls::stream_detail
