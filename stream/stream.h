// gls stream: the patch driver. Partitions a scan into overlapping patches, solves each
// patch's GLS system with its outer rim held (hard constraints), in parallel, and blends the
// patches back with weights that fall to zero towards each rim (a partition of unity).
// Repeating the solves with rims taken from the blended result is additive Schwarz
// (H. A. Schwarz 1870; P.-L. Lions 1988) and converges to the global solution.
//
// A patch's system is exactly the global one with its outer two rings held: the region is
// the core plus `halo_rings` + 1 rings, so every row that touches a free vertex is complete.
// The error at a free vertex decays geometrically with its distance from the rim (see the
// spec's halo table), so the blend only uses each patch within `halo_rings` / 4 rings of its
// core.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "../io/files.h"
#include "../solve/gls.h"
#include "memory.h"

namespace gls {

struct PatchOptions {
    SmoothOptions smooth;
    /// Core vertices per patch (about); 0 = from the memory budget and the vertex count (up to
    /// 2M, staged runs 200k; at least 4 patches), never from the thread count.
    std::uint64_t patch_vertices = 0;
    int halo_rings = 0;  ///< R; 0 = default_halo_rings(lambda)
    int passes = 1;      ///< additive Schwarz passes (>= 1)
    /// lambda = barycenter_weight_for_noise() of the scan's noise estimate (`--lambda auto`)
    /// instead of smooth.barycenter_weight; the halo is planned for its least value, 0.05.
    bool lambda_from_noise = false;
};

/// Halo width for about 1e-4 mean edge lengths after one pass: ceil(4.8 / sqrt(lambda)) rings
/// (the spec's 3.6 / sqrt(lambda) plus the quarter of the halo used for blending), at least 4.
int default_halo_rings(double lambda);

/// Out-of-core smoothing of a PLY file: what `gls smooth` runs when a scan is larger than
/// its memory budget.
struct StreamOptions {
    PatchOptions patches;
    std::uint64_t memory_budget = 0;  ///< peak resident bytes of the process; 0 = default_memory_budget()
    std::string work_directory;       ///< spill files go in a new directory inside; "" = $TMPDIR or /tmp
    bool keep_work = false;           ///< keep the spill files (their directory is reported)
    std::string feature_property;     ///< vertices with this PLY property non-zero are features
    /// PLY vertex property weighting each vertex's data terms (Constraints::confidence),
    /// normalised to a mean of 1 over the scan; "" = none.
    std::string confidence_property;
    std::vector<std::uint64_t> feature_vertices;  ///< feature vertex indices (any order)
    std::vector<std::uint64_t> fixed_vertices;    ///< vertices held exactly where they are
    int output_format = -1;                       ///< a PlyFormat, or -1 for the input's
    /// Called with the phase ("read", "partition", "route", "boundary", "solve", "blend",
    /// "normals", "write") and the share of it done, in [0, 1].
    std::function<void(const char*, double)> progress;
};

struct StreamReport {
    std::uint64_t vertices = 0, faces = 0;                 ///< faces: polygons, or triangles decoded from strips
    std::string faces_from;                                ///< the input's face element: "face", "tristrips", "none"
    std::uint64_t thin_faces = 0;                          ///< faces with face_aspect() above thin_face_aspect
    LaplacianWeights weights = LaplacianWeights::uniform;  ///< the weighting the patches used
    double noise_h = 0;                                    ///< estimate_noise() of the scan, in its h
    double lambda = 0;                                     ///< the barycenter weight the patches used
    bool lambda_from_noise = false;                        ///< PatchOptions::lambda_from_noise
    std::uint64_t patches = 0;
    std::uint64_t patch_vertices = 0;  ///< the core size aimed at
    int halo_rings = 0, passes = 0;
    std::int64_t max_iterations = 0;
    double mean_iterations = 0, max_residual = 0;
    double tolerance = 0;                   ///< the CG tolerance the patches were solved to
    std::int64_t iteration_cap = 0;         ///< the CG iteration cap they were solved with
    std::uint64_t max_region_vertices = 0;  ///< largest patch system (core + halo)
    std::uint64_t feature_vertices = 0, fixed_vertices = 0, boundary_vertices = 0, boundary_curves = 0;
    std::uint64_t rim_vertices = 0;  ///< on fan rims only, smoothed as curves then held (SmoothResult's)
    double rim_lambda = 0;           ///< SmoothResult's
    /// Halo vertices whose neighbours lay beyond the loaded halo (edges over 3x the mean
    /// length), held like the rim; 0 on regular scans.
    std::uint64_t truncated_vertices = 0;
    std::uint64_t memory_budget = 0;
    /// Disk the spill files were estimated to need at their peak (checked against the free
    /// space before the routing pass; see bench/disk_usage.sh for how it compares).
    std::uint64_t disk_estimate_bytes = 0;
    double read_seconds = 0, partition_seconds = 0, boundary_seconds = 0, solve_seconds = 0, blend_seconds = 0,
           write_seconds = 0;
    /// The patch solves of the last pass added up, across threads and the processes of a
    /// staged run; a staged blend reports this as solve_seconds too (the shards ran elsewhere).
    double patch_seconds = 0;
    std::string work_directory;  ///< where the spill files are, if kept
};

/// Smooths the PLY file `input` ("-" = standard input, spooled to the work directory) into
/// `output` ("-" = standard output) patch by patch, holding at most a few patches and
/// fixed-size buffers in memory: positions, patch buckets, faces and per-patch results are
/// spilled to the work directory. The output keeps the input's vertex order, faces and
/// every other property; nx, ny, nz are recomputed. It appears only when complete. Throws
/// gls::Error for an input with vertices and no faces (there is nothing to smooth).
StreamReport smooth_stream(const std::string& input, const std::string& output, const StreamOptions& options);

// Staged runs for batch schedulers (Slurm, PBS, Kubernetes job arrays) and clusters: the same
// passes as smooth_stream() over a work directory that outlives each command, so separate
// processes on separate machines (sharing the directory) can run them. Each patch result is
// written atomically and skipped when present, so a killed stage loses only unfinished
// patches; every stage checks the directory's manifest (tool version, input size and
// checksum, options) and refuses a mismatched or incomplete one, naming what is wrong.
// Any mix of shards gives the bytes smooth_stream() gives.

/// Reads and partitions `input` into `work_directory` (created if needed); returns the patch
/// count. Over a directory already partitioned with the same input and options it does
/// nothing; with others it refuses.
std::uint32_t stream_partition(const std::string& input, const std::string& work_directory,
                               const StreamOptions& options);
/// Solves shard `shard` (0-based) of `shards` for pass `pass` (1-based): the patches dealt out
/// largest first to the least-loaded shard. Uses `runtime`'s memory budget and progress only.
void stream_solve(const std::string& work_directory, int pass, std::uint32_t shard, std::uint32_t shards,
                  const StreamOptions& runtime);
/// Blends pass `pass` once all its patches are solved (the next pass needs it); for the last
/// pass and a non-empty `output`, also writes the output.
StreamReport stream_blend(const std::string& work_directory, int pass, const std::string& output,
                          const StreamOptions& runtime);
/// The patches of shard `shard` (0-based) of `shards`, ascending, given each patch's size:
/// dealt out largest first (ties by patch number) to the shard with the least load so far,
/// so shards finish together whatever the patch sizes.
std::vector<std::uint32_t> shard_patches(const std::vector<std::uint64_t>& sizes, std::uint32_t shard,
                                         std::uint32_t shards);
struct StreamStatus {
    std::uint32_t patches = 0;
    int passes = 0;
    std::vector<std::uint32_t> finished;  ///< per pass: patches solved
    std::vector<bool> blended;            ///< per pass
};
StreamStatus stream_status(const std::string& work_directory);

/// Refuses (InputError naming `name` and the vertex) a confidence that is not a finite number
/// >= 0 among `count` values of vertices first, first + 1, ...
void check_confidence(const double* values, std::uint64_t count, std::uint64_t first, const std::string& name);
/// Every confidence divided by their mean, so that lambda keeps its meaning; refuses
/// (InputError) values that check_confidence() refuses and a mean of 0.
std::vector<double> normalised_confidence(std::vector<double> values, const std::string& name);
/// The data weight of a vertex of confidence `c` in a scan of mean confidence `mean`: c / mean,
/// but at least min_confidence_weight, so that a part whose confidence is 0 throughout is still
/// held by its data (with no data term at all it would collapse to a point).
double confidence_weight(double c, double mean);
constexpr double min_confidence_weight = 0.1;

/// Bytes of memory an in-core smooth of `vertices` and `faces` with `options` needs (measured
/// with the CG solver: 431 MiB for a 1M-vertex torus with Jacobi, 1074 MiB with IC(0)).
std::uint64_t in_core_bytes(std::uint64_t vertices, std::uint64_t faces, const SmoothOptions& options);

/// Smooths `mesh` with smooth_stream(), through files in a directory made inside
/// `work_directory` ("" = the system's temporary directory) and removed at the end. Same
/// inputs and result as gls::smooth() (fixed vertices are held at their input positions;
/// confidence is normalised to a mean of 1, as smooth_file() does, so pass it normalised);
/// the result agrees with it to the halo's accuracy and is identical for any thread count.
SmoothResult smooth_patches(const Mesh& mesh, const Constraints& constraints, const PatchOptions& options,
                            StreamReport* report = nullptr, const std::string& work_directory = "");

}  // namespace gls
