// gls tools: figures of a smoothing result against a reference mesh.
#pragma once

#include <string>

#include "../io/ply.h"

namespace gls {

/// All lengths in units of the reference's mean edge length h ("_h") or of its bounding-box
/// diagonal ("_diagonal"). Figures that do not apply are NaN (written as null in JSON).
struct Comparison {
    std::uint64_t vertices = 0;
    std::uint64_t reference_vertices = 0;
    double mean_edge_length = 0;  ///< h of the reference, model units
    double diagonal = 0;          ///< bounding-box diagonal of the reference, model units
    double rms_h = 0, max_h = 0, rms_diagonal = 0, max_diagonal = 0;  ///< vertex-to-vertex (equal counts)
    double normal_angle_degrees = 0;              ///< mean angle between corresponding face normals (equal faces)
    double volume_change_percent = 0;             ///< (V_result - V_reference) / |V_reference|, closed references
    double surface_rms_h = 0, surface_max_h = 0;  ///< result vertices (in faces) to reference surface
    double mean_signed_offset_h = 0;              ///< along the closest reference triangle's normal (the first in
                                                  ///< face order of equally close ones); negative = shrinkage
};

/// Compares `result` with `reference`. Vertex-to-vertex and normal figures need equal counts;
/// surface figures take every result vertex in a face (stray points are skipped) to its exact
/// closest point on the reference's triangles (polygons fanned): O(m log m) for m reference
/// triangles, then typically O(log m) a vertex, near the reference or far from it (more only for
/// points nearly equidistant from much of the reference, such as a sphere's centre).
/// If `signed_distances` is given it receives, per result vertex, the signed distance (model
/// units, along the closest reference triangle's normal) to the reference surface; NaN for a
/// vertex in no face.
Comparison compare_meshes(const Mesh& result, const Mesh& reference, std::vector<double>* signed_distances = nullptr);

/// One JSON line with every figure of `c`.
std::string to_json(const Comparison& c);

/// Signed volume enclosed by a closed, consistently oriented mesh (polygons fanned).
double signed_volume(const Mesh& mesh);

}  // namespace gls
