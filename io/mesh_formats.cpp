// OBJ, OFF and STL (see mesh_formats.h). Formats: Wavefront Technologies, "Object Files
// (.obj)", Advanced Visualizer manual appendix B1; Geomview's OFF file format; 3D Systems,
// "StereoLithography Interface Specification" (1988).
#include "mesh_formats.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "../core/error.h"
#include "../core/geometry.h"
#include "files.h"
#include "ply.h"

namespace gls {
namespace {

std::string read_whole(const std::string& path, const std::string& name) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(name + ": cannot open: " + std::strerror(errno));
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw IoError(name + ": read error");
    return text.str();
}

std::vector<std::string> split_lines(const std::string& text) {
    std::vector<std::string> lines;
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        lines.push_back(text.substr(start, end - start));
        start = end + 1;
    }
    return lines;
}

// Whitespace-separated tokens of a line, with where each starts.
struct Tokens {
    std::vector<std::string> words;
    std::vector<std::size_t> starts;
    std::vector<std::size_t> ends;
};
Tokens tokens_of(const std::string& line) {
    Tokens t;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        if (i >= line.size()) break;
        const std::size_t start = i;
        while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        t.words.push_back(line.substr(start, i - start));
        t.starts.push_back(start);
        t.ends.push_back(i);
    }
    return t;
}

std::string where(const std::string& name, std::uint64_t line) { return name + ": line " + std::to_string(line + 1); }

double number(const std::string& word, const std::string& at) {
    double value = 0;
    const char* end = word.data() + word.size();
    const auto [stop, error] = std::from_chars(word.data(), end, value);
    if (error != std::errc() || stop != end || !std::isfinite(value))
        throw InputError(at + ": '" + word + "' is not a finite number");
    return value;
}

std::int64_t integer(const std::string& word, const std::string& at) {
    std::int64_t value = 0;
    const char* end = word.data() + word.size();
    const auto [stop, error] = std::from_chars(word.data(), end, value);
    if (error != std::errc() || stop != end) throw InputError(at + ": '" + word + "' is not an integer");
    return value;
}

std::string shortest(double value) {
    char buffer[32];
    const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, value);
    return error == std::errc() ? std::string(buffer, end) : std::to_string(value);
}

void add_face(Mesh& mesh, const std::vector<std::uint32_t>& corners) {
    mesh.face_indices.insert(mesh.face_indices.end(), corners.begin(), corners.end());
    mesh.face_offsets.push_back(mesh.face_indices.size());
}

// Writes `text` to `out` once it holds a megabyte, or at the end: text formats are built in
// pieces of bounded size.
void flush_text(OutputFile& out, std::string& text, bool end = false) {
    if (!end && text.size() < (1u << 20)) return;
    out.write(text.data(), text.size());
    text.clear();
}

// --- OBJ ---------------------------------------------------------------------------------

// A 1-based or negative (relative to `defined`) OBJ index as 0-based, or -1 if out of range.
std::int64_t obj_index(std::int64_t index, std::uint64_t defined) {
    if (index > 0) return index - 1;
    if (index < 0 && static_cast<std::uint64_t>(-index) <= defined) return static_cast<std::int64_t>(defined) + index;
    return -1;
}

void read_obj(const std::string& text, const std::string& name, MeshDocument& document) {
    document.lines = split_lines(text);
    Mesh& mesh = document.mesh;
    mesh.face_offsets.push_back(0);
    std::vector<std::uint32_t> corners;
    std::vector<std::uint64_t> face_line;  // forward references are checked at the end
    for (std::uint64_t l = 0; l < document.lines.size(); ++l) {
        const Tokens t = tokens_of(document.lines[l]);
        if (t.words.empty()) continue;
        const std::string& key = t.words[0];
        if (key == "v") {
            if (t.words.size() < 4) throw InputError(where(name, l) + ": a vertex needs x y z");
            for (int c = 1; c <= 3; ++c) mesh.positions.push_back(number(t.words[c], where(name, l)));
            document.vertex_line.push_back(l);
        } else if (key == "vn") {
            document.normal_line.push_back(l);
            document.normal_vertex.push_back(-2);
        } else if (key == "f" || key == "fo") {
            if (t.words.size() < 4) throw InputError(where(name, l) + ": a face needs at least 3 corners");
            corners.clear();
            for (std::size_t c = 1; c < t.words.size(); ++c) {
                const std::string& corner = t.words[c];
                const std::size_t slash = corner.find('/');
                const std::int64_t v =
                    obj_index(integer(corner.substr(0, slash), where(name, l)), document.vertex_line.size());
                if (v < 0)
                    throw InputError(where(name, l) + ": vertex index " + corner.substr(0, slash) +
                                     " is out of range (" + std::to_string(document.vertex_line.size()) +
                                     " vertices so far)");
                if (static_cast<std::uint64_t>(v) > UINT32_MAX) throw InputError(where(name, l) + ": index too large");
                corners.push_back(static_cast<std::uint32_t>(v));
                const std::size_t second = slash == std::string::npos ? slash : corner.find('/', slash + 1);
                if (second != std::string::npos && second + 1 < corner.size()) {
                    const std::int64_t n =
                        obj_index(integer(corner.substr(second + 1), where(name, l)), document.normal_line.size());
                    if (n < 0 || static_cast<std::uint64_t>(n) >= document.normal_line.size())
                        throw InputError(where(name, l) + ": normal index " + corner.substr(second + 1) +
                                         " is out of range");
                    std::int64_t& owner = document.normal_vertex[static_cast<std::size_t>(n)];
                    owner = owner == -2 || owner == v ? v : -1;
                }
            }
            add_face(mesh, corners);
            face_line.push_back(l);
        }
    }
    const std::uint64_t n = mesh.vertex_count();
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            if (mesh.face_indices[c] >= n)
                throw InputError(where(name, face_line[f]) + ": vertex index " +
                                 std::to_string(mesh.face_indices[c] + 1) + " is out of range (" + std::to_string(n) +
                                 " vertices)");
}

// The line with its three numbers from token `first` on replaced by `values`, the rest kept.
std::string replace_numbers(const std::string& line, std::size_t first, const double* values) {
    const Tokens t = tokens_of(line);
    std::string out = line.substr(0, first > 0 ? t.ends[first - 1] : t.starts[0]);
    for (int c = 0; c < 3; ++c) out += (c > 0 || first > 0 ? " " : "") + shortest(values[c]);
    return out + line.substr(t.ends[first + 2]);
}

// --- OFF ---------------------------------------------------------------------------------

void read_off(const std::string& text, const std::string& name, MeshDocument& document) {
    document.lines = split_lines(text);
    Mesh& mesh = document.mesh;
    mesh.face_offsets.push_back(0);
    std::uint64_t l = 0;
    auto next_tokens = [&](const char* what) {
        for (; l < document.lines.size(); ++l) {
            std::string line = document.lines[l];
            const std::size_t hash = line.find('#');
            if (hash != std::string::npos) line.resize(hash);
            Tokens t = tokens_of(line);
            if (!t.words.empty()) return t;
        }
        throw InputError(name + ": ends before " + what);
    };
    Tokens t = next_tokens("its header");
    const std::string& key = t.words[0];
    if (key.size() < 3 || key.compare(key.size() - 3, 3, "OFF") != 0)
        throw InputError(where(name, l) + ": not an OFF file (it starts with '" + key + "')");
    const std::string prefix = key.substr(0, key.size() - 3);
    if (prefix != "" && prefix != "C" && prefix != "N" && prefix != "CN" && prefix != "NC")
        throw InputError(where(name, l) + ": '" + key + "' is not supported (OFF, COFF, NOFF, CNOFF are)");
    document.off_normals = prefix.find('N') != std::string::npos;
    std::vector<std::string> counts(t.words.begin() + 1, t.words.end());
    ++l;
    if (counts.empty()) {
        counts = next_tokens("its counts").words;
        ++l;
    }
    if (counts.size() < 2) throw InputError(where(name, l - 1) + ": expected the vertex and face counts");
    const std::int64_t vertices = integer(counts[0], where(name, l - 1)),
                       faces = integer(counts[1], where(name, l - 1));
    if (vertices < 0 || faces < 0 || vertices > UINT32_MAX)
        throw InputError(where(name, l - 1) + ": counts out of range");
    const std::size_t needed = document.off_normals ? 6 : 3;
    for (std::int64_t v = 0; v < vertices; ++v, ++l) {
        t = next_tokens("all its vertices are listed");
        if (t.words.size() < needed)
            throw InputError(where(name, l) + ": a vertex needs " +
                             (document.off_normals ? "x y z nx ny nz" : "x y z"));
        for (int c = 0; c < 3; ++c) mesh.positions.push_back(number(t.words[c], where(name, l)));
        document.vertex_line.push_back(l);
    }
    std::vector<std::uint32_t> corners;
    for (std::int64_t f = 0; f < faces; ++f, ++l) {
        t = next_tokens("all its faces are listed");
        const std::int64_t k = integer(t.words[0], where(name, l));
        if (k < 3 || static_cast<std::size_t>(k) + 1 > t.words.size())
            throw InputError(where(name, l) + ": a face needs a corner count of at least 3 and that many indices");
        corners.clear();
        for (std::int64_t c = 1; c <= k; ++c) {
            const std::int64_t index = integer(t.words[static_cast<std::size_t>(c)], where(name, l));
            if (index < 0 || index >= vertices)
                throw InputError(where(name, l) + ": vertex index " + std::to_string(index) + " is out of range (" +
                                 std::to_string(vertices) + " vertices)");
            corners.push_back(static_cast<std::uint32_t>(index));
        }
        add_face(mesh, corners);
    }
}

// --- STL ---------------------------------------------------------------------------------

struct PositionKey {
    double x, y, z;
    bool operator==(const PositionKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct PositionHash {
    std::size_t operator()(const PositionKey& k) const {
        std::uint64_t bits[3];
        std::memcpy(&bits[0], &k.x, 8);
        std::memcpy(&bits[1], &k.y, 8);
        std::memcpy(&bits[2], &k.z, 8);
        std::uint64_t h = 1469598103934665603ull;
        for (std::uint64_t b : bits) h = (h ^ b) * 1099511628211ull;
        return static_cast<std::size_t>(h ^ (h >> 29));
    }
};

// Adds one facet's corners, merging corners at exactly the same position.
class Welder {
public:
    explicit Welder(Mesh& mesh) : mesh_(mesh) { mesh_.face_offsets.assign(1, 0); }
    void facet(const double corners[9]) {
        std::vector<std::uint32_t> indices(3);
        for (std::size_t c = 0; c < 3; ++c) {
            // -0 and 0 are one position.
            const PositionKey key{corners[3 * c] + 0.0, corners[3 * c + 1] + 0.0, corners[3 * c + 2] + 0.0};
            const auto [it, added] = index_.try_emplace(key, static_cast<std::uint32_t>(mesh_.vertex_count()));
            if (added) mesh_.positions.insert(mesh_.positions.end(), {key.x, key.y, key.z});
            else ++welded_;
            indices[c] = it->second;
        }
        add_face(mesh_, indices);
    }
    std::uint64_t welded() const { return welded_; }

private:
    Mesh& mesh_;
    std::unordered_map<PositionKey, std::uint32_t, PositionHash> index_;
    std::uint64_t welded_ = 0;
};

void read_stl(const std::string& bytes, const std::string& name, MeshDocument& document) {
    Welder welder(document.mesh);
    std::uint32_t facets = 0;
    if (bytes.size() >= 84) std::memcpy(&facets, bytes.data() + 80, 4);
    const bool binary = bytes.size() >= 84 && bytes.size() == 84 + 50 * std::uint64_t{facets};
    const std::size_t first = bytes.find_first_not_of(" \t\r\n");
    if (!binary && (first == std::string::npos || bytes.compare(first, 5, "solid") != 0)) {
        if (bytes.size() >= 84)
            throw InputError(name + ": not an STL file: " + std::to_string(bytes.size()) +
                             " bytes is not 84 + 50 per facet for the " + std::to_string(facets) +
                             " facets its binary header counts, nor does it start with \"solid\"");
        throw InputError(name + ": not an STL file (too short for binary, no \"solid\")");
    }
    document.stl_binary = binary;
    if (binary) {
        document.stl_header = bytes.substr(0, 80);
        document.stl_attributes.resize(facets);
        for (std::uint32_t f = 0; f < facets; ++f) {
            const char* record = bytes.data() + 84 + 50 * std::size_t{f};
            float values[12];
            std::memcpy(values, record, 48);
            double corners[9];
            for (int k = 0; k < 9; ++k) {
                corners[k] = values[3 + k];
                if (!std::isfinite(corners[k]))
                    throw InputError(name + ": facet " + std::to_string(f) + ": a corner is not a finite number");
            }
            std::memcpy(&document.stl_attributes[f], record + 48, 2);
            welder.facet(corners);
        }
    } else {
        const std::vector<std::string> lines = split_lines(bytes);
        double corners[9];
        int corner = 0;
        bool named = false;
        for (std::uint64_t l = 0; l < lines.size(); ++l) {
            const Tokens t = tokens_of(lines[l]);
            if (t.words.empty()) continue;
            const std::string& key = t.words[0];
            if (key == "solid" && !named) {
                document.stl_header =
                    t.words.size() > 1 ? lines[l].substr(t.starts[1], t.ends.back() - t.starts[1]) : "";
                named = true;
            } else if (key == "facet") {
                corner = 0;
            } else if (key == "vertex") {
                if (t.words.size() != 4 || corner >= 3)
                    throw InputError(where(name, l) + ": a facet has three \"vertex x y z\" lines");
                for (int c = 0; c < 3; ++c) corners[3 * corner + c] = number(t.words[1 + c], where(name, l));
                ++corner;
            } else if (key == "endfacet") {
                if (corner != 3) throw InputError(where(name, l) + ": a facet has three \"vertex x y z\" lines");
                welder.facet(corners);
                corner = 0;
            }
        }
    }
    if (document.mesh.face_count() == 0)
        throw InputError(name + ": no facets" +
                         (bytes.find('\0') != std::string::npos
                              ? std::string(": it looks like a binary STL whose size does not match its facet count "
                                            "(truncated?)")
                              : std::string()));
    document.welded_corners = welder.welded();
}

void facet_normal(const double* a, const double* b, const double* c, float out[3]) {
    const double* corners[3] = {a, b, c};
    double normal[3] = {0, 0, 0};
    add_face_normal(corners, 3, normal);
    normalize_normals(normal, 1);
    for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(normal[k]);
}

void write_stl(const Mesh& mesh, const std::vector<double>& positions, bool binary, const std::string& header,
               const std::vector<std::uint16_t>& attributes, OutputFile& out) {
    // Polygons are fanned from their first corner.
    std::uint64_t facets = 0;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) facets += mesh.face_offsets[f + 1] - mesh.face_offsets[f] - 2;
    if (binary && facets > UINT32_MAX) throw InputError("too many facets for a binary STL");
    std::string text;
    if (binary) {
        std::string head = header;
        head.resize(80, ' ');
        const auto count = static_cast<std::uint32_t>(facets);
        text = head;
        text.append(reinterpret_cast<const char*>(&count), 4);
    } else {
        text = "solid " + header + "\n";
    }
    std::uint64_t facet = 0;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        for (std::uint64_t c = begin + 1; c + 1 < end; ++c, ++facet) {
            const double* p[3] = {&positions[3 * std::size_t{mesh.face_indices[begin]}],
                                  &positions[3 * std::size_t{mesh.face_indices[c]}],
                                  &positions[3 * std::size_t{mesh.face_indices[c + 1]}]};
            float normal[3];
            facet_normal(p[0], p[1], p[2], normal);
            if (binary) {
                float values[12] = {normal[0], normal[1], normal[2]};
                for (int k = 0; k < 3; ++k)
                    for (int d = 0; d < 3; ++d) values[3 + 3 * k + d] = static_cast<float>(p[k][d]);
                const std::uint16_t attribute = facet < attributes.size() ? attributes[facet] : 0;
                text.append(reinterpret_cast<const char*>(values), 48);
                text.append(reinterpret_cast<const char*>(&attribute), 2);
            } else {
                text += "  facet normal " + shortest(normal[0]) + " " + shortest(normal[1]) + " " +
                        shortest(normal[2]) + "\n    outer loop\n";
                for (const double* q : p)
                    text += "      vertex " + shortest(q[0]) + " " + shortest(q[1]) + " " + shortest(q[2]) + "\n";
                text += "    endloop\n  endfacet\n";
            }
            flush_text(out, text);
        }
    }
    if (!binary) text += "endsolid " + header + "\n";
    flush_text(out, text, true);
}

}  // namespace

MeshFormat mesh_format_of(const std::string& path) {
    const std::size_t dot = path.rfind('.');
    if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return MeshFormat::ply;
    std::string extension = path.substr(dot + 1);
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (extension == "obj") return MeshFormat::obj;
    if (extension == "off") return MeshFormat::off;
    if (extension == "stl") return MeshFormat::stl;
    return MeshFormat::ply;
}

const char* mesh_format_name(MeshFormat format) {
    switch (format) {
    case MeshFormat::ply: return "PLY";
    case MeshFormat::obj: return "OBJ";
    case MeshFormat::off: return "OFF";
    case MeshFormat::stl: return "STL";
    }
    return "?";
}

PlyFile ply_of_mesh(const Mesh& mesh, const std::vector<double>& positions) {
    PlyFile ply;
    PlyElement vertex;
    vertex.name = "vertex";
    vertex.count = mesh.vertex_count();
    for (const char* axis : {"x", "y", "z"})
        vertex.properties.push_back({axis, PlyType::float64, false, PlyType::uint8, "", ""});
    vertex.data.resize(positions.size() * sizeof(double));
    std::memcpy(vertex.data.data(), positions.data(), vertex.data.size());
    PlyElement face;
    face.name = "face";
    face.count = mesh.face_count();
    face.properties.push_back({"vertex_indices", PlyType::int32, true, PlyType::uint32, "", ""});
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const auto corners = static_cast<std::uint32_t>(mesh.face_offsets[f + 1] - mesh.face_offsets[f]);
        const auto* bytes = reinterpret_cast<const std::uint8_t*>(&corners);
        face.data.insert(face.data.end(), bytes, bytes + 4);
        bytes = reinterpret_cast<const std::uint8_t*>(&mesh.face_indices[mesh.face_offsets[f]]);
        face.data.insert(face.data.end(), bytes, bytes + 4 * std::size_t{corners});
    }
    ply.elements.push_back(std::move(vertex));
    ply.elements.push_back(std::move(face));
    return ply;
}

Mesh read_mesh_file(const std::string& path) {
    const std::string name = path == "-" ? "<stdin>" : path;
    if (mesh_format_of(path) == MeshFormat::ply) return extract_mesh(read_ply(path), name);
    return read_mesh_document(path, name).mesh;
}

MeshDocument read_mesh_document(const std::string& path, const std::string& name) {
    MeshDocument document;
    document.format = mesh_format_of(path);
    const std::string bytes = read_whole(path, name);
    switch (document.format) {
    case MeshFormat::obj: read_obj(bytes, name, document); break;
    case MeshFormat::off: read_off(bytes, name, document); break;
    case MeshFormat::stl: read_stl(bytes, name, document); break;
    case MeshFormat::ply: throw InputError(name + ": a PLY file is read by read_ply");
    }
    return document;
}

std::uint64_t write_mesh_document(const MeshDocument& document, const std::vector<double>& positions,
                                  const std::string& path) {
    OutputFile out(path);
    std::uint64_t kept = 0;
    if (document.format == MeshFormat::stl) {
        write_stl(document.mesh, positions, document.stl_binary, document.stl_header, document.stl_attributes, out);
    } else {
        const std::vector<double> normals =
            document.format == MeshFormat::off && !document.off_normals && document.normal_line.empty()
                ? std::vector<double>()
                : vertex_normals(document.mesh, positions);
        std::vector<std::string> lines = document.lines;
        for (std::uint64_t v = 0; v < document.vertex_line.size(); ++v) {
            std::string& line = lines[document.vertex_line[v]];
            const bool obj = document.format == MeshFormat::obj;
            line = replace_numbers(line, obj ? 1 : 0, &positions[3 * v]);
            // NOFF: the three numbers after x y z are the normal.
            if (document.off_normals) line = replace_numbers(line, 3, &normals[3 * v]);
        }
        for (std::uint64_t n = 0; n < document.normal_line.size(); ++n) {
            const std::int64_t v = document.normal_vertex[n];
            if (v < 0) {
                kept += v == -1;
                continue;
            }
            std::string& line = lines[document.normal_line[n]];
            line = replace_numbers(line, 1, &normals[3 * static_cast<std::size_t>(v)]);
        }
        std::string text;
        for (const std::string& line : lines) {
            text += line;
            text += '\n';
            flush_text(out, text);
        }
        flush_text(out, text, true);
    }
    out.commit();
    return kept;
}

void write_mesh(const Mesh& mesh, const std::vector<double>& positions, MeshFormat format, const std::string& path) {
    OutputFile out(path);
    if (format == MeshFormat::stl) {
        write_stl(mesh, positions, true, "gls", {}, out);
        out.commit();
        return;
    }
    if (format == MeshFormat::ply) throw InputError("write_mesh: PLY is written by write_ply");
    std::string text = format == MeshFormat::off ? "OFF\n" + std::to_string(mesh.vertex_count()) + " " +
                                                       std::to_string(mesh.face_count()) + " 0\n"
                                                 : std::string();
    const char* vertex = format == MeshFormat::obj ? "v " : "";
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
        text += vertex + shortest(positions[3 * v]) + " " + shortest(positions[3 * v + 1]) + " " +
                shortest(positions[3 * v + 2]) + "\n";
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        text += format == MeshFormat::obj ? "f" : std::to_string(end - begin);
        for (std::uint64_t c = begin; c < end; ++c)
            text += " " + std::to_string(std::uint64_t{mesh.face_indices[c]} + (format == MeshFormat::obj ? 1 : 0));
        text += "\n";
        flush_text(out, text);
    }
    flush_text(out, text, true);
    out.commit();
}

}  // namespace gls
