// Out-of-core patch driver: a PLY file in, a PLY file out, with memory bounded by a budget
// whatever the scan's size. Every per-vertex or per-face array lives in a spill file; memory
// holds fixed-size buffers, a sparse voxel index and the patches being solved.
//
// Passes (n vertices, f faces; sequential unless noted):
//   read      input -> positions.bin (3 doubles per vertex), flags.bin (if any vertex is
//             constrained), and the edge lengths (corners looked up in a block cache).
//   partition positions.bin -> OpenVDB voxel counts -> recursive bisection into patches.
//   route     positions.bin -> patches/P.vtx: every vertex to every patch whose halo may hold
//             it (voxel dilation by the halo width); the input's faces -> patches/P.fac
//             likewise (a second read of the input, which costs less than spilling faces).
//   boundary  per patch: sides used by one face at a core vertex; the curves are solved in
//             memory (they are O(sqrt n)) and held by the patches.
//   solve     per patch, in parallel: rings by breadth-first search from the core, GLS with
//             the outer two rings held, blend-ring results -> passK/P.res (atomic).
//   blend     in vertex ranges that fit the budget, patch results summed in patch order (so
//             any thread count gives the same bits) -> positions-K.bin.
//   normals   in vertex ranges, if the output has nx, ny, nz.
//   write     input again, record by record, x y z (and normals) replaced -> OUT (atomic).
// The halo is loaded by distance: a vertex within R + 1 rings of a core is within R + 1 edge
// lengths of it, so routing by (R + 2) edge lengths loads every ring exactly; edges over 3x
// the mean length are not allowed for in that bound, and a vertex whose neighbourhood falls
// outside what was loaded is held like the rim (reported as truncated).
#include <fcntl.h>
#include <omp.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <type_traits>

#include "core/geometry.h"
#include "io/ply.h"
#include "memory.h"
#include "partition/partition.h"
#include "stream.h"

namespace gls {
namespace {

namespace fs = std::filesystem;


constexpr std::uint32_t home_flag = 1, feature_flag = 2, fixed_flag = 4;
constexpr std::uint64_t chunk_records = 1u << 16;
// Resident bytes per core vertex of a patch being solved (its halo, mesh, solver and IC(0)
// factor included), measured: what the budget is divided by.
constexpr std::uint64_t patch_bytes_per_vertex = 3000;

// A 64-bit mix (splitmix64's finaliser) of a directed side a -> b.
std::uint64_t side_hash(std::uint32_t a, std::uint32_t b) {
    std::uint64_t x = (static_cast<std::uint64_t>(a) << 32 | b) + 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

struct VertexRecord {
    std::uint32_t id;
    std::uint32_t flags;
    double position[3];
};

struct ResultRecord {
    std::uint32_t id;
    std::uint32_t held;  // 1: a held position, copied exactly rather than blended
    double weight;
    double position[3];
};

[[noreturn]] void file_error(const std::string& path, const char* what) {
    throw Error(path + ": " + what + ": " + std::strerror(errno));
}

class FileWriter {
public:
    explicit FileWriter(std::string path, const char* mode = "wb") : path_(std::move(path)) {
        file_ = std::fopen(path_.c_str(), mode);
        if (!file_) file_error(path_, "cannot create");
        std::setvbuf(file_, nullptr, _IOFBF, 1u << 20);
    }
    ~FileWriter() {
        if (file_) std::fclose(file_);
    }
    FileWriter(const FileWriter&) = delete;
    FileWriter& operator=(const FileWriter&) = delete;
    void write(const void* data, std::size_t size) {
        if (size && std::fwrite(data, 1, size, file_) != size) file_error(path_, "write error");
    }
    void close() {
        std::FILE* file = file_;
        file_ = nullptr;
        if (std::fclose(file) != 0) file_error(path_, "write error");
    }

private:
    std::string path_;
    std::FILE* file_ = nullptr;
};

class FileReader {
public:
    explicit FileReader(std::string path) : path_(std::move(path)) {
        file_ = std::fopen(path_.c_str(), "rb");
        if (!file_) file_error(path_, "cannot open");
        std::setvbuf(file_, nullptr, _IOFBF, 1u << 20);
    }
    ~FileReader() { std::fclose(file_); }
    FileReader(const FileReader&) = delete;
    FileReader& operator=(const FileReader&) = delete;
    /// Reads up to `size` bytes; returns how many there were.
    std::size_t read(void* data, std::size_t size) {
        if (size == 0) return 0;
        const std::size_t got = std::fread(data, 1, size, file_);
        if (std::ferror(file_)) file_error(path_, "read error");
        return got;
    }
    void read_exactly(void* data, std::size_t size) {
        if (read(data, size) != size) throw Error(path_ + ": spill file ends early");
    }
    void seek(std::uint64_t offset) {
        if (::fseeko(file_, static_cast<off_t>(offset), SEEK_SET) != 0) file_error(path_, "seek error");
    }

private:
    std::string path_;
    std::FILE* file_;
};

template <typename T>
std::vector<T> read_records(const std::string& path) {
    std::vector<T> records;
    std::error_code error;
    const auto size = fs::file_size(path, error);
    if (error) return records;  // a patch that received nothing
    records.resize(size / sizeof(T));
    FileReader(path).read_exactly(records.data(), records.size() * sizeof(T));
    return records;
}

// Random access to the K-value records of a per-vertex spill file through a direct-mapped
// cache of blocks: scans store neighbours close together, so faces hit it almost always.
template <typename T, std::size_t K>
class BlockCache {
public:
    BlockCache(const std::string& path, std::uint64_t vertices, std::uint64_t bytes) : path_(path), vertices_(vertices) {
        fd_ = ::open(path.c_str(), O_RDONLY);
        if (fd_ < 0) file_error(path, "cannot open");
        // No bigger than the file: first touch of fresh memory is slow here.
        slots_ = std::clamp<std::uint64_t>(bytes / (block * K * sizeof(T)), 1, (vertices + block - 1) / block);
        tags_.assign(slots_, std::numeric_limits<std::uint64_t>::max());
        data_.resize(slots_ * block * K);
    }
    ~BlockCache() { ::close(fd_); }
    BlockCache(const BlockCache&) = delete;
    BlockCache& operator=(const BlockCache&) = delete;
    /// Record of vertex v; valid until the next call.
    const T* get(std::uint64_t v) {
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

// Appends records to one file per patch through a bounded buffer each.
class Buckets {
public:
    Buckets(std::string directory, std::string extension, std::uint32_t count, std::size_t buffer_bytes)
        : directory_(std::move(directory)), extension_(std::move(extension)), buffers_(count),
          capacity_(std::max<std::size_t>(4096, buffer_bytes)) {}
    void add(std::uint32_t bucket, const void* data, std::size_t size) {
        auto& buffer = buffers_[bucket];
        if (buffer.size() + size > capacity_) flush(bucket);
        const auto* p = static_cast<const std::uint8_t*>(data);
        buffer.insert(buffer.end(), p, p + size);
    }
    void finish() {
        for (std::uint32_t b = 0; b < buffers_.size(); ++b) {
            flush(b);
            std::vector<std::uint8_t>().swap(buffers_[b]);
        }
    }
    std::string path(std::uint32_t bucket) const { return patch_path(directory_, bucket, extension_); }
    static std::string patch_path(const std::string& directory, std::uint32_t patch, const std::string& extension) {
        char name[32];
        std::snprintf(name, sizeof name, "%06u.%s", patch, extension.c_str());
        return directory + "/" + name;
    }

private:
    void flush(std::uint32_t bucket) {
        auto& buffer = buffers_[bucket];
        if (buffer.empty()) return;
        FileWriter out(path(bucket), "ab");
        out.write(buffer.data(), buffer.size());
        out.close();
        buffer.clear();
    }
    std::string directory_, extension_;
    std::vector<std::vector<std::uint8_t>> buffers_;
    std::size_t capacity_;
};

// A fresh directory for spill files, removed at the end (and on fatal signals) unless kept.
class WorkDirectory {
public:
    WorkDirectory(const std::string& parent, bool keep)
        : owned_(std::make_unique<TemporaryDirectory>(temporary_directory(parent), "gls-work-")),
          path_(owned_->path()),
          keep_(keep) {
        if (keep) owned_->keep();
        create_patches_directory();
    }
    /// An existing directory (a staged run's, the user's), created if needed and never removed.
    explicit WorkDirectory(const std::string& path) : path_(path), keep_(false) { create_patches_directory(); }
    WorkDirectory(const WorkDirectory&) = delete;
    WorkDirectory& operator=(const WorkDirectory&) = delete;
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }
    /// Removes a spill file or directory that is no longer needed (unless kept): deleted
    /// early, its pages never have to reach the disk.
    void discard(const std::string& name) const {
        std::error_code ignored;
        if (!keep_) fs::remove_all(file(name), ignored);
    }

private:
    void create_patches_directory() const {
        std::error_code error;
        fs::create_directories(path_ + "/patches", error);
        if (error) throw Error(path_ + ": cannot create the work directory: " + error.message());
    }
    std::unique_ptr<TemporaryDirectory> owned_;
    std::string path_;
    bool keep_;
};

// Reads every element of a PLY file in chunks, in file order.
template <typename Visit>
void for_each_chunk(const std::string& path, Visit visit) {
    PlyReader reader(path);
    PlyElement chunk;
    std::vector<std::uint64_t> first(reader.header().elements.size(), 0);
    for (std::int64_t e; (e = reader.read(chunk, chunk_records)) >= 0;) {
        visit(static_cast<std::size_t>(e), chunk, first[e]);
        first[e] += chunk.count;
    }
}

// Every face of a chunk of face records: visit(corners, corner count); `faces` is scratch.
template <typename Visit>
void visit_faces(const PlyElement& chunk, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                 Mesh& faces, Visit& visit) {
    faces.face_offsets.clear();
    faces.face_indices.clear();
    append_faces(chunk, name, first, vertex_count, faces);
    for (std::uint64_t k = 0; k + 1 < faces.face_offsets.size(); ++k)
        visit(&faces.face_indices[faces.face_offsets[k]],
              static_cast<std::uint32_t>(faces.face_offsets[k + 1] - faces.face_offsets[k]));
}

// Every face of the input's face element, in order.
template <typename Visit>
void for_each_face(const std::string& path, std::size_t face_element, const std::string& name,
                   std::uint64_t vertex_count, Visit visit) {
    Mesh faces;
    for_each_chunk(path, [&](std::size_t e, PlyElement& chunk, std::uint64_t first) {
        if (e == face_element) visit_faces(chunk, name, first, vertex_count, faces, visit);
    });
}

// Per-vertex constraint flags from flags.bin, or none if no vertex is constrained.
class SequentialFlags {
public:
    SequentialFlags(const std::string& path, bool present) {
        if (present) in_ = std::make_unique<FileReader>(path);
    }
    const std::uint32_t* next(std::uint64_t vertices) {
        buffer_.assign(vertices, 0);
        if (in_) in_->read_exactly(buffer_.data(), vertices * sizeof(std::uint32_t));
        return buffer_.data();
    }

private:
    std::unique_ptr<FileReader> in_;
    std::vector<std::uint32_t> buffer_;
};

// Copies `count` doubles per vertex, in order, from a file, chunk by chunk.
class SequentialPositions {
public:
    explicit SequentialPositions(const std::string& path) : in_(path) {}
    const double* next(std::uint64_t vertices) {
        buffer_.resize(3 * vertices);
        in_.read_exactly(buffer_.data(), buffer_.size() * sizeof(double));
        return buffer_.data();
    }

private:
    FileReader in_;
    std::vector<double> buffer_;
};

struct Boundary {
    std::vector<std::uint32_t> ids;  // ascending
    std::vector<double> positions;
    std::uint64_t curves = 0;
    const double* find(std::uint32_t id) const {
        const auto it = std::lower_bound(ids.begin(), ids.end(), id);
        return it != ids.end() && *it == id ? &positions[3 * (it - ids.begin())] : nullptr;
    }
};

struct Settings {
    std::uint32_t patches = 0;
    int rings = 0, blend_rings = 0;
    bool any_feature = false;
    SmoothOptions smooth;
};

// Start of each patch result file, before its ResultRecords.
struct ResultHeader {
    std::int64_t iterations = 0;
    double residual = 0;
    std::uint64_t region = 0, truncated = 0, features = 0, fixed = 0;
    double seconds = 0;  // the patch's assembly and solve, whichever process ran it
};

// What the passes after partition need, kept as the work directory's `manifest` (text,
// "key value" lines), so that separate processes can run them.
struct Manifest {
    std::string version = GLS_VERSION;
    std::string input, name;
    std::uint64_t input_bytes = 0, input_checksum = 0;  // 0: not recorded
    std::uint64_t vertices = 0, faces = 0, vertex_element = 0, face_element = 0;
    bool has_faces = false, output_normals = false;
    std::string faces_from = "none";  // face_source_name() of the input's faces
    int output_format = -1, passes = 1;
    std::uint64_t patch_vertices = 0, boundary_vertices = 0, boundary_curves = 0;
    std::uint64_t constraints_checksum = 0;  // of the feature and fixed vertex lists
    double read_seconds = 0, partition_seconds = 0, boundary_seconds = 0;  // of the partition stage
    Settings settings;

    template <typename Field>
    void fields(Field field) {
        field("version", version);
        field("input", input);
        field("name", name);
        field("input_bytes", input_bytes);
        field("input_checksum", input_checksum);
        field("vertices", vertices);
        field("faces", faces);
        field("vertex_element", vertex_element);
        field("face_element", face_element);
        field("has_faces", has_faces);
        field("faces_from", faces_from);
        field("output_normals", output_normals);
        field("output_format", output_format);
        field("passes", passes);
        field("patch_vertices", patch_vertices);
        field("boundary_vertices", boundary_vertices);
        field("boundary_curves", boundary_curves);
        field("constraints_checksum", constraints_checksum);
        field("read_seconds", read_seconds);
        field("partition_seconds", partition_seconds);
        field("boundary_seconds", boundary_seconds);
        field("patches", settings.patches);
        field("halo_rings", settings.rings);
        field("blend_rings", settings.blend_rings);
        field("any_feature", settings.any_feature);
        field("lambda", settings.smooth.barycenter_weight);
        field("omega", settings.smooth.feature_weight);
        field("weights", settings.smooth.weights);
        field("tolerance", settings.smooth.tolerance);
        field("max_iterations", settings.smooth.max_iterations);
        field("preconditioner", settings.smooth.preconditioner);
        field("smooth_boundaries", settings.smooth.smooth_boundaries);
    }
};

template <typename T>
std::string manifest_text(const T& value) {
    if constexpr (std::is_same_v<T, std::string>) {
        return value;
    } else if constexpr (std::is_floating_point_v<T>) {
        char text[64];
        std::snprintf(text, sizeof text, "%.17g", value);
        return text;
    } else if constexpr (std::is_enum_v<T>) {
        return std::to_string(static_cast<int>(value));
    } else {
        return std::to_string(value);
    }
}

void save_manifest(const std::string& path, Manifest manifest) {
    std::string text = "gls work directory\n";
    manifest.fields([&](const char* key, const auto& value) { text += std::string(key) + " " + manifest_text(value) + "\n"; });
    OutputFile out(path);
    out.write(text.data(), text.size());
    out.commit();
}

Manifest load_manifest(const std::string& directory) {
    const std::string path = directory + "/manifest";
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file)
        throw Error(directory + ": not a partitioned work directory (no manifest: run gls partition first)");
    std::string text;
    char buffer[4096];
    for (std::size_t got; (got = std::fread(buffer, 1, sizeof buffer, file)) > 0;) text.append(buffer, got);
    std::fclose(file);
    if (text.rfind("gls work directory\n", 0) != 0) throw Error(path + ": not a gls manifest");
    std::map<std::string, std::string> values;
    for (std::size_t at = text.find('\n') + 1; at < text.size();) {
        const std::size_t end = text.find('\n', at), space = text.find(' ', at);
        if (end == std::string::npos || space == std::string::npos || space > end) throw Error(path + ": damaged manifest");
        values[text.substr(at, space - at)] = text.substr(space + 1, end - space - 1);
        at = end + 1;
    }
    if (const auto version = values.find("version"); version == values.end() || version->second != GLS_VERSION)
        throw Error(path + ": written by gls " + (version == values.end() ? std::string("before 0.2") : version->second) +
                    ", this is gls " + GLS_VERSION + "; partition again with this version");
    Manifest manifest;
    manifest.fields([&](const char* key, auto& value) {
        const auto it = values.find(key);
        if (it == values.end()) throw Error(path + ": manifest has no '" + key + "'");
        using T = std::decay_t<decltype(value)>;
        if constexpr (std::is_same_v<T, std::string>) value = it->second;
        else if constexpr (std::is_floating_point_v<T>) value = std::strtod(it->second.c_str(), nullptr);
        else if constexpr (std::is_enum_v<T>) value = static_cast<T>(std::stoi(it->second));
        else value = static_cast<T>(std::stoull(it->second));
    });
    return manifest;
}

void save_boundary(const std::string& path, const Boundary& boundary) {
    FileWriter out(path);
    const std::uint64_t count = boundary.ids.size();
    out.write(&count, sizeof count);
    out.write(&boundary.curves, sizeof boundary.curves);
    out.write(boundary.ids.data(), count * sizeof(std::uint32_t));
    out.write(boundary.positions.data(), boundary.positions.size() * sizeof(double));
    out.close();
}

Boundary load_boundary(const std::string& path) {
    Boundary boundary;
    FileReader in(path);
    std::uint64_t count = 0;
    in.read_exactly(&count, sizeof count);
    in.read_exactly(&boundary.curves, sizeof boundary.curves);
    boundary.ids.resize(count);
    boundary.positions.resize(3 * count);
    in.read_exactly(boundary.ids.data(), count * sizeof(std::uint32_t));
    in.read_exactly(boundary.positions.data(), boundary.positions.size() * sizeof(double));
    return boundary;
}

// A 64-bit checksum of a file's bytes (word-wise multiply-xorshift; not cryptographic).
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

// One patch's vertices (ascending ids) and the faces routed to it, with corners as indices
// into `vertices` (faces with a corner that was not loaded are dropped, their loaded corners
// marked in `truncated`).
struct PatchInput {
    std::vector<VertexRecord> vertices;
    Mesh mesh;
    std::vector<std::uint8_t> truncated;
};

PatchInput load_patch(const std::string& directory, std::uint32_t patch) {
    PatchInput input;
    input.vertices = read_records<VertexRecord>(Buckets::patch_path(directory, patch, "vtx"));
    const std::uint64_t n = input.vertices.size();
    input.mesh.positions.resize(3 * n);
    for (std::uint64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) input.mesh.positions[3 * i + c] = input.vertices[i].position[c];
    input.truncated.assign(n, 0);
    input.mesh.face_offsets.push_back(0);
    const std::string faces = Buckets::patch_path(directory, patch, "fac");
    if (!fs::exists(faces)) return input;
    // Global id -> index into `vertices`: open addressing, at most half full.
    std::uint64_t slots = 2;
    while (slots < 2 * n) slots *= 2;
    std::vector<std::uint32_t> table(slots, std::numeric_limits<std::uint32_t>::max());
    auto slot_of = [&](std::uint32_t id) { return static_cast<std::uint32_t>(id * 0x9e3779b1u) & (slots - 1); };  // wraps on purpose
    for (std::uint64_t i = 0; i < n; ++i) {
        std::uint64_t h = slot_of(input.vertices[i].id);
        while (table[h] != std::numeric_limits<std::uint32_t>::max()) h = (h + 1) & (slots - 1);
        table[h] = static_cast<std::uint32_t>(i);
    }
    auto local_of = [&](std::uint32_t id) {
        for (std::uint64_t h = slot_of(id);; h = (h + 1) & (slots - 1)) {
            const std::uint32_t i = table[h];
            if (i == std::numeric_limits<std::uint32_t>::max() || input.vertices[i].id == id) return i;
        }
    };
    const std::vector<std::uint32_t> records = read_records<std::uint32_t>(faces);
    std::vector<std::uint32_t> local;
    for (std::size_t at = 0; at < records.size();) {
        const std::uint32_t count = records[at++];
        if (count > records.size() - at) throw Error(faces + ": spill file ends early");
        local.clear();
        for (std::uint32_t c = 0; c < count; ++c) {
            const std::uint32_t i = local_of(records[at + c]);
            if (i != std::numeric_limits<std::uint32_t>::max()) local.push_back(i);
        }
        at += count;
        if (local.size() < count) {
            for (std::uint32_t v : local) input.truncated[v] = 1;
            continue;
        }
        input.mesh.face_indices.insert(input.mesh.face_indices.end(), local.begin(), local.end());
        input.mesh.face_offsets.push_back(input.mesh.face_indices.size());
    }
    return input;
}

ResultHeader solve_patch(const std::string& directory, std::uint32_t patch, const std::string& result_path,
                       PositionCache* previous, const Boundary& boundary, const Settings& settings) {
    const PatchInput input = load_patch(directory, patch);
    const std::uint64_t n = input.vertices.size();
    const Mesh& mesh = input.mesh;
    // Faces around each loaded vertex, for the search.
    std::vector<std::uint64_t> around(n + 1, 0);
    std::vector<std::uint32_t> faces_around(mesh.face_indices.size());
    for (std::uint32_t v : mesh.face_indices) ++around[v + 1];
    for (std::uint64_t i = 0; i < n; ++i) around[i + 1] += around[i];
    {
        std::vector<std::uint64_t> fill(around.begin(), around.end() - 1);
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                faces_around[fill[mesh.face_indices[c]]++] = static_cast<std::uint32_t>(f);
    }
    // Rings 0 (core) .. rings + 1 by breadth-first search.
    std::vector<std::int32_t> ring(n, -1);
    std::vector<std::uint32_t> order;
    for (std::uint64_t i = 0; i < n; ++i)
        if (input.vertices[i].flags & home_flag) {
            ring[i] = 0;
            order.push_back(static_cast<std::uint32_t>(i));
        }
    for (std::size_t frontier = 0, r = 1; r <= static_cast<std::size_t>(settings.rings) + 1; ++r) {
        const std::size_t end = order.size();
        for (std::size_t k = frontier; k < end; ++k)
            for (std::uint64_t a = around[order[k]]; a < around[order[k] + 1]; ++a) {
                const std::uint32_t face = faces_around[a];
                for (std::uint64_t c = mesh.face_offsets[face]; c < mesh.face_offsets[face + 1]; ++c) {
                    const std::uint32_t u = mesh.face_indices[c];
                    if (ring[u] >= 0) continue;
                    ring[u] = static_cast<std::int32_t>(r);
                    order.push_back(u);
                }
            }
        frontier = end;
    }
    std::vector<std::uint32_t> region_of(n, 0), region;
    for (std::uint64_t i = 0; i < n; ++i)
        if (ring[i] >= 0) {
            region_of[i] = static_cast<std::uint32_t>(region.size());
            region.push_back(static_cast<std::uint32_t>(i));
        }

    Mesh local;
    Constraints constraints;
    const std::uint64_t m = region.size();
    local.positions.resize(3 * m);
    constraints.fixed.assign(m, 0);
    constraints.fixed_positions.resize(3 * m);
    if (settings.any_feature) constraints.feature.assign(m, 0);
    std::vector<std::uint8_t> exact(m, 0);
    ResultHeader stats;
    for (std::uint64_t k = 0; k < m; ++k) {
        const std::uint32_t i = region[k];
        const VertexRecord& record = input.vertices[i];
        const double* held_at = record.position;
        const double* on_boundary = boundary.find(record.id);
        if (record.flags & fixed_flag) {
            exact[k] = 1;
        } else if (on_boundary) {
            held_at = on_boundary;
            exact[k] = 1;
        } else if (ring[i] >= settings.rings || input.truncated[i]) {
            if (previous) held_at = previous->get(record.id);
            stats.truncated += input.truncated[i] && ring[i] <= settings.blend_rings;
        }
        constraints.fixed[k] = exact[k] || ring[i] >= settings.rings || input.truncated[i];
        for (int c = 0; c < 3; ++c) {
            local.positions[3 * k + c] = record.position[c];
            constraints.fixed_positions[3 * k + c] = held_at[c];
        }
        if (settings.any_feature) constraints.feature[k] = (record.flags & feature_flag) != 0;
        if (record.flags & home_flag) {
            const bool isolated = around[i + 1] == around[i];
            stats.fixed += (record.flags & fixed_flag) || isolated;
            stats.features += (record.flags & feature_flag) && !constraints.fixed[k] && !isolated;
        }
    }
    local.face_offsets.push_back(0);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        bool inside = true;
        for (std::uint64_t c = begin; c < end && inside; ++c) inside = ring[mesh.face_indices[c]] >= 0;
        if (!inside) continue;
        for (std::uint64_t c = begin; c < end; ++c) local.face_indices.push_back(region_of[mesh.face_indices[c]]);
        local.face_offsets.push_back(local.face_indices.size());
    }
    SmoothOptions options = settings.smooth;
    options.smooth_boundaries = false;  // done for the whole scan first
    options.progress = nullptr;
    const SmoothResult solved = smooth(local, constraints, options);
    stats.iterations = solved.iterations;
    stats.residual = solved.residual;
    stats.region = m;
    stats.seconds = solved.assemble_seconds + solved.solve_seconds;

    std::vector<ResultRecord> results;
    for (std::uint64_t k = 0; k < m; ++k) {
        const std::int32_t r = ring[region[k]];
        if (r > settings.blend_rings) continue;
        ResultRecord record{input.vertices[region[k]].id, exact[k],
                            0.5 * (1.0 + std::cos(M_PI * r / (settings.blend_rings + 1.0))), {}};
        for (int c = 0; c < 3; ++c) record.position[c] = solved.positions[3 * k + c];
        results.push_back(record);
    }
    OutputFile out(result_path);
    out.write(&stats, sizeof stats);
    out.write(results.data(), results.size() * sizeof(ResultRecord));
    out.commit();
    return stats;
}

// Refuses to start what the spill file system cannot hold, rather than fill it and fail.
void check_free_space(const WorkDirectory& work, double needed, const char* when) {
    struct statvfs status {};
    if (::statvfs(work.path().c_str(), &status) != 0) return;
    const double free = static_cast<double>(status.f_bavail) * static_cast<double>(status.f_frsize);
    if (needed <= free) return;
    char message[512];
    std::snprintf(message, sizeof message,
                  ": %s, the spill files need about %.1f MiB and the file system has %.1f MiB free; give --tmp a "
                  "directory with more space",
                  when, needed / (1 << 20), free / (1 << 20));
    throw Error(work.path() + message);
}

void report_progress(const StreamOptions& options, const char* stage, double done) {
    if (options.progress) options.progress(stage, std::min(1.0, std::max(0.0, done)));
}


// Read, partition, route and boundary passes into `work`; returns what the later passes need.
// The manifest fields that follow from the options alone (what a partition with them records).
Manifest plan(const StreamOptions& options) {
    const PatchOptions& patching = options.patches;
    if (patching.passes < 1) throw Error("passes must be at least 1");
    if (!(patching.smooth.barycenter_weight >= 0) || !std::isfinite(patching.smooth.barycenter_weight))
        throw Error("lambda (barycenter weight) must be a finite number >= 0");
    // The halo grows like 1 / sqrt(lambda), and below the minimum the global system is singular.
    if (patching.smooth.barycenter_weight < min_barycenter_weight)
    {
        char message[256];
        std::snprintf(message, sizeof message,
                      "out of core, lambda (barycenter weight) must be at least %g (it is %g); smaller lambda runs in "
                      "core (--in-core), with a feature or fixed vertex in every component",
                      min_barycenter_weight, patching.smooth.barycenter_weight);
        throw Error(message);
    }
    Manifest manifest;
    Settings& settings = manifest.settings;
    settings.rings = patching.halo_rings > 0 ? patching.halo_rings : default_halo_rings(patching.smooth.barycenter_weight);
    settings.blend_rings = std::max(1, settings.rings / 4);
    settings.smooth = patching.smooth;
    settings.smooth.progress = nullptr;
    manifest.passes = patching.passes;
    manifest.output_format = options.output_format;
    manifest.patch_vertices = patching.patch_vertices;
    std::vector<std::uint64_t> features = options.feature_vertices, fixed = options.fixed_vertices;
    std::sort(features.begin(), features.end());
    std::sort(fixed.begin(), fixed.end());
    std::uint64_t hash = std::hash<std::string>{}(options.feature_property);
    for (const auto* list : {&features, &fixed}) {
        hash = side_hash(static_cast<std::uint32_t>(hash >> 32), static_cast<std::uint32_t>(hash)) ^ list->size();
        for (std::uint64_t v : *list) hash = side_hash(static_cast<std::uint32_t>(hash), static_cast<std::uint32_t>(v)) ^ (v >> 32);
    }
    manifest.constraints_checksum = hash;
    return manifest;
}

// Read, partition, route and boundary passes into `work`; returns what the later passes need.
Manifest partition_work(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                        StreamReport& report, bool checksum) {
    const PatchOptions& patching = options.patches;
    const std::uint64_t budget = working_budget(report.memory_budget);
    Manifest manifest = plan(options);
    Settings& settings = manifest.settings;
    report.halo_rings = settings.rings;
    report.passes = patching.passes;
    // Pipes, FIFOs and process substitutions are read once, into the work directory.
    const bool spooled = !is_rereadable(input_path);
    const std::string input = spooled ? work.file("input.ply") : input_path;
    const std::string name = input_path == "-" ? std::string("<stdin>") : input_path;
    manifest.input = input;
    manifest.name = name;

    // --- read: positions, flags and faces to spill files; bounding box and edge lengths.
    auto start = std::chrono::steady_clock::now();
    report_progress(options, "read", 0);
    if (spooled) spool_input(input_path, input);
    std::size_t vertex_element = 0, face_element = 0;
    std::uint64_t n = 0, f = 0;
    bool has_faces = false, output_normals = false;
    {
        PlyReader reader(input);
        const PlyFile& header = reader.header();
        const std::int64_t v = header.find("vertex");
        if (v < 0) throw Error(name + ": no 'vertex' element");
        vertex_element = static_cast<std::size_t>(v);
        n = header.elements[vertex_element].count;
        const FaceSource source = face_source(header);
        manifest.faces_from = face_source_name(source.kind);
        if (source.kind == FaceSource::Kind::range_grid)
            throw Error(name + ": its faces are a range_grid, which is triangulated in core only (a range scan fits in "
                               "memory): run without --out-of-core");
        has_faces = source.element >= 0;
        face_element = has_faces ? static_cast<std::size_t>(source.element) : 0;
        f = has_faces ? header.elements[face_element].count : 0;
        output_normals = has_normals(header.elements[vertex_element]);
        if (!options.feature_property.empty() && header.elements[vertex_element].find(options.feature_property) < 0)
            throw Error(name + ": vertex element has no property '" + options.feature_property + "'");
    }
    report.vertices = n;
    std::vector<std::uint64_t> features = options.feature_vertices, fixed = options.fixed_vertices;
    std::sort(features.begin(), features.end());
    std::sort(fixed.begin(), fixed.end());
    for (const auto* list : {&features, &fixed})
        if (!list->empty() && list->back() >= n)
            throw Error("vertex " + std::to_string(list->back()) + " is outside 0.." + std::to_string(n ? n - 1 : 0) +
                        " of " + name);
    settings.any_feature = !features.empty() || !options.feature_property.empty();

    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    double edge_sum = 0, edge_max = 0;
    std::uint64_t edge_count = 0;
    // Sum of hash(a -> b) - hash(b -> a) over every face side: 0 when each side has a twin
    // running the other way, so there is no boundary (and no boundary pass), unless 2^-64.
    std::uint64_t unpaired_sides = 0;
    std::uint64_t polygons = 0;  // faces, or the triangles of strips
    const bool constrained = settings.any_feature || !fixed.empty();
    {
        FileWriter positions(work.file("positions.bin"));
        std::unique_ptr<FileWriter> flags;
        if (constrained) flags = std::make_unique<FileWriter>(work.file("flags.bin"));
        std::unique_ptr<PositionCache> cache;
        std::vector<double> xyz;
        std::vector<std::uint32_t> chunk_flags;
        std::size_t next_feature = 0, next_fixed = 0;
        bool positions_done = n == 0;
        auto measure = [&](const std::uint32_t* corners, std::uint32_t count) {
            ++polygons;
            double previous[3];
            std::memcpy(previous, cache->get(corners[count - 1]), sizeof previous);
            for (std::uint32_t c = 0; c < count; ++c) {
                const std::uint32_t a = corners[c == 0 ? count - 1 : c - 1], b = corners[c];
                unpaired_sides += side_hash(a, b) - side_hash(b, a);
                const double* p = cache->get(b);
                const double length = std::sqrt((p[0] - previous[0]) * (p[0] - previous[0]) +
                                                (p[1] - previous[1]) * (p[1] - previous[1]) +
                                                (p[2] - previous[2]) * (p[2] - previous[2]));
                edge_sum += length;
                edge_max = std::max(edge_max, length);
                ++edge_count;
                std::memcpy(previous, p, sizeof previous);
            }
        };
        Mesh faces;
        auto face_pass = [&](std::size_t e, PlyElement& chunk, std::uint64_t first) {
            if (e != face_element || !has_faces) return;
            if (!cache) cache = std::make_unique<PositionCache>(work.file("positions.bin"), n, budget / 8);
            visit_faces(chunk, name, first, n, faces, measure);
            report_progress(options, "read", 0.5 + 0.5 * static_cast<double>(first + chunk.count) / std::max<std::uint64_t>(1, f));
        };
        bool faces_seen_early = false;
        auto finish_vertices = [&] {
            positions.close();
            if (flags) flags->close();
            positions_done = true;
        };
        for_each_chunk(input, [&](std::size_t e, PlyElement& chunk, std::uint64_t first) {
            if (e == vertex_element) {
                // After the reader's own checks on the first chunk (a count the file cannot hold).
                if (n >= std::numeric_limits<std::uint32_t>::max())
                    throw Error(name + ": " + std::to_string(n) + " vertices: at most 2^32 - 2 are supported");
                // Positions, flags and voxel indices; a spooled input is already written.
                if (first == 0) check_free_space(work, 32.0 * static_cast<double>(n), "before reading");
                xyz.clear();
                append_positions(chunk, name, first, xyz);
                std::vector<double> property;
                if (!options.feature_property.empty()) property = element_property(chunk, options.feature_property, name);
                chunk_flags.assign(chunk.count, 0);
                for (std::uint64_t k = 0; k < chunk.count; ++k) {
                    const std::uint64_t id = first + k;
                    for (int c = 0; c < 3; ++c) {
                        const double value = xyz[3 * k + c];
                        if (id == 0) lo[c] = hi[c] = value;
                        lo[c] = std::min(lo[c], value);
                        hi[c] = std::max(hi[c], value);
                    }
                    while (next_feature < features.size() && features[next_feature] == id) {
                        chunk_flags[k] |= feature_flag;
                        ++next_feature;
                    }
                    while (next_fixed < fixed.size() && fixed[next_fixed] == id) {
                        chunk_flags[k] |= fixed_flag;
                        ++next_fixed;
                    }
                    if (!property.empty() && property[k] != 0) chunk_flags[k] |= feature_flag;
                }
                positions.write(xyz.data(), xyz.size() * sizeof(double));
                if (flags) flags->write(chunk_flags.data(), chunk_flags.size() * sizeof(std::uint32_t));
                if (first + chunk.count == n) finish_vertices();
                report_progress(options, "read", 0.5 * static_cast<double>(first + chunk.count) / std::max<std::uint64_t>(1, n));
            } else if (e == face_element && has_faces) {
                if (!positions_done) {
                    faces_seen_early = true;
                    return;
                }
                face_pass(e, chunk, first);
            }
        });
        if (n == 0) finish_vertices();
        if (faces_seen_early) for_each_chunk(input, face_pass);
    }
    report.read_seconds = seconds_since(start);
    // The output would be the input: say so instead.
    if (polygons == 0 && n > 0) throw Error(name + ": no faces: nothing to smooth");
    report.faces = polygons;

    manifest.vertices = n;
    manifest.faces = polygons;
    manifest.vertex_element = vertex_element;
    manifest.face_element = face_element;
    manifest.has_faces = has_faces;
    manifest.output_normals = output_normals;
    if (checksum) {
        manifest.input_bytes = fs::file_size(input);
        manifest.input_checksum = file_checksum(input);
    }

    // --- partition: voxel counts, bisection, halo lists.
    // Default patches: as large as the budget allows two in flight (the halo costs less), up
    // to 200k, and at least 10, an even number, so that threads finish together. Never from
    // the thread count: the output must not depend on it.
    report.patch_vertices = patching.patch_vertices;
    if (!report.patch_vertices) {
        const std::uint64_t cap = std::clamp<std::uint64_t>(budget / (2 * patch_bytes_per_vertex), 1000, 200000);
        std::uint64_t count = std::max<std::uint64_t>((n + cap - 1) / cap, 10);
        count += count % 2;
        report.patch_vertices = std::max<std::uint64_t>(1000, (n + count - 1) / count);
    }
    start = std::chrono::steady_clock::now();
    report_progress(options, "partition", 0);
    const double mean_edge = edge_count ? edge_sum / static_cast<double>(edge_count) : 0.0;
    const double margin = (settings.rings + 2) * std::min(edge_max, 3 * mean_edge);
    SpatialPartition partition(lo, hi, std::max<std::uint64_t>(n, 1), report.patch_vertices, margin / 8);
    const std::uint64_t read_block = chunk_records;
    {
        SequentialPositions positions(work.file("positions.bin"));
        for (std::uint64_t first = 0; first < n; first += read_block) {
            const std::uint64_t count = std::min(read_block, n - first);
            partition.count(positions.next(count), count);
        }
    }
    settings.patches = partition.split();
    partition.set_halo(margin);
    report.patches = settings.patches;
    report.partition_seconds = seconds_since(start);
    // The patches' vertex and face copies (each face about as often as its corners), the
    // results and blended positions of two passes (blend zones overlap less than halos; older
    // passes are deleted) and the normals; with the files of the read pass still there.
    {
        const double copies = static_cast<double>(partition.routed_vertices());
        const double share = n ? copies / static_cast<double>(n) : 1.0;
        const double corners = polygons ? static_cast<double>(edge_count) / static_cast<double>(polygons) : 3.0;
        const double vertices = static_cast<double>(n), faces = static_cast<double>(polygons);
        report.disk_estimate_bytes = static_cast<std::uint64_t>(
            32.0 * vertices + copies * sizeof(VertexRecord) + share * faces * 4.0 * (1.0 + corners) +
            std::min(patching.passes, 2) * vertices * (std::min(share, 2.0) * sizeof(ResultRecord) + 24.0) +
            24.0 * vertices);
        check_free_space(work, static_cast<double>(report.disk_estimate_bytes) - 32.0 * vertices, "after partitioning");
    }

    // --- route: vertices and faces to the patches whose halos may hold them.
    start = std::chrono::steady_clock::now();
    report_progress(options, "route", 0);
    const std::string patch_directory = work.file("patches");
    const std::size_t bucket_bytes =
        static_cast<std::size_t>(std::min<std::uint64_t>(1u << 20, budget / 8 / std::max<std::uint32_t>(1, settings.patches)));
    {
        Buckets vertex_buckets(patch_directory, "vtx", settings.patches, bucket_bytes);
        SequentialPositions positions(work.file("positions.bin"));
        FileWriter voxels(work.file("voxels.bin"));
        SequentialFlags flags(work.file("flags.bin"), constrained);
        std::vector<std::uint32_t> chunk_voxels;
        for (std::uint64_t first = 0; first < n; first += read_block) {
            const std::uint64_t count = std::min(read_block, n - first);
            const double* p = positions.next(count);
            const std::uint32_t* chunk_flags = flags.next(count);
            chunk_voxels.resize(count);
            for (std::uint64_t k = 0; k < count; ++k) {
                VertexRecord record{static_cast<std::uint32_t>(first + k), chunk_flags[k], {p[3 * k], p[3 * k + 1], p[3 * k + 2]}};
                const std::uint32_t voxel = partition.voxel_of(record.position);
                chunk_voxels[k] = voxel;
                const std::uint32_t home = partition.patch_of_voxel(voxel);
                const auto [near, near_count] = partition.near(voxel);
                for (std::size_t j = 0; j < near_count; ++j) {
                    record.flags = chunk_flags[k] | (near[j] == home ? home_flag : 0);
                    vertex_buckets.add(near[j], &record, sizeof record);
                }
            }
            voxels.write(chunk_voxels.data(), count * sizeof(std::uint32_t));
            report_progress(options, "route", 0.5 * static_cast<double>(first + count) / n);
        }
        vertex_buckets.finish();
        voxels.close();
    }
    // Everything later reads the patches: dropped now, these pages need never reach the disk.
    work.discard("flags.bin");
    work.discard("positions.bin");
    {
        Buckets face_buckets(patch_directory, "fac", settings.patches, bucket_bytes);
        BlockCache<std::uint32_t, 1> voxels(work.file("voxels.bin"), n, budget / 8);
        std::vector<std::uint32_t> targets, merged, record;
        std::uint64_t done = 0;
        for_each_face(input, face_element, name, n, [&](const std::uint32_t* corners, std::uint32_t count) {
            // Corners nearly always share their voxel, and so their list.
            std::uint32_t last_voxel = *voxels.get(corners[0]);
            const auto [first_near, first_count] = partition.near(last_voxel);
            targets.assign(first_near, first_near + first_count);
            for (std::uint32_t c = 1; c < count; ++c) {
                const std::uint32_t voxel = *voxels.get(corners[c]);
                if (voxel == last_voxel) continue;
                last_voxel = voxel;
                const auto [near, near_count] = partition.near(voxel);
                merged.clear();
                std::set_union(targets.begin(), targets.end(), near, near + near_count, std::back_inserter(merged));
                targets.swap(merged);
            }
            record.assign(1, count);
            record.insert(record.end(), corners, corners + count);
            for (std::uint32_t q : targets) face_buckets.add(q, record.data(), record.size() * sizeof(std::uint32_t));
            if (++done % (1u << 20) == 0) report_progress(options, "route", 0.5 + 0.5 * static_cast<double>(done) / f);
        });
        face_buckets.finish();
    }
    work.discard("voxels.bin");
    report.partition_seconds += seconds_since(start);

    // --- boundary: sides used by one face, found at their smaller end's home patch, then the
    // curves solved as one small system.
    start = std::chrono::steady_clock::now();
    Boundary boundary;
    if (settings.smooth.smooth_boundaries && unpaired_sides != 0) {
        report_progress(options, "boundary", 0);
        std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> sides(settings.patches);
        std::vector<std::vector<VertexRecord>> ends(settings.patches);  // the sides' vertices
        std::uint64_t patches_done = 0;
#pragma omp parallel for schedule(dynamic, 1)
        for (std::int64_t q = 0; q < static_cast<std::int64_t>(settings.patches); ++q) {
            const PatchInput patch = load_patch(patch_directory, static_cast<std::uint32_t>(q));
            std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // local indices, smaller first
            for (std::uint64_t k = 0; k < patch.mesh.face_count(); ++k) {
                const std::uint64_t begin = patch.mesh.face_offsets[k], end = patch.mesh.face_offsets[k + 1];
                for (std::uint64_t c = begin; c < end; ++c) {
                    std::uint32_t a = patch.mesh.face_indices[c], b = patch.mesh.face_indices[c + 1 < end ? c + 1 : begin];
                    if (a > b) std::swap(a, b);
                    if (patch.vertices[a].flags & home_flag) pairs.emplace_back(a, b);
                }
            }
            // Faces with unloaded corners were dropped; none touch a core vertex, whose
            // neighbours are all within one edge length.
            std::sort(pairs.begin(), pairs.end());
            for (std::size_t i = 0; i < pairs.size();) {
                std::size_t j = i;
                while (j < pairs.size() && pairs[j] == pairs[i]) ++j;
                if (j - i == 1 && pairs[i].first != pairs[i].second) {
                    sides[q].emplace_back(patch.vertices[pairs[i].first].id, patch.vertices[pairs[i].second].id);
                    ends[q].push_back(patch.vertices[pairs[i].first]);
                    ends[q].push_back(patch.vertices[pairs[i].second]);
                }
                i = j;
            }
#pragma omp critical(gls_boundary_progress)
            report_progress(options, "boundary", 0.9 * static_cast<double>(++patches_done) / settings.patches);
        }
        // The boundary vertices, ascending, with their positions and flags from the patches.
        std::vector<VertexRecord> vertices;
        for (auto& patch_ends : ends) {
            vertices.insert(vertices.end(), patch_ends.begin(), patch_ends.end());
            std::vector<VertexRecord>().swap(patch_ends);
        }
        std::sort(vertices.begin(), vertices.end(), [](const VertexRecord& a, const VertexRecord& b) { return a.id < b.id; });
        vertices.erase(std::unique(vertices.begin(), vertices.end(),
                                   [](const VertexRecord& a, const VertexRecord& b) { return a.id == b.id; }),
                       vertices.end());
        const std::uint64_t m = vertices.size();
        for (const VertexRecord& v : vertices) boundary.ids.push_back(v.id);
        Mesh curves;
        curves.face_offsets.push_back(0);
        if (m > 0) {
            auto index = [&](std::uint32_t id) {
                return static_cast<std::uint32_t>(std::lower_bound(boundary.ids.begin(), boundary.ids.end(), id) -
                                                  boundary.ids.begin());
            };
            for (const auto& patch_sides : sides)
                for (const auto& side : patch_sides) {
                    curves.face_indices.push_back(index(side.first));
                    curves.face_indices.push_back(index(side.second));
                    curves.face_offsets.push_back(curves.face_indices.size());
                }
            sides.clear();
            Constraints constraints;
            curves.positions.resize(3 * m);
            constraints.fixed.assign(m, 0);
            if (settings.any_feature) constraints.feature.assign(m, 0);
            for (std::uint64_t k = 0; k < m; ++k) {
                for (int c = 0; c < 3; ++c) curves.positions[3 * k + c] = vertices[k].position[c];
                constraints.fixed[k] = (vertices[k].flags & fixed_flag) != 0;
                if (settings.any_feature) constraints.feature[k] = (vertices[k].flags & feature_flag) != 0;
            }
            BoundaryCurves solved = smooth_curves(curves, constraints, settings.smooth);
            boundary.positions = std::move(solved.positions);
            boundary.curves = solved.curves;
            report.boundary_vertices = solved.vertices;
            report.boundary_curves = solved.curves;
        }
        report_progress(options, "boundary", 1);
    }
    report.boundary_seconds = seconds_since(start);

    manifest.boundary_vertices = report.boundary_vertices;
    manifest.boundary_curves = report.boundary_curves;
    manifest.patch_vertices = report.patch_vertices;
    manifest.read_seconds = report.read_seconds;
    manifest.partition_seconds = report.partition_seconds;
    manifest.boundary_seconds = report.boundary_seconds;
    save_boundary(work.file("boundary.bin"), boundary);
    save_manifest(work.file("manifest"), manifest);
    return manifest;
}

// Solves `patches` of pass `pass` that have no result yet, in parallel.
void solve_work(const Manifest& manifest, const WorkDirectory& work, int pass, const std::vector<std::uint32_t>& patches,
                std::uint64_t budget, const StreamOptions& options, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    const std::string pass_directory = work.file("pass" + std::to_string(pass));
    fs::create_directories(pass_directory);
    const std::string previous = work.file("positions-" + std::to_string(pass - 1) + ".bin");
    if (pass > 1 && !fs::exists(previous))
        throw Error(work.path() + ": pass " + std::to_string(pass - 1) + " is not blended yet (no " + previous + ")");
    const Boundary boundary = load_boundary(work.file("boundary.bin"));
    const int threads = std::max(1, omp_get_max_threads());
    const std::string patch_directory = work.file("patches");
    // As many patches in flight as the budget holds.
    const int in_flight = static_cast<int>(std::clamp<std::uint64_t>(
        budget / (patch_bytes_per_vertex * std::max<std::uint64_t>(1, manifest.patch_vertices)), 1,
        static_cast<std::uint64_t>(threads)));
    std::uint64_t done = 0;
#pragma omp parallel num_threads(in_flight)
    {
        std::unique_ptr<PositionCache> cache;
        if (pass > 1) cache = std::make_unique<PositionCache>(previous, manifest.vertices, budget / 16 / in_flight);
#pragma omp for schedule(dynamic, 1)
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(patches.size()); ++k) {
            const std::uint32_t patch = patches[k];
            const std::string result = Buckets::patch_path(pass_directory, patch, "res");
            if (!fs::exists(result)) solve_patch(patch_directory, patch, result, cache.get(), boundary, manifest.settings);
#pragma omp critical(gls_patch_progress)
            report_progress(options, "solve", static_cast<double>(++done) / static_cast<double>(patches.size()));
        }
    }
    report.solve_seconds += seconds_since(start);
}

// Blends the results of pass `pass` into positions-<pass>.bin, in vertex ranges, patch order.
void blend_work(const Manifest& manifest, const WorkDirectory& work, int pass, std::uint64_t budget,
                const StreamOptions& options, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    report_progress(options, "blend", 0);
    const std::uint64_t n = manifest.vertices;
    const std::uint32_t patches = manifest.settings.patches;
    const std::string pass_directory = work.file("pass" + std::to_string(pass));
    std::vector<std::uint32_t> missing;
    for (std::uint32_t q = 0; q < patches; ++q)
        if (!fs::exists(Buckets::patch_path(pass_directory, q, "res"))) missing.push_back(q);
    if (!missing.empty()) {
        std::string list;
        for (std::size_t i = 0; i < std::min<std::size_t>(missing.size(), 5); ++i)
            list += (i ? ", " : "") + std::to_string(missing[i]);
        throw Error(work.path() + ": pass " + std::to_string(pass) + " is incomplete: " + std::to_string(missing.size()) +
                    " of " + std::to_string(patches) + " patches have no result (patch " + list +
                    (missing.size() > 5 ? ", ..." : "") + "); run solve-patches for them first");
    }
    // Figures of the pass, from the result headers.
    std::int64_t iteration_sum = 0;
    report.patch_seconds = 0;
    report.max_iterations = 0;
    report.max_residual = 0;
    report.truncated_vertices = report.feature_vertices = report.fixed_vertices = 0;
    for (std::uint32_t q = 0; q < patches; ++q) {
        ResultHeader header;
        FileReader(Buckets::patch_path(pass_directory, q, "res")).read_exactly(&header, sizeof header);
        report.max_iterations = std::max(report.max_iterations, header.iterations);
        report.max_residual = std::max(report.max_residual, header.residual);
        report.max_region_vertices = std::max(report.max_region_vertices, header.region);
        report.truncated_vertices += header.truncated;
        report.feature_vertices += header.features;
        report.fixed_vertices += header.fixed;
        iteration_sum += header.iterations;
        report.patch_seconds += header.seconds;
    }
    report.mean_iterations = patches ? static_cast<double>(iteration_sum) / patches : 0.0;

    const std::uint64_t blend_range = std::max<std::uint64_t>(1, budget / 4 / 40);
    const std::string blended_path = work.file("positions-" + std::to_string(pass) + ".bin");
    OutputFile blended(blended_path);
    std::vector<std::uint64_t> offsets(patches, sizeof(ResultHeader));
    std::vector<double> sum, weight, held;
    std::vector<std::uint8_t> is_held;
    for (std::uint64_t first = 0; first < n; first += blend_range) {
        const std::uint64_t count = std::min(blend_range, n - first);
        sum.assign(3 * count, 0.0);
        weight.assign(count, 0.0);
        held.assign(3 * count, 0.0);
        is_held.assign(count, 0);
        for (std::uint32_t q = 0; q < patches; ++q) {
            FileReader in(Buckets::patch_path(pass_directory, q, "res"));
            in.seek(offsets[q]);
            ResultRecord record;
            while (in.read(&record, sizeof record) == sizeof record && record.id < first + count) {
                offsets[q] += sizeof record;
                const std::uint64_t k = record.id - first;
                weight[k] += record.weight;
                for (int c = 0; c < 3; ++c) sum[3 * k + c] += record.weight * record.position[c];
                if (record.held) {
                    is_held[k] = 1;
                    for (int c = 0; c < 3; ++c) held[3 * k + c] = record.position[c];
                }
            }
        }
        for (std::uint64_t k = 0; k < count; ++k) {
            if (!(weight[k] > 0)) throw Error("internal error: vertex " + std::to_string(first + k) + " is in no patch");
            for (int c = 0; c < 3; ++c) sum[3 * k + c] = is_held[k] ? held[3 * k + c] : sum[3 * k + c] / weight[k];
        }
        blended.write(sum.data(), sum.size() * sizeof(double));
        report_progress(options, "blend", static_cast<double>(first + count) / n);
    }
    blended.commit();
    report.blend_seconds += seconds_since(start);
}

// Normals (if the output has them) and the output: the input again, x y z and normals
// replaced, everything else as it was.
void write_work(const Manifest& manifest, const WorkDirectory& work, const std::string& output, std::uint64_t budget,
                const StreamOptions& options, StreamReport& report) {
    auto start = std::chrono::steady_clock::now();
    const std::uint64_t n = manifest.vertices;
    const std::string result = work.file("positions-" + std::to_string(manifest.passes) + ".bin");
    const std::string& input = manifest.input;
    if (manifest.output_normals) {
        report_progress(options, "normals", 0);
        FileWriter normals_out(work.file("normals.bin"));
        PositionCache cache(result, n, budget / 8);
        const std::uint64_t range = std::max<std::uint64_t>(1, budget / 4 / 24);
        std::vector<double> normals, corners;
        std::vector<const double*> pointers;
        for (std::uint64_t first = 0; first < n; first += range) {
            const std::uint64_t count = std::min(range, n - first);
            normals.assign(3 * count, 0.0);
            for_each_face(input, manifest.face_element, manifest.name, n, [&](const std::uint32_t* face, std::uint32_t k) {
                bool touches = false;
                for (std::uint32_t c = 0; c < k && !touches; ++c) touches = face[c] >= first && face[c] < first + count;
                if (!touches) return;
                corners.resize(3 * std::size_t{k});
                pointers.resize(k);
                for (std::uint32_t c = 0; c < k; ++c) {
                    std::memcpy(&corners[3 * std::size_t{c}], cache.get(face[c]), 3 * sizeof(double));
                    pointers[c] = &corners[3 * std::size_t{c}];
                }
                double normal[3] = {0, 0, 0};
                add_face_normal(pointers.data(), k, normal);
                for (std::uint32_t c = 0; c < k; ++c)
                    if (face[c] >= first && face[c] < first + count)
                        for (int j = 0; j < 3; ++j) normals[3 * (face[c] - first) + j] += normal[j];
            });
            normalize_normals(normals.data(), count);
            normals_out.write(normals.data(), normals.size() * sizeof(double));
            report_progress(options, "normals", static_cast<double>(first + count) / n);
        }
        normals_out.close();
    }
    report.blend_seconds += seconds_since(start);

    start = std::chrono::steady_clock::now();
    report_progress(options, "write", 0);
    OutputFile out(output);
    PlyReader reader(input);
    PlyFile header = reader.header();
    if (manifest.output_format >= 0) header.format = static_cast<PlyFormat>(manifest.output_format);
    const std::string text = ply_header(header, header.format);
    out.write(text.data(), text.size());
    SequentialPositions positions(result);
    std::unique_ptr<SequentialPositions> normals;
    if (manifest.output_normals) normals = std::make_unique<SequentialPositions>(work.file("normals.bin"));
    PlyElement chunk;
    std::uint64_t written = 0;
    for (std::int64_t e; (e = reader.read(chunk, chunk_records)) >= 0;) {
        if (static_cast<std::size_t>(e) == manifest.vertex_element) {
            const double* p = positions.next(chunk.count);
            store_chunk_positions(chunk, p, normals ? normals->next(chunk.count) : nullptr);
            written += chunk.count;
            report_progress(options, "write", static_cast<double>(written) / std::max<std::uint64_t>(1, n));
        }
        const auto bytes = encode_element(chunk, header.format);
        out.write(bytes.data(), bytes.size());
    }
    out.commit();
    work.discard("normals.bin");
    report.write_seconds = seconds_since(start);
}

std::vector<std::uint32_t> all_patches(const Manifest& manifest) {
    std::vector<std::uint32_t> patches(manifest.settings.patches);
    for (std::uint32_t q = 0; q < patches.size(); ++q) patches[q] = q;
    return patches;
}

void fill_report(const Manifest& manifest, StreamReport& report) {
    report.vertices = manifest.vertices;
    report.faces = manifest.faces;
    report.patches = manifest.settings.patches;
    report.patch_vertices = manifest.patch_vertices;
    report.halo_rings = manifest.settings.rings;
    report.passes = manifest.passes;
    report.boundary_vertices = manifest.boundary_vertices;
    report.boundary_curves = manifest.boundary_curves;
    report.tolerance = manifest.settings.smooth.tolerance;
    report.iteration_cap = manifest.settings.smooth.max_iterations;
    report.faces_from = manifest.faces_from;
    report.read_seconds = manifest.read_seconds;
    report.partition_seconds = manifest.partition_seconds;
    report.boundary_seconds = manifest.boundary_seconds;
}

}  // namespace

std::uint64_t in_core_bytes(std::uint64_t vertices, std::uint64_t faces, const SmoothOptions& options) {
    // 1M-vertex torus, 2M faces, CG, the PLY file held: 431 MiB peak (Jacobi), 1074 MiB
    // (IC(0): the assembled matrix and its factor).
    const double per_vertex = uses_incomplete_cholesky(options) ? 1080.0 : 400.0;
    const double bytes = per_vertex * static_cast<double>(vertices) + 24.0 * static_cast<double>(faces);
    return bytes < 1.8e19 ? static_cast<std::uint64_t>(bytes) : std::numeric_limits<std::uint64_t>::max();
}



StreamReport smooth_stream(const std::string& input, const std::string& output, const StreamOptions& options) {
    StreamReport report;
    report.memory_budget = resolve_memory_budget(options.memory_budget);
    const WorkDirectory work(options.work_directory, options.keep_work);
    if (options.keep_work) report.work_directory = work.path();
    const Manifest manifest = partition_work(input, work, options, report, false);
    fill_report(manifest, report);
    for (int pass = 1; pass <= manifest.passes; ++pass) {
        solve_work(manifest, work, pass, all_patches(manifest), working_budget(report.memory_budget), options, report);
        work.discard("positions-" + std::to_string(pass - 1) + ".bin");
        if (pass == manifest.passes) work.discard("patches");
        blend_work(manifest, work, pass, working_budget(report.memory_budget), options, report);
        work.discard("pass" + std::to_string(pass));
    }
    write_work(manifest, work, output, working_budget(report.memory_budget), options, report);
    return report;
}

namespace {

// Refuses a work directory partitioned from another input or with other options.
void check_same_run(const Manifest& found, const Manifest& planned, const std::string& directory) {
    auto differs = [&](const char* what, bool different) {
        if (different)
            throw Error(directory + ": already partitioned with a different " + what +
                        "; use a new work directory or remove this one");
    };
    differs("input file", found.input != planned.input);
    differs("input size", found.input_bytes != planned.input_bytes);
    differs("input content (checksum)", found.input_checksum != planned.input_checksum);
    const SmoothOptions &a = found.settings.smooth, &b = planned.settings.smooth;
    differs("lambda", a.barycenter_weight != b.barycenter_weight);
    differs("omega", a.feature_weight != b.feature_weight);
    differs("weighting", a.weights != b.weights);
    differs("tolerance", a.tolerance != b.tolerance);
    differs("iteration limit", a.max_iterations != b.max_iterations);
    differs("preconditioner", a.preconditioner != b.preconditioner);
    differs("boundary handling", a.smooth_boundaries != b.smooth_boundaries);
    differs("halo", found.settings.rings != planned.settings.rings);
    differs("pass count", found.passes != planned.passes);
    differs("output encoding", found.output_format != planned.output_format);
    differs("set of feature or fixed vertices", found.constraints_checksum != planned.constraints_checksum);
    differs("patch size", planned.patch_vertices != 0 && found.patch_vertices != planned.patch_vertices);
}

}  // namespace

std::uint32_t stream_partition(const std::string& input, const std::string& work_directory, const StreamOptions& options) {
    if (input == "-") throw Error("gls partition needs an input file (standard input cannot be read again by later stages)");
    Manifest planned = plan(options);
    planned.input = fs::absolute(input).string();
    std::error_code error;
    planned.input_bytes = fs::file_size(planned.input, error);
    if (error) throw Error(input + ": cannot open: " + error.message());
    if (fs::exists(work_directory + "/manifest")) {
        planned.input_checksum = file_checksum(planned.input);
        const Manifest found = load_manifest(work_directory);
        check_same_run(found, planned, work_directory);
        return found.settings.patches;
    }
    const WorkDirectory work(work_directory);
    StreamReport report;
    report.memory_budget = resolve_memory_budget(options.memory_budget);
    return partition_work(planned.input, work, options, report, true).settings.patches;
}

void stream_solve(const std::string& work_directory, int pass, std::uint32_t shard, std::uint32_t shards,
                  const StreamOptions& runtime) {
    const Manifest manifest = load_manifest(work_directory);
    if (pass < 1 || pass > manifest.passes)
        throw Error(work_directory + ": pass " + std::to_string(pass) + " does not exist (this run has " +
                    std::to_string(manifest.passes) + ")");
    if (shards < 1 || shard >= shards) throw Error("shard " + std::to_string(shard) + " of " + std::to_string(shards) + " does not exist");
    const WorkDirectory work(work_directory);
    // Shards balanced by patch size: largest first, each to the shard with the least so far.
    std::vector<std::pair<std::uint64_t, std::uint32_t>> sizes;
    for (std::uint32_t q = 0; q < manifest.settings.patches; ++q) {
        std::error_code error;
        const auto size = fs::file_size(Buckets::patch_path(work.file("patches"), q, "vtx"), error);
        sizes.emplace_back(error ? 0 : size, q);
    }
    std::sort(sizes.begin(), sizes.end(), [](const auto& a, const auto& b) {
        return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    std::vector<std::uint64_t> load(shards, 0);
    std::vector<std::uint32_t> mine;
    for (const auto& [size, q] : sizes) {
        const auto lightest = static_cast<std::uint32_t>(std::min_element(load.begin(), load.end()) - load.begin());
        load[lightest] += size + 1;
        if (lightest == shard) mine.push_back(q);
    }
    std::sort(mine.begin(), mine.end());
    StreamReport report;
    solve_work(manifest, work, pass, mine, working_budget(resolve_memory_budget(runtime.memory_budget)), runtime,
               report);
}

StreamReport stream_blend(const std::string& work_directory, int pass, const std::string& output, const StreamOptions& runtime) {
    const Manifest manifest = load_manifest(work_directory);
    if (pass < 1 || pass > manifest.passes)
        throw Error(work_directory + ": pass " + std::to_string(pass) + " does not exist (this run has " +
                    std::to_string(manifest.passes) + ")");
    if (!output.empty() && pass != manifest.passes)
        throw Error(work_directory + ": the output comes from the last pass, " + std::to_string(manifest.passes));
    const WorkDirectory work(work_directory);
    StreamReport report;
    report.memory_budget = resolve_memory_budget(runtime.memory_budget);
    fill_report(manifest, report);
    blend_work(manifest, work, pass, working_budget(report.memory_budget), runtime, report);
    report.solve_seconds = report.patch_seconds;  // the shards ran elsewhere: their solves added up
    if (output.empty()) return report;
    std::error_code error;
    if (fs::file_size(manifest.input, error) != manifest.input_bytes || error ||
        file_checksum(manifest.input) != manifest.input_checksum)
        throw Error(manifest.input + ": changed since it was partitioned (size or checksum differ); partition again");
    write_work(manifest, work, output, working_budget(report.memory_budget), runtime, report);
    return report;
}

StreamStatus stream_status(const std::string& work_directory) {
    const Manifest manifest = load_manifest(work_directory);
    StreamStatus status;
    status.patches = manifest.settings.patches;
    status.passes = manifest.passes;
    for (int pass = 1; pass <= manifest.passes; ++pass) {
        std::uint32_t finished = 0;
        const std::string directory = work_directory + "/pass" + std::to_string(pass);
        for (std::uint32_t q = 0; q < manifest.settings.patches; ++q)
            finished += fs::exists(Buckets::patch_path(directory, q, "res"));
        status.finished.push_back(finished);
        status.blended.push_back(fs::exists(work_directory + "/positions-" + std::to_string(pass) + ".bin"));
    }
    return status;
}

}  // namespace gls
