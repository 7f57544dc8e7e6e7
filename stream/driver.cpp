// gls stream, the out-of-core driver: a PLY file in, a PLY file out, with memory bounded by a
// budget whatever the scan's size. Every per-vertex or per-face array lives in a spill file;
// memory holds fixed-size buffers, a sparse voxel index and the patches being solved.
//
// The passes (n vertices, f faces; sequential unless noted), one file each:
//   read      input -> positions.bin (3 doubles per vertex), flags.bin (if any vertex is
//             constrained), bounding box and edge lengths                     pass_read.cpp
//   partition positions.bin -> voxel counts -> recursive bisection           pass_partition.cpp
//   route     every vertex and face -> patches/P.vtx, P.fac of each patch whose halo may
//             hold it (the input is read a second time)                      pass_partition.cpp
//   noise     the samples' 2-ring faces, kept while read and route stream the faces, fitted
//             with their corners from positions.bin                          pass_noise.cpp
//   boundary  open sides per patch -> the curves solved -> boundary.bin      pass_boundary.cpp
//   solve     per patch, in parallel: rings, GLS with the outer two rings held -> passK/P.res
//                                                                            pass_solve.cpp
//   blend     patch results summed in patch order -> positions-K.bin        pass_blend.cpp
//   normals   in vertex ranges, if the output has nx, ny, nz                 pass_write.cpp
//   write     the input again, x y z (and normals) replaced -> OUT (atomic)  pass_write.cpp
// The per-patch mathematics (rings, held rim, blend weights) is in patch.cpp, apart from
// the files.
#include <algorithm>
#include <chrono>
#include <filesystem>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls {

void check_confidence(const double* values, std::uint64_t count, std::uint64_t first, const std::string& name) {
    for (std::uint64_t k = 0; k < count; ++k)
        if (!(values[k] >= 0) || !std::isfinite(values[k]))
            throw InputError(name + ": vertex " + std::to_string(first + k) + " has confidence " +
                             std::to_string(values[k]) + "; confidences must be finite numbers >= 0");
}

double confidence_mean(double sum, std::uint64_t count, const std::string& name) {
    const double mean = count ? sum / static_cast<double>(count) : 0.0;
    if (count && !(mean > 0)) throw InputError(name + ": every confidence is 0");
    return mean;
}

double confidence_weight(double c, double mean) { return std::max(c / mean, min_confidence_weight); }

std::vector<double> normalised_confidence(std::vector<double> values, const std::string& name) {
    check_confidence(values.data(), values.size(), 0, name);
    double sum = 0;
    for (double c : values) sum += c;
    const double mean = confidence_mean(sum, values.size(), name);
    for (double& c : values) c = confidence_weight(c, mean);
    return values;
}

namespace stream_detail {

void report_progress(const StreamOptions& options, const char* stage, double done) {
    if (options.progress) options.progress(stage, std::min(1.0, std::max(0.0, done)));
}

std::vector<std::uint32_t> all_patches(const Manifest& manifest) {
    std::vector<std::uint32_t> patches(manifest.settings.patches);
    for (std::uint32_t q = 0; q < patches.size(); ++q) patches[q] = q;
    return patches;
}

namespace {

void record_input(const InputScan& scan, Manifest& manifest, bool checksum) {
    manifest.input = scan.input;
    manifest.name = scan.name;
    manifest.faces_from = scan.faces_from;
    manifest.vertices = scan.vertices;
    manifest.faces = scan.polygons;
    manifest.thin_faces = scan.thin_faces;
    manifest.vertex_element = scan.vertex_element;
    manifest.face_element = scan.face_element;
    manifest.has_faces = scan.has_faces;
    manifest.output_normals = scan.output_normals;
    manifest.settings.any_feature = scan.any_feature;
    manifest.settings.triangle_records = scan.triangles_only();
    if (scan.confidence)
        manifest.settings.confidence_mean = confidence_mean(scan.confidence_sum, scan.vertices, scan.name);
    if (checksum) {
        manifest.input_bytes = std::filesystem::file_size(scan.input);
        manifest.input_checksum = file_checksum(scan.input);
    }
}

void record_figures(const StreamReport& report, Manifest& manifest) {
    manifest.boundary_vertices = report.boundary_vertices;
    manifest.rim_vertices = report.rim_vertices;
    manifest.rim_lambda = report.rim_lambda;
    manifest.boundary_curves = report.boundary_curves;
    manifest.patch_vertices = report.patch_vertices;
    manifest.read_seconds = report.read_seconds;
    manifest.partition_seconds = report.partition_seconds;
    manifest.boundary_seconds = report.boundary_seconds;
}

}  // namespace

Manifest partition_work(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                        StreamReport& report, bool staged) {
    const WorkBudget budget(report.memory_budget, options.patches.smooth);
    Manifest manifest = plan(options);
    report.halo_rings = manifest.settings.rings;
    report.passes = manifest.passes;

    NoiseSampler noise;
    const InputScan scan = read_pass(input_path, work, options, budget, noise, report);
    record_input(scan, manifest, staged);
    SpatialPartition partition = partition_pass(scan, work, options, manifest.settings, budget, report, staged);
    const auto route_start = std::chrono::steady_clock::now();
    route_pass(scan, work, partition, manifest.settings, budget, options, noise);
    report.partition_seconds += seconds_since(route_start);
    const auto noise_start = std::chrono::steady_clock::now();
    manifest.noise_h = noise.estimate(work.file("positions.bin"), scan.sides).sigma_h();
    work.discard("positions.bin");
    report.boundary_seconds += seconds_since(noise_start);
    if (manifest.settings.lambda_from_noise)
        manifest.settings.smooth.barycenter_weight =
            barycenter_weight_for_noise(manifest.noise_h, scan.thin_faces, scan.polygons);
    const Boundary boundary = boundary_pass(work, manifest.settings, scan, options, report);

    record_figures(report, manifest);
    save_boundary(work.file("boundary.bin"), boundary);
    save_manifest(work.file("manifest"), manifest);
    return manifest;
}

}  // namespace stream_detail

using namespace stream_detail;

std::uint64_t in_core_bytes(std::uint64_t vertices, std::uint64_t faces, const SmoothOptions& options) {
    // 1M-vertex torus, 2M faces, CG, the PLY file held: 431 MiB peak (Jacobi), 1074 MiB
    // (IC(0): the assembled matrix and its factor); creases add about 390 MiB (face rings,
    // their spatial weights, the filter's guides, filtered normals; the 1M cube of
    // bench/creases.sh: about 760 MiB peak) and solve without IC(0).
    const double per_vertex = options.smooth_creases ? 820.0 : uses_incomplete_cholesky(options) ? 1080.0 : 400.0;
    const double bytes = per_vertex * static_cast<double>(vertices) + 24.0 * static_cast<double>(faces);
    return bytes < 1.8e19 ? static_cast<std::uint64_t>(bytes) : std::numeric_limits<std::uint64_t>::max();
}

StreamReport smooth_stream(const std::string& input, const std::string& output, const StreamOptions& options) {
    StreamReport report;
    report.memory_budget = resolve_memory_budget(options.memory_budget);
    const WorkBudget budget(report.memory_budget, options.patches.smooth);
    const WorkDirectory work(options.work_directory, options.keep_work);
    if (options.keep_work) report.work_directory = work.path();
    const Manifest manifest = partition_work(input, work, options, report, false);
    fill_report(manifest, report);
    for (int pass = 1; pass <= manifest.passes; ++pass) {
        solve_pass(manifest, work, pass, all_patches(manifest), budget, options, report);
        work.discard("positions-" + std::to_string(pass - 1) + ".bin");
        if (pass == manifest.passes) work.discard("patches");
        blend_pass(manifest, work, pass, budget, options, report);
        work.discard("pass" + std::to_string(pass));
    }
    write_pass(manifest, work, output, budget, options, report);
    return report;
}

}  // namespace gls
