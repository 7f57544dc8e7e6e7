// gls core: small geometry every stage needs.
#pragma once

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mesh.h"

namespace gls {

/// Adds the area-weighted normal of the polygon `corners[0 .. count)` (Newell's method) to
/// `normal`: summed over a vertex's faces, the area-weighted vertex normal.
void add_face_normal(const double* const* corners, std::size_t count, double normal[3]);
/// Scales each of `n` 3-vectors to unit length (zero stays zero).
void normalize_normals(double* normals, std::uint64_t n);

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
/// Throws gls::InputError for 2^32 faces or more (face numbers are 32-bit).
VertexFaces vertex_faces(const Mesh& mesh);

/// Seconds since `start` on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace gls
