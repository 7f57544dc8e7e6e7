// gls io: the mesh formats besides PLY that scanners, photogrammetry and CAD tools export:
// Wavefront OBJ, OFF (Geomview) and STL (binary and ASCII). They are read whole (PLY stays the
// streaming path for scans larger than memory) and written back keeping what the format
// carries: an OBJ's texture coordinates, groups, materials and every other line, an OFF's
// colours, an STL's header and facet attributes; normals are recomputed from the new positions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "../core/mesh.h"

namespace gls {

enum class MeshFormat : std::uint8_t { ply, obj, off, stl };

/// The format a file name's extension names (.ply, .obj, .off, .stl, any case); PLY for any
/// other name and for "-" (standard input or output).
MeshFormat mesh_format_of(const std::string& path);
/// "PLY", "OBJ", "OFF" or "STL", for messages.
const char* mesh_format_name(MeshFormat format);

/// A non-PLY mesh file held whole: the mesh, and what writing it back needs.
struct MeshDocument {
    MeshFormat format = MeshFormat::obj;
    Mesh mesh;
    /// STL: corners merged into shared vertices because they had exactly the same position
    /// (an STL lists each facet's three corners on their own; welding connects the surface).
    std::uint64_t welded_corners = 0;

    // What the writer gives back, by format.
    std::vector<std::string> lines;           ///< OBJ, OFF: the input's lines
    std::vector<std::uint64_t> vertex_line;   ///< OBJ, OFF: the line of each vertex
    std::vector<std::uint64_t> normal_line;   ///< OBJ: the line of each "vn"
    std::vector<std::int64_t> normal_vertex;  ///< OBJ: the one vertex each "vn" goes with, -1 if several
    bool off_normals = false;                 ///< OFF: NOFF (vertex normals after x y z)
    bool stl_binary = false;
    std::string stl_header;                     ///< STL: binary 80-byte header, or the ASCII solid's name
    std::vector<std::uint16_t> stl_attributes;  ///< STL binary: each facet's attribute bytes
};

/// Reads an OBJ, OFF or STL file (by mesh_format_of(path)). OBJ: "v x y z [w | r g b]", faces
/// "f" of 3 or more corners "i", "i/t", "i//n" or "i/t/n" with 1-based or negative (relative)
/// indices; lines "l" and "p" are kept but not smoothed. OFF: [C][N]OFF, counts, vertices,
/// faces "k i1 .. ik [colour]", '#' comments. STL: binary when the size is 84 + 50 per facet,
/// else ASCII "solid"; corners welded by exact position. Throws gls::InputError naming `name`
/// and the line (or facet) that is wrong, gls::IoError if the file cannot be read.
MeshDocument read_mesh_document(const std::string& path, const std::string& name);

/// Writes `document` back with `positions` (3 per vertex) in place of its own, to `path`
/// (atomically, as write_ply). In its own format everything is kept: OBJ and OFF lines as they
/// were, vertex coordinates replaced, "vn" normals recomputed where each goes with one vertex
/// (others kept); STL facets with recomputed normals, same encoding, header and attributes.
/// Returns how many normals were kept as they were (OBJ "vn" shared by several vertices).
std::uint64_t write_mesh_document(const MeshDocument& document, const std::vector<double>& positions,
                                  const std::string& path);

/// The mesh of any file gls reads, whole: PLY (extract_mesh) or a format above.
Mesh read_mesh_file(const std::string& path);

struct PlyFile;
/// A PLY file of `mesh` at `positions`: x y z as doubles, and the faces.
PlyFile ply_of_mesh(const Mesh& mesh, const std::vector<double>& positions);

/// Writes `mesh` (with `positions`) as a plain OBJ, OFF or binary STL (not PLY): vertices and
/// faces only, for output in another format than the input's. STL fans polygons.
void write_mesh(const Mesh& mesh, const std::vector<double>& positions, MeshFormat format, const std::string& path);

}  // namespace gls
