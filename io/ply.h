// gls io: PLY reading and writing, and the mesh view the solver consumes.
//
// Format: Greg Turk, "The PLY Polygon File Format" (1994). All three encodings (ascii,
// binary_little_endian, binary_big_endian), all eight scalar types under both their old
// (char, uchar, ...) and sized (int8, uint8, ...) names, list properties of any count type,
// any extra elements. Every element is kept as raw records so that a file read and written
// again in the same encoding is byte-identical, and every property the smoother does not
// touch is carried through unchanged.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "../core/error.h"
#include "../core/geometry.h"
#include "../core/mesh.h"

namespace gls {

enum class PlyType : std::uint8_t { int8, uint8, int16, uint16, int32, uint32, float32, float64 };
enum class PlyFormat : std::uint8_t { ascii, binary_little_endian, binary_big_endian };

/// Size in bytes of one value of `type`.
std::size_t ply_type_size(PlyType type);

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::float32;  ///< value type (item type for lists)
    bool is_list = false;
    PlyType count_type = PlyType::uint8;  ///< list length type, lists only
    std::string type_spelling;            ///< as written in the input header, kept on output
    std::string count_type_spelling;
};

/// One element ("vertex", "face", ...) with its records. `data` holds the records in the
/// declared types in host byte order, back to back; a list is its count followed by its items.
struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> properties;
    std::vector<std::uint8_t> data;

    bool has_lists() const;
    /// Index of the property called `name`, or -1.
    std::int64_t find(const std::string& property_name) const;
    /// Bytes of one record; only valid when !has_lists().
    std::size_t record_size() const;
};

struct PlyFile {
    PlyFormat format = PlyFormat::binary_little_endian;
    /// "comment ..." and "obj_info ..." lines, each with the number of element
    /// declarations that preceded it, so they are written back where they stood.
    struct HeaderLine {
        std::size_t before_element = 0;
        std::string text;
    };
    std::vector<HeaderLine> header_lines;
    std::vector<PlyElement> elements;

    /// Index of the element called `name`, or -1.
    std::int64_t find(const std::string& element_name) const;
};

/// Reads a whole PLY file; `path` "-" reads standard input. Throws gls::Error naming the file
/// and the header line or element record that is wrong (truncated body, count larger than
/// the file, unknown type, garbage in ASCII, ...).
PlyFile read_ply(const std::string& path);
/// Reads a PLY file as a stream of chunks of records, in file order, for files larger than
/// memory: the header first, then up to N records at a time. Errors as read_ply's.
class PlyReader {
public:
    /// Opens `path` ("-" = standard input) and reads its header.
    explicit PlyReader(const std::string& path);
    ~PlyReader();
    PlyReader(const PlyReader&) = delete;
    PlyReader& operator=(const PlyReader&) = delete;
    /// The elements with their declared counts and properties, and no records.
    const PlyFile& header() const;
    /// The name used in messages ("<stdin>" for standard input).
    const std::string& name() const;
    /// Reads the next min(max_records, left) records (at least 1) of the current element
    /// into `chunk` (its name, properties, count and data are replaced) and returns the
    /// element's index in header().elements; -1 when every element has been read.
    std::int64_t read(PlyElement& chunk, std::uint64_t max_records);

private:
    void skip_empty();
    struct State;
    std::unique_ptr<State> state_;
};

/// Parses PLY bytes already in memory; `name` is used in error messages.
PlyFile parse_ply(const std::uint8_t* bytes, std::size_t size, const std::string& name);

/// Writes `ply` in `format`. Writes to a temporary file beside `path` and renames it over
/// `path` at the end, so `path` is never left half-written; "-" writes standard output.
void write_ply(const PlyFile& ply, const std::string& path, PlyFormat format);
/// The header text write_ply would write for `ply` in `format` (element counts as declared),
/// for writers that stream the body themselves.
std::string ply_header(const PlyFile& ply, PlyFormat format);
/// The body bytes of `element`'s records in `format`, for writers that stream chunks of an
/// element (fill a PlyElement with some records, encode, write, repeat).
std::vector<std::uint8_t> encode_element(const PlyElement& element, PlyFormat format);
/// Serialises `ply` into bytes (what write_ply writes).
std::vector<std::uint8_t> serialize_ply(const PlyFile& ply, PlyFormat format);

/// Where a file's faces come from: element "face" (polygons), else "tristrips" (triangle
/// strips), else "range_grid" (a range scanner's grid of samples, triangulated); the first of
/// them with records. The element itself is always written back untouched.
struct FaceSource {
    enum class Kind : std::uint8_t { none, polygons, triangle_strips, range_grid };
    Kind kind = Kind::none;
    std::int64_t element = -1;  ///< index in PlyFile::elements, -1 for none
};
FaceSource face_source(const PlyFile& ply);
/// "face", "tristrips", "range_grid" or "none", for messages.
const char* face_source_name(FaceSource::Kind kind);

/// A range-grid triangle with an edge longer than this many median grid edges is dropped
/// (it spans a depth jump, as in the Stanford scanning tools).
constexpr double range_grid_edge_factor = 4.0;

/// Extracts positions (x, y, z of element "vertex", any scalar type) and faces from
/// face_source(): polygons (the first list property of element "face", "vertex_indices" or
/// "vertex_index" preferred); triangle strips ("tristrips": -1 restarts a strip, the winding
/// alternates, triangles with a repeated corner dropped); or a range grid ("range_grid", one
/// cell per record listing 0 or 1 vertex, size from "obj_info num_cols N" and "num_rows M":
/// each 2x2 square of existing samples becomes two triangles split along its shorter
/// diagonal, or one from three samples, skipping triangles with an edge over
/// range_grid_edge_factor median grid edges, oriented towards the scanner at the origin).
/// Throws gls::Error naming `name` on missing x/y/z, NaN or infinite coordinates, faces with
/// fewer than 3 corners, indices outside [0, vertex count), or a malformed grid.
Mesh extract_mesh(const PlyFile& ply, const std::string& name);

/// Writes `positions` (3 * vertex count) back into the x, y, z properties of `ply`'s vertex
/// element, converting to their declared types. If the vertex element has nx, ny, nz they
/// are recomputed as area-weighted face normals of the new geometry; a vertex in no face (or
/// only in degenerate ones) keeps its input normal.
void store_positions(PlyFile& ply, const Mesh& mesh, const std::vector<double>& positions);

/// Appends a float vertex property `property_name` with one value per vertex (a vertex element
/// without lists, and without that property yet; else gls::InputError naming `name`).
void set_vertex_property(PlyFile& ply, const std::string& property_name, const std::vector<double>& values,
                         const std::string& name);
/// Reads a per-vertex property as doubles (e.g. a feature mask or confidence).
std::vector<double> vertex_property(const PlyFile& ply, const std::string& property_name, const std::string& name);

// The same operations on one chunk of records (a whole element, or a part read by
// PlyReader), for stages that stream. `first` is the chunk's first record, for messages.

/// Appends the chunk's x, y, z to `positions` (3 per record); same checks as extract_mesh.
void append_positions(const PlyElement& vertices, const std::string& name, std::uint64_t first,
                      std::vector<double>& positions);
/// Appends the chunk's faces (polygons, or triangles of a "tristrips" chunk: each strip is one
/// record) to `mesh.face_offsets` / `face_indices`; indices are checked against `vertex_count`.
/// Range grids need the whole grid and the positions: append_range_grid.
void append_faces(const PlyElement& faces, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                  Mesh& mesh);
/// Appends the triangles of the range grid `grid` of `ply` (see extract_mesh) over the
/// positions already in `mesh`.
void append_range_grid(const PlyFile& ply, const PlyElement& grid, const std::string& name, Mesh& mesh);
/// One scalar vertex property of the chunk as doubles.
std::vector<double> element_property(const PlyElement& vertices, const std::string& property_name,
                                     const std::string& name);
/// True if the element has nx, ny and nz.
bool has_normals(const PlyElement& vertices);
/// Writes positions (3 per record) and, if not null, normals into the chunk's x, y, z and
/// nx, ny, nz, converted to their declared types; a zero normal leaves the record's as it was.
void store_chunk_positions(PlyElement& vertices, const double* positions, const double* normals);
}  // namespace gls
