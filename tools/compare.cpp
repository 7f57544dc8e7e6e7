// Result-versus-reference figures. Closest points on triangles: C. Ericson, "Real-Time
// Collision Detection" (2005), sec. 5.1.5, over a bounding-volume hierarchy of the reference's
// triangles.
#include "compare.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "solve/gls.h"

namespace gls {
namespace {

using Vec = std::array<double, 3>;

Vec at(const Mesh& mesh, std::uint32_t v) {
    return {mesh.positions[3 * std::size_t{v}], mesh.positions[3 * std::size_t{v} + 1],
            mesh.positions[3 * std::size_t{v} + 2]};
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

// Reference triangles (polygons fanned) in a bounding-volume hierarchy. Each node's triangles
// are split at the median of their centroids along the longest axis, down to leaves of at most
// `leaf_size`, so the tree is O(log m) deep and built in O(m log m). A node bounds its triangles
// by a box oriented along their mean normal: thin across a patch however it is tilted, so the
// bound stays tight for points far from a curved surface, where axis-aligned boxes would leave
// hundreds of leaves in reach. A query descends branch and bound, nearer child first, skipping
// nodes farther than the best triangle so far: a few dozen to a few hundred nodes, near the
// surface or far from it. Only points nearly equidistant from much of the surface (within about
// an edge length of a sphere's centre) see many leaves in reach, up to all of them.
class TriangleTree {
public:
    explicit TriangleTree(const Mesh& mesh) : mesh_(mesh) {
        std::uint64_t count = 0;
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
            count += std::max<std::uint64_t>(mesh.face_offsets[f + 1] - mesh.face_offsets[f], 2) - 2;
        std::vector<Item> items;
        items.reserve(count);
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
            for (std::uint64_t c = mesh.face_offsets[f] + 1; c + 1 < mesh.face_offsets[f + 1]; ++c) {
                Item item;
                item.triangle = {
                    {mesh.face_indices[mesh.face_offsets[f]], mesh.face_indices[c], mesh.face_indices[c + 1]},
                    static_cast<std::uint32_t>(items.size())};
                for (int k = 0; k < 3; ++k) {
                    double sum = 0;
                    for (std::uint32_t v : item.triangle.v) {
                        sum += mesh.positions[3 * v + k];
                        extent_ = std::max(extent_, std::fabs(mesh.positions[3 * v + k]));
                    }
                    item.centroid[k] = sum;
                }
                items.push_back(item);
            }
        if (items.empty()) return;
        nodes_.resize(subtree_nodes(items.size())[0]);
#pragma omp parallel
#pragma omp single
        build(items, 0, items.size(), 0);
        triangles_.reserve(items.size());
        for (const Item& item : items) triangles_.push_back(item.triangle);
    }

    /// Closest point of the reference to p, and the unit normal of its triangle. Of triangles
    /// at the same distance, the first in face order wins, whatever the traversal order.
    /// `guess` names a triangle to start from, any will do (the search is exact whatever it is;
    /// the answer for a nearby point prunes most): it is set to the answer's.
    bool closest(const Vec& p, Vec& point, Vec& normal, std::uint32_t& guess) const {
        if (nodes_.empty()) return false;
        // A triangle's computed distance, and a node's bound, are off by rounding: nodes are
        // only skipped when farther than the best by more than that.
        const double slack = 64 * std::numeric_limits<double>::epsilon() *
                             (extent_ + std::max({std::fabs(p[0]), std::fabs(p[1]), std::fabs(p[2])}));
        std::uint32_t best_slot = guess < triangles_.size() ? guess : 0;  // in triangles_
        const Triangle& first = triangles_[best_slot];
        point = closest_on_triangle(p, at(mesh_, first.v[0]), at(mesh_, first.v[1]), at(mesh_, first.v[2]));
        double best = norm(sub(p, point)), reach = (best + slack) * (best + slack);  // reach: squared, with slack
        // Nodes to search, with their bounds; the nearer child of a node goes on top.
        std::array<std::pair<double, std::uint32_t>, max_depth> stack{};
        std::size_t size = 0;
        stack[size++] = {bound(nodes_[0], p), 0};
        while (size > 0) {
            const auto [at_least, node] = stack[--size];
            if (at_least > reach) continue;  // the best improved since the push
            const Node& n = nodes_[node];
            if (n.count == 0) {
                const std::pair<double, std::uint32_t> a{bound(nodes_[node + 1], p), node + 1},
                    b{bound(nodes_[n.first], p), n.first};
                stack[size++] = a.first < b.first ? b : a;
                stack[size++] = a.first < b.first ? a : b;
                continue;
            }
            for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
                const Triangle& t = triangles_[i];
                const Vec q = closest_on_triangle(p, at(mesh_, t.v[0]), at(mesh_, t.v[1]), at(mesh_, t.v[2]));
                const double d = norm(sub(p, q));
                if (d < best || (d == best && t.id < triangles_[best_slot].id)) {
                    best = d;
                    best_slot = i;
                    point = q;
                    reach = (best + slack) * (best + slack);
                }
            }
        }
        if (!(best < std::numeric_limits<double>::infinity())) return false;
        guess = best_slot;
        const std::array<std::uint32_t, 3>& v = triangles_[best_slot].v;
        const Vec m = cross(sub(at(mesh_, v[1]), at(mesh_, v[0])), sub(at(mesh_, v[2]), at(mesh_, v[0])));
        const double length = norm(m);
        normal = length > 0 ? scale(m, 1 / length) : Vec{0, 0, 0};
        return true;
    }

private:
    static constexpr std::size_t leaf_size = 4;
    static constexpr std::size_t parallel_size = 1 << 14;  // triangles worth a task
    static constexpr std::size_t max_depth = 64;           // the median split halves: depth < 32

    struct Triangle {
        std::array<std::uint32_t, 3> v;
        std::uint32_t id;  // position in face order
    };
    struct Item {
        Triangle triangle;
        Vec centroid;  // times 3
    };
    // Inner nodes have count 0, their first child next in the array and the second at `first`;
    // leaves hold triangles_[first, first + count). Every triangle of the node lies in the box
    // of centre `centre` and half-sides `half` along `normal`, `tangent` and their cross product.
    struct Node {
        Vec centre, half, normal, tangent;
        std::uint32_t first = 0, count = 0;
    };

    // A lower bound on the squared distance from p to the node's triangles.
    static double bound(const Node& n, const Vec& p) {
        const Vec d = sub(p, n.centre);
        const std::array<double, 3> along{dot(n.normal, d), dot(n.tangent, d), dot(cross(n.normal, n.tangent), d)};
        double sum = 0;
        for (int k = 0; k < 3; ++k) {
            const double gap = std::fabs(along[k]) - n.half[k];
            if (gap > 0) sum += gap * gap;
        }
        return sum;
    }

    // {nodes of the subtree of s triangles, of s + 1}. The ranges of one depth differ by one at
    // most, so this takes O(log s).
    static std::array<std::size_t, 2> subtree_nodes(std::size_t s) {
        if (s + 1 <= leaf_size) return {1, 1};
        const std::size_t t = s / 2;
        const std::array<std::size_t, 2> below = subtree_nodes(t);  // of t and t + 1 triangles
        const auto nodes = [&](std::size_t k) {
            return k <= leaf_size ? std::size_t{1} : 1 + below[k / 2 - t] + below[(k + 1) / 2 - t];
        };
        return {nodes(s), nodes(s + 1)};
    }

    // Builds the subtree of items[begin, end) (reordering them) at nodes_[index], depth first;
    // returns the sum of its triangles' normals (times twice their areas). Large halves are built
    // as tasks of the enclosing OpenMP parallel region.
    Vec build(std::vector<Item>& items, std::size_t begin, std::size_t end, std::size_t index) {
        Node& node = nodes_[index];
        Vec sum{0, 0, 0};
        if (end - begin <= leaf_size) {
            node.first = static_cast<std::uint32_t>(begin);
            node.count = static_cast<std::uint32_t>(end - begin);
            for (std::size_t i = begin; i < end; ++i) {
                const std::array<std::uint32_t, 3>& v = items[i].triangle.v;
                sum = add(sum, cross(sub(at(mesh_, v[1]), at(mesh_, v[0])), sub(at(mesh_, v[2]), at(mesh_, v[0]))));
            }
        } else {
            Vec low, high;
            low.fill(std::numeric_limits<double>::infinity());
            high.fill(-std::numeric_limits<double>::infinity());
            for (std::size_t i = begin; i < end; ++i)
                for (int k = 0; k < 3; ++k) {
                    low[k] = std::min(low[k], items[i].centroid[k]);
                    high[k] = std::max(high[k], items[i].centroid[k]);
                }
            int axis = 0;
            for (int k = 1; k < 3; ++k)
                if (high[k] - low[k] > high[axis] - low[axis]) axis = k;
            const std::size_t middle = begin + (end - begin) / 2;
            const auto offset = [&items](std::size_t i) { return items.begin() + static_cast<std::ptrdiff_t>(i); };
            std::nth_element(offset(begin), offset(middle), offset(end),
                             [axis](const Item& a, const Item& b) { return a.centroid[axis] < b.centroid[axis]; });
            const std::size_t second = index + 1 + subtree_nodes(middle - begin)[0];
            node.first = static_cast<std::uint32_t>(second);
            Vec first_sum;
#pragma omp task default(shared) if (middle - begin > parallel_size)
            first_sum = build(items, begin, middle, index + 1);
            const Vec second_sum = build(items, middle, end, second);
#pragma omp taskwait
            sum = add(first_sum, second_sum);
        }
        // The box's frame: the mean normal (any axis if none) and a unit vector across it.
        const double length = norm(sum);
        node.normal = length > 0 ? scale(sum, 1 / length) : Vec{1, 0, 0};
        int least = 0;
        for (int k = 1; k < 3; ++k)
            if (std::fabs(node.normal[k]) < std::fabs(node.normal[least])) least = k;
        Vec e{0, 0, 0};
        e[least] = 1;
        const Vec t = cross(node.normal, e);
        node.tangent = scale(t, 1 / norm(t));
        const std::array<Vec, 3> frame{node.normal, node.tangent, cross(node.normal, node.tangent)};
        const double infinity = std::numeric_limits<double>::infinity();
        Vec lo{infinity, infinity, infinity}, hi = scale(lo, -1);
        for (std::size_t i = begin; i < end; ++i)
            for (std::uint32_t v : items[i].triangle.v)
                for (int k = 0; k < 3; ++k) {
                    const double x = dot(frame[k], at(mesh_, v));
                    lo[k] = std::min(lo[k], x);
                    hi[k] = std::max(hi[k], x);
                }
        // Padded by far more than the rounding of the projections and of the centre.
        const double pad = 32 * std::numeric_limits<double>::epsilon() * extent_;
        node.centre = {0, 0, 0};
        for (int k = 0; k < 3; ++k) {
            node.centre = add(node.centre, scale(frame[k], (lo[k] + hi[k]) / 2));
            node.half[k] = (hi[k] - lo[k]) / 2 + pad;
        }
        return sum;
    }

    const Mesh& mesh_;
    double extent_ = 0;  // largest |coordinate| of a triangle corner
    std::vector<Node> nodes_;
    std::vector<Triangle> triangles_;  // in leaf order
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
    return std::none_of(adjacency.edge_faces.begin(), adjacency.edge_faces.end(),
                        [](std::uint8_t c) { return c == 1; });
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

Comparison compare_meshes(const Mesh& result, const Mesh& reference, std::vector<double>* signed_distances) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Comparison c;
    c.vertices = result.vertex_count();
    c.reference_vertices = reference.vertex_count();
    c.mean_edge_length = mean_edge_length(reference);
    c.diagonal = bounding_box(reference.positions.data(), reference.vertex_count()).diagonal();
    const double h = c.mean_edge_length > 0 ? c.mean_edge_length : 1.0;
    const double diagonal = c.diagonal > 0 ? c.diagonal : 1.0;

    c.rms_h = c.max_h = c.rms_diagonal = c.max_diagonal = nan;
    if (c.vertices == c.reference_vertices) {
        double sum = 0, worst = 0;
        for (std::uint64_t v = 0; v < c.vertices; ++v) {
            const double d =
                norm(sub(at(result, static_cast<std::uint32_t>(v)), at(reference, static_cast<std::uint32_t>(v))));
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
    if (signed_distances) signed_distances->assign(result.vertex_count(), nan);
    if (reference.face_count() > 0 && result.face_count() > 0) {
        const TriangleTree tree(reference);
        // Only the result's surface counts: vertices in none of its faces are skipped.
        std::vector<char> in_face(result.vertex_count(), 0);
        for (std::uint32_t v : result.face_indices) in_face[v] = 1;
        const auto n = static_cast<std::int64_t>(result.vertex_count());
        double sum = 0, worst = 0, signed_sum = 0;
        std::uint64_t counted = 0;
        std::uint32_t guess = 0;  // each thread's last answer: its chunks are runs of vertices
#pragma omp parallel for schedule(dynamic, 1024) firstprivate(guess) reduction(+ : sum, signed_sum, counted) reduction(max : worst)
        for (std::int64_t v = 0; v < n; ++v) {
            Vec point{}, normal{};
            const Vec p = at(result, static_cast<std::uint32_t>(v));
            if (!in_face[v] || !tree.closest(p, point, normal, guess)) continue;
            const Vec d = sub(p, point);
            const double distance = norm(d);
            sum += distance * distance;
            worst = std::max(worst, distance);
            signed_sum += dot(d, normal);
            if (signed_distances)
                (*signed_distances)[static_cast<std::size_t>(v)] = dot(d, normal) >= 0 ? distance : -distance;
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
