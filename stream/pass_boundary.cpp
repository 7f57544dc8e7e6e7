// gls stream, boundary pass: the scan's open boundary (sides used by one face) and, on a CAD
// fan, its fans' rims, found patch by patch at each side's smaller end, then smoothed as curves
// in one small system (a scan's boundary has O(sqrt n) vertices) whose result every patch holds.
#include <algorithm>
#include <chrono>

#include "../core/geometry.h"
#include "detail/passes.h"

namespace gls::stream_detail {

namespace {

using Side = std::pair<std::uint32_t, std::uint32_t>;

// A side's vertex as its patch holds it.
struct BoundaryEnd {
    VertexRecord record;
    double confidence;  // 0 without a confidence property
};

bool any_side(const std::vector<std::vector<Side>>& sides) {
    return std::any_of(sides.begin(), sides.end(), [](const std::vector<Side>& s) { return !s.empty(); });
}

// The curves over the boundary and rim vertices (ascending ids), solved; sides in global ids.
BoundaryCurves solve_curves(const std::vector<BoundaryEnd>& vertices, const std::vector<std::uint32_t>& ids,
                            const std::vector<std::vector<Side>>& boundary_sides,
                            const std::vector<std::vector<Side>>& rim_sides, const std::vector<std::uint32_t>& corners,
                            const Settings& settings, const StreamOptions& options) {
    const std::uint64_t m = vertices.size();
    auto index = [&](std::uint32_t id) {
        return static_cast<std::uint32_t>(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin());
    };
    // As in core: each side once, (a < b) ascending; boundary vertices marked.
    std::vector<Side> all;
    std::vector<std::uint8_t> on_boundary(m, 0);
    for (const auto* list : {&boundary_sides, &rim_sides})
        for (const auto& patch_sides : *list)
            for (const auto& [a, b] : patch_sides) {
                all.emplace_back(std::min(index(a), index(b)), std::max(index(a), index(b)));
                if (list == &boundary_sides) on_boundary[all.back().first] = on_boundary[all.back().second] = 1;
            }
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    Mesh curves;
    curves.face_offsets.push_back(0);
    for (const auto& [a, b] : all) {
        curves.face_indices.insert(curves.face_indices.end(), {a, b});
        curves.face_offsets.push_back(curves.face_indices.size());
    }
    Constraints constraints;
    curves.positions.resize(3 * m);
    constraints.fixed.assign(m, 0);
    if (settings.any_feature) constraints.feature.assign(m, 0);
    if (settings.confidence_mean > 0) constraints.confidence.resize(m);
    for (std::uint64_t k = 0; k < m; ++k) {
        const VertexRecord& vertex = vertices[k].record;
        for (int c = 0; c < 3; ++c) curves.positions[3 * k + c] = vertex.position[c];
        constraints.fixed[k] = (vertex.flags & fixed_flag) != 0;
        if (settings.any_feature) constraints.feature[k] = (vertex.flags & feature_flag) != 0;
        if (settings.confidence_mean > 0)
            constraints.confidence[k] = confidence_weight(vertices[k].confidence, settings.confidence_mean);
    }
    std::vector<std::uint32_t> corner_indices;
    for (const std::uint32_t id : corners) corner_indices.push_back(index(id));
    SmoothOptions smooth = settings.smooth;
    smooth.progress = options.progress;  // the rims' cross-validation can take minutes
    BoundaryCurves result = any_side(rim_sides) ? smooth_rim_curves(curves, constraints, smooth, ids, corner_indices)
                                                : smooth_curves(curves, constraints, smooth);
    for (std::uint64_t k = 0; k < m; ++k) result.rim_vertices += result.boundary[k] && !on_boundary[k];
    return result;
}

}  // namespace

Boundary boundary_pass(const WorkDirectory& work, const Settings& settings, const InputScan& scan,
                       const StreamOptions& options, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    Boundary boundary;
    const bool boundaries = settings.smooth.smooth_boundaries && scan.unpaired_sides != 0;
    const bool rims = holds_fan_rims(settings.smooth, scan.thin_faces, scan.polygons);
    if (!boundaries && !rims) {
        report.boundary_seconds += seconds_since(start);
        return boundary;
    }
    report_progress(options, "boundary", 0);
    const std::string patch_directory = work.file("patches");
    std::vector<std::vector<Side>> sides(settings.patches), rim_sides(settings.patches);      // global ids
    std::vector<std::vector<BoundaryEnd>> ends(settings.patches), corners(settings.patches);  // the sides' vertices
    std::uint64_t patches_done = 0;
    FirstError error;
#pragma omp parallel for schedule(dynamic, 1)
    for (std::int64_t q = 0; q < static_cast<std::int64_t>(settings.patches); ++q)
        error.run([&] {
            const PatchInput patch =
                load_patch(patch_directory, static_cast<std::uint32_t>(q), settings.triangle_records);
            auto add = [&](std::vector<Side>& to, std::uint32_t a, std::uint32_t b) {
                to.emplace_back(patch.vertices[a].id, patch.vertices[b].id);
                for (const std::uint32_t end : {a, b})
                    ends[q].push_back({patch.vertices[end], patch.confidence.empty() ? 0.0 : patch.confidence[end]});
            };
            if (boundaries)
                for (const auto& [a, b] : core_boundary_sides(patch)) add(sides[q], a, b);
            // A rim at the home patch of its smaller id, whose faces at it are all loaded.
            if (rims) {
                const FanRims found = fan_rims(patch.mesh);
                for (const auto& [a, b] : found.sides) {
                    const bool first = patch.vertices[a].id < patch.vertices[b].id;
                    if (patch.vertices[first ? a : b].flags & home_flag) add(rim_sides[q], a, b);
                }
                for (const std::uint32_t v : found.corners)
                    if (patch.vertices[v].flags & home_flag)
                        corners[q].push_back({patch.vertices[v], patch.confidence.empty() ? 0.0 : patch.confidence[v]});
            }
#pragma omp critical(gls_boundary_progress)
            report_progress(options, "boundary", 0.9 * static_cast<double>(++patches_done) / settings.patches);
        });
    error.rethrow();
    // The boundary vertices, ascending, with their positions and flags from the patches; the
    // fans' corners as in core, only with rims.
    std::vector<BoundaryEnd> vertices;
    std::vector<std::uint32_t> corner_ids;
    for (auto& patch_ends : ends) {
        vertices.insert(vertices.end(), patch_ends.begin(), patch_ends.end());
        std::vector<BoundaryEnd>().swap(patch_ends);
    }
    if (any_side(rim_sides))
        for (const auto& patch_corners : corners)
            for (const BoundaryEnd& corner : patch_corners) {
                vertices.push_back(corner);
                corner_ids.push_back(corner.record.id);
            }
    std::sort(vertices.begin(), vertices.end(),
              [](const BoundaryEnd& a, const BoundaryEnd& b) { return a.record.id < b.record.id; });
    vertices.erase(std::unique(vertices.begin(), vertices.end(),
                               [](const BoundaryEnd& a, const BoundaryEnd& b) { return a.record.id == b.record.id; }),
                   vertices.end());
    for (const BoundaryEnd& v : vertices) boundary.ids.push_back(v.record.id);
    if (!vertices.empty()) {
        BoundaryCurves solved = solve_curves(vertices, boundary.ids, sides, rim_sides, corner_ids, settings, options);
        boundary.positions = std::move(solved.positions);
        boundary.curves = solved.curves;
        report.boundary_vertices = solved.vertices - solved.rim_vertices;
        report.rim_vertices = solved.rim_vertices;
        if (solved.rim_vertices > 0) report.rim_lambda = solved.lambda;
        report.boundary_curves = solved.curves;
    }
    report_progress(options, "boundary", 1);
    report.boundary_seconds += seconds_since(start);
    return boundary;
}

}  // namespace gls::stream_detail
