// Result-versus-reference figures. Closest points on triangles: C. Ericson, "Real-Time
// Collision Detection" (2005), sec. 5.1.5, over a uniform grid of the reference's triangles.
#include "compare.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "solve/gls.h"

namespace gls {
namespace {

using Vec = std::array<double, 3>;

Vec at(const Mesh& mesh, std::uint32_t v) {
    return {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
}
Vec sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec add(const Vec& a, const Vec& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec scale(const Vec& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec& a) { return std::sqrt(dot(a, a)); }

Vec closest_on_triangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c) {
    const Vec ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec bp = sub(p, b);
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return add(a, scale(ab, d1 / (d1 - d3)));
    const Vec cp = sub(p, c);
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return add(a, scale(ac, d2 / (d2 - d6)));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return add(b, scale(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    const double denominator = va + vb + vc;
    if (!(denominator > 0)) return a;  // degenerate triangle
    const double v = vb / denominator, w = vc / denominator;
    return add(a, add(scale(ab, v), scale(ac, w)));
}

// Reference triangles (polygons fanned) binned in a uniform grid.
class TriangleGrid {
public:
    TriangleGrid(const Mesh& mesh, double cell) : mesh_(mesh), cell_(cell) {
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
            for (std::uint64_t c = mesh.face_offsets[f] + 1; c + 1 < mesh.face_offsets[f + 1]; ++c)
                triangles_.push_back({mesh.face_indices[mesh.face_offsets[f]], mesh.face_indices[c], mesh.face_indices[c + 1]});
        lo_ = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
        for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
            for (int k = 0; k < 3; ++k) lo_[k] = std::min(lo_[k], mesh.positions[3 * v + k]);
        std::vector<std::pair<std::uint64_t, std::uint32_t>> entries;
        for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
            std::array<std::int64_t, 3> a{}, b{};
            for (int k = 0; k < 3; ++k) {
                double mn = std::numeric_limits<double>::max(), mx = -mn;
                for (std::uint32_t v : triangles_[t]) {
                    mn = std::min(mn, mesh.positions[3 * v + k]);
                    mx = std::max(mx, mesh.positions[3 * v + k]);
                }
                a[k] = coordinate(mn, k);
                b[k] = coordinate(mx, k);
                cells_ = std::max(cells_, b[k]);
            }
            for (std::int64_t x = a[0]; x <= b[0]; ++x)
                for (std::int64_t y = a[1]; y <= b[1]; ++y)
                    for (std::int64_t z = a[2]; z <= b[2]; ++z) entries.push_back({key(x, y, z), t});
        }
        std::sort(entries.begin(), entries.end());
        for (const auto& entry : entries) {
            if (keys_.empty() || keys_.back() != entry.first) {
                keys_.push_back(entry.first);
                starts_.push_back(items_.size());
            }
            items_.push_back(entry.second);
        }
        starts_.push_back(items_.size());
    }

    /// Closest point of the reference to p, and the unit normal of its triangle.
    bool closest(const Vec& p, Vec& point, Vec& normal) const {
        if (triangles_.empty()) return false;
        const std::int64_t cx = coordinate(p[0], 0), cy = coordinate(p[1], 1), cz = coordinate(p[2], 2);
        double best = std::numeric_limits<double>::max();
        std::int64_t best_triangle = -1;
        for (std::int64_t ring = 0; ring < (1 << 20); ++ring) {
            for (std::int64_t x = cx - ring; x <= cx + ring; ++x)
                for (std::int64_t y = cy - ring; y <= cy + ring; ++y)
                    for (std::int64_t z = cz - ring; z <= cz + ring; ++z) {
                        if (std::max({std::llabs(x - cx), std::llabs(y - cy), std::llabs(z - cz)}) != ring) continue;
                        visit(key(x, y, z), p, best, best_triangle, point);
                    }
            // Every triangle not yet seen lies at least `ring` cells away.
            if (best_triangle >= 0 && best <= static_cast<double>(ring) * cell_) break;
            if (ring > std::max({std::llabs(cx), std::llabs(cy), std::llabs(cz)}) + cells_) break;
        }
        if (best_triangle < 0) return false;
        const auto& t = triangles_[best_triangle];
        const Vec n = cross(sub(at(mesh_, t[1]), at(mesh_, t[0])), sub(at(mesh_, t[2]), at(mesh_, t[0])));
        const double length = norm(n);
        normal = length > 0 ? scale(n, 1 / length) : Vec{0, 0, 0};
        return true;
    }

private:
    std::int64_t coordinate(double value, int k) const { return static_cast<std::int64_t>(std::floor((value - lo_[k]) / cell_)); }
    static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) {
        const auto wrap = [](std::int64_t c) { return static_cast<std::uint64_t>(c + (1 << 20)) & 0x1fffff; };
        return wrap(x) << 42 | wrap(y) << 21 | wrap(z);
    }
    void visit(std::uint64_t k, const Vec& p, double& best, std::int64_t& best_triangle, Vec& point) const {
        const auto it = std::lower_bound(keys_.begin(), keys_.end(), k);
        if (it == keys_.end() || *it != k) return;
        const std::size_t slot = static_cast<std::size_t>(it - keys_.begin());
        for (std::size_t i = starts_[slot]; i < starts_[slot + 1]; ++i) {
            const auto& t = triangles_[items_[i]];
            const Vec q = closest_on_triangle(p, at(mesh_, t[0]), at(mesh_, t[1]), at(mesh_, t[2]));
            const double d = norm(sub(p, q));
            if (d < best) {
                best = d;
                best_triangle = items_[i];
                point = q;
            }
        }
    }

    const Mesh& mesh_;
    double cell_;
    Vec lo_{};
    std::int64_t cells_ = 0;  // largest cell coordinate in use
    std::vector<std::array<std::uint32_t, 3>> triangles_;
    std::vector<std::uint64_t> keys_;
    std::vector<std::size_t> starts_;
    std::vector<std::uint32_t> items_;
};

Vec face_normal(const Mesh& mesh, std::uint64_t f) {
    Vec n{0, 0, 0};
    const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
    for (std::uint64_t c = begin; c < end; ++c) {
        const Vec a = at(mesh, mesh.face_indices[c]), b = at(mesh, mesh.face_indices[c + 1 < end ? c + 1 : begin]);
        n = add(n, {(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]), (a[0] - b[0]) * (a[1] + b[1])});
    }
    return n;
}

bool closed(const Mesh& mesh) {
    if (mesh.face_count() == 0) return false;
    const Adjacency adjacency = build_adjacency(mesh);
    return std::none_of(adjacency.edge_faces.begin(), adjacency.edge_faces.end(), [](std::uint32_t c) { return c == 1; });
}

void put(std::ostringstream& out, const char* name, double value) {
    out << ",\"" << name << "\":";
    if (std::isfinite(value)) out << value;
    else out << "null";
}

}  // namespace

double signed_volume(const Mesh& mesh) {
    double volume = 0;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const Vec a = at(mesh, mesh.face_indices[mesh.face_offsets[f]]);
        for (std::uint64_t c = mesh.face_offsets[f] + 1; c + 1 < mesh.face_offsets[f + 1]; ++c)
            volume += dot(a, cross(at(mesh, mesh.face_indices[c]), at(mesh, mesh.face_indices[c + 1])));
    }
    return volume / 6.0;
}

Comparison compare_meshes(const Mesh& result, const Mesh& reference) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Comparison c;
    c.vertices = result.vertex_count();
    c.reference_vertices = reference.vertex_count();
    c.mean_edge_length = mean_edge_length(reference);
    Vec lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
    Vec hi = scale(lo, -1);
    for (std::uint64_t v = 0; v < reference.vertex_count(); ++v)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], reference.positions[3 * v + k]);
            hi[k] = std::max(hi[k], reference.positions[3 * v + k]);
        }
    c.diagonal = reference.vertex_count() ? norm(sub(hi, lo)) : 0.0;
    const double h = c.mean_edge_length > 0 ? c.mean_edge_length : 1.0;
    const double diagonal = c.diagonal > 0 ? c.diagonal : 1.0;

    c.rms_h = c.max_h = c.rms_diagonal = c.max_diagonal = nan;
    if (c.vertices == c.reference_vertices) {
        double sum = 0, worst = 0;
        for (std::uint64_t v = 0; v < c.vertices; ++v) {
            const double d = norm(sub(at(result, static_cast<std::uint32_t>(v)), at(reference, static_cast<std::uint32_t>(v))));
            sum += d * d;
            worst = std::max(worst, d);
        }
        const double rms = c.vertices ? std::sqrt(sum / static_cast<double>(c.vertices)) : 0.0;
        c.rms_h = rms / h;
        c.max_h = worst / h;
        c.rms_diagonal = rms / diagonal;
        c.max_diagonal = worst / diagonal;
    }
    c.normal_angle_degrees = nan;
    if (c.vertices == c.reference_vertices && result.face_offsets == reference.face_offsets &&
        result.face_indices == reference.face_indices && result.face_count() > 0) {
        double sum = 0;
        std::uint64_t counted = 0;
        for (std::uint64_t f = 0; f < result.face_count(); ++f) {
            const Vec a = face_normal(result, f), b = face_normal(reference, f);
            const double la = norm(a), lb = norm(b);
            if (la <= 0 || lb <= 0) continue;
            sum += std::acos(std::clamp(dot(a, b) / (la * lb), -1.0, 1.0));
            ++counted;
        }
        c.normal_angle_degrees = counted ? sum / static_cast<double>(counted) * 180.0 / M_PI : nan;
    }
    c.volume_change_percent = nan;
    if (closed(reference) && closed(result)) {
        const double reference_volume = signed_volume(reference);
        if (reference_volume != 0)
            c.volume_change_percent = (signed_volume(result) - reference_volume) / std::fabs(reference_volume) * 100.0;
    }

    c.surface_rms_h = c.surface_max_h = c.mean_signed_offset_h = nan;
    if (reference.face_count() > 0 && result.vertex_count() > 0) {
        const TriangleGrid grid(reference, 2 * h);
        const auto n = static_cast<std::int64_t>(result.vertex_count());
        double sum = 0, worst = 0, signed_sum = 0;
        std::uint64_t counted = 0;
#pragma omp parallel for schedule(dynamic, 1024) reduction(+ : sum, signed_sum, counted) reduction(max : worst)
        for (std::int64_t v = 0; v < n; ++v) {
            Vec point{}, normal{};
            const Vec p = at(result, static_cast<std::uint32_t>(v));
            if (!grid.closest(p, point, normal)) continue;
            const Vec d = sub(p, point);
            const double distance = norm(d);
            sum += distance * distance;
            worst = std::max(worst, distance);
            signed_sum += dot(d, normal);
            ++counted;
        }
        if (counted) {
            c.surface_rms_h = std::sqrt(sum / static_cast<double>(counted)) / h;
            c.surface_max_h = worst / h;
            c.mean_signed_offset_h = signed_sum / static_cast<double>(counted) / h;
        }
    }
    return c;
}

std::string to_json(const Comparison& c) {
    std::ostringstream out;
    out.precision(6);
    out << "{\"vertices\":" << c.vertices << ",\"reference_vertices\":" << c.reference_vertices;
    put(out, "mean_edge_length", c.mean_edge_length);
    put(out, "diagonal", c.diagonal);
    put(out, "rms_h", c.rms_h);
    put(out, "max_h", c.max_h);
    put(out, "rms_diagonal", c.rms_diagonal);
    put(out, "max_diagonal", c.max_diagonal);
    put(out, "normal_angle_degrees", c.normal_angle_degrees);
    put(out, "volume_change_percent", c.volume_change_percent);
    put(out, "surface_rms_h", c.surface_rms_h);
    put(out, "surface_max_h", c.surface_max_h);
    put(out, "mean_signed_offset_h", c.mean_signed_offset_h);
    out << "}";
    return out.str();
}

}  // namespace gls
