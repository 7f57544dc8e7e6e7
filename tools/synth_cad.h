// CAD-style test parts: planar faces and holes triangulated the way CAD exporters and STL
// writers do it (fans of long thin triangles from a few corners, dense circles next to sparse
// faces), for testing that smoothing does not depend on the triangulation.
#pragma once

#include <cstdint>
#include <vector>

namespace gls {

/// An explicit triangle mesh with a unit normal per vertex (the noise direction: the mean of
/// its faces' normals, so on a sharp edge it bisects the faces).
struct CadMesh {
    std::vector<double> positions, normals;  ///< 3n each
    std::vector<std::uint32_t> triangles;    ///< 3m, oriented outwards
};

/// A block 3 x 2 x 0.5 with six round through-holes of radius 0.3 on a unit grid. Each face
/// of the block is one CAD polygon: the top and bottom are fans from the grid corners to the
/// holes' circles, the walls single rows of tall triangles. About `target_vertices` vertices
/// (the circles' resolution grows with it).
CadMesh mesh_plate(std::uint64_t target_vertices);

/// A closed cylinder of radius 1 and height 2: each cap a fan from its centre, the side one
/// row of tall triangles, as STL writers make them. About `target_vertices` vertices.
CadMesh mesh_cylinder(std::uint64_t target_vertices);

}  // namespace gls
