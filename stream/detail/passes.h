// gls stream, internal: the out-of-core passes, one file each, in the order a run makes them
// (see driver.cpp for the sequence and for what each spill file holds).
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "../../core/geometry.h"
#include "../../partition/partition.h"
#include "budget.h"
#include "patch.h"
#include "work.h"

namespace gls::stream_detail {

/// The first exception the threads of a parallel pass throw, for the calling thread to
/// rethrow: one leaving an OpenMP region would terminate the process instead.
class FirstError {
public:
    /// Runs `work` unless a thread has failed already; keeps its exception if it is the first.
    template <typename Work>
    void run(Work&& work) noexcept {
        if (failed_.load(std::memory_order_relaxed)) return;
        try {
            work();
        } catch (...) {
            const std::lock_guard<std::mutex> lock(mutex_);
            if (!error_) error_ = std::current_exception();
            failed_.store(true, std::memory_order_relaxed);
        }
    }
    /// Throws the kept exception, if any (after the parallel region).
    void rethrow() const {
        if (error_) std::rethrow_exception(error_);
    }

private:
    std::atomic<bool> failed_{false};
    std::mutex mutex_;
    std::exception_ptr error_;
};

/// What the read pass learns about the input.
struct InputScan {
    std::string input;  ///< the file read (the spooled copy of a pipe)
    std::string name;   ///< the input as messages name it
    std::size_t vertex_element = 0, face_element = 0;
    bool has_faces = false, output_normals = false, any_feature = false, constrained = false;
    bool confidence = false;    ///< confidence.bin was written
    double confidence_sum = 0;  ///< of the confidence property, in vertex order
    std::string faces_from = "none";
    std::uint64_t vertices = 0;
    std::uint64_t face_records = 0;  ///< records of the face element
    std::uint64_t polygons = 0;      ///< faces, or the triangles of strips
    std::uint64_t thin_faces = 0;    ///< with face_aspect() above thin_face_aspect
    BoundingBox box;
    SideLengths sides;  ///< face sides, counted once per face
    double edge_max = 0;
    /// Sum of hash(a -> b) - hash(b -> a) over every face side: 0 when each side has a twin
    /// running the other way, so there is no boundary (and no boundary pass), unless 2^-64.
    std::uint64_t unpaired_sides = 0;
    double mean_edge() const { return sides.count ? sides.sum / static_cast<double>(sides.count) : 0.0; }
    /// Every face is a triangle (each has 3 sides or more; sides are counted once per face).
    bool triangles_only() const { return sides.count == 3 * polygons; }
};

/// The noise estimate's sample, gathered while the read and route passes stream the faces, so
/// that no patch is loaded for it: the samples of estimate_noise() (every
/// noise_sample_stride()-th vertex), the faces of their 2-rings, and from those the estimate.
/// Holds 1.5 bits per vertex (a set and its words' ranks; twice that while fitting: 38 MB at
/// 100M vertices) and the kept faces: about 24 per sample on a scan, a few MB whatever its size. A
/// hub of a CAD fan keeps noise_crossed_faces + 1, unless it is a sample itself: then every
/// face of its fan and of their corners is kept, as the fits read them in core.
class NoiseSampler {
public:
    NoiseSampler() = default;
    /// For a scan of `vertices` vertices (its header's count: nothing is allocated for it yet).
    explicit NoiseSampler(std::uint64_t vertices);
    /// Read pass, each face: its corners are the first ring if one of them is a sample.
    void read_face(const std::uint32_t* corners, std::uint32_t count);
    /// After the read pass (the vertex count checked): the first ring listed and marked.
    void end_of_read();
    /// Route pass, each face: kept if it holds a sample, or a first-ring vertex whose faces the
    /// fits may cross.
    void route_face(const std::uint32_t* corners, std::uint32_t count);
    /// After the route pass: noise_residual() of each sample that has a face, as (vertex,
    /// residual) in vertex order, from the kept faces, their corners read from `positions`
    /// (positions.bin).
    std::vector<std::pair<std::uint32_t, double>> residuals(const std::string& positions) const;
    /// The estimate from residuals(); `sides` for its unit h.
    NoiseEstimate estimate(const std::string& positions, const SideLengths& sides) const;

private:
    // A set of vertices as a bit each, and each word's count of the bits before it: a member's
    // rank is its index among the members, in vertex order.
    struct RankedVertices {
        std::vector<std::uint64_t> words;
        std::vector<std::uint32_t> before;
        std::uint32_t size = 0;
        RankedVertices() = default;
        RankedVertices(std::uint64_t vertices, const std::vector<std::uint32_t>& kept);
        bool has(std::uint32_t v) const { return words[v >> 6] >> (v & 63) & 1; }
        std::uint32_t rank(std::uint32_t v) const {
            return before[v >> 6] + static_cast<std::uint32_t>(
                                        __builtin_popcountll(words[v >> 6] & ((std::uint64_t{1} << (v & 63)) - 1)));
        }
    };
    // v % noise_sample_stride() == 0 with a multiplication by ceil(2^64 / stride) (Lemire et al.
    // 2019, "Faster remainder by direct computation"): a division per corner would cost a tenth
    // of the read pass.
    bool sampled(std::uint32_t v) const { return std::uint64_t{v} * multiplier_ <= multiplier_ - 1; }
    std::uint64_t vertices_ = 0, multiplier_ = 0;    // multiplier 0: stride 1, every vertex
    std::vector<std::uint32_t> first_ring_records_;  // read pass: the corners of the samples' faces
    RankedVertices first_ring_;
    std::vector<std::uint32_t> first_ring_faces_;  // by rank: faces kept so far
    std::vector<std::uint32_t> kept_;              // corner count, then the corners (global ids), per face
};

/// read: positions.bin (3 doubles per vertex), flags.bin (if any vertex is constrained), the
/// bounding box and edge lengths (corners looked up in a block cache); each face to `noise`.
/// Spools a pipe first.
InputScan read_pass(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                    const WorkBudget& budget, NoiseSampler& noise, StreamReport& report);

/// partition: voxel counts of positions.bin, recursive bisection into patches, halo lists;
/// checks the disk holds what routing and solving will write. `staged` as partition_work's.
SpatialPartition partition_pass(const InputScan& scan, const WorkDirectory& work, const StreamOptions& options,
                                Settings& settings, const WorkBudget& budget, StreamReport& report, bool staged);

/// route: every vertex to every patch whose halo may hold it (patches/P.vtx), then the
/// input's faces likewise (patches/P.fac, a second read of the input: cheaper than spilling),
/// each face to `noise`. Leaves positions.bin for the noise estimate.
void route_pass(const InputScan& scan, const WorkDirectory& work, SpatialPartition& partition, const Settings& settings,
                const WorkBudget& budget, const StreamOptions& options, NoiseSampler& noise);

/// boundary: sides used by one face, found at their smaller end's home patch, and the curves
/// solved as one small system (they are O(sqrt n)).
Boundary boundary_pass(const WorkDirectory& work, const Settings& settings, const InputScan& scan,
                       const StreamOptions& options, StreamReport& report);

/// One patch of the spill files: patches/P.vtx and patches/P.fac, faces as local indices;
/// `triangle_records` as Settings::triangle_records.
PatchInput load_patch(const std::string& directory, std::uint32_t patch, bool triangle_records);

/// The vertices routed to patch `patch` of `directory` (core and halo: patches/P.vtx's
/// records), 0 where it has no file.
std::uint64_t routed_vertices(const std::string& directory, std::uint32_t patch);

/// solve: the patches of `patches` of pass `pass` that have no result yet, in parallel
/// (passK/P.res, each atomic).
void solve_pass(const Manifest& manifest, const WorkDirectory& work, int pass,
                const std::vector<std::uint32_t>& patches, const WorkBudget& budget, const StreamOptions& options,
                StreamReport& report);

/// blend: the results of pass `pass`, in vertex ranges that fit the budget, summed in patch
/// order (any thread count gives the same bits) -> positions-K.bin.
void blend_pass(const Manifest& manifest, const WorkDirectory& work, int pass, const WorkBudget& budget,
                const StreamOptions& options, StreamReport& report);

/// normals (if the output has nx, ny, nz) and write: the input again, record by record, x y z
/// and normals replaced, everything else as it was -> `output` (atomic).
void write_pass(const Manifest& manifest, const WorkDirectory& work, const std::string& output,
                const WorkBudget& budget, const StreamOptions& options, StreamReport& report);

/// Every patch of a run, ascending.
std::vector<std::uint32_t> all_patches(const Manifest& manifest);

/// Reports `done` of `stage` (clamped to [0, 1]) if the options ask for progress.
void report_progress(const StreamOptions& options, const char* stage, double done);

/// Read, partition, route and boundary into `work`, and its manifest; returns the manifest.
/// `staged`: the shards may run elsewhere, within smaller budgets (default patches stay at
/// most staged_patch_cap), and later stages check the input's size and checksum.
Manifest partition_work(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                        StreamReport& report, bool staged);

}  // namespace gls::stream_detail
