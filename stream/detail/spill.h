// gls stream, internal: spill files. Sequential and buffered writers and readers, a block
// cache for random access to per-vertex files, per-patch buckets, and chunked PLY visits.
// Every failure throws gls::IoError naming the file (a bad record of the input: InputError).
#pragma once

#include <sys/types.h>

#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../../core/error.h"
#include "../../core/mesh.h"
#include "../../io/ply.h"
#include "budget.h"

namespace gls::stream_detail {

/// Records per chunk when a PLY file or a spill file is read sequentially.
constexpr std::uint64_t chunk_records = 1u << 16;

[[noreturn]] void file_error(const std::string& path, const char* what);

/// Writes copies of the caller's buffers in a thread of its own, in the order they are
/// queued: on these machines writing to the page cache is most of a spilling pass's time (the
/// kernel backs each new page), and the caller goes on meanwhile. Copies, so that the caller
/// refills a buffer still in its cache: appending to one the writing thread had just read was
/// 4x slower. Holds up to `queued` + 2 copies (queued, being written, being filled).
class WriteBehind {
public:
    explicit WriteBehind(std::size_t queued);
    /// Stops once what is queued is written.
    ~WriteBehind();
    WriteBehind(const WriteBehind&) = delete;
    WriteBehind& operator=(const WriteBehind&) = delete;
    /// Queues a copy of `size` bytes at `data`, to be appended to the open descriptor `fd`, or
    /// with `fd` < 0 to the file `path` (opened to append, created if need be, and closed
    /// again: a patch's bucket). Throws an earlier write's error.
    void append(int fd, const std::string& path, const void* data, std::size_t size);
    /// Returns once every queued buffer is written; throws the first write's error.
    void finish();

private:
    struct Pending {
        int fd;
        std::string path;
        std::vector<std::uint8_t> bytes;
    };
    void write_queued();
    void stop();
    std::size_t queued_;
    std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<Pending> queue_;
    std::vector<std::vector<std::uint8_t>> emptied_;
    bool writing_ = false, closing_ = false;
    std::exception_ptr error_;
    std::thread writer_;
};

/// A spill file written from the start, in 256 KiB blocks handed to a WriteBehind (1.25 MiB in
/// all with its copies, about stdio's 1 MiB buffer before).
class FileWriter {
public:
    explicit FileWriter(std::string path);
    /// Closes the file; what close() was not reached for is incomplete (the pass failed).
    ~FileWriter();
    FileWriter(const FileWriter&) = delete;
    FileWriter& operator=(const FileWriter&) = delete;
    void write(const void* data, std::size_t size);
    /// Writes what is buffered, waits for it and closes; throws if any write failed.
    void close();

private:
    static constexpr std::size_t block_bytes = std::size_t{256} << 10;
    std::string path_;
    int fd_ = -1;
    std::vector<std::uint8_t> block_;
    WriteBehind writes_{2};
};

class FileReader {
public:
    explicit FileReader(std::string path);
    ~FileReader();
    FileReader(const FileReader&) = delete;
    FileReader& operator=(const FileReader&) = delete;
    /// Reads up to `size` bytes; returns how many there were.
    std::size_t read(void* data, std::size_t size);
    void read_exactly(void* data, std::size_t size);
    void seek(std::uint64_t offset);

private:
    std::string path_;
    std::FILE* file_;
};

/// Every record of a spill file; none when it does not exist (a patch that received nothing).
template <typename T>
std::vector<T> read_records(const std::string& path);

/// Random access to the K-value records of a per-vertex spill file through a direct-mapped
/// cache of blocks: scans store neighbours close together, so faces hit it almost always.
template <typename T, std::size_t K>
class BlockCache {
public:
    BlockCache(const std::string& path, std::uint64_t vertices, std::uint64_t bytes);
    ~BlockCache();
    BlockCache(const BlockCache&) = delete;
    BlockCache& operator=(const BlockCache&) = delete;
    /// Record of vertex v; valid until the next call.
    const T* get(std::uint64_t v);

private:
    static constexpr std::uint64_t block = 1024;
    std::string path_;
    std::uint64_t vertices_;
    int fd_;
    std::uint64_t slots_;
    std::vector<std::uint64_t> tags_;
    std::vector<T> data_;
};
using PositionCache = BlockCache<double, 3>;
using VoxelCache = BlockCache<std::uint32_t, 1>;

/// patches/000042.vtx and the like.
std::string patch_path(const std::string& directory, std::uint32_t patch, const char* extension);

/// Appends records to one file per patch through a bounded buffer each; full buffers are
/// written behind (WriteBehind, queued_bucket_buffers of them: writer_bucket_buffers besides
/// the patches' buffers).
class Buckets {
public:
    Buckets(std::string directory, const char* extension, std::uint32_t count, std::size_t buffer_bytes);
    void add(std::uint32_t bucket, const void* data, std::size_t size);
    /// Flushes every buffer, waits until all is written and frees the buffers; throws if any
    /// write failed. Destroyed before it (the pass failed), the buffers are lost; the copies
    /// already queued are still written.
    void finish();

private:
    void flush(std::uint32_t bucket);
    std::string directory_;
    const char* extension_;
    std::vector<std::vector<std::uint8_t>> buffers_;
    std::size_t capacity_;
    WriteBehind writes_{queued_bucket_buffers};
};

/// Per-vertex constraint flags from flags.bin, chunk by chunk, or zeros if no vertex is
/// constrained (and there is no file).
class SequentialFlags {
public:
    SequentialFlags(const std::string& path, bool present);
    const std::uint32_t* next(std::uint64_t vertices);

private:
    std::unique_ptr<FileReader> in_;
    std::vector<std::uint32_t> buffer_;
};

/// `per_vertex` doubles per vertex (positions: 3), in order, from a file, chunk by chunk.
class SequentialValues {
public:
    explicit SequentialValues(const std::string& path, std::size_t per_vertex = 3);
    const double* next(std::uint64_t vertices);

private:
    FileReader in_;
    std::size_t per_vertex_;
    std::vector<double> buffer_;
};

/// A 64-bit checksum of a file's bytes (word-wise multiply-xorshift; not cryptographic).
std::uint64_t file_checksum(const std::string& path);

/// A chunk of a PLY element: its records, the index of its first record and, for the face
/// element, its faces decoded (face_offsets and face_indices only).
struct ReadChunk {
    std::int64_t element = -1;  ///< index in the header's elements; -1 past the end
    PlyElement records;
    std::uint64_t first = 0;
    Mesh faces;
};

/// Reads a PLY file's elements in chunks, in file order, one chunk ahead on a thread of its
/// own, which also decodes the face element's faces (their corners checked against
/// `vertex_count`): the pass measures or routes one chunk while the next is read and decoded
/// (a fifth of a read pass's time went to reading and decoding). The reading thread's errors
/// are thrown by next(), in file order.
class ChunkReader {
public:
    /// Opens `path` (its errors are thrown here); `face_element` is decoded (SIZE_MAX: none),
    /// `name` names the input in messages.
    ChunkReader(const std::string& path, std::size_t face_element, std::uint64_t vertex_count, std::string name);
    /// Stops the reading thread.
    ~ChunkReader();
    ChunkReader(const ChunkReader&) = delete;
    ChunkReader& operator=(const ChunkReader&) = delete;
    /// The next chunk, valid until the next call; nullptr after the last.
    const ReadChunk* next();

private:
    void read_ahead();
    PlyReader reader_;
    std::size_t face_element_;
    std::uint64_t vertex_count_;
    std::string name_;
    ReadChunk slots_[2];
    bool ready_[2] = {false, false};
    std::uint64_t taken_ = 0;  // chunks handed to the caller
    bool stopping_ = false;
    std::exception_ptr error_;
    std::uint64_t failed_at_ = ~std::uint64_t{0};  // the chunk whose reading threw error_
    std::mutex mutex_;
    std::condition_variable changed_;
    std::thread reader_thread_;
};

/// Every chunk of a PLY file in file order: visit(chunk) (ChunkReader, faces of
/// `face_element` decoded).
template <typename Visit>
void for_each_chunk(const std::string& path, std::size_t face_element, std::uint64_t vertex_count,
                    const std::string& name, Visit visit) {
    ChunkReader reader(path, face_element, vertex_count, name);
    while (const ReadChunk* chunk = reader.next()) visit(*chunk);
}

/// Every face of a decoded chunk: visit(corners, corner count).
template <typename Visit>
void visit_faces(const ReadChunk& chunk, Visit& visit) {
    const Mesh& faces = chunk.faces;
    for (std::uint64_t k = 0; k + 1 < faces.face_offsets.size(); ++k)
        visit(&faces.face_indices[faces.face_offsets[k]],
              static_cast<std::uint32_t>(faces.face_offsets[k + 1] - faces.face_offsets[k]));
}

/// Every face of the input's face element, in order.
template <typename Visit>
void for_each_face(const std::string& path, std::size_t face_element, const std::string& name,
                   std::uint64_t vertex_count, Visit visit) {
    for_each_chunk(path, face_element, vertex_count, name, [&](const ReadChunk& chunk) {
        if (chunk.element == static_cast<std::int64_t>(face_element)) visit_faces(chunk, visit);
    });
}

}  // namespace gls::stream_detail
