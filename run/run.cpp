// gls run: file in, file out, in core or out of core, with one report (see run.h).
#include "run.h"

#include <omp.h>
#include <sys/resource.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <type_traits>

#include "../core/geometry.h"
#include "../io/mesh_formats.h"
#include "../io/ply.h"
#include "json.h"

namespace gls {

const char* lambda_rule_name(LambdaRule rule) {
    return rule == LambdaRule::noise ? "auto" : rule == LambdaRule::risk ? "sure" : "given";
}

std::vector<std::uint64_t> read_vertex_indices(const std::string& path, std::uint64_t vertices) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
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
            throw InputError(path + ": line " + std::to_string(number) + ": '" + word + "' is not a vertex index");
        if (index < 0 || static_cast<std::uint64_t>(index) >= vertices)
            throw InputError(path + ": line " + std::to_string(number) + ": vertex " + word + " is outside 0.." +
                             std::to_string(vertices ? vertices - 1 : 0));
        indices.push_back(static_cast<std::uint64_t>(index));
    }
    return indices;
}

namespace {

std::string display_name(const std::string& path, const char* standard) { return path == "-" ? standard : path; }

struct InputCounts {
    std::uint64_t vertices = 0, faces = 0;  // faces: polygons, or about 2 triangles a vertex from strips or a grid
    FaceSource::Kind faces_from = FaceSource::Kind::none;
};

// The counts in `path`'s header.
InputCounts input_counts(const std::string& path, const std::string& name) {
    const PlyReader reader(path);
    const PlyFile& header = reader.header();
    const auto v = header.find("vertex");
    if (v < 0) throw InputError(name + ": no 'vertex' element");
    const FaceSource source = face_source(header);
    const std::uint64_t vertices = header.elements[v].count;
    const std::uint64_t records = source.element >= 0 ? header.elements[source.element].count : 0;
    return {vertices, source.kind == FaceSource::Kind::polygons ? records : 2 * vertices, source.kind};
}

void phase(const RunOptions& options, const std::string& text) {
    if (options.phase) options.phase(text);
}

// Stream progress: a phase line when the stage changes, then its share done.
std::function<void(const char*, double)> stage_progress(const RunOptions& options) {
    auto stage = std::make_shared<std::string>();
    return [&options, stage](const char* now, double done) {
        if (*stage != now) {
            *stage = now;
            phase(options, now);
        }
        if (options.progress) options.progress(now, done);
    };
}

// `--features auto` is the crease mode: no feature vertices, creases in the smoothing options.
RunOptions resolved(const RunOptions& given) {
    RunOptions options = given;
    if (options.features == "auto") {
        options.features = "none";
        options.patches.smooth.smooth_creases = true;
    }
    return options;
}

// Out-of-core options; index files are checked against `vertex_count`.
StreamOptions stream_options(const RunOptions& options, std::uint64_t vertex_count, std::uint64_t budget, bool staged) {
    // Detection looks at the whole mesh at once, which out of core is never in memory.
    if (options.features == "pinned-auto")
        throw InputError(std::string("--features pinned-auto needs the whole mesh in memory") +
                         (staged ? ", which a staged or MPI run never holds" : " (--in-core)") +
                         "; --features auto (creases) works everywhere, or give features as FILE or prop:NAME");
    if (options.lambda_rule == LambdaRule::risk)
        throw InputError(std::string("--lambda sure solves over the whole mesh, which needs it in memory") +
                         (staged ? ", and a staged or MPI run never holds it" : " (--in-core)") +
                         "; out of core use --lambda auto (from the noise) or give a number, e.g. the one --lambda "
                         "sure chooses on a part of the scan");
    StreamOptions stream;
    stream.patches = options.patches;
    stream.patches.lambda_from_noise = options.lambda_rule == LambdaRule::noise;
    stream.memory_budget = budget;
    stream.work_directory = options.work_directory;
    stream.keep_work = options.keep_work;
    stream.output_format = options.output_format;
    if (options.features.rfind("prop:", 0) == 0) stream.feature_property = options.features.substr(5);
    else if (options.features != "none") stream.feature_vertices = read_vertex_indices(options.features, vertex_count);
    if (!options.fixed_file.empty()) stream.fixed_vertices = read_vertex_indices(options.fixed_file, vertex_count);
    stream.confidence_property = options.confidence;
    stream.progress = stage_progress(options);
    return stream;
}

// The budget and progress of `options`, for the staged stages that read everything else from
// the work directory.
StreamOptions runtime_options(const RunOptions& options) {
    StreamOptions runtime;
    runtime.memory_budget = options.memory_budget;
    runtime.progress = stage_progress(options);
    return runtime;
}

// A residual above the tolerance (but below unsolved_residual, which throws), worded for
// what happened: the iteration cap, or a true residual that the recurrence did not see.
void add_convergence_warning(RunReport& report) {
    if (!(report.residual > report.tolerance)) return;
    char text[320];
    if (report.max_iterations >= report.iteration_cap)
        std::snprintf(text, sizeof text,
                      "CG stopped at --max-iterations %lld with residual %.2e above --tolerance %.2e",
                      static_cast<long long>(report.iteration_cap), report.residual, report.tolerance);
    else
        std::snprintf(text, sizeof text,
                      "CG converged after %lld iterations by its recurrence, but the true residual is %.2e, above "
                      "--tolerance %.2e (rounding: the system is ill-conditioned; a larger lambda helps)",
                      static_cast<long long>(report.max_iterations), report.residual, report.tolerance);
    report.warnings.emplace_back(text);
}

// Long thin triangles: uniform weights pull each vertex towards its neighbours' centroid,
// which is far from it along the surface. Measured on the CAD-style block with holes of `gls
// synth plate` at noise 0.3 h (bench/irregular.cpp): RMS distance 0.42 h against 0.24 h before
// smoothing, holes 49% wider; smoothed cotangent weights (the default there): 0.15 h, 6%; and
// with the fans' rims held (the default): 0.088 h, holes the input's size.
void add_triangulation_warning(RunReport& report) {
    if (!irregular_triangulation(report.thin_faces, report.faces)) return;
    const double share = static_cast<double>(report.thin_faces) / static_cast<double>(report.faces);
    const bool smoothed = report.weights == LaplacianWeights::smoothed_cotangent;
    const char* what = smoothed && report.rim_vertices > 0
                           ? "smoothed with cotangent weights of a presmoothed copy, the fans' outlines (hole rims, "
                             "cap edges) smoothed as curves and held first, which keep the shape and the holes' size; "
                             "the rims keep the noise that is longer than their spacing; remeshing to even triangles "
                             "does better"
                       : smoothed ? "smoothed with cotangent weights of a presmoothed copy, which keep most of the "
                                    "shape; sharp rims still round and round holes may widen by several percent; "
                                    "remeshing to even triangles does better"
                       : report.weights == LaplacianWeights::uniform
                           ? "uniform weights pull vertices along the surface there, widening holes and shrinking "
                             "the part"
                           : "the noise bends these triangles' angles and lengths, and weights from them shrink the "
                             "part";
    char text[512];
    std::snprintf(text, sizeof text,
                  "%.0f%% of the faces are long thin triangles (longest side over %g times its altitude, as CAD "
                  "exports have), where the noise estimate in mean edge lengths means little: %s%s",
                  100 * share, thin_face_aspect, what,
                  smoothed ? "" : "; --weights auto (the default) does better, remeshing better still");
    report.warnings.emplace_back(text);
}

// A patch solve's resident bytes per vertex of its region (core and halo), measured: a 1M
// CAD plate solved as one patch peaked at 790 MB (smoothed cotangent weights, lambda 0.05).
constexpr double region_bytes_per_vertex = 800;

// Fans of long thin triangles reach across a part, and with them each patch's halo: such a
// scan does not split into patches of the size the budget asks for.
void add_budget_warning(RunReport& report) {
    const double needed = region_bytes_per_vertex * static_cast<double>(report.max_region_vertices);
    if (report.memory_budget == 0 || needed <= static_cast<double>(report.memory_budget)) return;
    char text[512];
    std::snprintf(text, sizeof text,
                  "the largest patch held %llu vertices with its halo of %d rings (the aim was %llu a patch), so "
                  "this run needed about %.0f MiB, more than the memory budget of %.0f MiB: long sides (fans of "
                  "thin triangles, as CAD exports have) carry a halo across the part, and the patches a budget picks "
                  "hold at least 1000 vertices",
                  static_cast<unsigned long long>(report.max_region_vertices), report.halo_rings,
                  static_cast<unsigned long long>(report.patch_vertices), needed / 1048576.0,
                  static_cast<double>(report.memory_budget) / 1048576.0);
    report.warnings.emplace_back(text);
}

RunReport from_stream(const StreamReport& r) {
    RunReport report;
    report.out_of_core = true;
    report.vertices = r.vertices;
    report.faces = r.faces;
    report.thin_faces = r.thin_faces;
    report.weights = r.weights;
    report.noise_h = r.noise_h;
    report.lambda = r.lambda;
    report.lambda_rule = r.lambda_from_noise ? LambdaRule::noise : LambdaRule::given;
    report.faces_from = r.faces_from;
    report.feature_vertices = r.feature_vertices;
    report.fixed_vertices = r.fixed_vertices;
    report.boundary_vertices = r.boundary_vertices;
    report.rim_vertices = r.rim_vertices;
    report.rim_lambda = r.rim_lambda;
    report.boundary_curves = r.boundary_curves;
    report.patches = r.patches;
    report.patch_vertices = r.patch_vertices;
    report.max_region_vertices = r.max_region_vertices;
    report.truncated_vertices = r.truncated_vertices;
    report.halo_rings = r.halo_rings;
    report.passes = r.passes;
    report.max_iterations = r.max_iterations;
    report.iteration_cap = r.iteration_cap;
    report.mean_iterations = r.mean_iterations;
    report.residual = r.max_residual;
    report.tolerance = r.tolerance;
    report.memory_budget = r.memory_budget;
    report.disk_estimate_bytes = r.disk_estimate_bytes;
    report.seconds.read = r.read_seconds;
    report.seconds.partition = r.partition_seconds;
    report.seconds.boundary = r.boundary_seconds;
    report.seconds.solve = r.solve_seconds;
    report.seconds.patch_solves = r.patch_seconds;
    report.seconds.blend = r.blend_seconds;
    report.seconds.write = r.write_seconds;
    report.work_directory = r.work_directory;
    add_triangulation_warning(report);
    add_budget_warning(report);
    if (r.truncated_vertices > 0)
        report.warnings.push_back(
            std::to_string(r.truncated_vertices) +
            " halo vertices had edges longer than the halo allowed for and were held, so the result near them is not "
            "the in-core one" +
            (irregular_triangulation(report.thin_faces, report.faces)
                 ? " and fan rims that cross patches may have been missed"
                 : "") +
            "; larger patches (--patch-vertices) or --in-core, where it fits, avoid it");
    add_convergence_warning(report);
    return report;
}

// Feature and fixed vertices of a mesh in memory.
Constraints constraints_in_core(const RunOptions& options, const PlyFile& ply, const Mesh& mesh,
                                const std::string& name) {
    Constraints constraints;
    const std::uint64_t n = mesh.vertex_count();
    auto mask_of = [n](const std::vector<std::uint64_t>& indices) {
        std::vector<std::uint8_t> mask(n, 0);
        for (std::uint64_t v : indices) mask[v] = 1;
        return mask;
    };
    if (options.features == "pinned-auto") {
        phase(options, "detecting features");
        constraints.feature = detect_features(mesh);
    } else if (options.features.rfind("prop:", 0) == 0) {
        const auto values = vertex_property(ply, options.features.substr(5), name);
        constraints.feature.resize(values.size());
        for (std::size_t v = 0; v < values.size(); ++v) constraints.feature[v] = values[v] != 0;
    } else if (options.features != "none") {
        constraints.feature = mask_of(read_vertex_indices(options.features, n));
    }
    if (!options.fixed_file.empty()) constraints.fixed = mask_of(read_vertex_indices(options.fixed_file, n));
    if (!options.confidence.empty())
        constraints.confidence = normalised_confidence(vertex_property(ply, options.confidence, name), name);
    return constraints;
}

const char* format_name(PlyFormat format) {
    switch (format) {
    case PlyFormat::ascii: return "ascii";
    case PlyFormat::binary_little_endian: return "binary_little_endian";
    case PlyFormat::binary_big_endian: return "binary_big_endian";
    }
    return "?";
}

// One thread for a small mesh, the caller's count restored after: starting OpenMP's worker
// threads costs about 5 ms here, more than two threads save below about 10,000 vertices
// (measured on tori of 5,000-20,000 vertices: README, *Benchmark*).
class SerialIfSmall {
public:
    explicit SerialIfSmall(std::uint64_t vertices) : threads_(omp_get_max_threads()) {
        if (vertices < parallel_min_vertices) omp_set_num_threads(1);
    }
    ~SerialIfSmall() { omp_set_num_threads(threads_); }
    SerialIfSmall(const SerialIfSmall&) = delete;
    SerialIfSmall& operator=(const SerialIfSmall&) = delete;

private:
    static constexpr std::uint64_t parallel_min_vertices = 10000;
    int threads_;
};

RunReport smooth_in_core(const std::string& input, const std::string& in_name, const std::string& output,
                         const RunOptions& options, std::uint64_t budget) {
    auto clock = std::chrono::steady_clock::now();
    RunReport report;
    report.memory_budget = budget;
    phase(options, "reading " + in_name);
    const MeshFormat in_format = mesh_format_of(input), out_format = mesh_format_of(output);
    PlyFile ply;
    MeshDocument document;
    Mesh ply_mesh;
    if (in_format == MeshFormat::ply) {
        ply = read_ply(input);
        ply_mesh = extract_mesh(ply, in_name);
        report.faces_from = face_source_name(face_source(ply).kind);
        report.input_format = format_name(ply.format);
    } else {
        if (options.features.rfind("prop:", 0) == 0 || !options.confidence.empty())
            throw InputError(in_name + ": prop:NAME and --confidence read PLY vertex properties, which " +
                             mesh_format_name(in_format) + " files do not have");
        document = read_mesh_document(input, in_name);
        report.input_format = std::string(mesh_format_name(in_format)) +
                              (in_format == MeshFormat::stl ? (document.stl_binary ? " binary" : " ascii") : "");
        report.welded_corners = document.welded_corners;
    }
    const Mesh& mesh = in_format == MeshFormat::ply ? ply_mesh : document.mesh;
    const SerialIfSmall serial(mesh.vertex_count());
    if (mesh.face_count() == 0 && mesh.vertex_count() > 0) throw InputError(in_name + ": no faces: nothing to smooth");
    report.vertices = mesh.vertex_count();
    report.faces = mesh.face_count();
    report.thin_faces = thin_faces(mesh);
    report.weights = resolve_weights(options.patches.smooth.weights, report.thin_faces, report.faces);
    const NoiseEstimate noise = estimate_noise(mesh);
    report.noise_h = noise.sigma_h();
    phase(options, "read " + std::to_string(report.vertices) + " vertices, " + std::to_string(report.faces) +
                       " faces (" + report.input_format + ")");
    report.seconds.read = seconds_since(clock);

    SmoothOptions smoothing = options.patches.smooth;
    smoothing.weights = report.weights;
    clock = std::chrono::steady_clock::now();
    report.lambda_rule = options.lambda_rule;
    if (options.lambda_rule == LambdaRule::risk) {
        phase(options, "choosing lambda");
        LambdaOptions search;
        search.progress = options.progress;
        search.smooth_boundaries = smoothing.smooth_boundaries;
        smoothing.barycenter_weight = choose_barycenter_weight(mesh, noise, report.weights, search).lambda;
        phase(options, "lambda " + std::to_string(smoothing.barycenter_weight));
    } else if (options.lambda_rule == LambdaRule::noise) {
        smoothing.barycenter_weight = barycenter_weight_for_noise(report.noise_h, report.thin_faces, report.faces);
    }
    report.lambda = smoothing.barycenter_weight;
    report.seconds.lambda = seconds_since(clock);

    clock = std::chrono::steady_clock::now();
    const Constraints constraints = constraints_in_core(options, ply, mesh, in_name);
    report.seconds.features = seconds_since(clock);
    phase(options, "smoothing");
    smoothing.progress = options.progress;
    const SmoothResult result = smooth(mesh, constraints, smoothing);
    phase(options, "solved: " + std::to_string(result.iterations) + " iterations");

    clock = std::chrono::steady_clock::now();
    phase(options, "writing " + display_name(output, "<stdout>"));
    if (out_format == MeshFormat::ply) {
        const PlyFormat ply_format = options.output_format >= 0     ? static_cast<PlyFormat>(options.output_format)
                                     : in_format == MeshFormat::ply ? ply.format
                                                                    : PlyFormat::binary_little_endian;
        if (in_format == MeshFormat::ply) {
            store_positions(ply, mesh, result.positions);
            write_ply(ply, output, ply_format);
        } else {
            write_ply(ply_of_mesh(mesh, result.positions), output, ply_format);
        }
    } else if (out_format == in_format) {
        if (const std::uint64_t kept = write_mesh_document(document, result.positions, output))
            report.warnings.push_back(std::to_string(kept) +
                                      " OBJ normals (vn) shared by several vertices were kept as they were");
    } else {
        write_mesh(mesh, result.positions, out_format, output);
    }
    report.seconds.write = seconds_since(clock);

    report.direct = smoothing.solver == SolverKind::direct;
    report.feature_vertices = result.feature_vertices;
    report.fixed_vertices = result.fixed_vertices;
    report.boundary_vertices = result.boundary_vertices;
    report.rim_vertices = result.rim_vertices;
    report.rim_lambda = result.rim_lambda;
    report.boundary_curves = result.boundary_curves;
    report.crease_sides = result.crease_sides;
    report.trusted_faces = result.trusted_faces;
    report.seconds.features += result.crease_seconds;
    report.max_iterations = result.iterations;
    report.mean_iterations = static_cast<double>(result.iterations);
    report.iteration_cap = smoothing.max_iterations;
    report.residual = result.residual;
    report.tolerance = smoothing.tolerance;
    report.seconds.boundary = result.boundary_seconds;
    report.seconds.assemble = result.assemble_seconds;
    report.seconds.solve = result.solve_seconds;
    add_triangulation_warning(report);
    if (!report.direct) add_convergence_warning(report);
    return report;
}

// in_core_bytes() and, with --lambda sure, the choice's vectors beside the mesh (1M-vertex
// torus: a peak of 492 MB against 375 MB with a given lambda).
std::uint64_t needed_in_core(const RunOptions& options, std::uint64_t vertices, std::uint64_t faces) {
    return in_core_bytes(vertices, faces, options.patches.smooth) +
           (options.lambda_rule == LambdaRule::risk ? 120 * vertices : 0);
}

// Stays in core whatever the budget: the direct solve (asked for by name), range grids and
// triangle strips (decoded whole: a strip record can hold every triangle), and lambda below
// the minimum (only in core can every component be checked).
bool in_core_only(const SmoothOptions& smoothing, FaceSource::Kind faces_from) {
    return smoothing.solver == SolverKind::direct || faces_from == FaceSource::Kind::range_grid ||
           faces_from == FaceSource::Kind::triangle_strips || smoothing.barycenter_weight < min_barycenter_weight;
}

}  // namespace

RunReport smooth_file(const std::string& input, const std::string& output, const RunOptions& given) {
    const RunOptions options = resolved(given);
    const auto start = std::chrono::steady_clock::now();
    const std::string in_name = display_name(input, "<stdin>");
    const std::uint64_t budget = resolve_memory_budget(options.memory_budget);
    // Formats other than PLY are read once, whole, in core: never spooled.
    RunReport report;
    const MeshFormat in_format = mesh_format_of(input), out_format = mesh_format_of(output);
    if (in_format != MeshFormat::ply || out_format != MeshFormat::ply) {
        const MeshFormat other = in_format != MeshFormat::ply ? in_format : out_format;
        if (options.mode == RunMode::out_of_core)
            throw InputError(std::string(mesh_format_name(other)) +
                             " files are smoothed in core; convert to PLY to smooth out of core");
        report = smooth_in_core(input, in_name, output, options, budget);
        report.options = given;
        const std::uint64_t needed = needed_in_core(options, report.vertices, report.faces);
        if (needed > working_budget(budget))
            report.warnings.push_back("the run needed about " + std::to_string(needed >> 20) + " MiB, over the " +
                                      std::to_string(budget >> 20) + " MiB budget: " + mesh_format_name(other) +
                                      " files are smoothed in core; as PLY it would have run out of core");
        report.seconds.total = seconds_since(start);
        return report;
    }
    // Input that cannot be read twice is spooled when the mode depends on its size or it is
    // streamed.
    std::string file = input;
    std::unique_ptr<TemporaryFile> spool;
    if (!is_rereadable(input) && options.mode != RunMode::in_core) {
        spool = std::make_unique<TemporaryFile>(temporary_directory(options.work_directory), "gls-input-", ".ply");
        phase(options, "spooling " + in_name + " to " + spool->path());
        spool_input(input, spool->path());
        file = spool->path();
    }
    bool out_of_core = options.mode == RunMode::out_of_core;
    std::uint64_t vertex_count = std::numeric_limits<std::uint64_t>::max();
    if (options.mode != RunMode::in_core) {
        const InputCounts counts = input_counts(file, in_name);
        vertex_count = counts.vertices;
        if (options.mode == RunMode::automatic)
            out_of_core = !in_core_only(options.patches.smooth, counts.faces_from) &&
                          needed_in_core(options, counts.vertices, counts.faces) > working_budget(budget);
        if (out_of_core)
            phase(options, "out of core: " + std::to_string(vertex_count) + " vertices, budget " +
                               std::to_string(budget >> 20) + " MiB");
    }
    if (out_of_core)
        report = from_stream(smooth_stream(file, output, stream_options(options, vertex_count, budget, false)));
    else report = smooth_in_core(file, in_name, output, options, budget);
    report.seconds.total = seconds_since(start);
    report.options = given;
    return report;
}

RunReport smooth_file_in_group(const ProcessGroup& group, const std::string& input, const std::string& output,
                               const RunOptions& given) {
    const RunOptions options = resolved(given);
    const auto start = std::chrono::steady_clock::now();
    const bool root = group.rank() == 0;
    std::string error, work;
    // Every process runs each step, then all agree on going on.
    auto step = [&](const std::function<void()>& body) {
        if (error.empty()) try {
                body();
            } catch (const std::exception& e) {
                error = e.what();
            }
        if (group.all(error.empty())) return;
        if (!error.empty()) throw Error("rank " + std::to_string(group.rank()) + ": " + error);
        throw PeerFailure();
    };
    std::unique_ptr<TemporaryDirectory> owned;  // process 0's; the others only see its path
    StreamOptions runtime = runtime_options(options);
    runtime.memory_budget = resolve_memory_budget(options.memory_budget);
    step([&] {
        if (!root) return;
        owned = std::make_unique<TemporaryDirectory>(temporary_directory(options.work_directory), "gls-mpi-");
        if (options.keep_work) owned->keep();
        work = owned->path();
        std::string file = input;
        if (!is_rereadable(input)) {
            file = work + "/input.ply";
            spool_input(input, file);
        }
        phase(options, "partitioning for " + std::to_string(group.size()) + " ranks into " + work);
        partition_file(file, work, options);
    });
    work = group.broadcast(work);
    StreamReport last;
    for (int pass = 1; pass <= options.patches.passes; ++pass) {
        step([&] {
            stream_solve(work, pass, static_cast<std::uint32_t>(group.rank()), static_cast<std::uint32_t>(group.size()),
                         runtime);
        });
        step([&] {
            if (root) last = stream_blend(work, pass, pass == options.patches.passes ? output : "", runtime);
        });
    }
    RunReport report = from_stream(last);
    if (options.keep_work) report.work_directory = work;
    report.seconds.total = seconds_since(start);
    report.options = given;
    return report;
}

std::uint32_t partition_file(const std::string& input, const std::string& work_directory, const RunOptions& given) {
    const RunOptions options = resolved(given);
    const std::uint64_t vertices = input_counts(input, input).vertices;
    const std::uint64_t budget = resolve_memory_budget(options.memory_budget);
    return stream_partition(input, work_directory, stream_options(options, vertices, budget, true));
}

void solve_shard(const std::string& work_directory, int pass, std::uint32_t shard, std::uint32_t shards,
                 const RunOptions& options) {
    stream_solve(work_directory, pass, shard, shards, runtime_options(options));
}

RunReport blend_file(const std::string& work_directory, int pass, const std::string& output,
                     const RunOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    RunReport report = from_stream(stream_blend(work_directory, pass, output, runtime_options(options)));
    report.seconds.total = seconds_since(start);
    return report;
}

namespace {

// Every option of a run, under the names the CLI's options have (without "--", '-' as '_');
// null where the run chose (a default budget, patch size or halo).
JsonObject options_json(const RunOptions& o) {
    JsonObject json;
    SmoothOptions smooth = o.patches.smooth;
    const LambdaRule rule = o.lambda_rule;
    for_each_smoothing_field(smooth, [&json, rule](const char* key, const char*, auto& value) {
        using T = std::decay_t<decltype(value)>;
        if constexpr (std::is_same_v<T, LaplacianWeights>) json.text(key, weights_name(value));
        else if constexpr (std::is_same_v<T, Preconditioner>) json.text(key, preconditioner_name(value));
        else if constexpr (std::is_same_v<T, bool>) json.boolean(key, value);
        else if constexpr (std::is_floating_point_v<T>) {
            if (rule != LambdaRule::given && std::string(key) == "lambda") json.text(key, lambda_rule_name(rule));
            else json.number(key, value);
        } else json.integer(key, static_cast<std::int64_t>(value));
    });
    json.text("solver", smooth.solver == SolverKind::direct ? "direct" : "cg");
    json.text("features", o.features).text("fixed", o.fixed_file).text("confidence", o.confidence);
    json.text("mode", o.mode == RunMode::in_core ? "in-core" : o.mode == RunMode::out_of_core ? "out-of-core" : "auto");
    if (o.memory_budget) json.count("memory_budget", o.memory_budget);
    else json.null("memory_budget");
    if (o.patches.patch_vertices) json.count("patch_vertices", o.patches.patch_vertices);
    else json.null("patch_vertices");
    if (o.patches.halo_rings) json.integer("halo_rings", o.patches.halo_rings);
    else json.null("halo_rings");
    json.integer("passes", o.patches.passes);
    json.text("output", o.output_format < 0 ? "input" : format_name(static_cast<PlyFormat>(o.output_format)));
    return json;
}

}  // namespace

std::string report_json(const RunReport& r) {
    const bool streamed = r.out_of_core;
    auto applies = [](JsonObject& json, const char* key, bool yes, double value) -> JsonObject& {
        return json.number(key, yes ? value : std::numeric_limits<double>::quiet_NaN());
    };
    JsonObject seconds, iterations, json;
    seconds.number("read", r.seconds.read);
    applies(seconds, "lambda", !streamed, r.seconds.lambda);
    applies(seconds, "features", !streamed, r.seconds.features);
    applies(seconds, "partition", streamed, r.seconds.partition);
    seconds.number("boundary", r.seconds.boundary);
    applies(seconds, "assemble", !streamed, r.seconds.assemble);
    seconds.number("solve", r.seconds.solve);
    applies(seconds, "patch_solves", streamed, r.seconds.patch_solves);
    applies(seconds, "blend", streamed, r.seconds.blend);
    seconds.number("write", r.seconds.write).number("total", r.seconds.total);
    iterations.integer("max", r.max_iterations).number("mean", r.mean_iterations);
    json.count("vertices", r.vertices).count("faces", r.faces).text("faces_from", r.faces_from);
    json.count("thin_faces", r.thin_faces).text("weights_used", weights_name(r.weights)).number("noise_h", r.noise_h);
    json.number("lambda", r.lambda).text("lambda_rule", lambda_rule_name(r.lambda_rule));
    json.count("welded_corners", r.welded_corners);
    json.count("feature_vertices", r.feature_vertices).count("fixed_vertices", r.fixed_vertices);
    json.count("boundary_vertices", r.boundary_vertices).count("rim_vertices", r.rim_vertices);
    applies(json, "rim_lambda", r.rim_vertices > 0, r.rim_lambda).count("boundary_curves", r.boundary_curves);
    applies(json, "crease_sides", !streamed, static_cast<double>(r.crease_sides));
    applies(json, "trusted_faces", !streamed, static_cast<double>(r.trusted_faces));
    json.text("mode", streamed ? "out-of-core" : "in-core").text("solver", r.direct ? "direct" : "cg");
    json.count("patches", r.patches);
    applies(json, "patch_vertices", streamed, static_cast<double>(r.patch_vertices));
    applies(json, "max_region_vertices", streamed, static_cast<double>(r.max_region_vertices));
    applies(json, "halo_rings", streamed, r.halo_rings);
    json.integer("passes", r.passes).object("iterations", iterations).number("residual", r.residual);
    json.number("tolerance", r.tolerance).integer("iteration_cap", r.iteration_cap);
    applies(json, "truncated_vertices", streamed, static_cast<double>(r.truncated_vertices));
    json.count("memory_budget_bytes", r.memory_budget);
    applies(json, "disk_estimate_bytes", streamed, static_cast<double>(r.disk_estimate_bytes));
    json.object("seconds", seconds);
    if (r.work_directory.empty()) json.null("work_directory");
    else json.text("work_directory", r.work_directory);
    JsonArray warnings;
    for (const std::string& warning : r.warnings) warnings.text(warning);
    json.array("warnings", warnings);
    if (r.options) json.object("options", options_json(*r.options));
    else json.null("options");
    struct rusage usage {};
    getrusage(RUSAGE_SELF, &usage);
    json.count("peak_rss_bytes", static_cast<std::uint64_t>(usage.ru_maxrss) * 1024);
    return json.str();
}

}  // namespace gls
