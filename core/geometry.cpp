// Polygon normals: M. E. Newell's method (as in I. E. Sutherland et al., "A Characterization of
// Ten Hidden-Surface Algorithms", 1974).
#include "geometry.h"

#include <cmath>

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

void normalize_normals(double* normals, std::uint64_t n) {
    for (std::uint64_t v = 0; v < n; ++v) {
        double* nv = normals + 3 * v;
        const double length = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        for (int k = 0; k < 3; ++k) nv[k] = length > 0 ? nv[k] / length : 0.0;
    }
}

}  // namespace gls
