// smooth_patches: the out-of-core driver for a mesh already in memory, through files, so
// tests and benchmarks run exactly what `gls smooth --out-of-core` runs.
#include <cmath>
#include <cstring>

#include "io/ply.h"
#include "stream.h"

namespace gls {

int default_halo_rings(double lambda) {
    if (!(lambda > 0)) return 64;
    return std::max(4, static_cast<int>(std::ceil(4.8 / std::sqrt(lambda))));
}

SmoothResult smooth_patches(const Mesh& mesh, const Constraints& constraints, const PatchOptions& options,
                            StreamReport* report, const std::string& work_directory) {
    const std::uint64_t n = mesh.vertex_count();
    if (!constraints.fixed_positions.empty())
        throw InputError(
            "smooth_patches: fixed vertices are held at their input positions; fixed_positions is not supported");
    if (!constraints.fixed.empty() && constraints.fixed.size() != n)
        throw InputError("fixed mask size != vertex count");
    if (!constraints.feature.empty() && constraints.feature.size() != n)
        throw InputError("feature mask size != vertex count");
    // Every vertex isolated: nothing to stream (smooth_stream refuses such files), none moves.
    if (mesh.face_count() == 0) return smooth(mesh, constraints, options.smooth);
    const TemporaryDirectory directory(temporary_directory(work_directory), "gls-patches-");

    PlyFile ply;
    PlyElement vertices;
    vertices.name = "vertex";
    vertices.count = n;
    for (const char* axis : {"x", "y", "z"}) {
        PlyProperty p;
        p.name = axis;
        p.type = PlyType::float64;
        vertices.properties.push_back(p);
    }
    const bool confidence = !constraints.confidence.empty();
    if (confidence) {
        PlyProperty p;
        p.name = "confidence";
        p.type = PlyType::float64;
        vertices.properties.push_back(p);
    }
    const std::size_t per_vertex = confidence ? 4 : 3;
    vertices.data.resize(per_vertex * n * sizeof(double));
    for (std::uint64_t v = 0; v < n; ++v) {
        double record[4];
        for (int c = 0; c < 3; ++c) record[c] = mesh.positions[3 * v + c];
        if (confidence) record[3] = constraints.confidence[v];
        std::memcpy(vertices.data.data() + per_vertex * v * sizeof(double), record, per_vertex * sizeof(double));
    }
    PlyElement faces;
    faces.name = "face";
    faces.count = mesh.face_count();
    PlyProperty list;
    list.name = "vertex_indices";
    list.is_list = true;
    list.count_type = PlyType::uint32;
    list.type = PlyType::uint32;
    faces.properties.push_back(list);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const auto corners = static_cast<std::uint32_t>(mesh.face_offsets[f + 1] - mesh.face_offsets[f]);
        const auto* count = reinterpret_cast<const std::uint8_t*>(&corners);
        faces.data.insert(faces.data.end(), count, count + 4);
        const auto* first = reinterpret_cast<const std::uint8_t*>(&mesh.face_indices[mesh.face_offsets[f]]);
        faces.data.insert(faces.data.end(), first, first + 4 * std::size_t{corners});
    }
    ply.elements = {std::move(vertices), std::move(faces)};
    const std::string in = directory.path() + "/in.ply", out = directory.path() + "/out.ply";
    write_ply(ply, in, PlyFormat::binary_little_endian);
    ply = PlyFile{};

    StreamOptions stream;
    stream.patches = options;
    stream.work_directory = directory.path();
    stream.progress = options.smooth.progress;
    if (confidence) stream.confidence_property = "confidence";
    for (std::uint64_t v = 0; v < n; ++v) {
        if (!constraints.feature.empty() && constraints.feature[v]) stream.feature_vertices.push_back(v);
        if (!constraints.fixed.empty() && constraints.fixed[v]) stream.fixed_vertices.push_back(v);
    }
    const StreamReport figures = smooth_stream(in, out, stream);
    if (report) *report = figures;
    SmoothResult result;
    result.positions = extract_mesh(read_ply(out), out).positions;
    result.iterations = figures.max_iterations;
    result.residual = figures.max_residual;
    result.feature_vertices = figures.feature_vertices;
    result.fixed_vertices = figures.fixed_vertices;
    result.boundary_vertices = figures.boundary_vertices;
    result.rim_vertices = figures.rim_vertices;
    result.rim_lambda = figures.rim_lambda;
    result.boundary_curves = figures.boundary_curves;
    return result;
}

}  // namespace gls
