// Polygon normals: M. E. Newell's method (as in I. E. Sutherland et al., "A Characterization of
// Ten Hidden-Surface Algorithms", 1974).
#include "geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "error.h"
#include "pages.h"

namespace gls {

void add_face_normal(const double* const* corners, std::size_t count, double normal[3]) {
    // Newell's method: the area-weighted normal of any planar or near-planar polygon.
    for (std::size_t c = 0; c < count; ++c) {
        const double* a = corners[c];
        const double* b = corners[c + 1 < count ? c + 1 : 0];
        normal[0] += (a[1] - b[1]) * (a[2] + b[2]);
        normal[1] += (a[2] - b[2]) * (a[0] + b[0]);
        normal[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
}

double face_aspect(const double* const* corners, std::size_t count) {
    double normal[3] = {0, 0, 0}, longest = 0;
    add_face_normal(corners, count, normal);
    for (std::size_t c = 0; c < count; ++c) {
        const double* a = corners[c];
        const double* b = corners[c + 1 < count ? c + 1 : 0];
        longest = std::max(
            longest, (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
    }
    const double twice_area = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    return twice_area > 0 ? longest / twice_area : HUGE_VAL;
}

void normalize_normals(double* normals, std::uint64_t n) {
    for (std::uint64_t v = 0; v < n; ++v) {
        double* nv = normals + 3 * v;
        const double length = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        for (int k = 0; k < 3; ++k) nv[k] = length > 0 ? nv[k] / length : 0.0;
    }
}

std::vector<double> vertex_normals(const Mesh& mesh, const std::vector<double>& positions) {
    std::vector<double> normals(positions.size(), 0.0);
    std::vector<const double*> corners;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        corners.clear();
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            corners.push_back(&positions[3 * std::size_t{mesh.face_indices[c]}]);
        double normal[3] = {0, 0, 0};
        add_face_normal(corners.data(), corners.size(), normal);
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            for (int k = 0; k < 3; ++k) normals[3 * std::size_t{mesh.face_indices[c]} + k] += normal[k];
    }
    normalize_normals(normals.data(), positions.size() / 3);
    return normals;
}

double BoundingBox::diagonal() const {
    if (empty()) return 0.0;
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

BoundingBox bounding_box(const double* positions, std::uint64_t n) {
    BoundingBox box;
    for (std::uint64_t v = 0; v < n; ++v) box.add(positions + 3 * v);
    return box;
}

std::uint64_t thin_faces(const Mesh& mesh) {
    std::uint64_t thin = 0;
#pragma omp parallel reduction(+ : thin)
    {
        std::vector<const double*> corners;
#pragma omp for schedule(dynamic, 65536)
        for (std::int64_t f = 0; f < static_cast<std::int64_t>(mesh.face_count()); ++f) {
            corners.clear();
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                corners.push_back(&mesh.positions[3 * std::uint64_t{mesh.face_indices[c]}]);
            thin += face_aspect(corners.data(), corners.size()) > thin_face_aspect;
        }
    }
    return thin;
}

FanRims fan_rims(const Mesh& mesh) {
    std::vector<std::uint32_t> faces_at(mesh.vertex_count(), 0);
    bool any_apex = false;
    for (const std::uint32_t v : mesh.face_indices) any_apex |= ++faces_at[v] == fan_apex_faces;
    FanRims rims;
    if (!any_apex) return rims;
    auto apex = [&](std::uint32_t v) { return faces_at[v] >= fan_apex_faces; };
    std::vector<std::uint8_t> corner(mesh.vertex_count(), 0);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        if (mesh.face_offsets[f + 1] - mesh.face_offsets[f] != 3) continue;
        const std::uint32_t* at = &mesh.face_indices[mesh.face_offsets[f]];
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = at[(k + 1) % 3], b = at[(k + 2) % 3];
            if (!apex(at[k])) continue;
            if (!apex(a) && !apex(b) && a != b) rims.sides.emplace_back(std::min(a, b), std::max(a, b));
            if (apex(a) || apex(b)) corner[at[k]] = 1;
        }
    }
    std::sort(rims.sides.begin(), rims.sides.end());
    rims.sides.erase(std::unique(rims.sides.begin(), rims.sides.end()), rims.sides.end());
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
        if (corner[v]) rims.corners.push_back(static_cast<std::uint32_t>(v));
    return rims;
}

VertexFaces vertex_faces(const Mesh& mesh, const std::vector<std::uint8_t>* listed) {
    const std::uint64_t n = mesh.vertex_count();
    if (mesh.face_count() >= std::numeric_limits<std::uint32_t>::max())
        throw InputError("mesh has too many faces for one system (2^32)");
    auto is_listed = [listed](std::uint32_t v) { return !listed || (*listed)[v]; };
    VertexFaces incidence;
    std::vector<std::uint64_t>& offsets = incidence.offsets;
    resize_populated(offsets, n + 1);
    for (std::uint32_t v : mesh.face_indices) offsets[v + 1] += is_listed(v);
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    resize_populated(incidence.faces, offsets[n]);
    std::vector<std::uint64_t> cursor(offsets.begin(), offsets.end() - 1);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            if (is_listed(mesh.face_indices[c]))
                incidence.faces[cursor[mesh.face_indices[c]]++] = static_cast<std::uint32_t>(f);
    return incidence;
}

}  // namespace gls
