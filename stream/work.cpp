// gls stream: the work directory, its manifest and the boundary file (see detail/work.h).
#include "detail/work.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <type_traits>

#include "detail/spill.h"

namespace gls::stream_detail {

namespace fs = std::filesystem;

WorkDirectory::WorkDirectory(const std::string& parent, bool keep)
    : owned_(std::make_unique<TemporaryDirectory>(temporary_directory(parent), "gls-work-")),
      path_(owned_->path()),
      keep_(keep) {
    if (keep) owned_->keep();
    std::error_code error;
    fs::create_directories(path_ + "/patches", error);
    if (error) throw IoError(path_ + ": cannot create the work directory: " + error.message());
}

WorkDirectory::WorkDirectory(const std::string& path) : path_(path), keep_(false) {
    std::error_code error;
    fs::create_directories(path_ + "/patches", error);
    if (error) throw IoError(path_ + ": cannot create the work directory: " + error.message());
}

void WorkDirectory::discard(const std::string& name) const {
    std::error_code ignored;
    if (!keep_) fs::remove_all(file(name), ignored);
}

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
    throw IoError(work.path() + message);
}

std::uint64_t side_hash(std::uint32_t a, std::uint32_t b) {
    std::uint64_t x = (static_cast<std::uint64_t>(a) << 32 | b) + 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

namespace {

// Every manifest field once, for writing and reading.
template <typename M, typename Field>
void manifest_fields(M& manifest, Field field) {
    field("format", manifest.format);
    field("version", manifest.version);
    field("input", manifest.input);
    field("name", manifest.name);
    field("input_bytes", manifest.input_bytes);
    field("input_checksum", manifest.input_checksum);
    field("vertices", manifest.vertices);
    field("faces", manifest.faces);
    field("thin_faces", manifest.thin_faces);
    field("noise_h", manifest.noise_h);
    field("vertex_element", manifest.vertex_element);
    field("face_element", manifest.face_element);
    field("has_faces", manifest.has_faces);
    field("faces_from", manifest.faces_from);
    field("output_normals", manifest.output_normals);
    field("output_format", manifest.output_format);
    field("passes", manifest.passes);
    field("patch_vertices", manifest.patch_vertices);
    field("boundary_vertices", manifest.boundary_vertices);
    field("rim_vertices", manifest.rim_vertices);
    field("rim_lambda", manifest.rim_lambda);
    field("boundary_curves", manifest.boundary_curves);
    field("constraints_checksum", manifest.constraints_checksum);
    field("read_seconds", manifest.read_seconds);
    field("partition_seconds", manifest.partition_seconds);
    field("boundary_seconds", manifest.boundary_seconds);
    field("patches", manifest.settings.patches);
    field("halo_rings", manifest.settings.rings);
    field("blend_rings", manifest.settings.blend_rings);
    field("any_feature", manifest.settings.any_feature);
    field("confidence_mean", manifest.settings.confidence_mean);
    field("lambda_from_noise", manifest.settings.lambda_from_noise);
    field("triangle_records", manifest.settings.triangle_records);
    field("patch_bytes", manifest.settings.patch_bytes);
    for_each_smoothing_field(manifest.settings.smooth,
                             [&](const char* key, const char*, auto& value) { field(key, value); });
}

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

template <typename T>
void parse_manifest_value(const std::string& text, T& value) {
    if constexpr (std::is_same_v<T, std::string>) value = text;
    else if constexpr (std::is_floating_point_v<T>) value = std::strtod(text.c_str(), nullptr);
    else if constexpr (std::is_enum_v<T>) value = static_cast<T>(std::stoi(text));
    else value = static_cast<T>(std::stoull(text));
}

std::string read_text(const std::string& path, const std::string& directory) {
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file)
        throw InputError(directory + ": not a partitioned work directory (no manifest: run gls partition first)");
    std::string text;
    char buffer[4096];
    for (std::size_t got; (got = std::fread(buffer, 1, sizeof buffer, file)) > 0;) text.append(buffer, got);
    std::fclose(file);
    return text;
}

}  // namespace

Manifest plan(const StreamOptions& options) {
    const PatchOptions& patching = options.patches;
    if (patching.passes < 1) throw InputError("passes must be at least 1");
    if (!(patching.smooth.barycenter_weight >= 0) || !std::isfinite(patching.smooth.barycenter_weight))
        throw InputError("lambda (barycenter weight) must be a finite number >= 0");
    // The halo grows like 1 / sqrt(lambda), and below the minimum the global system is singular.
    if (patching.smooth.barycenter_weight < min_barycenter_weight) {
        char message[256];
        std::snprintf(message, sizeof message,
                      "out of core, lambda (barycenter weight) must be at least %g (it is %g); smaller lambda runs in "
                      "core (--in-core), with a feature or fixed vertex in every component",
                      min_barycenter_weight, patching.smooth.barycenter_weight);
        throw InputError(message);
    }
    Manifest manifest;
    manifest.version = GLS_VERSION;
    Settings& settings = manifest.settings;
    // barycenter_weight_for_noise() is never below the paper's default.
    const double least_lambda =
        patching.lambda_from_noise ? SmoothOptions{}.barycenter_weight : patching.smooth.barycenter_weight;
    settings.rings = patching.halo_rings > 0
                         ? patching.halo_rings
                         : default_halo_rings(least_lambda) +
                               (patching.smooth.smooth_creases ? crease_rings(patching.smooth.creases) + 1 : 0);
    settings.blend_rings = std::max(1, settings.rings / 4);
    settings.smooth = patching.smooth;
    settings.smooth.progress = nullptr;
    settings.lambda_from_noise = patching.lambda_from_noise;
    manifest.passes = patching.passes;
    manifest.output_format = options.output_format;
    manifest.patch_vertices = patching.patch_vertices;
    std::vector<std::uint64_t> features = options.feature_vertices, fixed = options.fixed_vertices;
    std::sort(features.begin(), features.end());
    std::sort(fixed.begin(), fixed.end());
    std::uint64_t hash = std::hash<std::string>{}(options.feature_property + "\n" + options.confidence_property);
    for (const auto* list : {&features, &fixed}) {
        hash = side_hash(static_cast<std::uint32_t>(hash >> 32), static_cast<std::uint32_t>(hash)) ^ list->size();
        for (std::uint64_t v : *list)
            hash = side_hash(static_cast<std::uint32_t>(hash), static_cast<std::uint32_t>(v)) ^ (v >> 32);
    }
    manifest.constraints_checksum = hash;
    return manifest;
}

void save_manifest(const std::string& path, const Manifest& manifest) {
    std::string text = "gls work directory\n";
    manifest_fields(manifest, [&](const char* key, const auto& value) {
        text += std::string(key) + " " + manifest_text(value) + "\n";
    });
    OutputFile out(path);
    out.write(text.data(), text.size());
    out.commit();
}

Manifest load_manifest(const std::string& directory) {
    const std::string path = directory + "/manifest";
    const std::string text = read_text(path, directory);
    if (text.rfind("gls work directory\n", 0) != 0) throw InputError(path + ": not a gls manifest");
    std::map<std::string, std::string> values;
    for (std::size_t at = text.find('\n') + 1; at < text.size();) {
        const std::size_t end = text.find('\n', at), space = text.find(' ', at);
        if (end == std::string::npos || space == std::string::npos || space > end)
            throw InputError(path + ": damaged manifest");
        values[text.substr(at, space - at)] = text.substr(space + 1, end - space - 1);
        at = end + 1;
    }
    const auto version = values.find("version");
    const auto format = values.find("format");
    if (version == values.end() || version->second != GLS_VERSION || format == values.end() ||
        format->second != std::to_string(work_format_version))
        throw InputError(path + ": written by gls " +
                         (version == values.end() ? std::string("before 0.2") : version->second) +
                         (format == values.end() ? std::string(" (an older work format)")
                                                 : " (work format " + format->second + ")") +
                         ", this is gls " + GLS_VERSION + " (work format " + std::to_string(work_format_version) +
                         "); partition again with this version");
    Manifest manifest;
    manifest_fields(manifest, [&](const char* key, auto& value) {
        const auto it = values.find(key);
        if (it == values.end()) throw InputError(path + ": manifest has no '" + key + "'");
        parse_manifest_value(it->second, value);
    });
    return manifest;
}

void check_same_run(const Manifest& found, const Manifest& planned, const std::string& directory) {
    auto differs = [&](const std::string& what, bool different) {
        if (different)
            throw InputError(directory + ": already partitioned with a different " + what +
                             "; use a new work directory or remove this one");
    };
    differs("input file", found.input != planned.input);
    differs("input size", found.input_bytes != planned.input_bytes);
    differs("input content (checksum)", found.input_checksum != planned.input_checksum);
    SmoothOptions a = found.settings.smooth;
    std::vector<std::string> values;
    for_each_smoothing_field(a, [&](const char*, const char*, auto& value) { values.push_back(manifest_text(value)); });
    SmoothOptions b = planned.settings.smooth;
    differs("lambda rule (a number or auto)", found.settings.lambda_from_noise != planned.settings.lambda_from_noise);
    // From the noise pass, which the plan has not run.
    if (planned.settings.lambda_from_noise) b.barycenter_weight = a.barycenter_weight;
    std::size_t k = 0;
    for_each_smoothing_field(
        b, [&](const char*, const char* what, auto& value) { differs(what, values[k++] != manifest_text(value)); });
    differs("halo", found.settings.rings != planned.settings.rings);
    differs("pass count", found.passes != planned.passes);
    differs("output encoding", found.output_format != planned.output_format);
    differs("set of feature or fixed vertices or confidence property",
            found.constraints_checksum != planned.constraints_checksum);
    differs("patch size", planned.patch_vertices != 0 && found.patch_vertices != planned.patch_vertices);
}

LaplacianWeights weights_used(const Manifest& manifest) {
    return resolve_weights(manifest.settings.smooth.weights, manifest.thin_faces, manifest.faces);
}

void fill_report(const Manifest& manifest, StreamReport& report) {
    report.vertices = manifest.vertices;
    report.faces = manifest.faces;
    report.thin_faces = manifest.thin_faces;
    report.weights = weights_used(manifest);
    report.lambda = manifest.settings.smooth.barycenter_weight;
    report.lambda_from_noise = manifest.settings.lambda_from_noise;
    report.noise_h = manifest.noise_h;
    report.patches = manifest.settings.patches;
    report.patch_vertices = manifest.patch_vertices;
    report.halo_rings = manifest.settings.rings;
    report.passes = manifest.passes;
    report.boundary_vertices = manifest.boundary_vertices;
    report.rim_vertices = manifest.rim_vertices;
    report.rim_lambda = manifest.rim_lambda;
    report.boundary_curves = manifest.boundary_curves;
    report.tolerance = manifest.settings.smooth.tolerance;
    report.iteration_cap = manifest.settings.smooth.max_iterations;
    report.faces_from = manifest.faces_from;
    report.read_seconds = manifest.read_seconds;
    report.partition_seconds = manifest.partition_seconds;
    report.boundary_seconds = manifest.boundary_seconds;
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

}  // namespace gls::stream_detail
