// gls stream, internal: the out-of-core passes, one file each, in the order a run makes them
// (see driver.cpp for the sequence and for what each spill file holds).
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string>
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
};

/// read: positions.bin (3 doubles per vertex), flags.bin (if any vertex is constrained), the
/// bounding box and edge lengths (corners looked up in a block cache). Spools a pipe first.
InputScan read_pass(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                    const WorkBudget& budget, StreamReport& report);

/// partition: voxel counts of positions.bin, recursive bisection into patches, halo lists;
/// checks the disk holds what routing and solving will write. `staged` as partition_work's.
SpatialPartition partition_pass(const InputScan& scan, const WorkDirectory& work, const StreamOptions& options,
                                Settings& settings, const WorkBudget& budget, StreamReport& report, bool staged);

/// route: every vertex to every patch whose halo may hold it (patches/P.vtx), then the
/// input's faces likewise (patches/P.fac, a second read of the input: cheaper than spilling).
void route_pass(const InputScan& scan, const WorkDirectory& work, SpatialPartition& partition, const Settings& settings,
                const WorkBudget& budget, const StreamOptions& options);

/// noise: the residuals of the sampled core vertices of every patch from local fits, merged
/// into the scan's noise estimate (the same sample and fits as estimate_noise() in core).
NoiseEstimate noise_pass(const WorkDirectory& work, const Settings& settings, const InputScan& scan,
                         const StreamOptions& options, StreamReport& report);

/// boundary: sides used by one face, found at their smaller end's home patch, and the curves
/// solved as one small system (they are O(sqrt n)).
Boundary boundary_pass(const WorkDirectory& work, const Settings& settings, const InputScan& scan,
                       const StreamOptions& options, StreamReport& report);

/// One patch of the spill files: patches/P.vtx and patches/P.fac, faces as local indices.
PatchInput load_patch(const std::string& directory, std::uint32_t patch);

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
