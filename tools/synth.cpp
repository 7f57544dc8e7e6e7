// Synthetic noisy scans with ground truth. Grid shapes are evaluated per vertex and per face
// from their index, so a file of any size is written in a stream; the noise is a counter-based
// Gaussian (SplitMix64 + Box-Muller), so it depends only on the seed and the vertex index.
#include "synth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "io/files.h"
#include "synth_cad.h"
#include "synth_eight.h"

namespace gls {
namespace {

// A surface whose vertices and triangles can be produced by index.
class Shape {
public:
    virtual ~Shape() = default;
    virtual std::uint64_t vertex_count() const = 0;
    virtual std::uint64_t face_count() const = 0;
    /// Clean position and unit normal of vertex v.
    virtual void vertex(std::uint64_t v, double p[3], double n[3]) const = 0;
    virtual void face(std::uint64_t f, std::uint32_t t[3]) const = 0;
};

void normalise(double v[3]) {
    const double length = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (length > 0)
        for (int c = 0; c < 3; ++c) v[c] /= length;
}

// Two triangles of grid quad (a, b, c, d), counter-clockwise seen from outside.
void quad_half(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d, bool second, std::uint32_t t[3]) {
    t[0] = a;
    t[1] = second ? c : b;
    t[2] = second ? d : c;
}

class Torus : public Shape {
public:
    explicit Torus(std::uint64_t target) {
        nv_ = std::max<std::uint64_t>(3, static_cast<std::uint64_t>(std::llround(std::sqrt(target / 2.5))));
        nu_ = std::max<std::uint64_t>(3, (target + nv_ / 2) / nv_);
    }
    std::uint64_t vertex_count() const override { return nu_ * nv_; }
    std::uint64_t face_count() const override { return 2 * nu_ * nv_; }
    void vertex(std::uint64_t v, double p[3], double n[3]) const override {
        const double u = 2 * M_PI * static_cast<double>(v / nv_) / static_cast<double>(nu_);
        const double w = 2 * M_PI * static_cast<double>(v % nv_) / static_cast<double>(nv_);
        n[0] = std::cos(w) * std::cos(u);
        n[1] = std::cos(w) * std::sin(u);
        n[2] = std::sin(w);
        p[0] = (1.0 + 0.4 * std::cos(w)) * std::cos(u);
        p[1] = (1.0 + 0.4 * std::cos(w)) * std::sin(u);
        p[2] = 0.4 * std::sin(w);
    }
    void face(std::uint64_t f, std::uint32_t t[3]) const override {
        const std::uint64_t q = f / 2, i = q / nv_, j = q % nv_;
        const std::uint64_t i1 = (i + 1) % nu_, j1 = (j + 1) % nv_;
        quad_half(static_cast<std::uint32_t>(i * nv_ + j), static_cast<std::uint32_t>(i1 * nv_ + j),
                  static_cast<std::uint32_t>(i1 * nv_ + j1), static_cast<std::uint32_t>(i * nv_ + j1), f % 2, t);
    }

private:
    std::uint64_t nu_, nv_;
};

class Sheet : public Shape {
public:
    explicit Sheet(std::uint64_t target) {
        side_ = std::max<std::uint64_t>(
            2, static_cast<std::uint64_t>(std::llround(std::sqrt(static_cast<double>(target)))));
    }
    std::uint64_t vertex_count() const override { return side_ * side_; }
    std::uint64_t face_count() const override { return 2 * (side_ - 1) * (side_ - 1); }
    void vertex(std::uint64_t v, double p[3], double n[3]) const override {
        const double x = static_cast<double>(v % side_) / static_cast<double>(side_ - 1);
        const double y = static_cast<double>(v / side_) / static_cast<double>(side_ - 1);
        const double a = 0.05, k = 2 * M_PI;
        p[0] = x;
        p[1] = y;
        p[2] = a * std::sin(k * x) * std::sin(k * y);
        n[0] = -a * k * std::cos(k * x) * std::sin(k * y);
        n[1] = -a * k * std::sin(k * x) * std::cos(k * y);
        n[2] = 1;
        normalise(n);
    }
    void face(std::uint64_t f, std::uint32_t t[3]) const override {
        const std::uint64_t q = f / 2, j = q / (side_ - 1), i = q % (side_ - 1);
        const auto id = [&](std::uint64_t a, std::uint64_t b) { return static_cast<std::uint32_t>(b * side_ + a); };
        quad_half(id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1), f % 2, t);
    }

private:
    std::uint64_t side_;
};

// The surface of the lattice cube [0, m]^3, numbered slice by slice in z; `round` projects it
// onto the sphere.
class CubeLattice : public Shape {
public:
    CubeLattice(std::uint64_t target, bool round) : round_(round) {
        m_ = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(std::sqrt((target - 2.0) / 6.0))));
    }
    std::uint64_t vertex_count() const override { return 6 * m_ * m_ + 2; }
    std::uint64_t face_count() const override { return 12 * m_ * m_; }
    void vertex(std::uint64_t v, double p[3], double n[3]) const override {
        std::uint64_t l[3];
        lattice(v, l);
        for (int c = 0; c < 3; ++c) p[c] = -1.0 + 2.0 * static_cast<double>(l[c]) / static_cast<double>(m_);
        if (round_) {
            normalise(p);
            for (int c = 0; c < 3; ++c) n[c] = p[c];
            return;
        }
        for (int c = 0; c < 3; ++c) n[c] = l[c] == 0 ? -1.0 : l[c] == m_ ? 1.0 : 0.0;
        normalise(n);
    }
    void face(std::uint64_t f, std::uint32_t t[3]) const override {
        const std::uint64_t per_side = 2 * m_ * m_;
        const std::uint64_t side = f / per_side, within = f % per_side;
        const int axis = static_cast<int>(side / 2);
        const bool positive = side % 2 == 1;
        const std::uint64_t q = within / 2, i = q % m_, j = q / m_;
        const int u = (axis + 1) % 3, w = (axis + 2) % 3;
        auto id = [&](std::uint64_t a, std::uint64_t b) {
            std::uint64_t l[3];
            l[axis] = positive ? m_ : 0;
            l[u] = a;
            l[w] = b;
            return static_cast<std::uint32_t>(index(l));
        };
        const std::uint32_t a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
        if (positive) quad_half(a, b, c, d, within % 2, t);
        else quad_half(a, d, c, b, within % 2, t);
    }

private:
    std::uint64_t ring_position(std::uint64_t x, std::uint64_t y) const {
        if (y == 0 && x < m_) return x;
        if (x == m_ && y < m_) return m_ + y;
        if (y == m_ && x > 0) return 2 * m_ + (m_ - x);
        return 3 * m_ + (m_ - y);
    }
    std::uint64_t index(const std::uint64_t l[3]) const {
        const std::uint64_t cap = (m_ + 1) * (m_ + 1);
        if (l[2] == 0) return l[1] * (m_ + 1) + l[0];
        if (l[2] == m_) return cap + (m_ - 1) * 4 * m_ + l[1] * (m_ + 1) + l[0];
        return cap + (l[2] - 1) * 4 * m_ + ring_position(l[0], l[1]);
    }
    void lattice(std::uint64_t v, std::uint64_t l[3]) const {
        const std::uint64_t cap = (m_ + 1) * (m_ + 1), ring = 4 * m_;
        if (v < cap) {
            l[0] = v % (m_ + 1);
            l[1] = v / (m_ + 1);
            l[2] = 0;
            return;
        }
        v -= cap;
        if (v >= (m_ - 1) * ring) {
            v -= (m_ - 1) * ring;
            l[0] = v % (m_ + 1);
            l[1] = v / (m_ + 1);
            l[2] = m_;
            return;
        }
        l[2] = 1 + v / ring;
        const std::uint64_t r = v % ring;
        if (r < m_) {
            l[0] = r;
            l[1] = 0;
        } else if (r < 2 * m_) {
            l[0] = m_;
            l[1] = r - m_;
        } else if (r < 3 * m_) {
            l[0] = m_ - (r - 2 * m_);
            l[1] = m_;
        } else {
            l[0] = 0;
            l[1] = m_ - (r - 3 * m_);
        }
    }
    std::uint64_t m_;
    bool round_;
};

// A mesh made in memory: the "8", the CAD-style parts.
class Explicit : public Shape {
public:
    explicit Explicit(CadMesh mesh)
        : positions_(std::move(mesh.positions)),
          normals_(std::move(mesh.normals)),
          triangles_(std::move(mesh.triangles)) {}
    static std::unique_ptr<Explicit> eight(std::uint64_t target) {
        CadMesh mesh;
        mesh_eight(target, mesh.positions, mesh.normals, mesh.triangles);
        return std::make_unique<Explicit>(std::move(mesh));
    }
    std::uint64_t vertex_count() const override { return positions_.size() / 3; }
    std::uint64_t face_count() const override { return triangles_.size() / 3; }
    void vertex(std::uint64_t v, double p[3], double n[3]) const override {
        for (int c = 0; c < 3; ++c) {
            p[c] = positions_[3 * v + c];
            n[c] = normals_[3 * v + c];
        }
    }
    void face(std::uint64_t f, std::uint32_t t[3]) const override {
        for (int c = 0; c < 3; ++c) t[c] = triangles_[3 * f + c];
    }

private:
    std::vector<double> positions_, normals_;
    std::vector<std::uint32_t> triangles_;
};

std::unique_ptr<Shape> make_shape(const SynthOptions& options) {
    if (options.vertices < 4) throw InputError("synth: --vertices must be at least 4");
    if (!(options.noise >= 0) || !std::isfinite(options.noise))
        throw InputError("synth: --noise must be a number >= 0");
    switch (options.shape) {
    case SynthShape::torus: return std::make_unique<Torus>(options.vertices);
    case SynthShape::sphere: return std::make_unique<CubeLattice>(options.vertices, true);
    case SynthShape::cube: return std::make_unique<CubeLattice>(options.vertices, false);
    case SynthShape::sheet: return std::make_unique<Sheet>(options.vertices);
    case SynthShape::eight: return Explicit::eight(options.vertices);
    case SynthShape::plate: return std::make_unique<Explicit>(mesh_plate(options.vertices));
    case SynthShape::cylinder: return std::make_unique<Explicit>(mesh_cylinder(options.vertices));
    }
    throw InputError("synth: unknown shape");
}

std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

double gaussian(std::uint64_t seed, std::uint64_t v) {
    const std::uint64_t a = splitmix64(seed * 0x632be59bd9b4e019ULL ^ (2 * v));
    const std::uint64_t b = splitmix64(seed * 0x632be59bd9b4e019ULL ^ (2 * v + 1));
    const double u1 = (static_cast<double>(a >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = static_cast<double>(b >> 11) * 0x1.0p-53;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

double shape_mean_edge_length(const Shape& shape) {
    double total = 0;
    double a[3], b[3], n[3];
    std::uint32_t t[3];
    for (std::uint64_t f = 0; f < shape.face_count(); ++f) {
        shape.face(f, t);
        for (int k = 0; k < 3; ++k) {
            shape.vertex(t[k], a, n);
            shape.vertex(t[(k + 1) % 3], b, n);
            total += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                               (a[2] - b[2]) * (a[2] - b[2]));
        }
    }
    return total / (3.0 * static_cast<double>(shape.face_count()));
}

// Clean and noisy positions of vertex v, rounded to the float the files hold.
void synth_vertex(const Shape& shape, const SynthOptions& options, double h, std::uint64_t v, float clean[3],
                  float noisy[3]) {
    double p[3], n[3];
    shape.vertex(v, p, n);
    const double offset = options.noise * h * gaussian(options.seed, v);
    for (int c = 0; c < 3; ++c) {
        clean[c] = static_cast<float>(p[c]);
        noisy[c] = static_cast<float>(p[c] + offset * n[c]);
    }
}

PlyFile mesh_header(std::uint64_t vertices, std::uint64_t faces, const SynthOptions& options, double h, bool noisy) {
    static const char* names[] = {"torus", "sphere", "cube", "sheet", "eight", "plate", "cylinder"};
    PlyFile ply;
    ply.header_lines.push_back({0, std::string("comment gls synth ") + names[static_cast<int>(options.shape)] +
                                       (noisy ? " noisy" : " clean") + " seed " + std::to_string(options.seed) +
                                       " noise " + std::to_string(options.noise) + " h " + std::to_string(h)});
    PlyElement vertex;
    vertex.name = "vertex";
    vertex.count = vertices;
    for (const char* axis : {"x", "y", "z"})
        vertex.properties.push_back({axis, PlyType::float32, false, PlyType::uint8, "", ""});
    PlyElement face;
    face.name = "face";
    face.count = faces;
    face.properties.push_back({"vertex_indices", PlyType::int32, true, PlyType::uint8, "", ""});
    ply.elements.push_back(std::move(vertex));
    ply.elements.push_back(std::move(face));
    return ply;
}

}  // namespace

SynthShape parse_shape(const std::string& name) {
    if (name == "torus") return SynthShape::torus;
    if (name == "sphere") return SynthShape::sphere;
    if (name == "cube") return SynthShape::cube;
    if (name == "sheet") return SynthShape::sheet;
    if (name == "eight") return SynthShape::eight;
    if (name == "plate") return SynthShape::plate;
    if (name == "cylinder") return SynthShape::cylinder;
    throw InputError("synth: unknown shape '" + name + "' (torus, sphere, cube, sheet, eight, plate, cylinder)");
}

SynthMeshes make_synthetic(const SynthOptions& options) {
    const auto shape = make_shape(options);
    SynthMeshes meshes;
    meshes.mean_edge_length = shape_mean_edge_length(*shape);
    const std::uint64_t n = shape->vertex_count(), m = shape->face_count();
    meshes.clean.positions.resize(3 * n);
    meshes.noisy.positions.resize(3 * n);
    for (std::uint64_t v = 0; v < n; ++v) {
        float clean[3], noisy[3];
        synth_vertex(*shape, options, meshes.mean_edge_length, v, clean, noisy);
        for (int c = 0; c < 3; ++c) {
            meshes.clean.positions[3 * v + c] = clean[c];
            meshes.noisy.positions[3 * v + c] = noisy[c];
        }
    }
    meshes.clean.face_offsets.resize(m + 1);
    meshes.clean.face_indices.resize(3 * m);
    for (std::uint64_t f = 0; f <= m; ++f) meshes.clean.face_offsets[f] = 3 * f;
    for (std::uint64_t f = 0; f < m; ++f) shape->face(f, &meshes.clean.face_indices[3 * f]);
    meshes.noisy.face_offsets = meshes.clean.face_offsets;
    meshes.noisy.face_indices = meshes.clean.face_indices;
    return meshes;
}

SynthReport write_synthetic(const SynthOptions& options, const std::string& noisy_path, const std::string& clean_path) {
    const auto shape = make_shape(options);
    SynthReport report;
    report.vertices = shape->vertex_count();
    report.faces = shape->face_count();
    report.mean_edge_length = shape_mean_edge_length(*shape);
    const bool with_clean = !clean_path.empty();
    OutputFile noisy_file(noisy_path);
    std::unique_ptr<OutputFile> clean_file = with_clean ? std::make_unique<OutputFile>(clean_path) : nullptr;
    auto both = [&](const std::vector<std::uint8_t>& noisy_bytes, const std::vector<std::uint8_t>& clean_bytes) {
        noisy_file.write(noisy_bytes.data(), noisy_bytes.size());
        if (with_clean) clean_file->write(clean_bytes.data(), clean_bytes.size());
    };
    PlyFile noisy_ply = mesh_header(report.vertices, report.faces, options, report.mean_edge_length, true);
    PlyFile clean_ply = mesh_header(report.vertices, report.faces, options, report.mean_edge_length, false);
    const std::string noisy_header = ply_header(noisy_ply, options.format);
    const std::string clean_header = ply_header(clean_ply, options.format);
    both(std::vector<std::uint8_t>(noisy_header.begin(), noisy_header.end()),
         std::vector<std::uint8_t>(clean_header.begin(), clean_header.end()));

    constexpr std::uint64_t chunk = 1u << 20;
    PlyElement noisy_chunk = noisy_ply.elements[0], clean_chunk = clean_ply.elements[0];
    for (std::uint64_t first = 0; first < report.vertices; first += chunk) {
        const std::uint64_t count = std::min(chunk, report.vertices - first);
        noisy_chunk.count = clean_chunk.count = count;
        noisy_chunk.data.resize(12 * count);
        clean_chunk.data.resize(12 * count);
        auto* noisy = reinterpret_cast<float*>(noisy_chunk.data.data());
        auto* clean = reinterpret_cast<float*>(clean_chunk.data.data());
#pragma omp parallel for schedule(static)
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(count); ++k)
            synth_vertex(*shape, options, report.mean_edge_length, first + k, clean + 3 * k, noisy + 3 * k);
        both(encode_element(noisy_chunk, options.format),
             with_clean ? encode_element(clean_chunk, options.format) : std::vector<std::uint8_t>());
    }
    PlyElement face_chunk = noisy_ply.elements[1];
    for (std::uint64_t first = 0; first < report.faces; first += chunk) {
        const std::uint64_t count = std::min(chunk, report.faces - first);
        face_chunk.count = count;
        face_chunk.data.resize(13 * count);
#pragma omp parallel for schedule(static)
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(count); ++k) {
            std::uint32_t t[3];
            shape->face(first + k, t);
            std::uint8_t* record = face_chunk.data.data() + 13 * k;
            record[0] = 3;
            std::memcpy(record + 1, t, 12);
        }
        const auto bytes = encode_element(face_chunk, options.format);
        both(bytes, bytes);
    }
    noisy_file.commit();
    if (with_clean) clean_file->commit();
    return report;
}

namespace {

// The axis of the round hole (or cylinder) a clean position lies on, and its radius; false
// for a position on no circle.
bool circle_of(SynthShape shape, const double* p, double centre[2], double& radius) {
    if (shape == SynthShape::plate) {
        if (p[0] >= 3 || p[1] >= 2) return false;
        centre[0] = std::floor(p[0]) + 0.5;
        centre[1] = std::floor(p[1]) + 0.5;
        radius = 0.3;
    } else {
        centre[0] = centre[1] = 0;
        radius = 1;
    }
    return std::abs(std::hypot(p[0] - centre[0], p[1] - centre[1]) - radius) < 1e-4;
}

}  // namespace

HoleSize hole_size(SynthShape shape, const Mesh& clean, const Mesh& result) {
    std::map<std::array<double, 3>, std::vector<std::pair<double, std::uint64_t>>> loops;
    double distance = 0, truth = 0;
    for (std::uint64_t v = 0; v < clean.vertex_count(); ++v) {
        double centre[2], radius;
        const double* p = &clean.positions[3 * v];
        if (!circle_of(shape, p, centre, radius)) continue;
        const double* q = &result.positions[3 * v];
        distance += std::hypot(q[0] - centre[0], q[1] - centre[1]);
        truth += radius;
        loops[{centre[0], centre[1], p[2]}].push_back({std::atan2(p[1] - centre[1], p[0] - centre[0]), v});
    }
    double length[2] = {0, 0}, area[2] = {0, 0};
    for (auto& [key, loop] : loops) {
        std::sort(loop.begin(), loop.end());
        for (int which = 0; which < 2; ++which) {
            const Mesh& mesh = which ? result : clean;
            for (std::size_t k = 0; k < loop.size(); ++k) {
                const double* a = &mesh.positions[3 * loop[k].second];
                const double* b = &mesh.positions[3 * loop[(k + 1) % loop.size()].second];
                length[which] += std::hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
                area[which] += 0.5 * ((a[0] - key[0]) * (b[1] - key[1]) - (b[0] - key[0]) * (a[1] - key[1]));
            }
        }
    }
    HoleSize size;
    if (truth == 0) return size;
    size.radius = distance / truth - 1;
    size.loop_length = length[1] / length[0] - 1;
    size.area_radius = std::sqrt(std::abs(area[1] / area[0])) - 1;
    return size;
}

}  // namespace gls
