// gls core: small geometry every stage needs.
#pragma once

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "mesh.h"

namespace gls {

/// Adds the area-weighted normal of the polygon `corners[0 .. count)` (Newell's method) to
/// `normal`: summed over a vertex's faces, the area-weighted vertex normal.
void add_face_normal(const double* const* corners, std::size_t count, double normal[3]);
/// A face's longest side over its altitude (longest side squared over twice the area, from
/// Newell's normal): 1.15 for an equilateral triangle, 2 for half of a square, in the hundreds
/// for the slivers CAD exporters fan from a polygon's corners; infinite for a face of no area.
double face_aspect(const double* const* corners, std::size_t count);
/// Faces with a larger face_aspect() are thin. Scans have under 5% of them (measured on the 96
/// meshes of ../shared/data: 0-4.9%); CAD-style fans 40-100%.
constexpr double thin_face_aspect = 10;
/// A mesh with more thin faces than this share is irregular enough that uniform umbrella
/// weights pull vertices along the surface (the run warns).
constexpr double irregular_thin_share = 0.10;
/// Whether `thin_faces` of `faces` is over irregular_thin_share (a CAD fan); false without faces.
inline bool irregular_triangulation(std::uint64_t thin_faces, std::uint64_t faces) {
    return static_cast<double>(thin_faces) > irregular_thin_share * static_cast<double>(faces);
}

/// How many faces of `mesh` are thin (face_aspect() above thin_face_aspect).
std::uint64_t thin_faces(const Mesh& mesh);

/// A vertex of at least this many faces is a fan's apex. Scans have none: the 99 meshes of
/// ../shared/data have at most 23 faces at a vertex.
constexpr std::uint64_t fan_apex_faces = 32;
/// The outlines of fanned faces. A CAD exporter fans a planar face from one of its corners,
/// and the side of each fan triangle away from that corner is then an edge of the face's
/// outline: a hole's rim, a cap's edge.
struct FanRims {
    /// The sides opposite a fan apex (fan_apex_faces) in its triangles, neither end an apex
    /// itself: pairs (a < b), ascending, without repeats.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> sides;
    /// Apexes that share a triangle with another apex: the corners of a part the fans meet
    /// at, which an umbrella of far rim vertices would drag along the faces (a fanned cap's
    /// centre, among rim vertices only, is not one). Ascending.
    std::vector<std::uint32_t> corners;
};
FanRims fan_rims(const Mesh& mesh);

/// Scales each of `n` 3-vectors to unit length (zero stays zero).
void normalize_normals(double* normals, std::uint64_t n);

/// Area-weighted vertex normals of `mesh`'s faces at `positions` (3n): unit, zero for a vertex
/// in no face.
std::vector<double> vertex_normals(const Mesh& mesh, const std::vector<double>& positions);

/// Axis-aligned bounding box of positions, grown one position at a time.
struct BoundingBox {
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL};
    double hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    bool empty() const { return lo[0] > hi[0]; }
    void add(const double p[3]) {
        for (int c = 0; c < 3; ++c) {
            lo[c] = p[c] < lo[c] ? p[c] : lo[c];
            hi[c] = p[c] > hi[c] ? p[c] : hi[c];
        }
    }
    /// Length of the diagonal; 0 when empty.
    double diagonal() const;
};
/// The box of `n` positions (3n doubles).
BoundingBox bounding_box(const double* positions, std::uint64_t n);

/// Vertex -> incident faces: `faces[offsets[v] .. offsets[v + 1])`, ascending, one entry per
/// corner occurrence (a face listing a vertex twice appears twice, next to itself).
struct VertexFaces {
    std::vector<std::uint64_t> offsets;  ///< vertex_count + 1
    std::vector<std::uint32_t> faces;
};
/// With `listed` (a flag per vertex), only the listed vertices' faces: the others' lists are
/// empty. Throws gls::InputError for 2^32 faces or more (face numbers are 32-bit).
VertexFaces vertex_faces(const Mesh& mesh, const std::vector<std::uint8_t>* listed = nullptr);

/// Seconds since `start` on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace gls
