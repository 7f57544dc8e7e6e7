// gls command-line tool: a thin layer over the run layer (run/run.h) and the tools. Each
// command declares its options once, in a table that parses them and prints --help.
#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "huge_pages.h"
#include "io/files.h"
#include "io/mesh_formats.h"
#include "io/ply.h"
#include "mpi.h"
#include "options.h"
#include "replay.h"
#include "run/json.h"
#include "run/run.h"
#include "tools/compare.h"
#include "tools/render.h"
#include "tools/synth.h"

const char* gls_commit();  // commit.cpp, generated at each build

namespace {

using namespace gls::cli;

const char* const main_help = R"(gls - Global Laplacian Smoothing of triangle-mesh scans (Ji, Liu, Wang 2005)

Usage:
  gls smooth IN.ply OUT.ply [options]   remove scanner noise without shrinking the scan
  gls synth SHAPE --vertices N --noise SIGMA --out NOISY.ply [--clean CLEAN.ply]
                                        make a synthetic noisy scan with ground truth
  gls compare RESULT REFERENCE          print figures of RESULT against REFERENCE (JSON)
  gls render IN [MORE...] --out PNG     draw meshes side by side (no display needed)
  gls partition IN.ply --work DIR [options]      staged runs for clusters and batch
  gls solve-patches --work DIR --shard I/N       schedulers: partition once, solve shards
  gls blend --work DIR OUT.ply                   anywhere in any order, blend once
  gls status --work DIR
  gls --help | gls COMMAND --help | gls --version

Exit status: 0 success, 1 bad input or failure, 2 bad usage.
)";

const char* const smooth_usage = R"(gls smooth IN.ply OUT.ply [options]

Smooths a mesh by Global Laplacian Smoothing: one sparse least-squares solve that pulls every
vertex towards the centroid of its neighbours while keeping each face's barycenter (and any
feature vertex) where the scan put it, so the result does not shrink. IN or OUT may be '-'
for standard input / output. The output keeps the input's vertex order, faces, comments and
every other property; only x, y, z change, and vertex normals (nx, ny, nz), if present, are
recomputed from the smoothed faces (a vertex in no face keeps its own). Faces may be polygons,
triangle strips (element tristrips) or a range scanner's grid (element range_grid). A regular
OUT is written under a temporary name and renamed at the end, so it never exists
half-written; a device, FIFO or /dev/stdout is written directly, and a symbolic link keeps
pointing at its target, which is replaced.

IN and OUT are PLY unless their extension is .obj, .off or .stl. Those are smoothed in core
and written in the input's format keeping what it carries (an OBJ's texture coordinates,
groups and materials, an OFF's colours, an STL's header and encoding; normals recomputed), or
converted by OUT's extension. An STL's corners are welded by position so that its facets
connect (the summary counts them). PLY is the format for scans larger than memory; a
gzip-compressed PLY is read as it is (scan.ply.gz), and an OUT ending in .gz is compressed.
)";

const char* const partition_usage = R"(gls partition IN.ply --work DIR [options]

First stage of a staged run (for Slurm, PBS or Kubernetes job arrays, or any scheduler): reads
IN and writes DIR (created if needed; it may be on a shared file system): a manifest, the
patches and the boundary solve. Prints the patch count on standard output. Rerun over the same
DIR with the same input and options, it does nothing; with others (@CHECKED@) it refuses.

Then:   gls solve-patches --work DIR --shard I/N   (for each shard; any order, any machines)
        gls blend --work DIR OUT.ply
With --passes K > 1, each pass P is solve-patches --pass P (all shards), then
gls blend --work DIR --pass P; the last blend writes OUT. gls status --work DIR shows progress.
The result is byte-identical to gls smooth --out-of-core with the same options.
)";

const char* const solve_patches_usage = R"(gls solve-patches --work DIR [--shard I/N | --shards N] [--pass P] [options]

Solves shard I (0-based) of N of pass P (default 1) of a partitioned work directory: the
patches dealt out largest first to the least-loaded shard. Finished patches (each written
atomically) are skipped, so a killed shard is simply rerun. Without --shard, I and N come from
(SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP and SLURM_ARRAY_TASK_COUNT
(arrays such as --array=0-15:2 included), or from PBS_ARRAY_INDEX
or Kubernetes' JOB_COMPLETION_INDEX with --shards N; with none of these, all patches.
)";

const char* const blend_usage = R"(gls blend --work DIR [--pass P] [OUT.ply] [--report FILE.json] [options]

Blends pass P (default: the last) once every patch of it is solved, and for the last pass writes
OUT (atomically, in the input's vertex order with every property kept). Refuses an incomplete
pass, naming the patches missing, and an input that changed since it was partitioned.
)";

const char* const status_usage = R"(gls status --work DIR [--json]

Prints the patch count, and per pass the patches solved and whether it is blended; with
--json one JSON line: {"work":..., "patches":N, "passes":[{"pass":1, "solved":K,
"blended":false}, ...]}.
)";

const char* const synth_usage = R"(gls synth SHAPE --vertices N --noise SIGMA --out NOISY.ply [options]

Writes a synthetic noisy scan and, with --clean, its ground truth (float x y z, triangles).
Shapes: torus, sphere, cube (sharp edges), sheet (open, one boundary loop), eight (the paper's
genus-2 "8" shape, meshed from an implicit surface with OpenVDB), and two parts triangulated
the way CAD exporters do it, with long thin triangles: plate (a block with six round
through-holes, its faces fanned from the corners) and cylinder (caps fanned from their
centres). The noise is Gaussian along the surface normal (on sharp edges, the mean of the
faces' normals), SIGMA in mean edge lengths. Grid shapes are written in a stream, so
hundreds of millions of vertices need no more memory than a few million.
)";

const char* const compare_help = R"(gls compare RESULT REFERENCE [--per-vertex OUT.ply]

RESULT and REFERENCE are PLY, OBJ, OFF or STL files.

Prints one JSON line. Lengths are in mean edge lengths of REFERENCE (_h) or in its
bounding-box diagonals (_diagonal):
  rms_h, max_h, rms_diagonal, max_diagonal   vertex-to-vertex distance (equal vertex counts)
  normal_angle_degrees   mean angle between corresponding face normals (same faces)
  volume_change_percent  enclosed volume change (both meshes closed)
  surface_rms_h, surface_max_h   distance from RESULT's vertices in faces to REFERENCE's faces
  mean_signed_offset_h   mean offset along REFERENCE's normals (negative = shrinkage; valid on
                         open scans, where volume is not)
Figures that do not apply are null.
)";

// Progress on stderr: on a terminal one line redrawn in place; in a batch log (--progress, or
// by default under Slurm or PBS) plain lines, one per phase and one at most every
// log_interval seconds during a long phase; otherwise nothing.
class Progress {
public:
    static constexpr double log_interval = 5;
    enum class Mode { off, terminal, log };
    static Mode mode_for(bool quiet, bool progress) {
        if (quiet) return Mode::off;
        if (::isatty(2)) return Mode::terminal;
        const bool batch = std::getenv("SLURM_JOB_ID") != nullptr || std::getenv("PBS_JOBID") != nullptr;
        return progress || batch ? Mode::log : Mode::off;
    }
    explicit Progress(Mode mode) : mode_(mode) {}
    void phase(const std::string& what) const {
        if (mode_ == Mode::off) return;
        if (in_line_) std::fputc('\n', stderr);
        in_line_ = false;
        phase_start_ = seconds();
        last_draw_ = phase_start_;
        stage_.clear();
        std::fprintf(stderr, "gls: %7.2f s  %s\n", phase_start_, what.c_str());
        std::fflush(stderr);
    }
    /// The share done, the rate and the time left: redrawn at most 5 times a second on a
    /// terminal, a line at most every log_interval seconds in a log.
    void fraction(const char* stage, double done) const {
        if (mode_ == Mode::off) return;
        const double now = seconds();
        // A phase may run stages one after the other (finding creases, then the solve): each
        // stage's rate and time left count from its own start.
        if (stage_ != stage) {
            stage_start_ = stage_.empty() ? phase_start_ : now;
            stage_ = stage;
        }
        if (now - last_draw_ < (mode_ == Mode::terminal ? 0.2 : log_interval) && done < 1) return;
        if (mode_ == Mode::log && done >= 1) return;  // the next phase line says so
        if (now - stage_start_ < 0.5) return;         // too soon for a rate
        last_draw_ = now;
        const double spent = now - stage_start_;
        const double left = done > 0 ? spent * (1 - done) / done : 0;
        std::fprintf(stderr, "%sgls: %7.2f s  %s %5.1f%%, %.1f%%/s, about %.0f s left%s",
                     mode_ == Mode::terminal ? "\r" : "", now, stage, 100 * done, spent > 0 ? 100 * done / spent : 0.0,
                     left, mode_ == Mode::terminal ? "   " : "\n");
        std::fflush(stderr);
        in_line_ = mode_ == Mode::terminal;
    }
    double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
    /// The run layer's callbacks, drawing on this.
    void attach(gls::RunOptions& options) const {
        options.phase = [this](const std::string& what) { phase(what); };
        options.progress = [this](const char* stage, double done) { fraction(stage, done); };
    }

private:
    Mode mode_;
    mutable bool in_line_ = false;
    mutable double phase_start_ = 0, last_draw_ = -1, stage_start_ = 0;
    mutable std::string stage_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

std::string number_text(double value, int significant = 6) {
    char text[40];
    std::snprintf(text, sizeof text, "%.*g", significant, value);
    return text;
}

// What every command that computes takes.
struct ProcessSettings {
    std::uint64_t memory_budget = 0;
    bool quiet = false;
    bool progress = false;
    Progress::Mode progress_mode() const { return Progress::mode_for(quiet, progress); }
};

void add_process_options(OptionTable& table, ProcessSettings& settings) {
    table.value("--threads", "N", "worker threads (default: all cores)",
                [](const std::string& option, const std::string& value) {
                    const std::uint64_t threads = parse_count(option, value);
                    if (threads == 0 || threads > 4096) throw UsageError("--threads must be between 1 and 4096");
                    omp_set_num_threads(static_cast<int>(threads));
                });
    table.value("--memory-budget", "SIZE",
                "peak resident memory of the whole process, e.g. 512M, 8G, 8GiB (powers of 1024) or 8GB (powers of "
                "1000) (default: a quarter of what the machine, "
                "its cgroup or the Slurm job allows). Scans whose in-core solve would need more are smoothed out of "
                "core.",
                [&settings](const std::string& option, const std::string& value) {
                    settings.memory_budget = parse_size(option, value);
                });
    table.flag("--quiet", "no progress and no summary line on stderr", [&settings] { settings.quiet = true; });
    table.flag("-q", "the same as --quiet", [&settings] { settings.quiet = true; });
    table.flag("--progress",
               "progress as plain lines for batch logs when stderr is no terminal: one per phase and one at most "
               "every 5 s with the share done and the time left (default under Slurm or PBS, i.e. when SLURM_JOB_ID "
               "or PBS_JOBID is set)",
               [&settings] { settings.progress = true; });
}

// `parse(name)` of a library name table (weights_from_name(), ...), its error as a usage error.
template <typename Parse>
auto named(Parse parse, const std::string& name) {
    try {
        return parse(name);
    } catch (const gls::InputError& e) {
        throw UsageError(std::string("--") + e.what());
    }
}

// The paper's options, in the terms of gls smooth.
void add_smoothing_options(OptionTable& table, gls::RunOptions& run, bool staged) {
    gls::SmoothOptions& options = run.patches.smooth;
    const gls::SmoothOptions defaults;
    table.value("--lambda", "L",
                "barycenter weight lambda: auto (the default), a number" + std::string(staged ? "" : ", or sure") +
                    ". Larger keeps more detail, smaller smooths more. Paper: 0.3 bird, 0.1 \"8\" shape, 0.06 "
                    "dragon, 0.05 Venus, 0.03 dog.\nauto: from the noise the scan shows, " +
                    number_text(gls::noise_lambda_scale) + " / noise (in mean edge lengths) within [" +
                    number_text(defaults.barycenter_weight) +
                    ", 1]: lighter noise is smoothed less; from 0.18 h of noise up, and on CAD fans, " +
                    number_text(defaults.barycenter_weight) + "." +
                    (staged ? std::string()
                            : "\nsure (in core only): the lambda from 0.02 to 0.5 with the least estimated error "
                              "along the normals (Stein's unbiased risk estimate; 2-7x the time).") +
                    "\nBelow " + number_text(gls::min_barycenter_weight) +
                    " (and at 0) every connected component needs a feature or fixed vertex; out of core it must be "
                    "at least " +
                    number_text(gls::min_barycenter_weight) + ".",
                [&options, &run, staged](const std::string& option, const std::string& value) {
                    if (value == "sure" && staged)
                        throw UsageError(option +
                                         " sure solves over the whole mesh, which a staged run never holds; "
                                         "use auto or a number");
                    run.lambda_rule = value == "auto"   ? gls::LambdaRule::noise
                                      : value == "sure" ? gls::LambdaRule::risk
                                                        : gls::LambdaRule::given;
                    if (run.lambda_rule != gls::LambdaRule::given) return;
                    try {
                        options.barycenter_weight = parse_double(option, value);
                    } catch (const UsageError&) {
                        throw UsageError(option + ": '" + value + "' is not a number" +
                                         (staged ? " or auto" : ", auto or sure"));
                    }
                });
    table.value("--omega", "W",
                "feature-vertex weight omega (default " + number_text(defaults.feature_weight) +
                    ": features almost interpolated; 1 lets them drift)",
                [&options](const std::string& option, const std::string& value) {
                    options.feature_weight = parse_double(option, value);
                });
    table.value("--features", "SPEC",
                std::string(staged ? "none (default) | auto | FILE | prop:NAME"
                                   : "none (default) | auto | pinned-auto | FILE | prop:NAME") +
                    "\nauto: find sharp creases on filtered face normals, confirmed on the raw geometry, and keep "
                    "them sharp while their noise is removed (3-5x the time of plain GLS);" +
                    (staged ? ""
                            : "\npinned-auto: the paper's feature vertices (normal cone and multi-scale surface "
                              "variation), held at their noisy positions; in core only;") +
                    "\nFILE: one 0-based vertex index per line ('#' comments allowed);\nprop:NAME: vertices whose "
                    "PLY property NAME is non-zero",
                [&run](const std::string&, const std::string& value) { run.features = value; });
    table.value("--fixed", "FILE", "vertices (same file format) held exactly where they are",
                [&run](const std::string&, const std::string& value) { run.fixed_file = value; });
    table.value("--confidence", "NAME",
                "PLY vertex property (scanner confidence, quality, intensity; >= 0) that weights each vertex's data "
                "terms: low-confidence vertices are smoothed more (normalised to a mean of 1, so lambda keeps its "
                "meaning)",
                [&run](const std::string&, const std::string& value) { run.confidence = value; });
    table.value(
        "--weights", "W",
        "auto (default) | uniform | cotangent | edge | smoothed-cotangent : umbrella weights, normalised to "
        "1. auto: uniform (the paper's, best on scans), or smoothed-cotangent (cotangent weights of a copy "
        "smoothed twice) when over 10% of the faces are long thin triangles, as CAD exports have",
        [&options](const std::string&, const std::string& w) { options.weights = named(gls::weights_from_name, w); });
    if (!staged)
        table.value("--solver", "S",
                    "cg (default, Jacobi-preconditioned conjugate gradients) | direct (sparse Cholesky: exact, slow "
                    "and memory-hungry on big scans; in core only)",
                    [&options](const std::string&, const std::string& s) {
                        if (s == "cg") options.solver = gls::SolverKind::conjugate_gradient;
                        else if (s == "direct") options.solver = gls::SolverKind::direct;
                        else throw UsageError("--solver: '" + s + "' is not cg or direct");
                    });
    table.value("--preconditioner", "P",
                "auto (default: ic below lambda 0.02, else jacobi) | jacobi (the diagonal, matrix free) | ic "
                "(incomplete Cholesky IC(0) of the assembled matrix: about 5x fewer iterations at lambda 0.01, a "
                "setup of a few Jacobi solves' worth, sequential within a patch)",
                [&options](const std::string&, const std::string& k) {
                    options.preconditioner = named(gls::preconditioner_from_name, k);
                });
    table.value("--tolerance", "T",
                "CG relative residual to stop at (default " + number_text(defaults.tolerance) +
                    ": within 1e-4 mean edge lengths of the direct solve on real scans)",
                [&options](const std::string& option, const std::string& value) {
                    options.tolerance = parse_double(option, value);
                });
    table.value("--max-iterations", "N", "CG iteration cap (default " + std::to_string(defaults.max_iterations) + ")",
                [&options](const std::string& option, const std::string& value) {
                    options.max_iterations = static_cast<std::int64_t>(parse_count(option, value));
                });
    table.flag("--no-boundary",
               "do not smooth open boundaries as curves first (they then move like interior vertices and are pulled "
               "inwards)",
               [&options] { options.smooth_boundaries = false; });
    table.flag("--no-fan-rims",
               "on a CAD fan (over 10% long thin triangles), do not smooth the fanned faces' outlines (hole rims, cap "
               "edges) as curves first (GLS then widens holes and shrinks the part)",
               [&options] { options.smooth_fan_rims = false; });
    table.flag("--ascii", "output encoding ASCII (default: the input's)",
               [&run] { run.output_format = static_cast<int>(gls::PlyFormat::ascii); });
    table.flag("--binary", "output encoding binary little endian (default: the input's)",
               [&run] { run.output_format = static_cast<int>(gls::PlyFormat::binary_little_endian); });
}

// How the patches are made, out of core.
void add_patch_options(OptionTable& table, gls::RunOptions& run) {
    gls::PatchOptions& patches = run.patches;
    table.value("--patch-vertices", "N",
                "core vertices per patch (default: from the budget and the scan's size, at most 2000000 (gls "
                "partition: 200000), at least 4 patches; never from --threads)",
                [&patches](const std::string& option, const std::string& value) {
                    patches.patch_vertices = parse_count(option, value);
                    if (patches.patch_vertices == 0) throw UsageError("--patch-vertices must be at least 1");
                });
    table.value(
        "--halo-rings", "R",
        "halo width in rings (default ceil(4.8 / sqrt(lambda)): " + std::to_string(gls::default_halo_rings(0.05)) +
            " at lambda 0.05, " + std::to_string(gls::default_halo_rings(0.01)) +
            " at 0.01, for about 1e-4 mean edge lengths in one pass; --features auto adds the " +
            std::to_string(gls::crease_rings(gls::CreaseOptions{}) + 1) +
            " rings its crease test reads, and a halo given here should too)",
        [&patches](const std::string& option, const std::string& value) {
            const std::uint64_t rings = parse_count(option, value);
            if (rings < 1 || rings > 100000) throw UsageError("--halo-rings must be between 1 and 100000");
            patches.halo_rings = static_cast<int>(rings);
        });
    table.value("--passes", "K",
                "additive Schwarz passes: rims from the previous blended result (default 1; more passes converge to "
                "the global solution for any halo)",
                [&patches](const std::string& option, const std::string& value) {
                    const std::uint64_t passes = parse_count(option, value);
                    if (passes < 1 || passes > 1000) throw UsageError("--passes must be between 1 and 1000");
                    patches.passes = static_cast<int>(passes);
                });
}

void add_report_option(OptionTable& table, std::string& report_file) {
    table.value("--report", "FILE",
                "write the run's figures as JSON (counts, mode, patches, halo_rings, passes, iterations, residual, "
                "seconds per phase, warnings, peak_rss_bytes; README lists them)",
                [&report_file](const std::string&, const std::string& value) { report_file = value; });
}

void add_work_option(OptionTable& table, std::string& work) {
    table.value("--work", "DIR", "the staged run's work directory",
                [&work](const std::string&, const std::string& value) { work = value; });
}

// Contradictions the options alone show (usage errors, exit status 2).
void validate(const gls::RunOptions& run, bool staged) {
    const gls::SmoothOptions& options = run.patches.smooth;
    if (run.mode == gls::RunMode::out_of_core && options.solver == gls::SolverKind::direct)
        throw UsageError("--solver direct runs in core only (out of core, patches are solved by CG)");
    if (!(options.barycenter_weight >= 0)) throw UsageError("--lambda must be >= 0");
    if (!(options.feature_weight >= 0)) throw UsageError("--omega must be >= 0");
    if (run.features == "auto" && options.solver == gls::SolverKind::direct)
        throw UsageError("--features auto and --solver direct exclude each other (the crease rows are solved by CG)");
    if (run.features == "auto" && options.preconditioner == gls::Preconditioner::incomplete_cholesky)
        throw UsageError(
            "--features auto and --preconditioner ic exclude each other (the crease rows couple x, y and z; "
            "CG uses 3 x 3 block Jacobi)");
    if (!(options.tolerance > 0)) throw UsageError("--tolerance must be > 0");
    if (run.features.empty() || run.features == "prop:")
        throw UsageError("--features: expected none, auto, pinned-auto, FILE or prop:NAME");
    if (run.features == "pinned-auto" && (staged || run.mode == gls::RunMode::out_of_core))
        throw UsageError(std::string("--features pinned-auto needs the whole mesh in memory") +
                         (staged ? ", which a staged or MPI run never holds" : " (--in-core)") +
                         "; --features auto (creases) works everywhere, or give features as FILE or prop:NAME");
}

// "1 patch", "3 patches".
std::string counted(long long count, const char* one, const char* many) {
    return std::to_string(count) + " " + (count == 1 ? one : many);
}

std::string fixed_text(double value, int digits) {
    char text[64];
    std::snprintf(text, sizeof text, "%.*f", digits, value);
    return text;
}

void refuse_report_on_stdout(const std::string& out, const std::string& report_file) {
    if (!report_file.empty() && gls::descriptor_of_path(out) == 1 && gls::descriptor_of_path(report_file) == 1)
        throw UsageError("--report - and OUT - would both write standard output; give the report a file");
}

void write_report(const std::string& path, const gls::RunReport& report) {
    gls::OutputFile file(path);
    const std::string text = gls::report_json(report) + "\n";
    file.write(text.data(), text.size());
    file.commit();
}

// The report file, the summary line and the warnings of a run.
void finish_run(const gls::RunReport& r, const std::string& report_file, bool quiet, const Progress& progress) {
    if (r.out_of_core) progress.phase("done");
    if (!report_file.empty()) write_report(report_file, r);
    if (!quiet) {
        const std::string decoded =
            r.faces_from == "face" || r.faces_from == "none" ? "" : " (triangles from " + r.faces_from + ")";
        std::string line =
            "gls: " + counted(r.vertices, "vertex", "vertices") + ", " + counted(r.faces, "face", "faces") + decoded +
            (r.welded_corners ? " (" + counted(r.welded_corners, "STL corner", "STL corners") + " welded)" : "") +
            ", noise " + fixed_text(r.noise_h, 3) + " h, " + "lambda " + number_text(r.lambda, 3) +
            (r.lambda_rule == gls::LambdaRule::given
                 ? std::string(", ")
                 : std::string(" (") + gls::lambda_rule_name(r.lambda_rule) + "), ") +
            (r.weights == gls::LaplacianWeights::uniform ? ""
                                                         : gls::weights_name(r.weights) + std::string(" weights, "));
        if (r.rim_vertices > 0)
            line += counted(r.rim_vertices, "fan rim vertex", "fan rim vertices") + " held (lambda " +
                    number_text(r.rim_lambda, 3) + "), ";
        if (r.out_of_core)
            line += "out of core in " + counted(r.patches, "patch", "patches") + " (halo " +
                    counted(r.halo_rings, "ring", "rings") + ", " + counted(r.passes, "pass", "passes") + "), up to " +
                    counted(r.max_iterations, "iteration", "iterations");
        else
            line += counted(r.feature_vertices, "feature vertex", "feature vertices") + ", " +
                    counted(r.boundary_vertices, "boundary vertex", "boundary vertices") + ", " +
                    counted(r.crease_sides, "crease side", "crease sides") + ", solver " +
                    (r.direct ? "direct" : "cg") + ", " + counted(r.max_iterations, "iteration", "iterations");
        char tail[64];
        std::snprintf(tail, sizeof tail, ", residual %.2e, %.2f s", r.residual, r.seconds.total);
        std::fprintf(stderr, "%s%s\n", line.c_str(), tail);
        if (!r.work_directory.empty()) std::fprintf(stderr, "gls: work files kept in %s\n", r.work_directory.c_str());
    }
    for (const std::string& warning : r.warnings) std::fprintf(stderr, "gls: warning: %s\n", warning.c_str());
}

int run_smooth(Arguments& args, const gls::MpiSession& mpi) {
    gls::RunOptions run;
    ProcessSettings process;
    std::string report_file;
    OptionTable table;
    table.heading("Options (defaults are the paper's, with lambda from the noise):");
    add_smoothing_options(table, run, false);
    add_process_options(table, process);
    auto set_mode = [&run](gls::RunMode mode) {
        if (run.mode != gls::RunMode::automatic && run.mode != mode)
            throw UsageError("--in-core and --out-of-core exclude each other");
        run.mode = mode;
    };
    table.flag("--in-core", "solve the whole mesh as one system, whatever its size",
               [set_mode] { set_mode(gls::RunMode::in_core); });
    table.flag("--out-of-core",
               "stream the scan through spill files: overlapping patches with held rims, solved in parallel and "
               "blended back (partition of unity); memory stays within --memory-budget for any input size",
               [set_mode] { set_mode(gls::RunMode::out_of_core); });
    table.value("--tmp", "DIR",
                "where temporaries and out-of-core spill files go (default $TMPDIR or /tmp); a fresh directory "
                "inside it is removed at the end",
                [&run](const std::string&, const std::string& value) { run.work_directory = value; });
    table.flag("--keep-work", "keep that directory (its path is printed)", [&run] { run.keep_work = true; });
    add_patch_options(table, run);
    add_report_option(table, report_file);
    table.value("--options", "REPORT.json",
                "replay the options a run's --report recorded; options given here take precedence",
                [](const std::string&, const std::string&) {});
    // Replayed options go first, so that the user's own come after them.
    if (const std::string replay = args.take("--options"); !replay.empty()) {
        try {
            args.prepend(replayed_arguments(replay, args.remaining()));
        } catch (UsageError& e) {
            e.command = "smooth";
            throw;
        }
    }
    std::vector<std::string> files;
    if (!table.parse(args, "smooth", smooth_usage, files)) return 0;
    if (files.size() != 2) throw UsageError("smooth needs IN and OUT (PLY, OBJ, OFF or STL)");
    refuse_report_on_stdout(files[1], report_file);
    run.memory_budget = process.memory_budget;
    const bool group = mpi.size() > 1;
    validate(run, group);
    if (group && run.patches.smooth.solver == gls::SolverKind::direct)
        throw UsageError("--solver direct runs in core only (an MPI run is out of core)");
    const Progress progress(mpi.rank() != 0 ? Progress::Mode::off : process.progress_mode());
    progress.attach(run);
    const gls::RunReport report =
        group ? gls::smooth_file_in_group(mpi, files[0], files[1], run) : gls::smooth_file(files[0], files[1], run);
    if (mpi.rank() == 0) finish_run(report, report_file, process.quiet, progress);
    return 0;
}

int run_partition(Arguments& args) {
    gls::RunOptions run;
    ProcessSettings process;
    std::string work;
    OptionTable table;
    table.heading("Options (those of gls smooth):");
    add_work_option(table, work);
    add_smoothing_options(table, run, true);
    add_patch_options(table, run);
    add_process_options(table, process);
    std::string checked;
    gls::for_each_smoothing_field(run.patches.smooth,
                                  [&](const char*, const char* what, auto&) { checked += what + std::string(", "); });
    checked += "halo, passes, output encoding, feature or fixed vertices, patch size";
    std::string usage = partition_usage;
    usage.replace(usage.find("@CHECKED@"), 9, checked);
    std::vector<std::string> plain;
    if (!table.parse(args, "partition", usage.c_str(), plain)) return 0;
    if (work.empty()) throw UsageError("--work DIR is needed");
    if (plain.size() != 1) throw UsageError("partition needs one input file IN.ply");
    validate(run, true);
    run.memory_budget = process.memory_budget;
    const Progress progress(process.progress_mode());
    progress.attach(run);
    const std::uint32_t patches = gls::partition_file(plain[0], work, run);
    progress.phase("done");
    std::printf("%u\n", patches);
    if (!process.quiet) std::fprintf(stderr, "gls: %s: %u patches\n", work.c_str(), patches);
    return 0;
}

std::uint32_t environment_number(const char* name, bool& found) {
    const char* value = std::getenv(name);
    found = value && *value;
    return found ? static_cast<std::uint32_t>(parse_count(name, value)) : 0;
}

// Shard I of N: from --shard, else from the scheduler's array task (Slurm, PBS, Kubernetes).
std::pair<std::uint32_t, std::uint32_t> shard_of(const std::string& shard_text, std::uint64_t shards_option) {
    std::uint32_t shard = 0, shards = 1;
    bool found = false;
    if (!shard_text.empty()) {
        const auto slash = shard_text.find('/');
        if (slash == std::string::npos) throw UsageError("--shard: expected I/N, e.g. 0/4");
        shard = static_cast<std::uint32_t>(parse_count("--shard", shard_text.substr(0, slash)));
        shards = static_cast<std::uint32_t>(parse_count("--shard", shard_text.substr(slash + 1)));
    } else if (shard = environment_number("SLURM_ARRAY_TASK_ID", found); found) {
        // --array=MIN-MAX:STEP numbers the tasks MIN, MIN + STEP, ...
        bool have = false;
        const std::uint32_t first = environment_number("SLURM_ARRAY_TASK_MIN", have);
        std::uint32_t step = environment_number("SLURM_ARRAY_TASK_STEP", have);
        if (!have || step == 0) step = 1;
        if (shard < first || (shard - first) % step != 0)
            throw UsageError("SLURM_ARRAY_TASK_ID " + std::to_string(shard) + " is not SLURM_ARRAY_TASK_MIN " +
                             std::to_string(first) + " plus a multiple of SLURM_ARRAY_TASK_STEP " +
                             std::to_string(step));
        shard = (shard - first) / step;
        shards = environment_number("SLURM_ARRAY_TASK_COUNT", have);
        if (!have) shards = static_cast<std::uint32_t>(shards_option);
    } else if (shard = environment_number("PBS_ARRAY_INDEX", found); found) {
        shards = static_cast<std::uint32_t>(shards_option);
    } else if (shard = environment_number("JOB_COMPLETION_INDEX", found); found) {
        shards = static_cast<std::uint32_t>(shards_option);
    } else if (shards_option) {
        throw UsageError("--shards N needs a shard index from --shard or the scheduler's environment");
    }
    if (shards == 0) throw UsageError("the shard count is unknown: give --shards N");
    if (shard >= shards)
        throw UsageError("shard " + std::to_string(shard) + " is not below the shard count " + std::to_string(shards));
    return {shard, shards};
}

int run_solve_patches(Arguments& args) {
    std::string work, shard_text;
    std::uint64_t pass = 1, shards_option = 0;
    ProcessSettings process;
    OptionTable table;
    table.heading("Options:");
    add_work_option(table, work);
    table.value("--shard", "I/N", "shard I (0-based) of N",
                [&shard_text](const std::string&, const std::string& value) { shard_text = value; });
    table.value("--shards", "N", "the shard count, with the index from the scheduler's environment",
                [&shards_option](const std::string& option, const std::string& value) {
                    shards_option = parse_count(option, value);
                });
    table.value("--pass", "P", "the pass to solve (default 1)",
                [&pass](const std::string& option, const std::string& value) { pass = parse_count(option, value); });
    add_process_options(table, process);
    std::vector<std::string> plain;
    if (!table.parse(args, "solve-patches", solve_patches_usage, plain)) return 0;
    if (work.empty()) throw UsageError("--work DIR is needed");
    if (!plain.empty()) throw UsageError("solve-patches: unexpected argument '" + plain[0] + "'");
    const auto [shard, shards] = shard_of(shard_text, shards_option);
    if (pass < 1 || pass > 1000) throw UsageError("--pass must be between 1 and 1000");
    gls::RunOptions run;
    run.memory_budget = process.memory_budget;
    const Progress progress(process.progress_mode());
    progress.attach(run);
    gls::solve_shard(work, static_cast<int>(pass), shard, shards, run);
    progress.phase("done");
    if (!process.quiet)
        std::fprintf(stderr, "gls: %s: pass %llu, shard %u of %u solved\n", work.c_str(),
                     static_cast<unsigned long long>(pass), shard, shards);
    return 0;
}

int run_blend(Arguments& args) {
    std::string work, report_file;
    std::uint64_t pass = 0;
    ProcessSettings process;
    OptionTable table;
    table.heading("Options:");
    add_work_option(table, work);
    table.value("--pass", "P", "the pass to blend (default: the last)",
                [&pass](const std::string& option, const std::string& value) { pass = parse_count(option, value); });
    add_report_option(table, report_file);
    add_process_options(table, process);
    std::vector<std::string> plain;
    if (!table.parse(args, "blend", blend_usage, plain)) return 0;
    if (work.empty()) throw UsageError("--work DIR is needed");
    if (plain.size() > 1) throw UsageError("blend takes at most one output file");
    if (!plain.empty()) refuse_report_on_stdout(plain[0], report_file);
    const gls::StreamStatus status = gls::stream_status(work);
    if (pass == 0) pass = static_cast<std::uint64_t>(status.passes);
    if (plain.empty() && pass == static_cast<std::uint64_t>(status.passes))
        throw UsageError("blend of the last pass needs OUT.ply");
    gls::RunOptions run;
    run.memory_budget = process.memory_budget;
    const Progress progress(process.progress_mode());
    progress.attach(run);
    const gls::RunReport report = gls::blend_file(work, static_cast<int>(pass), plain.empty() ? "" : plain[0], run);
    if (!plain.empty()) finish_run(report, report_file, process.quiet, progress);
    return 0;
}

int run_status(Arguments& args) {
    std::string work;
    bool json = false;
    OptionTable table;
    table.heading("Options:");
    add_work_option(table, work);
    table.flag("--json", "one JSON line instead of text (for scripts and job monitors)", [&json] { json = true; });
    std::vector<std::string> plain;
    if (!table.parse(args, "status", status_usage, plain)) return 0;
    if (work.empty()) throw UsageError("--work DIR is needed");
    if (!plain.empty()) throw UsageError("status: unexpected argument '" + plain[0] + "'");
    const gls::StreamStatus status = gls::stream_status(work);
    if (json) {
        gls::JsonArray passes;
        for (int pass = 1; pass <= status.passes; ++pass)
            passes.object(gls::JsonObject()
                              .integer("pass", pass)
                              .count("solved", status.finished[pass - 1])
                              .boolean("blended", status.blended[pass - 1]));
        std::printf("%s\n", gls::JsonObject()
                                .text("work", work)
                                .count("patches", status.patches)
                                .array("passes", passes)
                                .str()
                                .c_str());
        return 0;
    }
    std::printf("%s: %s, %s\n", work.c_str(), counted(status.patches, "patch", "patches").c_str(),
                counted(status.passes, "pass", "passes").c_str());
    for (int pass = 1; pass <= status.passes; ++pass)
        std::printf("pass %d: %u/%u patches solved, %s\n", pass, status.finished[pass - 1], status.patches,
                    status.blended[pass - 1] ? "blended" : "not blended");
    return 0;
}

int run_synth(Arguments& args) {
    gls::SynthOptions options;
    const gls::SynthOptions defaults;
    std::string out, clean;
    OptionTable table;
    table.heading("Options:");
    table.value(
        "--vertices", "N", "approximate vertex count (default " + std::to_string(defaults.vertices) + ")",
        [&](const std::string& option, const std::string& value) { options.vertices = parse_count(option, value); });
    table.value(
        "--noise", "SIGMA",
        "noise standard deviation in mean edge lengths (default " + number_text(defaults.noise) + ")",
        [&](const std::string& option, const std::string& value) { options.noise = parse_double(option, value); });
    table.value("--out", "FILE", "noisy mesh (required)",
                [&](const std::string&, const std::string& value) { out = value; });
    table.value("--clean", "FILE", "ground-truth mesh (same vertices and faces, no noise)",
                [&](const std::string&, const std::string& value) { clean = value; });
    table.value(
        "--seed", "S", "random seed (default " + std::to_string(defaults.seed) + ")",
        [&](const std::string& option, const std::string& value) { options.seed = parse_count(option, value); });
    table.flag("--ascii", "ASCII instead of binary little-endian PLY", [&] { options.format = gls::PlyFormat::ascii; });
    std::vector<std::string> plain;
    if (!table.parse(args, "synth", synth_usage, plain)) return 0;
    if (plain.empty()) throw UsageError("synth needs a SHAPE (torus, sphere, cube, sheet, eight)");
    if (plain.size() > 1) throw UsageError("synth: unexpected argument '" + plain[1] + "'");
    if (out.empty()) throw UsageError("synth needs --out NOISY.ply");
    try {
        options.shape = gls::parse_shape(plain[0]);
    } catch (const gls::Error& e) {
        throw UsageError(e.what());
    }
    if (options.vertices < 4) throw UsageError("--vertices must be at least 4");
    if (!(options.noise >= 0)) throw UsageError("--noise must be >= 0");
    const gls::SynthReport report = gls::write_synthetic(options, out, clean);
    std::fprintf(stderr, "gls: %s: %llu vertices, %llu faces, mean edge length %.6g, noise %.3g h\n", plain[0].c_str(),
                 static_cast<unsigned long long>(report.vertices), static_cast<unsigned long long>(report.faces),
                 report.mean_edge_length, options.noise);
    return 0;
}

const char* const render_help = R"(gls render IN [MORE...] --out PICTURE.png [options]

Draws each mesh (PLY, OBJ, OFF or STL) into one PNG, side by side under the same camera (an
orthographic view that frames them all), flat-shaded and lit from the camera, so that noise and
its removal show: `gls render noisy.ply smooth.ply --out before_after.png`. A PLY is streamed:
its positions are kept as floats and its faces drawn as they are read, so a scan of any size
is drawn. No display or GPU is needed.
)";

int run_render(Arguments& args) {
    std::vector<std::string> files;
    std::string out;
    gls::RenderOptions options;
    OptionTable table;
    table.value("--out", "PNG", "the picture to write",
                [&](const std::string&, const std::string& value) { out = value; });
    table.value("--view", "V", "front, back, left, right, top, bottom, iso (default) or AZIMUTH,ELEVATION in degrees",
                [&](const std::string&, const std::string& value) {
                    try {
                        gls::parse_view(value, options);
                    } catch (const gls::Error& e) {
                        throw UsageError(std::string("--view: ") + e.what());
                    }
                });
    table.value("--up", "AXIS", "x, y (default, as scans) or z (terrain, CAD): the axis drawn upwards",
                [&](const std::string&, const std::string& value) {
                    if (value != "x" && value != "y" && value != "z") throw UsageError("--up: x, y or z");
                    options.up_axis = value[0] - 'x';
                });
    table.value(
        "--size", "WxH", "pixels of each panel (default 640x640)", [&](const std::string&, const std::string& value) {
            int w = 0, h = 0;
            char end = 0;
            if (std::sscanf(value.c_str(), "%dx%d%c", &w, &h, &end) != 2 || w < 16 || h < 16 || w > 16384 || h > 16384)
                throw UsageError("--size: WIDTHxHEIGHT, 16 to 16384 each (e.g. 800x600)");
            options.width = w;
            options.height = h;
        });
    table.value("--colour", "C",
                "shade (default, grey); displacement (each panel after the first coloured by how far its vertices "
                "moved from the first's, with a colour bar in model units); quality (the vertex property 'quality', "
                "e.g. from gls compare --per-vertex: signed, blue below 0, red above)",
                [&](const std::string&, const std::string& value) {
                    if (value == "shade") options.colour = gls::RenderColour::shade;
                    else if (value == "displacement") options.colour = gls::RenderColour::displacement;
                    else if (value == "quality") options.colour = gls::RenderColour::quality;
                    else throw UsageError("--colour: shade, displacement or quality");
                });
    if (!table.parse(args, "render", render_help, files)) return 0;
    if (files.empty()) throw UsageError("render needs at least one mesh");
    if (out.empty()) throw UsageError("render needs --out PICTURE.png");
    const gls::RenderReport report = gls::render_meshes(files, out, options);
    std::fprintf(stderr, "gls: %s: %s, %llu triangles drawn%s\n", out.c_str(),
                 counted(static_cast<long long>(files.size()), "panel", "panels").c_str(),
                 static_cast<unsigned long long>(report.triangles),
                 options.colour == gls::RenderColour::shade
                     ? ""
                     : (", colour bar to " + fixed_text(report.colour_max, 4)).c_str());
    return 0;
}

int run_compare(Arguments& args) {
    std::vector<std::string> files;
    std::string per_vertex;
    OptionTable table;
    table.value("--per-vertex", "OUT.ply",
                "RESULT with each vertex's signed distance to REFERENCE's surface (model units, negative inside) "
                "as vertex property 'quality', which MeshLab and CloudCompare colour-map",
                [&](const std::string&, const std::string& value) { per_vertex = value; });
    if (!table.parse(args, "compare", compare_help, files)) return 0;
    if (files.size() != 2) throw UsageError("compare needs RESULT and REFERENCE");
    // RESULT is read once (it may be standard input), as PLY records when they are written back.
    const bool keep_records = !per_vertex.empty() && gls::mesh_format_of(files[0]) == gls::MeshFormat::ply;
    gls::PlyFile records = keep_records ? gls::read_ply(files[0]) : gls::PlyFile();
    const gls::Mesh result = keep_records ? gls::extract_mesh(records, files[0]) : gls::read_mesh_file(files[0]);
    const gls::Mesh reference = gls::read_mesh_file(files[1]);
    std::vector<double> distances;
    const gls::Comparison comparison =
        gls::compare_meshes(result, reference, per_vertex.empty() ? nullptr : &distances);
    if (!per_vertex.empty()) {
        gls::PlyFile ply = keep_records ? std::move(records) : gls::ply_of_mesh(result, result.positions);
        gls::set_vertex_property(ply, "quality", distances, files[0]);
        gls::write_ply(ply, per_vertex, ply.format);
    }
    std::printf("%s\n", gls::to_json(comparison).c_str());
    return 0;
}

int run_command(int argc, char** argv, const gls::MpiSession& mpi) {
    if (argc < 2) throw UsageError("no command given");
    const std::string command = argv[1];
    Arguments args(argc, argv, 2);
    if (command == "--help" || command == "-h" || command == "help") {
        std::fputs(main_help, stdout);
        return 0;
    }
    if (command == "--version") {
#ifdef GLS_MPI
        const char* mpi_part = "with MPI";
#else
        const char* mpi_part = "without MPI";
#endif
#ifdef GLS_PYTHON
        const char* python_part = "with the Python module";
#else
        const char* python_part = "without the Python module";
#endif
        std::printf("gls %s (commit %s, %s, %s)\n", GLS_VERSION, gls_commit(), mpi_part, python_part);
        return 0;
    }
    const std::map<std::string, std::function<int()>> commands = {
        {"smooth", [&] { return run_smooth(args, mpi); }},  {"synth", [&] { return run_synth(args); }},
        {"compare", [&] { return run_compare(args); }},     {"render", [&] { return run_render(args); }},
        {"partition", [&] { return run_partition(args); }}, {"solve-patches", [&] { return run_solve_patches(args); }},
        {"blend", [&] { return run_blend(args); }},         {"status", [&] { return run_status(args); }}};
    const auto found = commands.find(command);
    if (found == commands.end()) {
        std::vector<std::string> names;
        for (const auto& entry : commands) names.push_back(entry.first);
        const std::string near = closest(command, names);
        throw UsageError("unknown command '" + command + "'" + (near.empty() ? "" : " (did you mean " + near + "?)"));
    }
    try {
        return found->second();
    } catch (UsageError& e) {
        e.command = command;
        throw;
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (gls::wants_huge_pages(argc, argv)) gls::reexec_with_huge_pages(argv);
    gls::tune_allocator();
    std::unique_ptr<const gls::MpiSession> session;
    try {
        session = std::make_unique<const gls::MpiSession>(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "gls: %s\n", e.what());
        return 1;
    }
    const gls::MpiSession& mpi = *session;
    gls::remove_temporaries_on_signals();
    try {
        const int status = run_command(argc, argv, mpi);
        gls::finish_signal_cleanup();  // a signal's cleanup under way ends the process, not us
        return status;
    } catch (const UsageError& e) {
        std::fprintf(stderr, "gls: %s\n(see gls %s%s--help)\n", e.what(), e.command.c_str(),
                     e.command.empty() ? "" : " ");
        return 2;
    } catch (const std::bad_alloc&) {
        gls::finish_signal_cleanup();
        std::fprintf(stderr, "gls: out of memory\n");
        return 1;
    } catch (const gls::PeerFailure&) {
        gls::finish_signal_cleanup();  // the failing process said why
        return 1;
    } catch (const std::exception& e) {
        gls::finish_signal_cleanup();
        std::fprintf(stderr, "gls: %s\n", e.what());
        return 1;
    }
}
