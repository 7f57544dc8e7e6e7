// gls compare's surface figures against a brute-force search over every reference triangle:
// results far from the reference (where a search growing outwards from the point never ends),
// random meshes and triangle soups, and vertices in no face.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <thread>

#include "meshes.h"
#include "tools/compare.h"

namespace {

using gls::Mesh;
using Vec = std::array<double, 3>;

Vec at(const Mesh& mesh, std::uint32_t v) {
    return {mesh.positions[3 * std::size_t{v}], mesh.positions[3 * std::size_t{v} + 1],
            mesh.positions[3 * std::size_t{v} + 2]};
}
Vec minus(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec along(const Vec& a, const Vec& d, double t) { return {a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double length(const Vec& a) { return std::sqrt(dot(a, a)); }

Vec closest_on_segment(const Vec& p, const Vec& a, const Vec& b) {
    const Vec d = minus(b, a);
    const double dd = dot(d, d);
    return dd > 0 ? along(a, d, std::clamp(dot(minus(p, a), d) / dd, 0.0, 1.0)) : a;
}

// By projection onto the plane when it falls inside, else the nearest of the three sides.
Vec closest_on_triangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c) {
    const Vec n = cross(minus(b, a), minus(c, a));
    const double nn = dot(n, n);
    if (nn > 0) {
        const Vec q = along(p, n, -dot(minus(p, a), n) / nn);
        const double u = dot(cross(minus(c, b), minus(q, b)), n), v = dot(cross(minus(a, c), minus(q, c)), n),
                     w = dot(cross(minus(b, a), minus(q, a)), n);
        if (u >= 0 && v >= 0 && w >= 0) return q;
    }
    Vec best = closest_on_segment(p, a, b);
    for (const Vec& q : {closest_on_segment(p, b, c), closest_on_segment(p, c, a)})
        if (length(minus(p, q)) < length(minus(p, best))) best = q;
    return best;
}

// The surface figures by brute force, in model units. The signed offset of a point depends on
// which of several equidistant triangles (sharing the closest edge or corner) is taken: it is
// given as the range over those choices.
struct Surface {
    double rms = 0, max = 0, offset_low = 0, offset_high = 0;
};

Surface brute_force(const Mesh& result, const Mesh& reference) {
    std::vector<char> in_face(result.vertex_count(), 0);
    for (std::uint32_t v : result.face_indices) in_face[v] = 1;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    for (std::uint64_t f = 0; f < reference.face_count(); ++f)
        for (std::uint64_t c = reference.face_offsets[f] + 1; c + 1 < reference.face_offsets[f + 1]; ++c)
            triangles.push_back({reference.face_indices[reference.face_offsets[f]], reference.face_indices[c],
                                 reference.face_indices[c + 1]});
    Surface s;
    double sum = 0;
    std::uint64_t counted = 0;
    for (std::uint32_t v = 0; v < result.vertex_count(); ++v) {
        if (!in_face[v]) continue;
        const Vec p = at(result, v);
        std::vector<double> distance(triangles.size()), offset(triangles.size());
        double nearest = std::numeric_limits<double>::infinity();
        for (std::size_t t = 0; t < triangles.size(); ++t) {
            const Vec a = at(reference, triangles[t][0]), b = at(reference, triangles[t][1]),
                      c = at(reference, triangles[t][2]);
            const Vec d = minus(p, closest_on_triangle(p, a, b, c));
            const Vec n = cross(minus(b, a), minus(c, a));
            distance[t] = length(d);
            offset[t] = dot(d, n) / length(n);
            nearest = std::min(nearest, distance[t]);
        }
        double low = std::numeric_limits<double>::infinity(), high = -low;
        for (std::size_t t = 0; t < triangles.size(); ++t)
            if (distance[t] <= nearest * (1 + 1e-9) + 1e-12) {
                low = std::min(low, offset[t]);
                high = std::max(high, offset[t]);
            }
        sum += nearest * nearest;
        s.max = std::max(s.max, nearest);
        s.offset_low += low;
        s.offset_high += high;
        ++counted;
    }
    s.rms = std::sqrt(sum / static_cast<double>(counted));
    s.offset_low /= static_cast<double>(counted);
    s.offset_high /= static_cast<double>(counted);
    return s;
}

void expect_equal_to_brute_force(const gls::Comparison& c, const Mesh& result, const Mesh& reference) {
    const Surface s = brute_force(result, reference);
    const double h = c.mean_edge_length;
    EXPECT_NEAR(c.surface_rms_h, s.rms / h, 1e-12 * s.rms / h);
    EXPECT_NEAR(c.surface_max_h, s.max / h, 1e-12 * s.max / h);
    EXPECT_GE(c.mean_signed_offset_h, s.offset_low / h - 1e-12 * s.rms / h);
    EXPECT_LE(c.mean_signed_offset_h, s.offset_high / h + 1e-12 * s.rms / h);
}

// compare_meshes, or nothing when it takes longer than `limit` (it is then left running, on
// copies of the meshes, so that the test fails instead of hanging).
std::optional<gls::Comparison> compare_within(const Mesh& result, const Mesh& reference, std::chrono::seconds limit) {
    auto task = std::make_shared<std::packaged_task<gls::Comparison()>>(
        [result, reference] { return gls::compare_meshes(result, reference); });
    std::future<gls::Comparison> done = task->get_future();
    std::thread([task] { (*task)(); }).detach();
    if (done.wait_for(limit) != std::future_status::ready) return std::nullopt;
    return done.get();
}

Mesh transformed(Mesh mesh, double factor, const Vec& shift) {
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
        mesh.positions[i] = factor * mesh.positions[i] + shift[i % 3];
    return mesh;
}

TEST(Compare, FarFromTheReferenceFinishesAndEqualsBruteForce) {
    const auto sphere = test_meshes::synthetic(gls::SynthShape::sphere, 600, 0.3);
    const auto torus = test_meshes::synthetic(gls::SynthShape::torus, 400, 0.3);
    const double h = sphere.mean_edge_length;
    const double far = 1000 * h / std::sqrt(14.0);
    const Mesh away = transformed(torus.noisy, 1, {far, 2 * far, 3 * far});  // 1000 h along (1, 2, 3)
    const Mesh scaled = transformed(sphere.noisy, 100, {0, 0, 0});
    for (const Mesh* result : {&away, &scaled}) {
        const auto c = compare_within(*result, sphere.clean, std::chrono::seconds(60));
        ASSERT_TRUE(c.has_value()) << "compare_meshes did not finish within 60 s";
        EXPECT_GT(c->surface_max_h, 200);
        expect_equal_to_brute_force(*c, *result, sphere.clean);
    }
}

TEST(Compare, SurfaceFiguresEqualBruteForceOnRandomMeshes) {
    // A noisy scan against a finer ground truth, and the other way round.
    const auto coarse = test_meshes::synthetic(gls::SynthShape::sphere, 500, 0.5);
    const auto fine = test_meshes::synthetic(gls::SynthShape::sphere, 900, 0.5);
    expect_equal_to_brute_force(gls::compare_meshes(coarse.noisy, fine.clean), coarse.noisy, fine.clean);
    expect_equal_to_brute_force(gls::compare_meshes(fine.clean, coarse.noisy), fine.clean, coarse.noisy);
    // Polygons, fanned, against another noisy sheet, moved by random amounts of up to a few edges.
    std::mt19937 random(11);
    std::normal_distribution<double> noise(0.0, 0.7);
    Mesh sheet = test_meshes::mixed_grid(14, 5);
    for (double& x : sheet.positions) x += noise(random);
    const Mesh grid = test_meshes::mixed_grid(14, 3);
    expect_equal_to_brute_force(gls::compare_meshes(sheet, grid), sheet, grid);
    // Triangle soups: overlapping triangles of all sizes and shapes, points inside and around.
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    const auto soup = [&](int triangles, double spread) {
        std::vector<double> positions;
        std::vector<std::vector<std::uint32_t>> faces;
        for (int t = 0; t < triangles; ++t) {
            const Vec centre{spread * uniform(random), spread * uniform(random), spread * uniform(random)};
            const double size = std::pow(10.0, uniform(random));
            for (int corner = 0; corner < 3; ++corner)
                for (int k = 0; k < 3; ++k) positions.push_back(centre[k] + 0.1 * size * uniform(random));
            const auto first = static_cast<std::uint32_t>(3 * t);
            faces.push_back({first, first + 1, first + 2});
        }
        return test_meshes::from(positions, faces);
    };
    const Mesh reference = soup(400, 1.0);
    const Mesh result = soup(200, 3.0);
    expect_equal_to_brute_force(gls::compare_meshes(result, reference), result, reference);
}

TEST(Compare, VerticesInNoFaceDoNotCountAndTheSurfaceIsOnlyFaces) {
    // A scan with stray points (in no face), compared with itself: its surface is on itself.
    Mesh scan = test_meshes::synthetic(gls::SynthShape::torus, 2000, 0.3).noisy;
    for (const double x : {0.0, 0.3, 13.0, -40.0}) scan.positions.insert(scan.positions.end(), {x, 1.5 * x, 2.5});
    for (const Mesh& mesh : {scan, test_meshes::non_manifold()}) {
        const gls::Comparison c = gls::compare_meshes(mesh, mesh);
        EXPECT_EQ(c.vertices, mesh.vertex_count());
        EXPECT_EQ(c.rms_h, 0.0);
        EXPECT_EQ(c.surface_rms_h, 0.0);
        EXPECT_EQ(c.surface_max_h, 0.0);
        EXPECT_EQ(c.mean_signed_offset_h, 0.0);
    }
    // A reference vertex in no face is not on the reference's surface.
    const Mesh reference = test_meshes::from({0, 0, 0, 1, 0, 0, 0, 1, 0, 0.2, 0.2, 2}, {{0, 1, 2}});
    const Mesh result = test_meshes::from({0.2, 0.2, 2, 3, 0, 2, 0, 3, 2}, {{0, 1, 2}});
    const gls::Comparison c = gls::compare_meshes(result, reference);
    EXPECT_GT(c.surface_rms_h, 0);
    expect_equal_to_brute_force(c, result, reference);
    // A result with no face at all has no surface figures.
    Mesh cloud = scan;
    cloud.face_offsets = {0};
    cloud.face_indices.clear();
    EXPECT_TRUE(std::isnan(gls::compare_meshes(cloud, scan).surface_rms_h));
}

}  // namespace
