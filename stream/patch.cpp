// gls stream: the per-patch decomposition (see detail/patch.h). Patches with held rims,
// solved and blended as in additive Schwarz (H. A. Schwarz 1870; P.-L. Lions 1988).
#include "detail/patch.h"

#include "stream.h"

#include <algorithm>
#include <cmath>

namespace gls::stream_detail {

const double* Boundary::find(std::uint32_t id) const {
    const auto it = std::lower_bound(ids.begin(), ids.end(), id);
    return it != ids.end() && *it == id ? &positions[3 * static_cast<std::size_t>(it - ids.begin())] : nullptr;
}

std::vector<std::int32_t> patch_rings(const Mesh& mesh, const VertexFaces& incidence,
                                      const std::vector<std::uint8_t>& core, int max_ring) {
    const std::uint64_t n = mesh.vertex_count();
    std::vector<std::int32_t> ring(n, -1);
    std::vector<std::uint32_t> order;
    for (std::uint64_t i = 0; i < n; ++i)
        if (core[i]) {
            ring[i] = 0;
            order.push_back(static_cast<std::uint32_t>(i));
        }
    // Breadth first: ring r is the frontier after r steps across faces.
    for (std::size_t frontier = 0, r = 1; r <= static_cast<std::size_t>(std::max(max_ring, 0)); ++r) {
        const std::size_t end = order.size();
        for (std::size_t k = frontier; k < end; ++k)
            for (std::uint64_t a = incidence.offsets[order[k]]; a < incidence.offsets[order[k] + 1]; ++a) {
                const std::uint32_t face = incidence.faces[a];
                for (std::uint64_t c = mesh.face_offsets[face]; c < mesh.face_offsets[face + 1]; ++c) {
                    const std::uint32_t u = mesh.face_indices[c];
                    if (ring[u] >= 0) continue;
                    ring[u] = static_cast<std::int32_t>(r);
                    order.push_back(u);
                }
            }
        frontier = end;
    }
    return ring;
}

double blend_weight(int ring, int blend_rings) { return 0.5 * (1.0 + std::cos(M_PI * ring / (blend_rings + 1.0))); }

namespace {

// The local mesh: the faces whose corners all lie in the region, renumbered.
void region_faces(const Mesh& mesh, const std::vector<std::int32_t>& ring, const std::vector<std::uint32_t>& region_of,
                  Mesh& local) {
    local.face_offsets.push_back(0);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        bool inside = true;
        for (std::uint64_t c = begin; c < end && inside; ++c) inside = ring[mesh.face_indices[c]] >= 0;
        if (!inside) continue;
        for (std::uint64_t c = begin; c < end; ++c) local.face_indices.push_back(region_of[mesh.face_indices[c]]);
        local.face_offsets.push_back(local.face_indices.size());
    }
}

}  // namespace

PatchSystem patch_system(const PatchInput& input, const VertexFaces& incidence, const std::vector<std::int32_t>& ring,
                         const Boundary& boundary, const PreviousPositions& previous, const Settings& settings) {
    const std::uint64_t n = input.vertices.size();
    PatchSystem system;
    std::vector<std::uint32_t> region_of(n, 0);
    for (std::uint64_t i = 0; i < n; ++i)
        if (ring[i] >= 0) {
            region_of[i] = static_cast<std::uint32_t>(system.region.size());
            system.region.push_back(static_cast<std::uint32_t>(i));
        }
    const std::uint64_t m = system.region.size();
    Mesh& local = system.mesh;
    Constraints& constraints = system.constraints;
    local.positions.resize(3 * m);
    constraints.fixed.assign(m, 0);
    constraints.fixed_positions.resize(3 * m);
    if (settings.any_feature) constraints.feature.assign(m, 0);
    if (settings.confidence_mean > 0) constraints.confidence.resize(m);
    system.exact.assign(m, 0);
    ResultHeader& stats = system.stats;
    for (std::uint64_t k = 0; k < m; ++k) {
        const std::uint32_t i = system.region[k];
        const VertexRecord& record = input.vertices[i];
        const bool rim = ring[i] >= settings.rings || input.truncated[i];
        const double* held_at = record.position;
        const double* on_boundary = boundary.find(record.id);
        if (record.flags & fixed_flag) {
            system.exact[k] = 1;
        } else if (on_boundary) {
            held_at = on_boundary;
            system.exact[k] = 1;
        } else if (rim) {
            if (previous) held_at = previous(record.id);
            stats.truncated += input.truncated[i] && ring[i] <= settings.blend_rings;
        }
        constraints.fixed[k] = system.exact[k] || rim;
        for (int c = 0; c < 3; ++c) {
            local.positions[3 * k + c] = record.position[c];
            constraints.fixed_positions[3 * k + c] = held_at[c];
        }
        if (settings.any_feature) constraints.feature[k] = (record.flags & feature_flag) != 0;
        if (settings.confidence_mean > 0)
            constraints.confidence[k] = confidence_weight(input.confidence[i], settings.confidence_mean);
        if (record.flags & home_flag) {
            const bool isolated = incidence.offsets[i + 1] == incidence.offsets[i];
            stats.fixed += (record.flags & fixed_flag) || isolated;
            stats.features += (record.flags & feature_flag) && !constraints.fixed[k] && !isolated;
        }
    }
    region_faces(input.mesh, ring, region_of, local);
    return system;
}

std::vector<ResultRecord> patch_contributions(const PatchInput& input, const PatchSystem& system,
                                              const std::vector<std::int32_t>& ring, const std::vector<double>& solved,
                                              int blend_rings) {
    std::vector<ResultRecord> results;
    for (std::uint64_t k = 0; k < system.region.size(); ++k) {
        const std::int32_t r = ring[system.region[k]];
        if (r > blend_rings) continue;
        ResultRecord record{input.vertices[system.region[k]].id, ResultRecord::pack(r, system.exact[k]), {}};
        for (int c = 0; c < 3; ++c) record.position[c] = solved[3 * k + c];
        results.push_back(record);
    }
    return results;
}

BlendRange::BlendRange(std::uint64_t first, std::uint64_t count, int blend_rings)
    : first_(first), sum_(3 * count, 0.0), weight_(count, 0.0), held_(3 * count, 0.0), is_held_(count, 0) {
    for (int r = 0; r <= blend_rings; ++r) ring_weight_.push_back(blend_weight(r, blend_rings));
}

void BlendRange::add(const ResultRecord& record) {
    const std::uint64_t k = record.id - first_;
    if (static_cast<std::size_t>(record.ring()) >= ring_weight_.size())
        throw Error("internal error: a result of vertex " + std::to_string(record.id) + " lies outside the blend");
    const double weight = ring_weight_[static_cast<std::size_t>(record.ring())];
    weight_[k] += weight;
    for (int c = 0; c < 3; ++c) sum_[3 * k + c] += weight * record.position[c];
    if (record.held()) {
        is_held_[k] = 1;
        for (int c = 0; c < 3; ++c) held_[3 * k + c] = record.position[c];
    }
}

const std::vector<double>& BlendRange::finish() {
    for (std::uint64_t k = 0; k < weight_.size(); ++k) {
        if (!(weight_[k] > 0)) throw Error("internal error: vertex " + std::to_string(first_ + k) + " is in no patch");
        for (int c = 0; c < 3; ++c) sum_[3 * k + c] = is_held_[k] ? held_[3 * k + c] : sum_[3 * k + c] / weight_[k];
    }
    return sum_;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> core_boundary_sides(const PatchInput& input) {
    const Mesh& mesh = input.mesh;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    for (std::uint64_t k = 0; k < mesh.face_count(); ++k) {
        const std::uint64_t begin = mesh.face_offsets[k], end = mesh.face_offsets[k + 1];
        for (std::uint64_t c = begin; c < end; ++c) {
            std::uint32_t a = mesh.face_indices[c], b = mesh.face_indices[c + 1 < end ? c + 1 : begin];
            if (a > b) std::swap(a, b);
            if (input.vertices[a].flags & home_flag) pairs.emplace_back(a, b);
        }
    }
    // Faces with unloaded corners were dropped; none touch a core vertex, whose neighbours
    // are all within one edge length.
    std::sort(pairs.begin(), pairs.end());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> sides;
    for (std::size_t i = 0; i < pairs.size();) {
        std::size_t j = i;
        while (j < pairs.size() && pairs[j] == pairs[i]) ++j;
        if (j - i == 1 && pairs[i].first != pairs[i].second) sides.push_back(pairs[i]);
        i = j;
    }
    return sides;
}

}  // namespace gls::stream_detail
