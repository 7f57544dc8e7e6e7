// OBJ, OFF and STL: read as scanners and CAD tools write them, smoothed exactly as the same mesh
// in PLY, written back keeping what each format carries.
#include <cmath>
#include <cstring>

#include "cli_fixture.h"
#include "io/mesh_formats.h"
#include "io/ply.h"
#include "solve/gls.h"
#include "tools/synth.h"

namespace {

class Formats : public Cli {
protected:
    void SetUp() override {
        Cli::SetUp();
        gls::SynthOptions options;
        options.shape = gls::SynthShape::sphere;
        options.vertices = 2000;
        options.noise = 0.2;
        sphere_ = gls::make_synthetic(options).noisy;
        expected_ = smoothed(sphere_);
    }
    // The library's result, with the lambda `gls smooth` takes from the noise.
    static std::vector<double> smoothed(const gls::Mesh& mesh) {
        gls::SmoothOptions smoothing;
        smoothing.barycenter_weight = gls::barycenter_weight_for_noise(gls::estimate_noise(mesh).sigma_h());
        return gls::smooth(mesh, {}, smoothing).positions;
    }
    static std::string number(double value) {
        char buffer[40];
        std::snprintf(buffer, sizeof buffer, "%.17g", value);
        return buffer;
    }
    // `text` parsed back into its mesh, through the reader under test.
    gls::Mesh read_back(const std::string& name) const { return gls::read_mesh_document(path(name), name).mesh; }
    // Exactly the library's result on the same mesh, vertex for vertex.
    void expect_smoothed(const gls::Mesh& result) const {
        ASSERT_EQ(result.positions.size(), expected_.size());
        for (std::size_t i = 0; i < expected_.size(); ++i) ASSERT_EQ(result.positions[i], expected_[i]) << i;
        EXPECT_EQ(result.face_indices, sphere_.face_indices);
    }
    gls::Mesh sphere_;
    std::vector<double> expected_;
};

// Texture coordinates, groups, materials and comments come through untouched; faces given as
// v/vt/vn with negative indices count; per-vertex normals are recomputed.
TEST_F(Formats, ObjKeepsEveryLineAndSmoothsExactlyAsTheLibrary) {
    const std::uint64_t n = sphere_.vertex_count();
    std::string obj = "# scanner export\nmtllib part.mtl\no sphere\n";
    for (std::uint64_t v = 0; v < n; ++v)
        obj += "v " + number(sphere_.positions[3 * v]) + " " + number(sphere_.positions[3 * v + 1]) + " " +
               number(sphere_.positions[3 * v + 2]) + " 0.5 0.25 1\n";
    for (std::uint64_t v = 0; v < n; ++v) obj += "vt 0." + std::to_string(v % 10) + " 0.5\nvn 0 0 1\n";
    obj += "g shell\nusemtl grey\ns 1\n";
    for (std::uint64_t f = 0; f < sphere_.face_count(); ++f) {
        obj += "f";
        for (int c = 0; c < 3; ++c) {
            const std::int64_t i = sphere_.face_indices[3 * f + static_cast<std::uint64_t>(c)];
            // Every other face with relative indices, as some exporters write them.
            const std::string index = f % 2 ? std::to_string(i - static_cast<std::int64_t>(n)) : std::to_string(i + 1);
            obj += " " + index + "/" + index + "/" + index;
        }
        obj += "\n";
    }
    write("in.obj", obj);
    const Outcome run = cli("smooth " + path("in.obj") + " " + path("out.obj"));
    ASSERT_EQ(run.code, 0) << run.err;
    expect_smoothed(read_back("out.obj"));
    const std::string out = read(path("out.obj"));
    for (const char* line : {"# scanner export\n", "mtllib part.mtl\n", "g shell\nusemtl grey\ns 1\n", "vt 0.7 0.5\n"})
        EXPECT_NE(out.find(line), std::string::npos) << line;
    EXPECT_NE(out.find(" 0.5 0.25 1\n"), std::string::npos) << "vertex colours kept";
    EXPECT_EQ(out.find("vn 0 0 1\n"), std::string::npos) << "normals recomputed";
    // On a sphere about the origin the recomputed normals point outwards.
    std::istringstream lines(out);
    std::string line;
    std::uint64_t v = 0, outward = 0;
    while (std::getline(lines, line))
        if (line.rfind("vn ", 0) == 0) {
            double x, y, z;
            ASSERT_EQ(std::sscanf(line.c_str(), "vn %lf %lf %lf", &x, &y, &z), 3);
            EXPECT_NEAR(x * x + y * y + z * z, 1.0, 1e-9);
            outward += x * expected_[3 * v] + y * expected_[3 * v + 1] + z * expected_[3 * v + 2] > 0;
            ++v;
        }
    EXPECT_EQ(v, n);
    EXPECT_EQ(outward, n);
}

// An STL lists every facet's corners on their own: they are welded by position, counted in
// the summary and the report, and the output is an STL in the input's encoding.
TEST_F(Formats, StlIsWeldedAndWrittenBackInItsEncoding) {
    gls::Mesh floats = sphere_;
    for (double& x : floats.positions) x = static_cast<float>(x);
    expected_ = smoothed(floats);
    std::string binary(80, ' ');
    binary.replace(0, 12, "scanner head");
    const auto facets = static_cast<std::uint32_t>(floats.face_count());
    binary.append(reinterpret_cast<const char*>(&facets), 4);
    std::string ascii = "solid part\n";
    for (std::uint64_t f = 0; f < floats.face_count(); ++f) {
        float record[12] = {0, 0, 0};
        ascii += "facet normal 0 0 0\nouter loop\n";
        for (int c = 0; c < 3; ++c) {
            const double* p =
                &floats.positions[3 * std::size_t{floats.face_indices[3 * f + static_cast<std::uint64_t>(c)]}];
            ascii += "vertex " + number(p[0]) + " " + number(p[1]) + " " + number(p[2]) + "\n";
            for (int d = 0; d < 3; ++d) record[3 + 3 * c + d] = static_cast<float>(p[d]);
        }
        ascii += "endloop\nendfacet\n";
        const std::uint16_t attribute = static_cast<std::uint16_t>(f % 7);
        binary.append(reinterpret_cast<const char*>(record), 48);
        binary.append(reinterpret_cast<const char*>(&attribute), 2);
    }
    ascii += "endsolid part\n";
    write("binary.stl", binary);
    write("ascii.stl", ascii);
    const std::uint64_t welded = 3 * floats.face_count() - floats.vertex_count();
    for (const char* name : {"binary", "ascii"}) {
        const std::string in = path(std::string(name) + ".stl"), out = path(std::string(name) + "_out.stl");
        const Outcome run = cli("smooth " + in + " " + out + " --report " + path("r.json"));
        ASSERT_EQ(run.code, 0) << run.err;
        EXPECT_NE(run.err.find(std::to_string(welded) + " STL corners welded"), std::string::npos) << run.err;
        EXPECT_NE(read(path("r.json")).find("\"welded_corners\":" + std::to_string(welded)), std::string::npos);
        const gls::MeshDocument result = gls::read_mesh_document(out, name);
        EXPECT_EQ(result.stl_binary, std::string(name) == "binary");
        EXPECT_EQ(result.mesh.vertex_count(), floats.vertex_count());
        // Written as floats (binary) or shortest text (ASCII): the library's result to float precision.
        double worst = 0;
        const gls::Mesh& m = result.mesh;
        for (std::uint64_t f = 0; f < m.face_count(); ++f)
            for (int c = 0; c < 3; ++c) {
                const std::uint32_t a = m.face_indices[3 * f + static_cast<std::uint64_t>(c)];
                const std::uint32_t b = floats.face_indices[3 * f + static_cast<std::uint64_t>(c)];
                for (int d = 0; d < 3; ++d)
                    worst = std::max(worst,
                                     std::abs(m.positions[3 * std::size_t{a} + d] - expected_[3 * std::size_t{b} + d]));
            }
        EXPECT_LT(worst, 1e-6);
    }
    const std::string out = read(path("binary_out.stl"));
    ASSERT_EQ(out.size(), binary.size());
    EXPECT_EQ(out.substr(0, 80), binary.substr(0, 80)) << "header kept";
    std::uint16_t attribute = 0;
    const std::size_t sixth_facet = 84 + 50 * std::size_t{5};
    std::memcpy(&attribute, out.data() + sixth_facet + 48, 2);
    EXPECT_EQ(attribute, 5) << "facet attributes kept";
    float normal[3];
    std::memcpy(normal, out.data() + 84, 12);
    EXPECT_NEAR(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2], 1.0, 1e-5) << "recomputed";
    EXPECT_NE(read(path("ascii_out.stl")).find("solid part\n"), std::string::npos);
}

// OFF with per-vertex colours (COFF) keeps them; each format converts to the others by the
// output's extension, the positions the library's.
TEST_F(Formats, OffKeepsColoursAndEveryFormatConvertsToTheOthers) {
    std::string off = "COFF\n# exported\n" + std::to_string(sphere_.vertex_count()) + " " +
                      std::to_string(sphere_.face_count()) + " 0\n";
    for (std::uint64_t v = 0; v < sphere_.vertex_count(); ++v)
        off += number(sphere_.positions[3 * v]) + " " + number(sphere_.positions[3 * v + 1]) + " " +
               number(sphere_.positions[3 * v + 2]) + " 255 128 0 255\n";
    for (std::uint64_t f = 0; f < sphere_.face_count(); ++f)
        off += "3 " + std::to_string(sphere_.face_indices[3 * f]) + " " +
               std::to_string(sphere_.face_indices[3 * f + 1]) + " " + std::to_string(sphere_.face_indices[3 * f + 2]) +
               "\n";
    write("in.off", off);
    ASSERT_EQ(cli("smooth " + path("in.off") + " " + path("out.off") + " -q").code, 0);
    expect_smoothed(read_back("out.off"));
    const std::string out = read(path("out.off"));
    EXPECT_EQ(out.rfind("COFF\n# exported\n", 0), 0u);
    EXPECT_NE(out.find(" 255 128 0 255\n"), std::string::npos);
    ASSERT_EQ(cli("smooth " + path("in.off") + " " + path("out.obj") + " -q").code, 0);
    expect_smoothed(read_back("out.obj"));
    ASSERT_EQ(cli("smooth " + path("in.off") + " " + path("out.ply") + " -q").code, 0);
    gls::PlyFile ply = gls::read_ply(path("out.ply"));
    expect_smoothed(gls::extract_mesh(ply, "out.ply"));
}

TEST_F(Formats, BadFilesNameTheLineAndLeaveNoOutput) {
    write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    Outcome run = cli("smooth " + path("bad.obj") + " " + path("out.obj"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("bad.obj: line 4: vertex index 4 is out of range (3 vertices)"), std::string::npos)
        << run.err;
    expect_no_output("out.obj");
    write("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n");
    run = cli("smooth " + path("bad.off") + " " + path("out.off"));
    EXPECT_NE(run.err.find("bad.off: line 4: 'x' is not a finite number"), std::string::npos) << run.err;
    expect_no_output("out.off");
    write("bad.stl", std::string(100, 'x'));
    run = cli("smooth " + path("bad.stl") + " " + path("out.stl"));
    EXPECT_NE(run.err.find("bad.stl: not an STL file"), std::string::npos) << run.err;
    write("ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n");
    run = cli("smooth " + path("ok.obj") + " " + path("out.obj") + " --out-of-core");
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("OBJ files are smoothed in core"), std::string::npos) << run.err;
    run = cli("smooth " + path("ok.obj") + " " + path("out.obj") + " --confidence quality");
    EXPECT_NE(run.err.find("OBJ files do not have"), std::string::npos) << run.err;
    expect_no_output("out.obj");
}

// gls compare reads every format and writes each vertex's signed distance for a viewer.
TEST_F(Formats, ComparePerVertexWritesSignedDistances) {
    gls::SynthOptions options;
    options.shape = gls::SynthShape::sphere;
    options.vertices = 2000;
    const gls::Mesh sphere = gls::make_synthetic(options).clean;
    std::vector<double> grown = sphere.positions;
    for (double& x : grown) x *= 1.01;
    gls::write_mesh(sphere, sphere.positions, gls::MeshFormat::obj, path("sphere.obj"));
    gls::write_mesh(sphere, grown, gls::MeshFormat::off, path("grown.off"));
    for (const int sign : {1, -1}) {
        const std::string result = path(sign > 0 ? "grown.off" : "sphere.obj");
        const std::string reference = path(sign > 0 ? "sphere.obj" : "grown.off");
        const Outcome run = cli("compare " + result + " " + reference + " --per-vertex " + path("d.ply"));
        ASSERT_EQ(run.code, 0) << run.err;
        EXPECT_NE(run.out.find("\"surface_rms_h\":"), std::string::npos) << run.out;
        gls::PlyFile ply = gls::read_ply(path("d.ply"));
        const std::vector<double> d = gls::vertex_property(ply, "quality", "d.ply");
        ASSERT_EQ(d.size(), sphere.vertex_count());
        for (std::size_t v = 0; v < d.size(); ++v) {
            const double* p = &sphere.positions[3 * v];
            const double expected = sign * 0.01 * std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            ASSERT_NEAR(d[v], expected, 0.05 * std::abs(expected)) << v << " sign " << sign;
        }
    }
}

// Big PLYs travel gzipped: read by their magic bytes (in core and streamed out of core), and an
// OUT ending in .gz is written compressed; the bytes inside are the plain run's.
TEST_F(Formats, GzipPlyInAndOutInEveryMode) {
    ASSERT_EQ(cli("synth torus --vertices 4000 --noise 0.3 --out " + path("t.ply")).code, 0);
    ASSERT_EQ(cli("smooth " + path("t.ply") + " " + path("plain.ply") + " -q").code, 0);
    ASSERT_EQ(cli("smooth " + path("t.ply") + " " + path("out.ply.gz") + " -q").code, 0);
    const std::string compressed = read(path("out.ply.gz"));
    ASSERT_GT(compressed.size(), 2u);
    EXPECT_EQ(compressed.substr(0, 2), "\x1f\x8b");
    ASSERT_EQ(std::system(("gzip -dc " + path("out.ply.gz") + " > " + path("inside.ply")).c_str()), 0);
    EXPECT_EQ(read(path("inside.ply")), read(path("plain.ply")));
    ASSERT_EQ(std::system(("gzip -c " + path("t.ply") + " > " + path("t.ply.gz")).c_str()), 0);
    ASSERT_EQ(cli("smooth " + path("t.ply.gz") + " " + path("from_gz.ply") + " -q").code, 0);
    EXPECT_EQ(read(path("from_gz.ply")), read(path("plain.ply")));
    const std::string streamed = " -q --out-of-core --patch-vertices 1000";
    ASSERT_EQ(cli("smooth " + path("t.ply") + " " + path("s_plain.ply") + streamed).code, 0);
    ASSERT_EQ(cli("smooth " + path("t.ply.gz") + " " + path("s_gz.ply.gz") + streamed).code, 0);
    ASSERT_EQ(std::system(("gzip -dc " + path("s_gz.ply.gz") + " > " + path("s_inside.ply")).c_str()), 0);
    EXPECT_EQ(read(path("s_inside.ply")), read(path("s_plain.ply")));
    write("bad.ply.gz", std::string("\x1f\x8b", 2) + "not gzip at all");
    const Outcome bad = cli("smooth " + path("bad.ply.gz") + " " + path("o.ply"));
    EXPECT_EQ(bad.code, 1);
    EXPECT_NE(bad.err.find("bad.ply.gz"), std::string::npos) << bad.err;
    expect_no_output("o.ply");
}

}  // namespace
