// gls command-line tool: a thin layer over the io, solve and tools libraries.
#include <omp.h>
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "huge_pages.h"
#include "mpi.h"
#include "io/files.h"
#include "json.h"
#include "io/ply.h"
#include "solve/gls.h"
#include "stream/stream.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {


struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

const char* const main_help = R"(gls - Global Laplacian Smoothing of triangle-mesh scans (Ji, Liu, Wang 2005)

Usage:
  gls smooth IN.ply OUT.ply [options]   remove scanner noise without shrinking the scan
  gls synth SHAPE --vertices N --noise SIGMA --out NOISY.ply [--clean CLEAN.ply]
                                        make a synthetic noisy scan with ground truth
  gls compare RESULT.ply REFERENCE.ply  print figures of RESULT against REFERENCE (JSON)
  gls partition IN.ply --work DIR [options]      staged runs for clusters and batch
  gls solve-patches --work DIR --shard I/N       schedulers: partition once, solve shards
  gls blend --work DIR OUT.ply                   anywhere in any order, blend once
  gls status --work DIR
  gls --help | gls COMMAND --help | gls --version

Exit status: 0 success, 1 bad input or failure, 2 bad usage.
)";

const char* const smooth_help = R"(gls smooth IN.ply OUT.ply [options]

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

Options (defaults are the paper's):
  --lambda L         barycenter weight lambda (default 0.05). Larger keeps more detail, smaller
                     smooths more. Paper: 0.3 bird, 0.1 "8" shape, 0.06 dragon, 0.05 Venus,
                     0.03 dog. Below 1e-4 (and at 0) every connected component needs a
                     feature or fixed vertex; out of core it must be at least 1e-4.
  --omega W          feature-vertex weight omega (default 5: features almost interpolated;
                     1 lets them drift)
  --features SPEC    none (default) | auto | FILE | prop:NAME
                     auto: detect sharp edges and corners (normal cone and multi-scale
                     surface variation at 4 and 8 mean edge lengths, above the noise);
                     FILE: one 0-based vertex index per line ('#' comments allowed);
                     prop:NAME: vertices whose PLY property NAME is non-zero
  --fixed FILE       vertices (same file format) held exactly where they are
  --weights W        uniform (default) | cotangent | edge : umbrella weights, normalised to 1
  --solver S         cg (default, Jacobi-preconditioned conjugate gradients) | direct
                     (sparse Cholesky: exact, slow and memory-hungry on big scans)
  --preconditioner P auto (default: ic below lambda 0.02, else jacobi) | jacobi (the
                     diagonal, matrix free) | ic (incomplete Cholesky IC(0) of the assembled
                     matrix: about 5x fewer iterations at lambda 0.01, a setup of a few
                     Jacobi solves' worth, sequential within a patch)
  --tolerance T      CG relative residual to stop at (default 1e-9: within
                     1e-4 mean edge lengths of the direct solve on real scans)
  --max-iterations N CG iteration cap (default 10000)
  --no-boundary      do not smooth open boundaries as curves first (they then move like
                     interior vertices and are pulled inwards)
  --threads N        worker threads (default: all cores)
  --ascii | --binary output encoding (default: the input's; --binary = little endian)
  --memory-budget SIZE  peak resident memory of the whole process, e.g. 512M, 8G (default:
                     a quarter of what the machine, its cgroup or the Slurm job allows).
                     Scans whose in-core solve would need more are smoothed out of core.
  --in-core          solve the whole mesh as one system, whatever its size
  --out-of-core      stream the scan through spill files: overlapping patches with held rims,
                     solved in parallel and blended back (partition of unity); memory stays
                     within --memory-budget for any input size
  --tmp DIR          where out-of-core spill files go (default $TMPDIR or /tmp); a fresh
                     directory inside it is removed at the end
  --keep-work        keep that directory (its path is printed)
  --patch-vertices N core vertices per patch (default: from the budget and the scan's size,
                     at most 200000, at least 10 patches; never from --threads)
  --halo-rings R     halo width in rings (default ceil(4.8 / sqrt(lambda)): 22 at lambda
                     0.05, 48 at 0.01, for about 1e-4 mean edge lengths in one pass)
  --passes K         additive Schwarz passes: rims from the previous blended result
                     (default 1; more passes converge to the global solution for any halo)
  --report FILE      write the run's figures as JSON (vertices, faces, patches, halo_rings,
                     passes, iterations, residual, seconds per phase, peak_rss_bytes)
  --quiet            no progress and no summary line on stderr
)";

const char* const synth_help = R"(gls synth SHAPE --vertices N --noise SIGMA --out NOISY.ply [options]

Writes a synthetic noisy scan and, with --clean, its ground truth (float x y z, triangles).
Shapes: torus, sphere, cube (sharp edges), sheet (open, one boundary loop), eight (the paper's
genus-2 "8" shape, meshed from an implicit surface with OpenVDB). The noise is Gaussian along
the surface normal, SIGMA in mean edge lengths. Grid shapes are written in a stream, so
hundreds of millions of vertices need no more memory than a few million.

Options:
  --vertices N       approximate vertex count (default 100000)
  --noise SIGMA      noise standard deviation in mean edge lengths (default 0.2)
  --out FILE         noisy mesh (required)
  --clean FILE       ground-truth mesh (same vertices and faces, no noise)
  --seed S           random seed (default 1)
  --ascii            ASCII instead of binary little-endian PLY
)";

const char* const compare_help = R"(gls compare RESULT.ply REFERENCE.ply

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

class Arguments {
public:
    Arguments(int argc, char** argv, int first) {
        for (int i = first; i < argc; ++i) items_.emplace_back(argv[i]);
    }
    bool empty() const { return position_ >= items_.size(); }
    std::string next() { return items_[position_++]; }
    std::string value(const std::string& option) {
        if (empty()) throw UsageError(option + " needs a value");
        return next();
    }

private:
    std::vector<std::string> items_;
    std::size_t position_ = 0;
};

double parse_double(const std::string& option, const std::string& text) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(value))
        throw UsageError(option + ": '" + text + "' is not a number");
    return value;
}

std::uint64_t parse_count(const std::string& option, const std::string& text) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long value = std::strtoull(text.c_str(), &end, 10);
    if (text.empty() || text[0] == '-' || *end != '\0' || errno != 0)
        throw UsageError(option + ": '" + text + "' is not a whole number");
    return value;
}

class Progress {
public:
    explicit Progress(bool quiet) : enabled_(!quiet && ::isatty(2)) {}
    void phase(const std::string& what) const {
        if (!enabled_) return;
        if (in_line_) std::fputc('\n', stderr);
        in_line_ = false;
        phase_start_ = seconds();
        std::fprintf(stderr, "gls: %7.2f s  %s\n", phase_start_, what.c_str());
    }
    /// A line redrawn in place with the share done, the rate and the time left; at most 5 a second.
    void fraction(const char* stage, double done) const {
        if (!enabled_) return;
        const double now = seconds();
        if (now - last_draw_ < 0.2 && done < 1) return;
        last_draw_ = now;
        const double spent = now - phase_start_;
        const double left = done > 0 ? spent * (1 - done) / done : 0;
        std::fprintf(stderr, "\rgls: %7.2f s  %s %5.1f%%, %.1f%%/s, about %.0f s left   ", now, stage, 100 * done,
                     spent > 0 ? 100 * done / spent : 0.0, left);
        in_line_ = true;
    }
    double seconds() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    }

private:
    bool enabled_;
    mutable bool in_line_ = false;
    mutable double phase_start_ = 0, last_draw_ = -1;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Reads a vertex index list: one 0-based index per line, blank lines and '#' comments allowed.
// Indices are checked against `vertices` when it is known (not UINT64_MAX).
std::vector<std::uint64_t> read_index_file(const std::string& path, std::uint64_t vertices) {
    std::ifstream in(path);
    if (!in) throw gls::Error(path + ": cannot open: " + std::strerror(errno));
    std::vector<std::uint64_t> indices;
    std::string line;
    for (std::uint64_t number = 1; std::getline(in, line); ++number) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        const auto first = line.find_first_not_of(" \t\r");
        if (first == std::string::npos) continue;
        const auto last = line.find_last_not_of(" \t\r");
        const std::string word = line.substr(first, last - first + 1);
        char* end = nullptr;
        errno = 0;
        const long long index = std::strtoll(word.c_str(), &end, 10);
        if (*end != '\0' || errno != 0)
            throw gls::Error(path + ": line " + std::to_string(number) + ": '" + word + "' is not a vertex index");
        if (index < 0 || static_cast<std::uint64_t>(index) >= vertices)
            throw gls::Error(path + ": line " + std::to_string(number) + ": vertex " + word + " is outside 0.." +
                             std::to_string(vertices ? vertices - 1 : 0));
        indices.push_back(static_cast<std::uint64_t>(index));
    }
    return indices;
}

std::vector<std::uint8_t> mask_of(const std::vector<std::uint64_t>& indices, std::uint64_t vertices) {
    std::vector<std::uint8_t> mask(vertices, 0);
    for (std::uint64_t v : indices) mask[v] = 1;
    return mask;
}

// "512M", "8G", "1.5G", "100000000": bytes.
std::uint64_t parse_size(const std::string& option, const std::string& text) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    double scale = 1;
    const std::string unit = end ? std::string(end) : "";
    if (unit == "K" || unit == "k" || unit == "KiB") scale = 1024.0;
    else if (unit == "M" || unit == "m" || unit == "MiB") scale = 1024.0 * 1024;
    else if (unit == "G" || unit == "g" || unit == "GiB") scale = 1024.0 * 1024 * 1024;
    else if (unit == "T" || unit == "t" || unit == "TiB") scale = 1024.0 * 1024 * 1024 * 1024;
    else if (!unit.empty()) throw UsageError(option + ": '" + text + "' is not a size like 512M or 8G");
    if (text.empty() || end == text.c_str() || !(value > 0) || !std::isfinite(value))
        throw UsageError(option + ": '" + text + "' is not a size like 512M or 8G");
    const double bytes = value * scale;
    if (bytes < 16.0 * 1024 * 1024) throw UsageError(option + ": at least 16M is needed");
    return static_cast<std::uint64_t>(bytes);
}

const char* format_name(gls::PlyFormat format) {
    switch (format) {
    case gls::PlyFormat::ascii: return "ascii";
    case gls::PlyFormat::binary_little_endian: return "binary_little_endian";
    case gls::PlyFormat::binary_big_endian: return "binary_big_endian";
    }
    return "?";
}

// Adds the peak resident memory and writes the report atomically.
void write_report(const std::string& path, gls::JsonObject& json) {
    struct rusage usage {};
    getrusage(RUSAGE_SELF, &usage);
    json.count("peak_rss_bytes", static_cast<std::uint64_t>(usage.ru_maxrss) * 1024);
    gls::OutputFile report(path);
    const std::string text = json.str() + "\n";
    report.write(text.data(), text.size());
    report.commit();
}

// A residual above the tolerance (but below gls::unsolved_residual, which throws), worded for
// what happened: the iteration cap, or a true residual that the recurrence did not see.
void warn_unconverged(std::int64_t iterations, std::int64_t iteration_cap, double residual, double tolerance) {
    if (!(residual > tolerance)) return;
    if (iterations >= iteration_cap)
        std::fprintf(stderr, "gls: warning: CG stopped at --max-iterations %lld with residual %.2e above --tolerance %.2e\n",
                     static_cast<long long>(iteration_cap), residual, tolerance);
    else
        std::fprintf(stderr,
                     "gls: warning: CG converged after %lld iterations by its recurrence, but the true residual is "
                     "%.2e, above --tolerance %.2e (rounding: the system is ill-conditioned; a larger lambda helps)\n",
                     static_cast<long long>(iterations), residual, tolerance);
}

enum class Mode { automatic, in_core, out_of_core };

struct InputCounts {
    std::uint64_t vertices = 0, faces = 0;  // faces: polygons, or about 2 triangles a vertex from strips or a grid
    gls::FaceSource::Kind faces_from = gls::FaceSource::Kind::none;
};

// The counts in `path`'s header.
InputCounts input_counts(const std::string& path, const std::string& name) {
    const gls::PlyReader reader(path);
    const gls::PlyFile& header = reader.header();
    const auto v = header.find("vertex");
    if (v < 0) throw gls::Error(name + ": no 'vertex' element");
    const gls::FaceSource source = gls::face_source(header);
    const std::uint64_t vertices = header.elements[v].count;
    const std::uint64_t records = source.element >= 0 ? header.elements[source.element].count : 0;
    return {vertices, source.kind == gls::FaceSource::Kind::polygons ? records : 2 * vertices, source.kind};
}

// --threads, --memory-budget and --quiet, which every command that computes takes.
bool parse_common(const std::string& a, Arguments& args, std::uint64_t& memory_budget, bool& quiet) {
    if (a == "--threads") {
        const std::uint64_t threads = parse_count(a, args.value(a));
        if (threads == 0 || threads > 4096) throw UsageError("--threads must be between 1 and 4096");
        omp_set_num_threads(static_cast<int>(threads));
    } else if (a == "--memory-budget") memory_budget = parse_size(a, args.value(a));
    else if (a == "--quiet" || a == "-q") quiet = true;
    else return false;
    return true;
}

// Progress of the out-of-core phases: a line per phase, then its share done.
std::function<void(const char*, double)> phase_progress(const Progress& progress, std::string& stage) {
    return [&progress, &stage](const char* now, double done) {
        if (stage != now) {
            stage = now;
            progress.phase(stage);
        }
        progress.fraction(now, done);
    };
}

// The options of `gls smooth`, shared by `gls partition`.
struct SmoothCommand {
    gls::PatchOptions patching;
    std::string features = "none", fixed_file, report_file, tmp_directory;
    bool quiet = false, keep_work = false;
    Mode mode = Mode::automatic;
    std::uint64_t memory_budget = 0;
    int format = -1;

    // Consumes option `a` (and its value) if it is one of these; false if it is not.
    bool parse(const std::string& a, Arguments& args) {
        gls::SmoothOptions& options = patching.smooth;
        if (a == "--lambda") options.barycenter_weight = parse_double(a, args.value(a));
        else if (a == "--omega") options.feature_weight = parse_double(a, args.value(a));
        else if (a == "--features") features = args.value(a);
        else if (a == "--fixed") fixed_file = args.value(a);
        else if (a == "--weights") {
            const std::string w = args.value(a);
            if (w == "uniform") options.weights = gls::LaplacianWeights::uniform;
            else if (w == "cotangent") options.weights = gls::LaplacianWeights::cotangent;
            else if (w == "edge") options.weights = gls::LaplacianWeights::edge_length;
            else throw UsageError("--weights: '" + w + "' is not uniform, cotangent or edge");
        } else if (a == "--solver") {
            const std::string s = args.value(a);
            if (s == "cg") options.solver = gls::SolverKind::conjugate_gradient;
            else if (s == "direct") options.solver = gls::SolverKind::direct;
            else throw UsageError("--solver: '" + s + "' is not cg or direct");
        } else if (a == "--preconditioner") {
            const std::string k = args.value(a);
            if (k == "auto") options.preconditioner = gls::Preconditioner::automatic;
            else if (k == "jacobi") options.preconditioner = gls::Preconditioner::jacobi;
            else if (k == "ic") options.preconditioner = gls::Preconditioner::incomplete_cholesky;
            else throw UsageError("--preconditioner: '" + k + "' is not auto, jacobi or ic");
        } else if (a == "--tolerance") options.tolerance = parse_double(a, args.value(a));
        else if (a == "--max-iterations") options.max_iterations = static_cast<std::int64_t>(parse_count(a, args.value(a)));
        else if (parse_common(a, args, memory_budget, quiet)) {
        } else if (a == "--ascii") format = static_cast<int>(gls::PlyFormat::ascii);
        else if (a == "--binary") format = static_cast<int>(gls::PlyFormat::binary_little_endian);
        else if (a == "--in-core") mode = Mode::in_core;
        else if (a == "--out-of-core") mode = Mode::out_of_core;
        else if (a == "--tmp") tmp_directory = args.value(a);
        else if (a == "--keep-work") keep_work = true;
        else if (a == "--patch-vertices") {
            patching.patch_vertices = parse_count(a, args.value(a));
            if (patching.patch_vertices == 0) throw UsageError("--patch-vertices must be at least 1");
        } else if (a == "--halo-rings") {
            const std::uint64_t rings = parse_count(a, args.value(a));
            if (rings < 1 || rings > 100000) throw UsageError("--halo-rings must be between 1 and 100000");
            patching.halo_rings = static_cast<int>(rings);
        } else if (a == "--passes") {
            const std::uint64_t passes = parse_count(a, args.value(a));
            if (passes < 1 || passes > 1000) throw UsageError("--passes must be between 1 and 1000");
            patching.passes = static_cast<int>(passes);
        } else if (a == "--report") report_file = args.value(a);
        else if (a == "--no-boundary") options.smooth_boundaries = false;
        else return false;
        return true;
    }
    void validate() const {
        const gls::SmoothOptions& options = patching.smooth;
        if (mode == Mode::out_of_core && options.solver == gls::SolverKind::direct)
            throw UsageError("--solver direct runs in core only (out of core, patches are solved by CG)");
        if (!(options.barycenter_weight >= 0)) throw UsageError("--lambda must be >= 0");
        if (!(options.feature_weight >= 0)) throw UsageError("--omega must be >= 0");
        if (!(options.tolerance > 0)) throw UsageError("--tolerance must be > 0");
        if (features.empty() || features == "prop:") throw UsageError("--features: expected none, auto, FILE or prop:NAME");
    }
    // --features auto detects on the whole mesh at once, which out of core is never in memory.
    void refuse_auto_features(bool staged) const {
        if (features == "auto")
            throw UsageError(std::string("--features auto needs the whole mesh in memory") +
                             (staged ? ", which a staged or MPI run never holds" : " (--in-core)") +
                             "; give features as FILE or prop:NAME");
    }
    // Out-of-core options; index files are checked against `vertex_count`.
    gls::StreamOptions stream(std::uint64_t vertex_count, std::uint64_t budget, const Progress& progress,
                              std::string& stage, bool staged) const {
        refuse_auto_features(staged);
        gls::StreamOptions options;
        options.patches = patching;
        options.memory_budget = budget;
        options.work_directory = tmp_directory;
        options.keep_work = keep_work;
        options.output_format = format;
        if (features.rfind("prop:", 0) == 0) options.feature_property = features.substr(5);
        else if (features != "none") options.feature_vertices = read_index_file(features, vertex_count);
        if (!fixed_file.empty()) options.fixed_vertices = read_index_file(fixed_file, vertex_count);
        options.progress = phase_progress(progress, stage);
        return options;
    }
};

// The report file, summary line and warnings of an out-of-core run.
void finish_stream_run(const gls::StreamReport& r, const std::string& report_file, bool quiet, const Progress& progress) {
    progress.phase("done");
    if (!report_file.empty()) {
        gls::JsonObject seconds, iterations, json;
        seconds.number("read", r.read_seconds).number("partition", r.partition_seconds).number("boundary", r.boundary_seconds)
            .number("solve", r.solve_seconds).number("patch_solves", r.patch_seconds).number("blend", r.blend_seconds)
            .number("write", r.write_seconds)
            .number("total", progress.seconds());
        iterations.integer("max", r.max_iterations).number("mean", r.mean_iterations);
        json.count("vertices", r.vertices).count("faces", r.faces).text("faces_from", r.faces_from)
            .count("feature_vertices", r.feature_vertices)
            .count("boundary_vertices", r.boundary_vertices).text("mode", "out-of-core").count("patches", r.patches)
            .count("patch_vertices", r.patch_vertices).count("max_region_vertices", r.max_region_vertices)
            .integer("halo_rings", r.halo_rings).integer("passes", r.passes).object("iterations", iterations)
            .number("residual", r.max_residual).count("truncated_vertices", r.truncated_vertices)
            .count("memory_budget_bytes", r.memory_budget).count("disk_estimate_bytes", r.disk_estimate_bytes)
            .object("seconds", seconds);
        if (!r.work_directory.empty()) json.text("work_directory", r.work_directory);
        write_report(report_file, json);
    }
    if (!quiet) {
        std::fprintf(stderr,
             "gls: %llu vertices, %llu faces%s, out of core in %llu patches (halo %d rings, %d passes), up to %lld "
             "iterations, residual %.2e, %.2f s\n",
             static_cast<unsigned long long>(r.vertices), static_cast<unsigned long long>(r.faces),
             r.faces_from == "face" ? "" : (" (triangles from " + r.faces_from + ")").c_str(),
             static_cast<unsigned long long>(r.patches), r.halo_rings, r.passes,
             static_cast<long long>(r.max_iterations), r.max_residual, progress.seconds());
        if (!r.work_directory.empty()) std::fprintf(stderr, "gls: work files kept in %s\n", r.work_directory.c_str());
    }
    if (r.truncated_vertices > 0)
        std::fprintf(stderr, "gls: warning: %llu halo vertices had edges longer than the halo allowed for and were held\n",
             static_cast<unsigned long long>(r.truncated_vertices));
    warn_unconverged(r.max_iterations, r.iteration_cap, r.max_residual, r.tolerance);
}

// `mpirun -n N gls smooth`: the staged functions over ranks, with a work directory inside
// --tmp (which all ranks must see). Every rank runs each step, then all agree on going on.
int run_smooth_mpi(const SmoothCommand& command, const std::string& in, const std::string& out, const gls::MpiSession& mpi) {
    command.refuse_auto_features(true);
    const bool root = mpi.rank() == 0;
    const Progress progress(command.quiet || !root);
    std::string error, work, stage;
    std::unique_ptr<gls::TemporaryDirectory> owned;  // rank 0's; the others only see its path
    auto step = [&](const std::function<void()>& body) {
        if (error.empty()) try {
                body();
            } catch (const std::exception& e) {
                error = e.what();
            }
        const bool ok = mpi.all(error.empty());
        if (!error.empty()) std::fprintf(stderr, "gls: rank %d: %s\n", mpi.rank(), error.c_str());
        return ok;
    };
    const std::uint64_t budget = gls::resolve_memory_budget(command.memory_budget);
    gls::StreamOptions runtime;
    runtime.memory_budget = budget;
    runtime.progress = phase_progress(progress, stage);
    bool ok = step([&] {
        if (!root) return;
        owned = std::make_unique<gls::TemporaryDirectory>(gls::temporary_directory(command.tmp_directory), "gls-mpi-");
        if (command.keep_work) owned->keep();
        work = owned->path();
        std::string input = in;
        if (!gls::is_rereadable(in)) {
            input = work + "/input.ply";
            gls::spool_input(in, input);
        }
        const std::uint64_t vertices = input_counts(input, in == "-" ? "<stdin>" : in).vertices;
        progress.phase("partitioning for " + std::to_string(mpi.size()) + " ranks into " + work);
        gls::stream_partition(input, work, command.stream(vertices, budget, progress, stage, true));
    });
    work = mpi.broadcast(work);
    gls::StreamReport report;
    for (int pass = 1; ok && pass <= command.patching.passes; ++pass) {
        ok = step([&] { gls::stream_solve(work, pass, static_cast<std::uint32_t>(mpi.rank()), static_cast<std::uint32_t>(mpi.size()), runtime); });
        if (ok) ok = step([&] {
            if (root) report = gls::stream_blend(work, pass, pass == command.patching.passes ? out : "", runtime);
        });
    }
    if (root) {
        if (ok) finish_stream_run(report, command.report_file, command.quiet, progress);
        if (command.keep_work && !work.empty() && !command.quiet)
            std::fprintf(stderr, "gls: work files kept in %s\n", work.c_str());
    }
    return ok ? 0 : 1;
}

int run_smooth(Arguments& args, const gls::MpiSession& mpi) {
    std::vector<std::string> files;
    SmoothCommand command;
    while (!args.empty()) {
        const std::string a = args.next();
        if (a == "--help" || a == "-h") {
            std::fputs(smooth_help, stdout);
            return 0;
        }
        if (command.parse(a, args)) continue;
        if (a.size() > 1 && a[0] == '-') throw UsageError("smooth: unknown option '" + a + "'");
        files.push_back(a);
    }
    if (files.size() != 2) throw UsageError("smooth needs IN.ply and OUT.ply (see gls smooth --help)");
    if (!command.report_file.empty() && gls::descriptor_of_path(files[1]) == 1 &&
        gls::descriptor_of_path(command.report_file) == 1)
        throw UsageError("--report - and OUT - would both write standard output; give the report a file");
    command.validate();
    if (mpi.size() > 1) return run_smooth_mpi(command, files[0], files[1], mpi);
    gls::PatchOptions& patching = command.patching;
    gls::SmoothOptions& options = patching.smooth;
    const std::string &features = command.features, &fixed_file = command.fixed_file, &report_file = command.report_file,
                      &tmp_directory = command.tmp_directory;
    const bool quiet = command.quiet;
    const Mode mode = command.mode;
    const std::uint64_t memory_budget = command.memory_budget;
    const int format = command.format;

    const Progress progress(quiet);
    const std::string& in = files[0];
    const std::string& out = files[1];
    const std::string in_name = in == "-" ? "<stdin>" : in;
    const std::uint64_t budget = gls::resolve_memory_budget(memory_budget);

    // Input that cannot be read twice (standard input, a pipe, a process substitution) is
    // spooled when the mode depends on its size or it is streamed.
    std::string input = in;
    std::unique_ptr<gls::TemporaryFile> spool;
    if (!gls::is_rereadable(in) && mode != Mode::in_core) {
        spool = std::make_unique<gls::TemporaryFile>(gls::temporary_directory(tmp_directory), "gls-input-", ".ply");
        progress.phase("spooling " + in_name + " to " + spool->path());
        gls::spool_input(in, spool->path());
        input = spool->path();
    }
    std::uint64_t vertex_count = std::numeric_limits<std::uint64_t>::max();
    bool out_of_core = mode == Mode::out_of_core;
    if (mode != Mode::in_core) {
        const InputCounts counts = input_counts(input, in_name);
        vertex_count = counts.vertices;
        const std::uint64_t faces = counts.faces;
        // Stays in core, whatever the budget: the direct solve (asked for by name), range grids
        // and triangle strips (decoded whole: a strip record can hold every triangle), and
        // lambda below the minimum (only in core can every component be checked).
        const bool in_core_only = options.solver == gls::SolverKind::direct ||
                                  counts.faces_from == gls::FaceSource::Kind::range_grid ||
                                  counts.faces_from == gls::FaceSource::Kind::triangle_strips ||
                                  options.barycenter_weight < gls::min_barycenter_weight;
        if (mode == Mode::automatic)
            out_of_core = !in_core_only && gls::in_core_bytes(vertex_count, faces, options) > gls::working_budget(budget);
        if (out_of_core) progress.phase("out of core: " + std::to_string(vertex_count) + " vertices, budget " +
                                        std::to_string(budget >> 20) + " MiB");
    }
    options.progress = [&progress](const char* stage, double done) { progress.fraction(stage, done); };
    if (out_of_core) {
        std::string stage;
        const gls::StreamOptions stream = command.stream(vertex_count, budget, progress, stage, false);
        const gls::StreamReport r = gls::smooth_stream(input, out, stream);
        finish_stream_run(r, report_file, quiet, progress);
        return 0;
    }

    progress.phase("reading " + in_name);
    gls::PlyFile ply = gls::read_ply(input);
    const gls::Mesh mesh = gls::extract_mesh(ply, in_name);
    if (mesh.face_count() == 0 && mesh.vertex_count() > 0) throw gls::Error(in_name + ": no faces: nothing to smooth");
    const gls::FaceSource::Kind face_kind = gls::face_source(ply).kind;
    // Faces decoded from strips or a grid: the output keeps that element, the summary says so.
    const std::string decoded = face_kind == gls::FaceSource::Kind::polygons
                                    ? ""
                                    : std::string(" (triangles from ") + gls::face_source_name(face_kind) + ")";
    progress.phase("read " + std::to_string(mesh.vertex_count()) + " vertices, " +
                   std::to_string(mesh.face_count()) + " faces (" + format_name(ply.format) + ")");

    const double read_seconds = progress.seconds();
    gls::Constraints constraints;
    if (features == "auto") {
        progress.phase("detecting features");
        constraints.feature = gls::detect_features(mesh);
    } else if (features.rfind("prop:", 0) == 0) {
        const auto values = gls::vertex_property(ply, features.substr(5), in_name);
        constraints.feature.resize(values.size());
        for (std::size_t v = 0; v < values.size(); ++v) constraints.feature[v] = values[v] != 0;
    } else if (features != "none") {
        constraints.feature = mask_of(read_index_file(features, mesh.vertex_count()), mesh.vertex_count());
    }
    if (!fixed_file.empty())
        constraints.fixed = mask_of(read_index_file(fixed_file, mesh.vertex_count()), mesh.vertex_count());

    const double feature_seconds = progress.seconds() - read_seconds;
    progress.phase("smoothing");
    const gls::SmoothResult result = gls::smooth(mesh, constraints, options);
    const double smooth_end = progress.seconds(), smooth_seconds = smooth_end - read_seconds - feature_seconds;
    progress.phase("solved: " + std::to_string(result.iterations) + " iterations");
    gls::store_positions(ply, mesh, result.positions);
    const gls::PlyFormat out_format = format < 0 ? ply.format : static_cast<gls::PlyFormat>(format);
    progress.phase("writing " + std::string(out == "-" ? "<stdout>" : out));
    gls::write_ply(ply, out, out_format);
    if (!report_file.empty()) {
        gls::JsonObject seconds, iterations, json;
        seconds.number("read", read_seconds).number("features", feature_seconds)
            .number("assemble", result.assemble_seconds).number("solve", result.solve_seconds)
            .number("smooth", smooth_seconds).number("write", progress.seconds() - smooth_end)
            .number("total", progress.seconds());
        iterations.integer("max", result.iterations).integer("mean", result.iterations);
        json.count("vertices", mesh.vertex_count()).count("faces", mesh.face_count())
            .text("faces_from", gls::face_source_name(face_kind))
            .count("feature_vertices", result.feature_vertices).count("boundary_vertices", result.boundary_vertices)
            .text("mode", "in-core").count("patches", 1).integer("halo_rings", 0).integer("passes", 1)
            .object("iterations", iterations).number("residual", result.residual).count("memory_budget_bytes", budget)
            .object("seconds", seconds);
        write_report(report_file, json);
    }
    if (!quiet) {
        char line[512];
        std::snprintf(line, sizeof line,
                      "gls: %llu vertices, %llu faces%s, %llu feature vertices, %llu boundary vertices, solver %s, "
                      "%lld iterations, residual %.2e, %.2f s\n",
                      static_cast<unsigned long long>(mesh.vertex_count()),
                      static_cast<unsigned long long>(mesh.face_count()), decoded.c_str(),
                      static_cast<unsigned long long>(result.feature_vertices),
                      static_cast<unsigned long long>(result.boundary_vertices),
                      options.solver == gls::SolverKind::direct ? "direct" : "cg",
                      static_cast<long long>(result.iterations), result.residual, progress.seconds());
        std::fputs(line, stderr);
    }
    if (options.solver == gls::SolverKind::conjugate_gradient)
        warn_unconverged(result.iterations, options.max_iterations, result.residual, options.tolerance);
    return 0;
}

const char* const partition_help = R"(gls partition IN.ply --work DIR [smoothing options]

First stage of a staged run (for Slurm, PBS or Kubernetes job arrays, or any scheduler): reads
IN and writes DIR (created if needed; it may be on a shared file system): a manifest, the
patches and the boundary solve. Prints the patch count on standard output. Takes the options of
gls smooth (--lambda, --omega, --features FILE|prop:NAME, --fixed, --weights, --tolerance,
--max-iterations, --no-boundary, --ascii|--binary, --patch-vertices, --halo-rings, --passes,
--memory-budget, --threads, --quiet). Rerun over the same DIR with the same input and options,
it does nothing; with others it refuses.

Then:   gls solve-patches --work DIR --shard I/N   (for each shard; any order, any machines)
        gls blend --work DIR OUT.ply
With --passes K > 1, each pass P is solve-patches --pass P (all shards), then
gls blend --work DIR --pass P; the last blend writes OUT. gls status --work DIR shows progress.
The result is byte-identical to gls smooth --out-of-core with the same options.
)";

const char* const solve_patches_help = R"(gls solve-patches --work DIR [--shard I/N | --shards N] [--pass P] [options]

Solves shard I (0-based) of N of pass P (default 1) of a partitioned work directory: the
patches dealt out largest first to the least-loaded shard. Finished patches (each written
atomically) are skipped, so a killed shard is simply rerun. Without --shard, I and N come from
(SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP and SLURM_ARRAY_TASK_COUNT
(arrays such as --array=0-15:2 included), or from PBS_ARRAY_INDEX
or Kubernetes' JOB_COMPLETION_INDEX with --shards N; with none of these, all patches.

Options: --threads N, --memory-budget SIZE, --quiet
)";

const char* const blend_help = R"(gls blend --work DIR [--pass P] [OUT.ply] [--report FILE.json] [options]

Blends pass P (default: the last) once every patch of it is solved, and for the last pass writes
OUT (atomically, in the input's vertex order with every property kept). Refuses an incomplete
pass, naming the patches missing, and an input that changed since it was partitioned.

Options: --threads N, --memory-budget SIZE, --quiet
)";

const char* const status_help = R"(gls status --work DIR

Prints the patch count, and per pass the patches solved and whether it is blended.
)";

// Reads "--work DIR" and the common options; returns the remaining plain arguments.
std::vector<std::string> parse_stage(Arguments& args, const char* help, std::string& work, std::uint64_t& budget,
                                     bool& quiet, const std::function<bool(const std::string&)>& extra) {
    std::vector<std::string> plain;
    while (!args.empty()) {
        const std::string a = args.next();
        if (a == "--help" || a == "-h") {
            std::fputs(help, stdout);
            std::exit(0);
        }
        if (a == "--work") work = args.value(a);
        else if (parse_common(a, args, budget, quiet) || extra(a)) {
        } else if (a.size() > 1 && a[0] == '-') throw UsageError("unknown option '" + a + "'");
        else plain.push_back(a);
    }
    if (work.empty()) throw UsageError("--work DIR is needed");
    return plain;
}

int run_partition(Arguments& args) {
    SmoothCommand command;
    std::string work;
    const auto plain = parse_stage(args, partition_help, work, command.memory_budget, command.quiet,
                                   [&](const std::string& a) { return command.parse(a, args); });
    if (plain.size() != 1) throw UsageError("partition needs one input file IN.ply");
    command.validate();
    if (command.mode == Mode::in_core) throw UsageError("partition: --in-core does not apply to a staged run");
    const Progress progress(command.quiet);
    const std::uint64_t vertex_count = input_counts(plain[0], plain[0]).vertices;
    std::string stage;
    const std::uint64_t budget = gls::resolve_memory_budget(command.memory_budget);
    const std::uint32_t patches = gls::stream_partition(plain[0], work, command.stream(vertex_count, budget, progress, stage, true));
    progress.phase("done");
    std::printf("%u\n", patches);
    if (!command.quiet) std::fprintf(stderr, "gls: %s: %u patches\n", work.c_str(), patches);
    return 0;
}

std::uint32_t environment_number(const char* name, bool& found) {
    const char* value = std::getenv(name);
    found = value && *value;
    return found ? static_cast<std::uint32_t>(parse_count(name, value)) : 0;
}

int run_solve_patches(Arguments& args) {
    std::string work, shard_text;
    std::uint64_t budget = 0, pass = 1, shards_option = 0;
    bool quiet = false;
    parse_stage(args, solve_patches_help, work, budget, quiet, [&](const std::string& a) {
        if (a == "--shard") shard_text = args.value(a);
        else if (a == "--shards") shards_option = parse_count(a, args.value(a));
        else if (a == "--pass") pass = parse_count(a, args.value(a));
        else return false;
        return true;
    });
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
                             std::to_string(first) + " plus a multiple of SLURM_ARRAY_TASK_STEP " + std::to_string(step));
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
    if (shard >= shards) throw UsageError("shard " + std::to_string(shard) + " is not below the shard count " + std::to_string(shards));
    if (pass < 1 || pass > 1000) throw UsageError("--pass must be between 1 and 1000");
    const Progress progress(quiet);
    std::string stage;
    gls::StreamOptions runtime;
    runtime.memory_budget = budget;
    runtime.progress = phase_progress(progress, stage);
    gls::stream_solve(work, static_cast<int>(pass), shard, shards, runtime);
    progress.phase("done");
    if (!quiet) std::fprintf(stderr, "gls: %s: pass %llu, shard %u of %u solved\n", work.c_str(),
                             static_cast<unsigned long long>(pass), shard, shards);
    return 0;
}

int run_blend(Arguments& args) {
    std::string work, report_file;
    std::uint64_t budget = 0, pass = 0;
    bool quiet = false;
    const auto plain = parse_stage(args, blend_help, work, budget, quiet, [&](const std::string& a) {
        if (a == "--pass") pass = parse_count(a, args.value(a));
        else if (a == "--report") report_file = args.value(a);
        else return false;
        return true;
    });
    if (plain.size() > 1) throw UsageError("blend takes at most one output file");
    if (!plain.empty() && !report_file.empty() && gls::descriptor_of_path(plain[0]) == 1 &&
        gls::descriptor_of_path(report_file) == 1)
        throw UsageError("--report - and OUT - would both write standard output; give the report a file");
    const gls::StreamStatus status = gls::stream_status(work);
    if (pass == 0) pass = static_cast<std::uint64_t>(status.passes);
    if (plain.empty() && pass == static_cast<std::uint64_t>(status.passes))
        throw UsageError("blend of the last pass needs OUT.ply");
    const Progress progress(quiet);
    std::string stage;
    gls::StreamOptions runtime;
    runtime.memory_budget = budget;
    runtime.progress = phase_progress(progress, stage);
    const gls::StreamReport r = gls::stream_blend(work, static_cast<int>(pass), plain.empty() ? "" : plain[0], runtime);
    if (!plain.empty()) finish_stream_run(r, report_file, quiet, progress);
    return 0;
}

int run_status(Arguments& args) {
    std::string work;
    std::uint64_t budget = 0;
    bool quiet = false;
    parse_stage(args, status_help, work, budget, quiet, [](const std::string&) { return false; });
    const gls::StreamStatus status = gls::stream_status(work);
    std::printf("%s: %u patches, %d passes\n", work.c_str(), status.patches, status.passes);
    for (int pass = 1; pass <= status.passes; ++pass)
        std::printf("pass %d: %u/%u patches solved, %s\n", pass, status.finished[pass - 1], status.patches,
                    status.blended[pass - 1] ? "blended" : "not blended");
    return 0;
}

int run_synth(Arguments& args) {
    gls::SynthOptions options;
    std::string shape, out, clean;
    while (!args.empty()) {
        const std::string a = args.next();
        if (a == "--help" || a == "-h") {
            std::fputs(synth_help, stdout);
            return 0;
        }
        if (a == "--vertices") options.vertices = parse_count(a, args.value(a));
        else if (a == "--noise") options.noise = parse_double(a, args.value(a));
        else if (a == "--out") out = args.value(a);
        else if (a == "--clean") clean = args.value(a);
        else if (a == "--seed") options.seed = parse_count(a, args.value(a));
        else if (a == "--ascii") options.format = gls::PlyFormat::ascii;
        else if (a.size() > 1 && a[0] == '-') throw UsageError("synth: unknown option '" + a + "'");
        else if (shape.empty()) shape = a;
        else throw UsageError("synth: unexpected argument '" + a + "'");
    }
    if (shape.empty()) throw UsageError("synth needs a SHAPE (torus, sphere, cube, sheet, eight)");
    if (out.empty()) throw UsageError("synth needs --out NOISY.ply");
    try {
        options.shape = gls::parse_shape(shape);
    } catch (const gls::Error& e) {
        throw UsageError(e.what());
    }
    if (options.vertices < 4) throw UsageError("--vertices must be at least 4");
    if (!(options.noise >= 0)) throw UsageError("--noise must be >= 0");
    const gls::SynthReport report = gls::write_synthetic(options, out, clean);
    std::fprintf(stderr, "gls: %s: %llu vertices, %llu faces, mean edge length %.6g, noise %.3g h\n", shape.c_str(),
                 static_cast<unsigned long long>(report.vertices), static_cast<unsigned long long>(report.faces),
                 report.mean_edge_length, options.noise);
    return 0;
}

int run_compare(Arguments& args) {
    std::vector<std::string> files;
    while (!args.empty()) {
        const std::string a = args.next();
        if (a == "--help" || a == "-h") {
            std::fputs(compare_help, stdout);
            return 0;
        }
        if (a.size() > 1 && a[0] == '-') throw UsageError("compare: unknown option '" + a + "'");
        files.push_back(a);
    }
    if (files.size() != 2) throw UsageError("compare needs RESULT.ply and REFERENCE.ply");
    const gls::Mesh result = gls::extract_mesh(gls::read_ply(files[0]), files[0]);
    const gls::Mesh reference = gls::extract_mesh(gls::read_ply(files[1]), files[1]);
    std::printf("%s\n", gls::to_json(gls::compare_meshes(result, reference)).c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    gls::reexec_with_huge_pages(argv);
    const gls::MpiSession mpi(argc, argv);
    // Patches allocate and free buffers of the same sizes over and over: keep freed memory in
    // the heap, since touching fresh pages costs more here than the solve's own passes.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    gls::remove_temporaries_on_signals();
    try {
        if (argc < 2) throw UsageError("no command given");
        const std::string command = argv[1];
        Arguments args(argc, argv, 2);
        if (command == "--help" || command == "-h" || command == "help") {
            std::fputs(main_help, stdout);
            return 0;
        }
        if (command == "--version") {
            std::printf("gls %s\n", GLS_VERSION);
            return 0;
        }
        const std::map<std::string, std::function<int()>> commands = {
            {"smooth", [&] { return run_smooth(args, mpi); }},  {"synth", [&] { return run_synth(args); }},
            {"compare", [&] { return run_compare(args); }},     {"partition", [&] { return run_partition(args); }},
            {"solve-patches", [&] { return run_solve_patches(args); }}, {"blend", [&] { return run_blend(args); }},
            {"status", [&] { return run_status(args); }}};
        const auto found = commands.find(command);
        if (found == commands.end()) throw UsageError("unknown command '" + command + "'");
        const int status = found->second();
        gls::finish_signal_cleanup();  // a signal's cleanup under way ends the process, not us
        return status;
    } catch (const UsageError& e) {
        std::fprintf(stderr, "gls: %s\n(see gls --help)\n", e.what());
        return 2;
    } catch (const std::bad_alloc&) {
        gls::finish_signal_cleanup();
        std::fprintf(stderr, "gls: out of memory\n");
        return 1;
    } catch (const std::exception& e) {
        gls::finish_signal_cleanup();
        std::fprintf(stderr, "gls: %s\n", e.what());
        return 1;
    }
}
