// PLY reader and writer: round trips, extra properties, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <unistd.h>

#include "bad_inputs.h"
#include "face_elements.h"
#include "io/ply.h"

namespace {

using gls::PlyElement;
using gls::PlyFile;
using gls::PlyFormat;
using gls::PlyProperty;
using gls::PlyType;

template <typename T>
void put(std::vector<std::uint8_t>& data, T value) {
    std::uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    data.insert(data.end(), bytes, bytes + sizeof(T));
}

PlyProperty scalar(const std::string& name, PlyType type, const std::string& spelling = "") {
    PlyProperty p;
    p.name = name;
    p.type = type;
    p.type_spelling = spelling;
    return p;
}

PlyProperty list(const std::string& name, PlyType count, PlyType item) {
    PlyProperty p;
    p.name = name;
    p.is_list = true;
    p.count_type = count;
    p.type = item;
    return p;
}

// Every scalar type, old and sized spellings, three list types, an extra element, comments.
PlyFile every_type_file() {
    PlyFile ply;
    ply.header_lines.push_back({0, "comment made by the gls tests"});
    ply.header_lines.push_back({0, "obj_info scanner: none"});
    PlyElement vertex;
    vertex.name = "vertex";
    vertex.count = 4;
    vertex.properties = {scalar("x", PlyType::float32),
                         scalar("y", PlyType::float32, "float32"),
                         scalar("z", PlyType::float64),
                         scalar("red", PlyType::uint8, "uchar"),
                         scalar("c", PlyType::int8),
                         scalar("s", PlyType::int16, "int16"),
                         scalar("us", PlyType::uint16),
                         scalar("i", PlyType::int32),
                         scalar("u", PlyType::uint32, "uint32"),
                         scalar("confidence", PlyType::float32)};
    const float xs[] = {0.0f, 1.0f, 0.1f, -0.0f};
    const float ys[] = {0.0f, 0.0f, 1.5e-40f, std::numeric_limits<float>::max()};
    const double zs[] = {0.0, 1e-300, 0.30000000000000004, -2.5};
    for (int v = 0; v < 4; ++v) {
        put(vertex.data, xs[v]);
        put(vertex.data, ys[v]);
        put(vertex.data, zs[v]);
        put(vertex.data, static_cast<std::uint8_t>(255 - v));
        put(vertex.data, static_cast<std::int8_t>(-128 + v));
        put(vertex.data, static_cast<std::int16_t>(-32768 + v));
        put(vertex.data, static_cast<std::uint16_t>(65535 - v));
        put(vertex.data, static_cast<std::int32_t>(-2147483647 - 1 + v));
        put(vertex.data, static_cast<std::uint32_t>(4294967295u - v));
        put(vertex.data, 0.25f * static_cast<float>(v));
    }
    PlyElement face;
    face.name = "face";
    face.count = 2;
    face.properties = {list("vertex_indices", PlyType::uint8, PlyType::int32), scalar("flags", PlyType::uint16),
                       list("texcoord", PlyType::uint16, PlyType::float32)};
    put(face.data, static_cast<std::uint8_t>(3));
    for (std::int32_t i : {0, 1, 2}) put(face.data, i);
    put(face.data, static_cast<std::uint16_t>(7));
    put(face.data, static_cast<std::uint16_t>(2));
    put(face.data, 0.5f);
    put(face.data, 0.75f);
    put(face.data, static_cast<std::uint8_t>(4));
    for (std::int32_t i : {0, 2, 3, 1}) put(face.data, i);
    put(face.data, static_cast<std::uint16_t>(9));
    put(face.data, static_cast<std::uint16_t>(0));
    PlyElement edge;
    edge.name = "edge";
    edge.count = 1;
    edge.properties = {scalar("vertex1", PlyType::int32), scalar("vertex2", PlyType::uint32)};
    put(edge.data, std::int32_t{0});
    put(edge.data, std::uint32_t{3});
    ply.header_lines.push_back({2, "comment before the edge element"});
    ply.elements = {vertex, face, edge};
    return ply;
}

const PlyFormat formats[] = {PlyFormat::ascii, PlyFormat::binary_little_endian, PlyFormat::binary_big_endian};

TEST(Ply, RoundTripIsBitExactInEveryFormat) {
    const PlyFile original = every_type_file();
    for (PlyFormat format : formats) {
        const auto bytes = gls::serialize_ply(original, format);
        const PlyFile parsed = gls::parse_ply(bytes.data(), bytes.size(), "memory");
        EXPECT_EQ(parsed.format, format);
        ASSERT_EQ(parsed.elements.size(), 3u);
        for (std::size_t e = 0; e < 3; ++e) {
            EXPECT_EQ(parsed.elements[e].data, original.elements[e].data) << "element " << e;
            EXPECT_EQ(parsed.elements[e].count, original.elements[e].count);
        }
        EXPECT_EQ(gls::serialize_ply(parsed, format), bytes);
        // Through every other encoding and back: still the same bytes.
        for (PlyFormat other : formats) {
            const auto there = gls::serialize_ply(parsed, other);
            const PlyFile back = gls::parse_ply(there.data(), there.size(), "memory");
            EXPECT_EQ(gls::serialize_ply(back, format), bytes);
        }
    }
}

// The streaming reader, one record at a time, gives what the whole-file reader gives.
TEST(Ply, StreamingReaderMatchesWholeFileReader) {
    const PlyFile original = every_type_file();
    const auto path = std::filesystem::temp_directory_path() / ("gls-stream-" + std::to_string(::getpid()) + ".ply");
    for (PlyFormat format : formats) {
        gls::write_ply(original, path.string(), format);
        const PlyFile whole = gls::read_ply(path.string());
        for (std::uint64_t chunk_records : {1ull, 2ull, 1000ull}) {
            gls::PlyReader reader(path.string());
            ASSERT_EQ(reader.header().elements.size(), 3u);
            std::vector<std::vector<std::uint8_t>> data(3);
            PlyElement chunk;
            for (std::int64_t e; (e = reader.read(chunk, chunk_records)) >= 0;) {
                EXPECT_LE(chunk.count, chunk_records);
                data[e].insert(data[e].end(), chunk.data.begin(), chunk.data.end());
            }
            for (std::size_t e = 0; e < 3; ++e) EXPECT_EQ(data[e], whole.elements[e].data) << "element " << e;
        }
    }
    std::filesystem::remove(path);
}

TEST(Ply, KeepsCommentsObjInfoAndSpellings) {
    const auto bytes = gls::serialize_ply(every_type_file(), PlyFormat::ascii);
    const std::string text(bytes.begin(), bytes.end());
    EXPECT_NE(text.find("comment made by the gls tests\nobj_info scanner: none\nelement vertex 4\n"),
              std::string::npos);
    EXPECT_NE(text.find("property float32 y\n"), std::string::npos);
    EXPECT_NE(text.find("property uchar red\n"), std::string::npos);
    EXPECT_NE(text.find("comment before the edge element\nelement edge 1\n"), std::string::npos);
}

TEST(Ply, ExtractsPolygonsAndStoresPositionsOnly) {
    PlyFile ply = every_type_file();
    const gls::Mesh mesh = gls::extract_mesh(ply, "memory");
    ASSERT_EQ(mesh.vertex_count(), 4u);
    ASSERT_EQ(mesh.face_count(), 2u);
    EXPECT_EQ(mesh.face_offsets, (std::vector<std::uint64_t>{0, 3, 7}));
    EXPECT_EQ(mesh.face_indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 1}));
    EXPECT_EQ(mesh.positions[3 * 2 + 2], 0.30000000000000004);
    const PlyFile before = ply;
    std::vector<double> moved = mesh.positions;
    for (double& p : moved) p += 0.5;
    gls::store_positions(ply, mesh, moved);
    const gls::Mesh after = gls::extract_mesh(ply, "memory");
    for (std::size_t i = 0; i < moved.size(); ++i)
        EXPECT_EQ(after.positions[i], i % 3 == 2 ? moved[i] : static_cast<double>(static_cast<float>(moved[i])));
    // Every non-position byte is unchanged.
    const auto& a = before.elements[0].data;
    const auto& b = ply.elements[0].data;
    const std::size_t record = before.elements[0].record_size();
    for (std::size_t i = 0; i < a.size(); ++i)
        if (i % record >= 16) {
            EXPECT_EQ(a[i], b[i]) << "byte " << i;
        }
    EXPECT_EQ(before.elements[1].data, ply.elements[1].data);
    EXPECT_EQ(before.elements[2].data, ply.elements[2].data);
}

TEST(Ply, RecomputesNormals) {
    const std::string text =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int "
        "vertex_indices\n"
        "end_header\n0 0 0 1 0 0\n1 0 0 1 0 0\n0 1 0 1 0 0\n3 0 1 2\n";
    PlyFile ply = gls::parse_ply(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), "normals");
    const gls::Mesh mesh = gls::extract_mesh(ply, "normals");
    gls::store_positions(ply, mesh, mesh.positions);
    const auto nz = gls::vertex_property(ply, "nz", "normals");
    const auto nx = gls::vertex_property(ply, "nx", "normals");
    for (int v = 0; v < 3; ++v) {
        EXPECT_FLOAT_EQ(nz[v], 1.0f);
        EXPECT_FLOAT_EQ(nx[v], 0.0f);
    }
}

std::string error_of(const std::string& text) {
    try {
        const PlyFile ply = gls::parse_ply(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), "bad.ply");
        gls::extract_mesh(ply, "bad.ply");
    } catch (const gls::Error& e) {
        return e.what();
    }
    return "";
}

TEST(Ply, ErrorsNameTheFileAndTheProblem) {
    for (const auto& c : bad_inputs::cases()) {
        if (c.reads) {
            EXPECT_EQ(error_of(c.bytes), "") << c.name;
            continue;
        }
        const std::string message = error_of(c.bytes);
        EXPECT_NE(message.find("bad.ply"), std::string::npos) << c.name << ": " << message;
        EXPECT_NE(message.find(c.expected), std::string::npos)
            << c.name << ": expected '" << c.expected << "', got '" << message << "'";
    }
}

TEST(Ply, TruncatedBinaryBodyIsAnError) {
    const auto bytes = gls::serialize_ply(every_type_file(), PlyFormat::binary_little_endian);
    for (std::size_t cut = 1; cut < 40; ++cut) {
        EXPECT_THROW(gls::parse_ply(bytes.data(), bytes.size() - cut, "cut.ply"), gls::Error) << cut;
    }
}

gls::Mesh mesh_of(const std::string& text) {
    return gls::extract_mesh(gls::parse_ply(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), "t.ply"),
                             "t.ply");
}

TEST(Ply, TriangleStripsDecodeToTheTrianglesOfTheFaceList) {
    const gls::Mesh strips = mesh_of(face_elements::strips_file(7, 5));
    const gls::Mesh faces = mesh_of(face_elements::faces_file(7, 5));
    EXPECT_EQ(strips.face_count(), 2u * 6 * 4);
    EXPECT_EQ(strips.face_offsets, faces.face_offsets);
    EXPECT_EQ(strips.face_indices, faces.face_indices) << "same triangles, same winding";
    // A stitch (a repeated vertex) flips the parity but adds no triangle.
    const std::string stitched =
        face_elements::header("ascii", 4, "element tristrips 1\nproperty list int int vertex_indices\n") +
        "0 0 0\n1 0 0\n0 1 0\n1 1 0\n6 0 1 2 2 3 1\n";
    const gls::Mesh mesh = mesh_of(stitched);
    ASSERT_EQ(mesh.face_count(), 2u) << "(1 2 2) and (2 2 3) repeat a corner";
    EXPECT_EQ(mesh.face_indices, (std::vector<std::uint32_t>{0, 1, 2, 3, 2, 1})) << "consistently oriented";
}

TEST(Ply, RangeGridTriangulatesSquaresSkipsHolesAndDepthJumps) {
    // 4 x 4 samples: 9 squares, 18 triangles.
    EXPECT_EQ(mesh_of(face_elements::range_grid_file(4, 4, 5, {})).face_count(), 18u);
    // Cell 0 missing: its square keeps one triangle of three samples.
    EXPECT_EQ(mesh_of(face_elements::range_grid_file(4, 4, 5, {0})).face_count(), 17u);
    // Sample 15 far behind the others: the square's other triangle stays.
    std::string vertices;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            vertices += std::to_string(c) + " " + std::to_string(r) + (r * 4 + c == 15 ? " 50\n" : " 5\n");
    const gls::Mesh jump = mesh_of(face_elements::range_grid_file(4, 4, 5, {0}, vertices));
    EXPECT_EQ(jump.face_count(), 16u);
    for (std::uint32_t v : jump.face_indices) EXPECT_NE(v, 15u);
    // Faces turn towards the scanner at the origin: normals point to -z for a grid at z = 5.
    const gls::Mesh grid = mesh_of(face_elements::range_grid_file(6, 5, 5, {3, 17}));
    for (std::uint64_t f = 0; f < grid.face_count(); ++f) {
        const double* p[3];
        for (int k = 0; k < 3; ++k)
            p[k] = &grid.positions[3 * std::size_t{grid.face_indices[grid.face_offsets[f] + k]}];
        double normal[3] = {0, 0, 0};
        gls::add_face_normal(p, 3, normal);
        EXPECT_LT(normal[2], 0) << "face " << f;
    }
}

// Inputs the fuzzer found (tests/fuzz/README); the sanitizer build runs them under
// AddressSanitizer and UndefinedBehaviorSanitizer.
TEST(Ply, FuzzRegressions) {
    // An empty element followed by data: the reader copied 0 bytes to a null pointer.
    const std::string empty_element =
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nend_header\n0 0\n";
    const gls::PlyFile ply =
        gls::parse_ply(reinterpret_cast<const std::uint8_t*>(empty_element.data()), empty_element.size(), "fuzz");
    EXPECT_EQ(ply.elements[0].count, 0u);
    // Billions of records without properties in a binary file: nothing to read, but each
    // would have been a line of an ASCII copy. Refused in ASCII too, so encodings convert.
    const std::string ascii_empty = "ply\nformat ascii 1.0\nelement face 2\nend_header\n\n\n";
    EXPECT_THROW(gls::parse_ply(reinterpret_cast<const std::uint8_t*>(ascii_empty.data()), ascii_empty.size(), "fuzz"),
                 gls::Error);
    const std::string no_properties =
        "ply\nformat binary_little_endian 1.0\nelement vertex 2238994010196672511\nend_header\n";
    try {
        gls::parse_ply(reinterpret_cast<const std::uint8_t*>(no_properties.data()), no_properties.size(), "fuzz");
        ADD_FAILURE() << "accepted";
    } catch (const gls::Error& e) {
        EXPECT_NE(std::string(e.what()).find("declares no properties"), std::string::npos) << e.what();
    }
}

TEST(Ply, RealScanRoundTripsByteForByte) {
    const std::string path = std::string(GLS_SHARED_DATA) + "/bunny_zipper_res2.ply";
    std::ifstream in(path, std::ios::binary);
    if (!in) GTEST_SKIP() << "shared data not present: " << path;
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const PlyFile ply = gls::parse_ply(bytes.data(), bytes.size(), path);
    EXPECT_EQ(gls::serialize_ply(ply, ply.format), bytes);
    const gls::Mesh mesh = gls::extract_mesh(ply, path);
    EXPECT_EQ(mesh.vertex_count(), 8171u);
    EXPECT_EQ(mesh.face_count(), 16301u);
}

}  // namespace

namespace {

// Writes the fuzzer's seed corpus (tests/fuzz/README) while checking every seed: the valid
// files in all three encodings parse, every broken one is refused.
TEST(Ply, SeedCorpusForTheFuzzer) {
    namespace fs = std::filesystem;
    const fs::path dir = GLS_FUZZ_CORPUS;
    fs::create_directories(dir);
    auto save = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir / name, std::ios::binary) << bytes;
    };
    const char* names[] = {"valid_ascii.ply", "valid_le.ply", "valid_be.ply"};
    for (int f = 0; f < 3; ++f) {
        const auto bytes = gls::serialize_ply(every_type_file(), formats[f]);
        EXPECT_NO_THROW(gls::parse_ply(bytes.data(), bytes.size(), names[f]));
        save(names[f], std::string(bytes.begin(), bytes.end()));
    }
    // The other face elements in every encoding, for the fuzzer's mutations of their decoders.
    const std::pair<const char*, std::string> decoded[] = {{"strips", face_elements::strips_file(4, 3)},
                                                           {"grid", face_elements::range_grid_file(4, 3, 5, {2})}};
    for (const auto& [stem, text] : decoded)
        for (int f = 0; f < 3; ++f) {
            const auto ply = gls::parse_ply(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), stem);
            EXPECT_GT(gls::extract_mesh(ply, stem).face_count(), 0u) << stem;
            const auto bytes = gls::serialize_ply(ply, formats[f]);
            save(std::string(stem) + "_" + names[f], std::string(bytes.begin(), bytes.end()));
        }
    for (const auto& c : bad_inputs::cases()) {
        if (c.bytes.size() > 4096) continue;  // the fuzzer's input limit
        save(c.name, c.bytes);
        if (c.reads) continue;
        EXPECT_THROW(
            gls::extract_mesh(
                gls::parse_ply(reinterpret_cast<const std::uint8_t*>(c.bytes.data()), c.bytes.size(), c.name), c.name),
            gls::Error)
            << c.name;
    }
    EXPECT_GE(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 20);
}

}  // namespace
