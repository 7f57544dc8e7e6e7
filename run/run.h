// gls run: a PLY file smoothed into another, the way `gls smooth` does it, for every caller
// (the CLI, the benchmark, the MPI driver, bindings). It decides between the in-core solve
// and the out-of-core stream, resolves feature and fixed vertices, and describes every run
// with one report (one JSON schema, whatever the mode).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "../stream/stream.h"

namespace gls {

enum class RunMode {
    automatic,    ///< in core when the solve fits the memory budget, else out of core
    in_core,      ///< one system for the whole mesh, whatever its size
    out_of_core,  ///< patches through spill files, within the budget for any size
};

/// Where a run's lambda (the barycenter weight) comes from.
enum class LambdaRule : std::uint8_t {
    given,  ///< patches.smooth.barycenter_weight (`--lambda 0.05`)
    noise,  ///< barycenter_weight_for_noise() of the scan's noise estimate (`--lambda auto`), everywhere
    risk,   ///< choose_barycenter_weight(), Stein's unbiased risk estimate (`--lambda sure`), in core only
};
/// The rule's name in reports: "given", or the CLI's word, "auto" or "sure".
const char* lambda_rule_name(LambdaRule rule);

struct RunOptions {
    /// The paper's smoothing options and the patch decomposition (used out of core).
    PatchOptions patches;
    RunMode mode = RunMode::automatic;
    /// Features: "none"; "auto" (sharp creases found and kept sharp, denoised:
    /// SmoothOptions::smooth_creases, in every mode); "pinned-auto" (the paper's point-type
    /// features from detect_features(), held at their noisy positions; in core only); a FILE of
    /// 0-based feature vertex indices; or "prop:NAME" (vertices whose PLY property NAME is
    /// non-zero).
    std::string features = "none";
    std::string fixed_file;  ///< vertices held exactly where they are ("" = none)
    /// PLY vertex property (scanner confidence, quality, intensity) weighting each vertex's data
    /// terms, normalised to a mean of 1 (Constraints::confidence); "" = none.
    std::string confidence;
    /// Lambda from the noise estimate by default, as `gls smooth` does: patches.smooth.barycenter_weight
    /// is then ignored, and a lambda of one's own needs `given`. Sets patches.lambda_from_noise.
    LambdaRule lambda_rule = LambdaRule::noise;
    std::uint64_t memory_budget = 0;  ///< peak resident bytes of the process; 0 = default_memory_budget()
    std::string work_directory;       ///< temporaries and spill files go inside; "" = $TMPDIR or /tmp
    bool keep_work = false;           ///< keep the spill files (their directory is reported)
    int output_format = -1;           ///< a PlyFormat, or -1 for the input's
    /// A new phase of the run began: "reading scan.ply", "smoothing", a stream pass ("solve").
    std::function<void(const std::string& phase)> phase;
    /// Share done (0..1) of the running stage, now and then.
    std::function<void(const char* stage, double done)> progress;
};

/// What a run did. Fields that do not apply to its mode are marked so in the JSON (null).
struct RunReport {
    bool out_of_core = false;
    bool direct = false;                    ///< the in-core direct solve
    std::uint64_t vertices = 0, faces = 0;  ///< faces: polygons, or the triangles decoded from strips or a grid
    std::string faces_from = "face";        ///< face_source_name() of the input's faces
    std::string input_format;               ///< the input's PLY encoding or format, when it was read in core
    /// STL input: corners merged into shared vertices (same position), so the facets connect.
    std::uint64_t welded_corners = 0;
    /// Faces with face_aspect() above thin_face_aspect (long thin triangles, as CAD exports
    /// have); above irregular_thin_share of the faces the run warns.
    std::uint64_t thin_faces = 0;
    /// The umbrella weighting used: the requested one, `automatic` resolved (resolve_weights()).
    LaplacianWeights weights = LaplacianWeights::uniform;
    /// The scan's noise, estimated from local fits (estimate_noise()), in units of its mean
    /// side length with the noise's lengthening taken out.
    double noise_h = 0;
    double lambda = 0;                           ///< the barycenter weight used: the option's, or the one chosen
    LambdaRule lambda_rule = LambdaRule::given;  ///< how it was chosen
    std::uint64_t feature_vertices = 0, fixed_vertices = 0, boundary_vertices = 0, boundary_curves = 0;
    /// On the outlines of a CAD fan's faces (SmoothOptions::smooth_fan_rims), smoothed as
    /// curves and held, as boundaries are; 0 on scans.
    std::uint64_t rim_vertices = 0;
    double rim_lambda = 0;  ///< their curves' lambda (choose_curve_weight()), where there are any
    /// Sides found sharp (--features auto); in core only: patches count their halos' too.
    std::uint64_t crease_sides = 0;
    /// Faces whose filtered normals the solve trusted away from creases (the same; in core only).
    std::uint64_t trusted_faces = 0;
    std::uint64_t patches = 1, patch_vertices = 0, max_region_vertices = 0, truncated_vertices = 0;
    int halo_rings = 0, passes = 1;
    std::int64_t max_iterations = 0, iteration_cap = 0;
    double mean_iterations = 0, residual = 0, tolerance = 0;
    std::uint64_t memory_budget = 0, disk_estimate_bytes = 0;
    struct Seconds {
        double read = 0, lambda = 0, features = 0, partition = 0, boundary = 0, assemble = 0, solve = 0,
               patch_solves = 0, blend = 0, write = 0, total = 0;
    } seconds;
    std::string work_directory;  ///< where the spill files were kept, if they were
    /// What the caller should tell the user (an unconverged solve, held halo vertices), worded.
    std::vector<std::string> warnings;
    /// The options the run was given (report_json writes them as "options", which
    /// `gls smooth --options REPORT.json` replays); none for a staged blend, whose smoothing
    /// options are its partition's ("options" is null).
    std::optional<RunOptions> options;
};

/// Smooths the mesh file `input` into `output` ("-" for standard input or output; an input
/// that cannot be read twice is spooled when the mode depends on its size or it is
/// streamed). The output keeps the input's vertex order, faces, comments and every other
/// property; x y z change and nx ny nz are recomputed. It appears only when complete. Both
/// are PLY unless their extension names OBJ, OFF or STL (mesh_formats.h): those run in core,
/// in the input's format keeping what it carries, or converted to the output's.
/// Throws InputError (bad file, index file or options), IoError, SolverError.
RunReport smooth_file(const std::string& input, const std::string& output, const RunOptions& options);

/// A group of cooperating processes (MPI ranks) that all call smooth_file_in_group().
class ProcessGroup {
public:
    virtual ~ProcessGroup() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    /// True on every process if `ok` is true on every process (a barrier).
    virtual bool all(bool ok) const = 0;
    /// Process 0's `text` on every process.
    virtual std::string broadcast(const std::string& text) const = 0;
};

/// Thrown on the processes of a group that did not fail themselves when another one did
/// (that one throws its own error, prefixed with its rank).
class PeerFailure : public Error {
public:
    PeerFailure() : Error("another process of the group failed") {}
};

/// smooth_file() out of core across `group`: process 0 partitions into a work directory
/// inside options.work_directory (which every process must see), each process solves its
/// shard of every pass, process 0 blends and writes. The bytes are those of one process.
/// The report is process 0's.
RunReport smooth_file_in_group(const ProcessGroup& group, const std::string& input, const std::string& output,
                               const RunOptions& options);

/// The first stage of a staged run (stream_partition()) with the features and fixed vertices
/// of `options` resolved; returns the patch count.
std::uint32_t partition_file(const std::string& input, const std::string& work_directory, const RunOptions& options);
/// A shard of a pass (stream_solve()) with the budget and progress of `options`.
void solve_shard(const std::string& work_directory, int pass, std::uint32_t shard, std::uint32_t shards,
                 const RunOptions& options);
/// The last stage (stream_blend()) as a report; `output` empty for a pass before the last.
RunReport blend_file(const std::string& work_directory, int pass, const std::string& output, const RunOptions& options);

/// The report as one JSON object (the schema README documents), with the process's peak
/// resident memory so far.
std::string report_json(const RunReport& report);

/// A vertex index list: one 0-based index per line, blank lines and '#' comments allowed,
/// each checked against `vertices`. Throws InputError naming the file and line.
std::vector<std::uint64_t> read_vertex_indices(const std::string& path, std::uint64_t vertices);

}  // namespace gls
