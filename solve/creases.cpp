// Sharp creases: found on filtered face normals, confirmed on the raw geometry, then kept
// sharp by the GLS system (crease umbrella here, side-orthogonal rows in operator.cpp).
// Papers: Y. Zheng, H. Fu, O. K.-C. Au, C.-L. Tai, "Bilateral Normal Filtering for Mesh
// Denoising", IEEE TVCG 2011 (the normal filter, here with a local spatial scale); X. Sun,
// P. L. Rosin, R. R. Martin, F. C. Langbein, "Fast and Effective Feature-Preserving Mesh
// Denoising", IEEE TVCG 2007 (sides orthogonal to the filtered normals); W. Zhang, B. Deng,
// J. Zhang, S. Bouaziz, L. Liu, "Guided Mesh Normal Filtering", Computer Graphics Forum 2015
// (the guides of the first iterations); J. Canny, "A Computational Approach to Edge
// Detection", IEEE PAMI 1986 (hysteresis along a run).
#include <algorithm>
#include <cmath>

#include "core/geometry.h"
#include "core/pages.h"
#include "gls.h"

namespace gls {
namespace {

// Faces sharing a vertex with each face (the face itself included), in ascending order. At a
// vertex of more than max_ring_degree faces (the apex of a CAD fan of slivers) only the faces
// across f's sides there count, which keeps every ring small.
struct FaceRings {
    std::vector<std::uint64_t> offsets;
    std::vector<std::uint32_t> faces;
};

constexpr std::uint64_t max_ring_degree = 16;

// Face f's ring into `list`, sorted and without repeats.
void face_ring(const Mesh& mesh, const VertexFaces& incidence, std::uint32_t f, std::vector<std::uint32_t>& list) {
    auto degree = [&](std::uint32_t v) { return incidence.offsets[v + 1] - incidence.offsets[v]; };
    auto has_corner = [&](std::uint32_t g, std::uint32_t v) {
        for (std::uint64_t d = mesh.face_offsets[g]; d < mesh.face_offsets[g + 1]; ++d)
            if (mesh.face_indices[d] == v) return true;
        return false;
    };
    list.assign(1, f);
    const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
    for (std::uint64_t c = begin; c < end; ++c) {
        const std::uint32_t v = mesh.face_indices[c];
        if (degree(v) <= max_ring_degree) {
            list.insert(list.end(), incidence.faces.begin() + static_cast<std::ptrdiff_t>(incidence.offsets[v]),
                        incidence.faces.begin() + static_cast<std::ptrdiff_t>(incidence.offsets[v + 1]));
            continue;
        }
        // The faces across the sides at v: those at v's neighbours in f that also hold v.
        for (const std::uint32_t w :
             {mesh.face_indices[c > begin ? c - 1 : end - 1], mesh.face_indices[c + 1 < end ? c + 1 : begin]}) {
            if (degree(w) > max_ring_degree) continue;  // a side between two apexes: rare
            for (std::uint64_t k = incidence.offsets[w]; k < incidence.offsets[w + 1]; ++k)
                if (has_corner(incidence.faces[k], v)) list.push_back(incidence.faces[k]);
        }
    }
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
}

// Two passes (count, then fill) over the faces, each thread with one reused list.
FaceRings face_rings(const Mesh& mesh, const VertexFaces& incidence) {
    FaceRings rings;
    const auto m = static_cast<std::int64_t>(mesh.face_count());
    resize_populated(rings.offsets, static_cast<std::uint64_t>(m) + 1);
#pragma omp parallel
    {
        std::vector<std::uint32_t> list;
#pragma omp for schedule(dynamic, 4096)
        for (std::int64_t f = 0; f < m; ++f) {
            face_ring(mesh, incidence, static_cast<std::uint32_t>(f), list);
            rings.offsets[f + 1] = list.size();
        }
    }
    for (std::int64_t f = 0; f < m; ++f) rings.offsets[f + 1] += rings.offsets[f];
    resize_populated(rings.faces, rings.offsets[m]);
#pragma omp parallel
    {
        std::vector<std::uint32_t> list;
#pragma omp for schedule(dynamic, 4096)
        for (std::int64_t f = 0; f < m; ++f) {
            face_ring(mesh, incidence, static_cast<std::uint32_t>(f), list);
            std::copy(list.begin(), list.end(), rings.faces.begin() + static_cast<std::ptrdiff_t>(rings.offsets[f]));
        }
    }
    return rings;
}

struct FaceGeometry {
    std::vector<double> normals, centroids, areas;  // 3m, 3m, m
};

FaceGeometry face_geometry(const Mesh& mesh) {
    const std::uint64_t m = mesh.face_count();
    FaceGeometry g;
    resize_populated(g.normals, 3 * m);
    resize_populated(g.centroids, 3 * m);
    resize_populated(g.areas, m);
#pragma omp parallel
    {
        std::vector<const double*> corners;
#pragma omp for schedule(dynamic, 4096)
        for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
            corners.clear();
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                corners.push_back(&mesh.positions[3 * static_cast<std::uint64_t>(mesh.face_indices[c])]);
            add_face_normal(corners.data(), corners.size(), &g.normals[3 * f]);
            const double* n = &g.normals[3 * f];
            g.areas[f] = 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            for (const double* p : corners)
                for (int c = 0; c < 3; ++c) g.centroids[3 * f + c] += p[c] / static_cast<double>(corners.size());
        }
    }
    normalize_normals(g.normals.data(), m);
    return g;
}

double distance2(const double* a, const double* b) {
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
}

// A crease side with its two faces.
struct Side {
    std::uint32_t a, b, f, g;
};

// Sides shared by exactly two faces (a < b), ascending in (a, b), with their faces f < g.
// Found per vertex a from the faces at it (in parallel, without sorting every side of the
// mesh): each face side names its far end once from its near end a.
std::vector<Side> interior_sides(const Mesh& mesh, const VertexFaces& incidence) {
    const auto n = static_cast<std::int64_t>(mesh.vertex_count());
    // Vertex a's sides into `out` (cleared): the (b, f) of each face side a-b with b > a,
    // sorted, then the pairs of exactly two faces.
    auto sides_at = [&](std::uint32_t a, std::vector<std::pair<std::uint32_t, std::uint32_t>>& ends,
                        std::vector<Side>& out) {
        ends.clear();
        out.clear();
        for (std::uint64_t k = incidence.offsets[a]; k < incidence.offsets[a + 1]; ++k) {
            const std::uint32_t f = incidence.faces[k];
            // A face is listed once per corner at a, side by side; its corners are walked once.
            if (k > incidence.offsets[a] && incidence.faces[k - 1] == f) continue;
            const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
            for (std::uint64_t c = begin; c < end; ++c) {
                if (mesh.face_indices[c] != a) continue;
                const std::uint32_t after = mesh.face_indices[c + 1 < end ? c + 1 : begin];
                const std::uint32_t before = mesh.face_indices[c > begin ? c - 1 : end - 1];
                if (after > a) ends.emplace_back(after, f);
                if (before > a) ends.emplace_back(before, f);
            }
        }
        std::sort(ends.begin(), ends.end());
        for (std::size_t i = 0; i < ends.size();) {
            std::size_t j = i;
            while (j < ends.size() && ends[j].first == ends[i].first) ++j;
            if (j - i == 2) out.push_back({a, ends[i].first, ends[i].second, ends[i + 1].second});
            i = j;
        }
    };
    // Twice (count, then fill), each thread with its own buffers.
    auto each_vertex = [&](auto&& use) {
#pragma omp parallel
        {
            std::vector<std::pair<std::uint32_t, std::uint32_t>> ends;
            std::vector<Side> out;
#pragma omp for schedule(dynamic, 4096)
            for (std::int64_t a = 0; a < n; ++a) {
                sides_at(static_cast<std::uint32_t>(a), ends, out);
                use(a, out);
            }
        }
    };
    std::vector<std::uint64_t> offsets(static_cast<std::uint64_t>(n) + 1, 0);
    each_vertex([&](std::int64_t a, const std::vector<Side>& out) { offsets[a + 1] = out.size(); });
    for (std::int64_t a = 0; a < n; ++a) offsets[a + 1] += offsets[a];
    std::vector<Side> sides(offsets[n]);
    each_vertex([&](std::int64_t a, const std::vector<Side>& out) {
        std::copy(out.begin(), out.end(), sides.begin() + static_cast<std::ptrdiff_t>(offsets[a]));
    });
    return sides;
}

// The filter's iterations that are guided: the filter and the halo must agree on it.
int guided_iterations(const CreaseOptions& options) {
    return std::max(0, std::min(options.guided_iterations, options.filter_iterations));
}

}  // namespace

int crease_rings(const CreaseOptions& options) {
    // The filter reaches one face ring per iteration (plus the spatial scale's ring), a guided
    // one three (a ring's guides, each the mean of a ring around a face of a ring), the flank
    // check flank_rings more, the run test min_sides more along the crease; the trust test
    // reads trust_rings.
    return options.filter_iterations + 2 * guided_iterations(options) + 2 +
           std::max(options.flank_rings + options.min_sides, options.trust_rings);
}

namespace {

// Guide normals (guided mesh normal filtering, Zhang et al. 2015): face f's guide is the
// area-weighted mean normal of the most consistent face ring that holds f, the ring around f or
// around a face of f's ring, whichever has normals straying least from their mean. Beside an
// edge that is a ring on f's own flank, so a face that the noise tilts halfway to the other
// flank is still filtered with its own. Zhang et al. rate a ring by its normals' largest
// pairwise difference and its edges' saliency; the largest distance from the mean rated as
// well on the quality cube, in one pass. `means` (3 per face) and `spread` (1 per face) are
// scratch, `guides` (3 per face) the result.
void guide_normals(const FaceGeometry& geometry, const FaceRings& rings, const float* normals, float* means,
                   float* spread, float* guides) {
    const auto m = static_cast<std::int64_t>(geometry.areas.size());
#pragma omp parallel for schedule(dynamic, 1024)
    for (std::int64_t f = 0; f < m; ++f) {
        double mean[3] = {0, 0, 0};
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k) {
            const std::uint32_t g = rings.faces[k];
            for (int c = 0; c < 3; ++c) mean[c] += geometry.areas[g] * normals[3 * std::uint64_t{g} + c];
        }
        normalize_normals(mean, 1);
        double largest = 0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k) {
            const float* n = &normals[3 * std::uint64_t{rings.faces[k]}];
            const double d[3] = {mean[0] - n[0], mean[1] - n[1], mean[2] - n[2]};
            largest = std::max(largest, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        for (int c = 0; c < 3; ++c) means[3 * f + c] = static_cast<float>(mean[c]);
        spread[f] = static_cast<float>(largest);
    }
#pragma omp parallel for schedule(dynamic, 1024)
    for (std::int64_t f = 0; f < m; ++f) {
        auto best = static_cast<std::uint64_t>(f);
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k)
            if (spread[rings.faces[k]] < spread[best]) best = rings.faces[k];
        for (int c = 0; c < 3; ++c) guides[3 * f + c] = means[3 * best + c];
    }
}

// The iterations hold normals and weights in single precision: half the memory traffic of the
// filter's gathers, and their rounding (1e-7) is far below the degrees the filter resolves.
std::vector<double> filter_normals(const FaceGeometry& geometry, const FaceRings& rings, const CreaseOptions& options,
                                   const Progress& progress = {}) {
    const std::uint64_t m = geometry.areas.size();
    // Spatial weights A_g W_s(|c_f - c_g|) do not change between iterations; sigma_s is the
    // face's own mean distance to its ring's centroids (Zheng et al. use the mesh's mean, which
    // a patch cannot know; the local one gives a patch the whole mesh's bits).
    std::vector<float> spatial = populated<float>(rings.faces.size());
#pragma omp parallel for schedule(dynamic, 1024)
    for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
        const double* cf = &geometry.centroids[3 * f];
        double mean = 0;
        std::uint64_t count = 0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k)
            if (rings.faces[k] != f) {
                mean += std::sqrt(distance2(cf, &geometry.centroids[3 * std::uint64_t{rings.faces[k]}]));
                ++count;
            }
        const double sigma = count ? mean / static_cast<double>(count) : 1.0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k) {
            const std::uint32_t g = rings.faces[k];
            const double d2 = distance2(cf, &geometry.centroids[3 * std::uint64_t{g}]);
            spatial[k] = static_cast<float>(sigma > 0 ? -d2 / (2 * sigma * sigma) : 0.0);
        }
        // The exponentials apart, so that they pipeline instead of waiting on the gathers. The
        // areas relative to f's, so that single precision holds whatever the mesh's units.
        const double area = geometry.areas[f] > 0 ? geometry.areas[f] : 1.0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k)
            spatial[k] = static_cast<float>(geometry.areas[rings.faces[k]] / area *
                                            (sigma > 0 ? std::exp(static_cast<double>(spatial[k])) : 1.0));
    }
    // The range weight W_r(|n_f - n_g|^2), |n_f - n_g|^2 in [0, 4], from a table with linear
    // interpolation: the exponential was most of the filter's time.
    constexpr int steps_per_unit = 1024;
    std::vector<float> range_weight(4 * steps_per_unit + 2);
    const double range = 2 * options.normal_sigma * options.normal_sigma;
    for (std::size_t i = 0; i < range_weight.size(); ++i)
        range_weight[i] = static_cast<float>(std::exp(-static_cast<double>(i) / steps_per_unit / range));
    const float* __restrict table = range_weight.data();
    auto weight_of = [table](float d2) {
        const float x = std::min(d2, 4.0f) * steps_per_unit;
        const auto i = static_cast<std::size_t>(x);
        return table[i] + (x - static_cast<float>(i)) * (table[i + 1] - table[i]);
    };
    std::vector<float> normals = populated<float>(3 * m), next = populated<float>(3 * m);
    std::copy(geometry.normals.begin(), geometry.normals.end(), normals.begin());
    const int guided = guided_iterations(options);
    std::vector<float> guides = populated<float>(guided > 0 ? 3 * m : 0), means = populated<float>(guides.size()),
                       spread = populated<float>(guided > 0 ? m : 0);
    for (int iteration = 0; iteration < options.filter_iterations; ++iteration) {
        // The filter is most of the detection's time: the loop reads restrict locals and
        // normalises inline.
        if (progress) progress("finding creases", static_cast<double>(iteration) / (options.filter_iterations + 1));
        const float* __restrict from = normals.data();
        float* __restrict to = next.data();
        // The range kernel compares guides in the first iterations, the normals themselves after.
        if (iteration < guided) guide_normals(geometry, rings, from, means.data(), spread.data(), guides.data());
        const float* __restrict kernel = iteration < guided ? guides.data() : from;
        const float* __restrict weights = spatial.data();
        const std::uint64_t* __restrict offsets = rings.offsets.data();
        const std::uint32_t* __restrict faces = rings.faces.data();
#pragma omp parallel for schedule(dynamic, 1024)
        for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
            const float* kf = kernel + 3 * f;
            float sum[3] = {0, 0, 0};
            for (std::uint64_t k = offsets[f]; k < offsets[f + 1]; ++k) {
                const std::uint64_t g = 3 * std::uint64_t{faces[k]};
                const float d[3] = {kf[0] - kernel[g], kf[1] - kernel[g + 1], kf[2] - kernel[g + 2]};
                const float w = weights[k] * weight_of(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                for (int c = 0; c < 3; ++c) sum[c] += w * from[g + c];
            }
            const float length = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
            for (int c = 0; c < 3; ++c) to[3 * f + c] = length > 0 ? sum[c] / length : 0.0f;
        }
        normals.swap(next);
    }
    std::vector<double> filtered = populated<double>(normals.size());
    std::copy(normals.begin(), normals.end(), filtered.begin());
    // Unit length in double precision: the crease and trust tests compare dot products of
    // them with cosines.
    normalize_normals(filtered.data(), m);
    return filtered;
}

// The faces within `reach` face rings of f and g, into `faces` (f and g first). `stamps`
// (one per face, kept between calls) marks the faces seen with the call's `mark`.
void faces_near(const FaceRings& rings, std::uint32_t f, std::uint32_t g, int reach, std::vector<std::uint32_t>& faces,
                std::vector<std::uint32_t>& stamps, std::uint32_t mark) {
    faces.assign({f, g});
    stamps[f] = stamps[g] = mark;
    std::size_t ring_begin = 0;
    for (int ring = 0; ring < reach; ++ring) {
        const std::size_t ring_end = faces.size();
        for (std::size_t k = ring_begin; k < ring_end; ++k)
            for (std::uint64_t e = rings.offsets[faces[k]]; e < rings.offsets[faces[k] + 1]; ++e) {
                const std::uint32_t h = rings.faces[e];
                if (stamps[h] == mark) continue;
                stamps[h] = mark;
                faces.push_back(h);
            }
        ring_begin = ring_end;
    }
}

struct Flanks {
    double cosine = 1;      // between the flanks' area-weighted raw normals
    double flat_share = 0;  // the smaller flank's share of area with filtered normals near its mean
};

// The two flanks of the side (a, b) between faces f and g, over `faces`. A face belongs to the
// flank its centroid lies on, across the plane through the side that holds both filtered
// normals' mean: geometry alone, so the raw normals' noise does not choose the flank. Noise
// averages out over a flank's raw normals; a facet seam that the filter made on a curved
// surface opens only as wide as the surface curves there, and its flanks are not flat.
Flanks flanks(const FaceGeometry& geometry, const std::vector<double>& filtered, const double* a, const double* b,
              std::uint32_t f, std::uint32_t g, const std::vector<std::uint32_t>& faces, double flat_degrees) {
    const double* nf = &filtered[3 * std::uint64_t{f}];
    const double* ng = &filtered[3 * std::uint64_t{g}];
    const double mean[3] = {nf[0] + ng[0], nf[1] + ng[1], nf[2] + ng[2]};
    const double along[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double across[3] = {along[1] * mean[2] - along[2] * mean[1], along[2] * mean[0] - along[0] * mean[2],
                              along[0] * mean[1] - along[1] * mean[0]};
    auto offside = [&](std::uint32_t h) {
        const double* c = &geometry.centroids[3 * std::uint64_t{h}];
        return (c[0] - a[0]) * across[0] + (c[1] - a[1]) * across[1] + (c[2] - a[2]) * across[2] > 0;
    };
    const bool f_side = offside(f);
    double raw[2][3] = {{0, 0, 0}, {0, 0, 0}}, smooth[2][3] = {{0, 0, 0}, {0, 0, 0}};
    for (const std::uint32_t h : faces) {
        const int k = offside(h) == f_side;
        for (int c = 0; c < 3; ++c) {
            raw[k][c] += geometry.areas[h] * geometry.normals[3 * std::uint64_t{h} + c];
            smooth[k][c] += geometry.areas[h] * filtered[3 * std::uint64_t{h} + c];
        }
    }
    normalize_normals(&raw[0][0], 2);
    normalize_normals(&smooth[0][0], 2);
    const double flat_cos = std::cos(flat_degrees * M_PI / 180.0);
    double flat[2] = {0, 0}, area[2] = {0, 0};
    for (const std::uint32_t h : faces) {
        const int k = offside(h) == f_side;
        const double* n = &filtered[3 * std::uint64_t{h}];
        area[k] += geometry.areas[h];
        if (n[0] * smooth[k][0] + n[1] * smooth[k][1] + n[2] * smooth[k][2] > flat_cos) flat[k] += geometry.areas[h];
    }
    Flanks result;
    result.cosine = raw[0][0] * raw[1][0] + raw[0][1] * raw[1][1] + raw[0][2] * raw[1][2];
    result.flat_share = std::min(area[0] > 0 ? flat[0] / area[0] : 0.0, area[1] > 0 ? flat[1] / area[1] : 0.0);
    return result;
}

// Faces whose filtered normal is within trust_degrees of every face's in its ring, eroded so
// that the whole of their trust_rings face rings passes too.
std::vector<std::uint8_t> trusted_faces(const FaceRings& rings, const std::vector<double>& normals,
                                        const CreaseOptions& options) {
    const auto m = static_cast<std::int64_t>(rings.offsets.size() - 1);
    std::vector<std::uint8_t> trusted(static_cast<std::uint64_t>(m), options.trust_rings > 0), next(trusted.size());
    if (options.trust_rings <= 0) return trusted;
    const double limit = std::cos(options.trust_degrees * M_PI / 180.0);
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t f = 0; f < m; ++f) {
        const double* nf = &normals[3 * f];
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1] && trusted[f]; ++k) {
            const double* ng = &normals[3 * std::uint64_t{rings.faces[k]}];
            trusted[f] = nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] >= limit;
        }
    }
    for (int ring = 1; ring < options.trust_rings; ++ring) {
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t f = 0; f < m; ++f) {
            next[f] = trusted[f];
            for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1] && next[f]; ++k)
                next[f] = trusted[rings.faces[k]];
        }
        trusted.swap(next);
    }
    return trusted;
}

}  // namespace

std::uint64_t Creases::trusted_count() const {
    return static_cast<std::uint64_t>(std::count(trusted_faces.begin(), trusted_faces.end(), std::uint8_t{1}));
}

std::vector<double> filter_face_normals(const Mesh& mesh, const CreaseOptions& options) {
    return filter_normals(face_geometry(mesh), face_rings(mesh, vertex_faces(mesh)), options);
}

Creases find_creases(const Mesh& mesh, const CreaseOptions& options, const Progress& progress) {
    Creases result;
    if (mesh.face_count() == 0) return result;
    const FaceGeometry geometry = face_geometry(mesh);
    const VertexFaces incidence = vertex_faces(mesh);
    const FaceRings rings = face_rings(mesh, incidence);
    result.face_normals = filter_normals(geometry, rings, options, progress);

    const std::vector<double>& normals = result.face_normals;
    result.trusted_faces = trusted_faces(rings, normals, options);
    const double cos_limit = std::cos(options.angle_degrees * M_PI / 180.0);
    const double flank_limit = std::cos(options.flank_angle_degrees * M_PI / 180.0);
    // Candidates pass the filtered normals' test; strong ones the raw flanks' test too. A run of
    // candidates is kept where enough of it is strong (hysteresis, as in edge detection:
    // a part's edge is strong for most of its length, a facet seam rarely).
    std::vector<Side> creases;
    for (const Side& side : interior_sides(mesh, incidence)) {
        const double* nf = &normals[3 * std::uint64_t{side.f}];
        const double* ng = &normals[3 * std::uint64_t{side.g}];
        if (nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] < cos_limit) creases.push_back(side);
    }
    std::vector<std::uint8_t> strong(creases.size());
#pragma omp parallel
    {
        std::vector<std::uint32_t> faces, stamps(mesh.face_count(), 0);
#pragma omp for schedule(dynamic, 64)
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(creases.size()); ++k) {
            const Side& side = creases[k];
            faces_near(rings, side.f, side.g, options.flank_rings, faces, stamps, static_cast<std::uint32_t>(k + 1));
            const Flanks two =
                flanks(geometry, normals, &mesh.positions[3 * std::uint64_t{side.a}],
                       &mesh.positions[3 * std::uint64_t{side.b}], side.f, side.g, faces, options.flat_degrees);
            strong[k] = two.cosine < flank_limit && two.flat_share >= options.flat_share;
        }
    }
    // The crease graph, to walk the runs.
    const std::uint64_t n = mesh.vertex_count();
    std::vector<std::uint64_t> offsets(n + 1, 0);
    for (const Side& s : creases) ++offsets[s.a + 1], ++offsets[s.b + 1];
    for (std::uint64_t v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
    std::vector<std::uint32_t> next(offsets[n]), next_side(offsets[n]);
    std::vector<std::uint64_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::uint32_t k = 0; k < creases.size(); ++k) {
        const Side& s = creases[k];
        next_side[fill[s.a]] = k, next[fill[s.a]++] = s.b;
        next_side[fill[s.b]] = k, next[fill[s.b]++] = s.a;
    }
    auto degree = [&](std::uint32_t v) { return offsets[v + 1] - offsets[v]; };
    // Along the run from `from` through `to` onwards, up to `limit` sides, through vertices
    // where the crease neither ends nor branches: adds the sides walked and the strong ones.
    // Returns whether the walk came round a closed loop back to `from`.
    auto run = [&](std::uint32_t from, std::uint32_t to, int limit, int& sides, int& strong_sides) {
        const std::uint32_t start = from;
        for (int walked = 0; walked < limit && degree(to) == 2 && to != start; ++walked) {
            const std::uint64_t e = next[offsets[to]] == from ? offsets[to] + 1 : offsets[to];
            from = to;
            to = next[e];
            ++sides;
            strong_sides += strong[next_side[e]];
        }
        return to == start;
    };
    for (std::uint32_t k = 0; k < creases.size(); ++k) {
        const Side& s = creases[k];
        int sides = 1, strong_sides = strong[k];
        // A closed loop walked round once is not walked again the other way.
        if (!run(s.a, s.b, options.min_sides, sides, strong_sides))
            run(s.b, s.a, options.min_sides, sides, strong_sides);
        if (sides < options.min_sides || strong_sides < options.strong_share * sides) continue;
        result.sides.push_back(s.a);
        result.sides.push_back(s.b);
    }
    return result;
}

std::vector<double> crease_weights(const Adjacency& adjacency, const Creases& creases, std::vector<double> weights) {
    const std::uint64_t n = adjacency.offsets.size() - 1;
    std::vector<std::uint32_t> degree(n, 0);
    for (std::uint64_t k = 0; k < creases.side_count(); ++k) {
        ++degree[creases.sides[2 * k]];
        ++degree[creases.sides[2 * k + 1]];
    }
    // No row moves (trusted faces only, say): uniform weights stay implicit, and the product
    // keeps its uniform path.
    if (std::find(degree.begin(), degree.end(), 2u) == degree.end()) return weights;
    if (weights.empty()) {
        weights.resize(adjacency.neighbours.size());
        for (std::uint64_t v = 0; v < n; ++v)
            for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
                weights[e] = 1.0 / static_cast<double>(adjacency.offsets[v + 1] - adjacency.offsets[v]);
    }
    std::vector<std::uint8_t> on_crease(adjacency.neighbours.size(), 0);
    for (std::uint64_t k = 0; k < creases.side_count(); ++k) {
        const std::uint32_t a = creases.sides[2 * k], b = creases.sides[2 * k + 1];
        on_crease[adjacency.entry(a, b)] = on_crease[adjacency.entry(b, a)] = 1;
    }
    for (std::uint64_t v = 0; v < n; ++v) {
        if (degree[v] != 2) continue;
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
            weights[e] = on_crease[e] ? 1.0 / degree[v] : 0.0;
    }
    return weights;
}

}  // namespace gls
