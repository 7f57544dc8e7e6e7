// Meshes from PLY records and back: positions, faces from polygons, triangle strips or a range
// scanner's grid, vertex properties, and the smoothed positions and normals stored in place.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "../core/geometry.h"
#include "../core/pages.h"
#include "detail/ply_detail.h"

namespace gls {

using namespace ply_detail;

namespace {

// Record start offsets of an element whose records have lists.
std::vector<std::uint64_t> record_starts(const PlyElement& element) {
    std::vector<std::uint64_t> starts(element.count + 1);
    std::uint64_t offset = 0;
    for (std::uint64_t r = 0; r < element.count; ++r) {
        starts[r] = offset;
        for (const auto& property : element.properties) {
            if (!property.is_list) {
                offset += ply_type_size(property.type);
                continue;
            }
            const std::int64_t n = load_integer(element.data.data() + offset, property.count_type);
            offset += ply_type_size(property.count_type) + n * ply_type_size(property.type);
        }
    }
    starts[element.count] = offset;
    return starts;
}

// Byte offset of each property within a record with no lists.
std::vector<std::size_t> property_offsets(const PlyElement& element) {
    std::vector<std::size_t> offsets;
    std::size_t offset = 0;
    for (const auto& property : element.properties) {
        offsets.push_back(offset);
        offset += ply_type_size(property.type);
    }
    return offsets;
}

// Calls visit(record, byte offset of the record) for every record of `element`.
template <typename Visit>
void for_each_record(const PlyElement& element, Visit visit) {
    if (!element.has_lists()) {
        const std::size_t size = element.record_size();
        for (std::uint64_t r = 0; r < element.count; ++r) visit(r, r * size);
        return;
    }
    const auto starts = record_starts(element);
    for (std::uint64_t r = 0; r < element.count; ++r) visit(r, starts[r]);
}

const PlyElement& vertex_element(const PlyFile& ply, const std::string& name) {
    const auto index = ply.find("vertex");
    if (index < 0) throw InputError(name + ": no 'vertex' element");
    return ply.elements[static_cast<std::size_t>(index)];
}

// Offset of scalar property `property` within a record starting at `start`.
std::size_t scalar_offset(const PlyElement& element, std::size_t property, std::uint64_t start) {
    std::uint64_t offset = start;
    for (std::size_t k = 0; k < property; ++k) {
        const auto& p = element.properties[k];
        if (!p.is_list) {
            offset += ply_type_size(p.type);
            continue;
        }
        const std::int64_t n = load_integer(element.data.data() + offset, p.count_type);
        offset += ply_type_size(p.count_type) + n * ply_type_size(p.type);
    }
    return offset;
}

}  // namespace

void append_positions(const PlyElement& vertices, const std::string& name, std::uint64_t first,
                      std::vector<double>& positions) {
    std::int64_t xyz[3] = {vertices.find("x"), vertices.find("y"), vertices.find("z")};
    for (int c = 0; c < 3; ++c) {
        if (xyz[c] < 0) throw InputError(name + ": vertex element has no '" + std::string(1, "xyz"[c]) + "' property");
        if (vertices.properties[xyz[c]].is_list)
            throw InputError(name + ": vertex property '" + std::string(1, "xyz"[c]) + "' is a list");
    }
    const std::uint64_t n = vertices.count;
    const std::size_t old = positions.size();
    resize_populated(positions, old + 3 * n);
    double* out = positions.data() + old;
    if (!vertices.has_lists()) {
        const auto offsets = property_offsets(vertices);
        const std::size_t stride = vertices.record_size();
        const std::uint8_t* data = vertices.data.data();
        PlyType types[3];
        std::size_t at[3];
        for (int c = 0; c < 3; ++c) {
            types[c] = vertices.properties[xyz[c]].type;
            at[c] = offsets[xyz[c]];
        }
        for (std::uint64_t v = 0; v < n; ++v)
            for (int c = 0; c < 3; ++c) out[3 * v + c] = load_value(data + v * stride + at[c], types[c]);
    } else {
        for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
            for (int c = 0; c < 3; ++c)
                out[3 * v + c] = load_value(vertices.data.data() + scalar_offset(vertices, xyz[c], start),
                                            vertices.properties[xyz[c]].type);
        });
    }
    for (std::uint64_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(out[3 * v + c]))
                throw InputError(name + ": vertex " + std::to_string(first + v) + " has a " +
                                 (std::isnan(out[3 * v + c]) ? "NaN" : "infinite") + " coordinate");
}

namespace {

// The index list of a face-like element: "vertex_indices", "vertex_index", or its first list.
std::size_t index_list(const PlyElement& faces, const std::string& name) {
    std::int64_t list = faces.find("vertex_indices");
    if (list < 0) list = faces.find("vertex_index");
    if (list < 0)
        for (std::size_t k = 0; k < faces.properties.size() && list < 0; ++k)
            if (faces.properties[k].is_list) list = static_cast<std::int64_t>(k);
    if (list < 0 || !faces.properties[list].is_list)
        throw InputError(name + ": " + faces.name + " element has no vertex index list");
    if (!is_integer(faces.properties[list].type))
        throw InputError(name + ": " + faces.name + " vertex indices are not of an integer type");
    return static_cast<std::size_t>(list);
}

// Calls visit(record, items, count) with each record's index list (items in the declared type).
template <typename Visit>
void for_each_index_list(const PlyElement& faces, std::size_t list, Visit visit) {
    std::uint64_t offset = 0;
    const std::uint8_t* data = faces.data.data();
    for (std::uint64_t f = 0; f < faces.count; ++f) {
        for (std::size_t k = 0; k < faces.properties.size(); ++k) {
            const auto& p = faces.properties[k];
            if (!p.is_list) {
                offset += ply_type_size(p.type);
                continue;
            }
            const std::int64_t items = load_integer(data + offset, p.count_type);
            offset += ply_type_size(p.count_type);
            if (k == list) visit(f, data + offset, items);
            offset += items * ply_type_size(p.type);
        }
    }
}

std::uint32_t checked_index(std::int64_t index, std::uint64_t vertex_count, const std::string& name, const char* what,
                            std::uint64_t record) {
    if (index < 0 || static_cast<std::uint64_t>(index) >= vertex_count)
        throw InputError(name + ": " + what + " " + std::to_string(record) + " refers to vertex " +
                         std::to_string(index) + ", outside 0.." + std::to_string(vertex_count ? vertex_count - 1 : 0));
    return static_cast<std::uint32_t>(index);
}

void push_triangle(Mesh& mesh, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    mesh.face_indices.insert(mesh.face_indices.end(), {a, b, c});
    mesh.face_offsets.push_back(mesh.face_indices.size());
}

// Triangle strips (Cyberware and Stanford files): -1 restarts a strip, the winding alternates
// along it, and triangles with a repeated corner (the strips' stitches) are dropped.
void append_strips(const PlyElement& strips, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                   Mesh& mesh) {
    const std::size_t list = index_list(strips, name);
    const PlyType type = strips.properties[list].type;
    const std::size_t item_size = ply_type_size(type);
    const std::int64_t restart = type == PlyType::uint8    ? 0xff
                                 : type == PlyType::uint16 ? 0xffff
                                 : type == PlyType::uint32 ? 0xffffffffll
                                                           : -1;
    for_each_index_list(strips, list, [&](std::uint64_t f, const std::uint8_t* items, std::int64_t count) {
        std::uint32_t window[2] = {0, 0};
        std::int64_t in_strip = 0;
        for (std::int64_t c = 0; c < count; ++c) {
            const std::int64_t index = load_integer(items + c * item_size, type);
            // -1 restarts a strip; written into an unsigned list it reads as the type's maximum.
            if (index == -1 || index == restart) {
                in_strip = 0;
                continue;
            }
            const std::uint32_t v = checked_index(index, vertex_count, name, "triangle strip", first + f);
            if (in_strip >= 2 && window[0] != window[1] && window[1] != v && window[0] != v) {
                if (in_strip % 2 == 0) push_triangle(mesh, window[0], window[1], v);
                else push_triangle(mesh, window[1], window[0], v);
            }
            window[0] = window[1];
            window[1] = v;
            ++in_strip;
        }
    });
}

}  // namespace

FaceSource face_source(const PlyFile& ply) {
    // The first of these with records, else the first present.
    FaceSource found;
    for (const auto& [kind, element] :
         {std::pair{FaceSource::Kind::polygons, "face"}, std::pair{FaceSource::Kind::triangle_strips, "tristrips"},
          std::pair{FaceSource::Kind::range_grid, "range_grid"}}) {
        const std::int64_t index = ply.find(element);
        if (index < 0) continue;
        if (ply.elements[static_cast<std::size_t>(index)].count > 0) return {kind, index};
        if (found.element < 0) found = {kind, index};
    }
    return found;
}

const char* face_source_name(FaceSource::Kind kind) {
    switch (kind) {
    case FaceSource::Kind::polygons: return "face";
    case FaceSource::Kind::triangle_strips: return "tristrips";
    case FaceSource::Kind::range_grid: return "range_grid";
    case FaceSource::Kind::none: break;
    }
    return "none";
}

void append_faces(const PlyElement& faces, const std::string& name, std::uint64_t first, std::uint64_t vertex_count,
                  Mesh& mesh) {
    if (mesh.face_offsets.empty()) mesh.face_offsets.push_back(0);
    if (faces.name == "tristrips") return append_strips(faces, name, first, vertex_count, mesh);
    const std::size_t list = index_list(faces, name);
    const PlyType type = faces.properties[list].type;
    const std::size_t item_size = ply_type_size(type);
    mesh.face_offsets.reserve(mesh.face_offsets.size() + faces.count);
    // 32-bit indices (nearly every file) are read without a type switch per corner.
    const bool wide = type == PlyType::int32 || type == PlyType::uint32;
    // Sized for triangles up front, grown only for larger polygons, trimmed at the end.
    std::size_t at = mesh.face_indices.size();
    resize_populated(mesh.face_indices, at + 3 * faces.count);
    for_each_index_list(faces, list, [&](std::uint64_t f, const std::uint8_t* items, std::int64_t corners) {
        if (corners < 3)
            throw InputError(name + ": face " + std::to_string(first + f) + " has " + std::to_string(corners) +
                             " corners (at least 3 needed)");
        const auto count = static_cast<std::size_t>(corners);
        if (at + count > mesh.face_indices.size())
            mesh.face_indices.resize(std::max(2 * mesh.face_indices.size(), at + count));
        std::uint32_t* out = mesh.face_indices.data() + at;
        if (wide) std::memcpy(out, items, count * sizeof(std::uint32_t));
        for (std::size_t c = 0; c < count; ++c)
            if (!wide || out[c] >= vertex_count)
                out[c] =
                    checked_index(load_integer(items + c * item_size, type), vertex_count, name, "face", first + f);
        at += count;
        mesh.face_offsets.push_back(at);
    });
    mesh.face_indices.resize(at);
}

namespace {

// "obj_info num_cols 640": the value of a range grid's size, or 0 when absent.
std::uint64_t grid_size(const PlyFile& ply, const std::string& key, const std::string& name) {
    for (const auto& line : ply.header_lines) {
        std::istringstream words(line.text);
        std::string keyword, field, value;
        words >> keyword >> field >> value;
        if (keyword != "obj_info" || field != key) continue;
        char* end = nullptr;
        const unsigned long long number = std::strtoull(value.c_str(), &end, 10);
        if (value.empty() || *end != '\0' || number == 0 || number >= (1ull << 32))
            throw InputError(name + ": obj_info " + key + " '" + value + "' is not a grid size");
        return number;
    }
    return 0;
}

double distance(const std::vector<double>& p, std::size_t a, std::size_t b) {
    const double dx = p[3 * a] - p[3 * b], dy = p[3 * a + 1] - p[3 * b + 1], dz = p[3 * a + 2] - p[3 * b + 2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

void append_range_grid(const PlyFile& ply, const PlyElement& grid, const std::string& name, Mesh& mesh) {
    const std::uint64_t columns = grid_size(ply, "num_cols", name), rows = grid_size(ply, "num_rows", name);
    if (columns == 0 || rows == 0) throw InputError(name + ": range_grid without 'obj_info num_cols' and 'num_rows'");
    std::uint64_t cells = 0;
    if (__builtin_mul_overflow(columns, rows, &cells) || cells != grid.count)
        throw InputError(name + ": range_grid has " + std::to_string(grid.count) +
                         " cells, not num_cols x num_rows = " + std::to_string(columns) + " x " + std::to_string(rows));
    const std::uint64_t n = mesh.vertex_count();
    constexpr std::uint32_t empty = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> cell(grid.count, empty);
    const std::size_t list = index_list(grid, name);
    const PlyType type = grid.properties[list].type;
    for_each_index_list(grid, list, [&](std::uint64_t c, const std::uint8_t* items, std::int64_t count) {
        if (count > 1)
            throw InputError(name + ": range_grid cell " + std::to_string(c) + " lists " + std::to_string(count) +
                             " vertices (0 or 1 expected)");
        if (count == 1) cell[c] = checked_index(load_integer(items, type), n, name, "range_grid cell", c);
    });
    // Edges longer than range_grid_edge_factor x the median grid edge span depth jumps
    // (silhouettes, occlusions), not surface: no triangle across them.
    std::vector<double> edges;
    for (std::uint64_t r = 0; r < rows; ++r)
        for (std::uint64_t c = 0; c < columns; ++c) {
            const std::uint32_t v = cell[r * columns + c];
            if (v == empty) continue;
            if (c + 1 < columns && cell[r * columns + c + 1] != empty)
                edges.push_back(distance(mesh.positions, v, cell[r * columns + c + 1]));
            if (r + 1 < rows && cell[(r + 1) * columns + c] != empty)
                edges.push_back(distance(mesh.positions, v, cell[(r + 1) * columns + c]));
        }
    if (edges.empty()) return;
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    // Duplicate samples can make the median 0; then only depth jumps of the largest edges are
    // unknowable, and nothing is dropped.
    const double median = edges[edges.size() / 2];
    const double longest = median > 0 ? range_grid_edge_factor * median : std::numeric_limits<double>::infinity();
    const std::size_t first_face = mesh.face_offsets.size() - 1;
    auto add = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        const auto& p = mesh.positions;
        if (distance(p, a, b) <= longest && distance(p, b, c) <= longest && distance(p, c, a) <= longest)
            push_triangle(mesh, a, b, c);
    };
    for (std::uint64_t r = 0; r + 1 < rows; ++r)
        for (std::uint64_t c = 0; c + 1 < columns; ++c) {
            // The square's corners in cyclic order.
            const std::uint32_t corner[4] = {cell[r * columns + c], cell[(r + 1) * columns + c],
                                             cell[(r + 1) * columns + c + 1], cell[r * columns + c + 1]};
            const int present =
                (corner[0] != empty) + (corner[1] != empty) + (corner[2] != empty) + (corner[3] != empty);
            if (present == 4) {
                // Split along the shorter diagonal.
                if (distance(mesh.positions, corner[0], corner[2]) <= distance(mesh.positions, corner[1], corner[3])) {
                    add(corner[0], corner[1], corner[2]);
                    add(corner[0], corner[2], corner[3]);
                } else {
                    add(corner[0], corner[1], corner[3]);
                    add(corner[1], corner[2], corner[3]);
                }
            } else if (present == 3) {
                std::uint32_t three[3];
                int k = 0;
                for (std::uint32_t v : corner)
                    if (v != empty) three[k++] = v;
                add(three[0], three[1], three[2]);
            }
        }
    // Orient the faces towards the scanner, at the origin of the grid's coordinates.
    double facing = 0;
    for (std::size_t f = first_face; f + 1 < mesh.face_offsets.size(); ++f) {
        const double* corners[3];
        for (int k = 0; k < 3; ++k)
            corners[k] = &mesh.positions[3 * std::size_t{mesh.face_indices[mesh.face_offsets[f] + k]}];
        double normal[3] = {0, 0, 0};
        add_face_normal(corners, 3, normal);
        for (int k = 0; k < 3; ++k) facing -= normal[k] * corners[0][k];
    }
    if (facing < 0)
        for (std::size_t f = first_face; f + 1 < mesh.face_offsets.size(); ++f)
            std::swap(mesh.face_indices[mesh.face_offsets[f] + 1], mesh.face_indices[mesh.face_offsets[f] + 2]);
}

Mesh extract_mesh(const PlyFile& ply, const std::string& name) {
    Mesh mesh;
    const PlyElement& vertices = vertex_element(ply, name);
    const std::uint64_t n = vertices.count;
    if (n >= std::numeric_limits<std::uint32_t>::max())
        throw InputError(name + ": " + std::to_string(n) + " vertices do not fit one in-core mesh (limit 2^32 - 1)");
    append_positions(vertices, name, 0, mesh.positions);
    mesh.face_offsets.push_back(0);
    const FaceSource faces = face_source(ply);
    if (faces.kind == FaceSource::Kind::range_grid)
        append_range_grid(ply, ply.elements[static_cast<std::size_t>(faces.element)], name, mesh);
    else if (faces.element >= 0) append_faces(ply.elements[static_cast<std::size_t>(faces.element)], name, 0, n, mesh);
    return mesh;
}

bool has_normals(const PlyElement& vertices) {
    return vertices.find("nx") >= 0 && vertices.find("ny") >= 0 && vertices.find("nz") >= 0;
}

void store_chunk_positions(PlyElement& vertices, const double* positions, const double* normals) {
    const std::int64_t xyz[3] = {vertices.find("x"), vertices.find("y"), vertices.find("z")};
    const std::int64_t normal[3] = {vertices.find("nx"), vertices.find("ny"), vertices.find("nz")};
    for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
        for (int c = 0; c < 3; ++c) {
            store_value(vertices.data.data() + scalar_offset(vertices, xyz[c], start), vertices.properties[xyz[c]].type,
                        positions[3 * v + c]);
            // A zero normal (a vertex in no face, or only in degenerate ones) keeps the input's.
            if (normals && (normals[3 * v] != 0 || normals[3 * v + 1] != 0 || normals[3 * v + 2] != 0))
                store_value(vertices.data.data() + scalar_offset(vertices, normal[c], start),
                            vertices.properties[normal[c]].type, normals[3 * v + c]);
        }
    });
}

void store_positions(PlyFile& ply, const Mesh& mesh, const std::vector<double>& positions) {
    const auto index = ply.find("vertex");
    if (index < 0) throw InputError("store_positions: no vertex element");
    PlyElement& vertices = ply.elements[static_cast<std::size_t>(index)];
    if (positions.size() != 3 * vertices.count) throw InputError("store_positions: position count does not match");
    std::vector<double> normals;
    if (has_normals(vertices)) normals = vertex_normals(mesh, positions);
    store_chunk_positions(vertices, positions.data(), normals.empty() ? nullptr : normals.data());
}

std::vector<double> element_property(const PlyElement& vertices, const std::string& property_name,
                                     const std::string& name) {
    const std::int64_t k = vertices.find(property_name);
    if (k < 0) throw InputError(name + ": vertex element has no property '" + property_name + "'");
    if (vertices.properties[k].is_list) throw InputError(name + ": vertex property '" + property_name + "' is a list");
    std::vector<double> values(vertices.count);
    for_each_record(vertices, [&](std::uint64_t v, std::uint64_t start) {
        values[v] = load_value(vertices.data.data() + scalar_offset(vertices, k, start), vertices.properties[k].type);
    });
    return values;
}

std::vector<double> vertex_property(const PlyFile& ply, const std::string& property_name, const std::string& name) {
    return element_property(vertex_element(ply, name), property_name, name);
}

void set_vertex_property(PlyFile& ply, const std::string& property_name, const std::vector<double>& values,
                         const std::string& name) {
    const auto index = ply.find("vertex");
    if (index < 0) throw InputError(name + ": no 'vertex' element");
    PlyElement& vertices = ply.elements[static_cast<std::size_t>(index)];
    if (values.size() != vertices.count) throw InputError(name + ": one value per vertex is needed");
    if (vertices.has_lists())
        throw InputError(name + ": the vertex element has lists; cannot add '" + property_name + "'");
    if (vertices.find(property_name) >= 0)
        throw InputError(name + ": the vertices already have a property '" + property_name + "'");
    const std::size_t old_size = vertices.record_size(), new_size = old_size + sizeof(float);
    std::vector<std::uint8_t> data(new_size * values.size());
    for (std::size_t v = 0; v < values.size(); ++v) {
        std::memcpy(&data[v * new_size], &vertices.data[v * old_size], old_size);
        const auto value = static_cast<float>(values[v]);
        std::memcpy(&data[v * new_size + old_size], &value, sizeof value);
    }
    vertices.data = std::move(data);
    vertices.properties.push_back({property_name, PlyType::float32, false, PlyType::uint8, "", ""});
}

}  // namespace gls
