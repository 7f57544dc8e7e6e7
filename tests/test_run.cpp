// The run layer: one report schema in every mode, the process group form, and error kinds a
// caller can tell apart without reading messages.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/geometry.h"
#include "face_elements.h"
#include "io/mesh_formats.h"
#include "io/ply.h"
#include "meshes.h"
#include "run/run.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

namespace fs = std::filesystem;

class RunLayer : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("gls_run_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        gls::SynthOptions synth;
        synth.vertices = 6000;
        gls::write_synthetic(synth, path("in.ply"), "");
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    // `input` smoothed in core into a.ply and out of core (patches of `patch_vertices`) into b.ply.
    std::pair<gls::RunReport, gls::RunReport> both_modes(const std::string& input, std::uint64_t patch_vertices) const {
        gls::RunOptions options;
        options.mode = gls::RunMode::in_core;
        const gls::RunReport in_core = gls::smooth_file(path(input), path("a.ply"), options);
        options.mode = gls::RunMode::out_of_core;
        options.patches.patch_vertices = patch_vertices;
        return {in_core, gls::smooth_file(path(input), path("b.ply"), options)};
    }
    // The message of the InputError that `run` throws; a failure if it throws none.
    template <typename Run>
    static std::string input_error(Run run) {
        try {
            run();
        } catch (const gls::InputError& e) {
            return e.what();
        }
        ADD_FAILURE() << "no InputError";
        return "";
    }
    static std::string read(const std::string& file) {
        std::ifstream in(file, std::ios::binary);
        std::stringstream text;
        text << in.rdbuf();
        return text.str();
    }
    fs::path dir_;
};

// The keys of a JSON object's top level and of its nested objects, as "outer.inner".
std::set<std::string> keys(const std::string& json) {
    std::set<std::string> found;
    std::vector<std::string> outer;
    std::string last;
    for (std::size_t at = 0; at < json.size(); ++at) {
        const char c = json[at];
        if (c == '"') {
            const std::size_t end = json.find('"', at + 1);
            const std::string word = json.substr(at + 1, end - at - 1);
            at = end;
            if (json[end + 1] == ':') {
                last = word;
                found.insert((outer.empty() ? "" : outer.back() + ".") + word);
            }
        } else if (c == '{' && at > 0) {
            outer.push_back(last);
        } else if (c == '}' && !outer.empty()) {
            outer.pop_back();
        }
    }
    return found;
}

TEST_F(RunLayer, OneReportSchemaInCoreAndOutOfCore) {
    const auto [in_core, streamed] = both_modes("in.ply", 1000);
    EXPECT_FALSE(in_core.out_of_core);
    EXPECT_TRUE(streamed.out_of_core);
    EXPECT_EQ(in_core.vertices, streamed.vertices);
    EXPECT_EQ(in_core.faces, streamed.faces);
    EXPECT_GT(streamed.patches, 4u);
    const std::string a = gls::report_json(in_core), b = gls::report_json(streamed);
    EXPECT_EQ(keys(a), keys(b)) << a << "\n" << b;
    // The run's figures, before the options it was given (which have keys of the same names).
    const std::string figures_a = a.substr(0, a.find(",\"options\":")),
                      figures_b = b.substr(0, b.find(",\"options\":"));
    EXPECT_NE(figures_a.find("\"halo_rings\":null"), std::string::npos) << a;
    EXPECT_NE(figures_a.find("\"mode\":\"in-core\""), std::string::npos);
    EXPECT_NE(figures_b.find("\"mode\":\"out-of-core\""), std::string::npos);
    EXPECT_EQ(figures_b.find("\"halo_rings\":null"), std::string::npos) << b;
    EXPECT_NE(figures_b.find("\"features\":null"), std::string::npos) << "no detection out of core: " << b;
    for (const char* key : {"seconds.total", "iterations.max", "warnings", "peak_rss_bytes", "memory_budget_bytes",
                            "options.lambda", "options.mode", "options.halo_rings"})
        EXPECT_TRUE(keys(b).count(key)) << key;
}

// A group of one process runs the staged functions and gives the bytes of one process.
class Alone : public gls::ProcessGroup {
public:
    int rank() const override { return 0; }
    int size() const override { return 1; }
    bool all(bool ok) const override { return ok; }
    std::string broadcast(const std::string& text) const override { return text; }
};

TEST_F(RunLayer, AGroupGivesTheBytesOfOneProcess) {
    gls::RunOptions options;
    options.mode = gls::RunMode::out_of_core;
    options.patches.patch_vertices = 1000;
    options.patches.passes = 2;
    options.work_directory = dir_.string();
    gls::smooth_file(path("in.ply"), path("one.ply"), options);
    const gls::RunReport report = gls::smooth_file_in_group(Alone(), path("in.ply"), path("group.ply"), options);
    EXPECT_EQ(read(path("group.ply")), read(path("one.ply")));
    EXPECT_EQ(report.passes, 2);
    EXPECT_TRUE(report.out_of_core);
    for (const auto& entry : fs::directory_iterator(dir_))
        EXPECT_EQ(entry.path().filename().string().rfind("gls-", 0), std::string::npos)
            << "left behind: " << entry.path();
}

TEST_F(RunLayer, ErrorKindsCanBeToldApart) {
    gls::RunOptions options;
    EXPECT_THROW(gls::smooth_file(path("missing.ply"), path("o.ply"), options), gls::IoError);
    std::ofstream(path("bad.ply")) << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\nabc\n";
    EXPECT_THROW(gls::smooth_file(path("bad.ply"), path("o.ply"), options), gls::InputError);
    EXPECT_THROW(gls::smooth_file(path("in.ply"), path("no/such/dir/o.ply"), options), gls::IoError);
    std::ofstream(path("features.txt")) << "0\n99999999\n";
    options.features = path("features.txt");
    EXPECT_THROW(gls::smooth_file(path("in.ply"), path("o.ply"), options), gls::InputError);
    options.features = "none";
    // lambda 0 and nothing held: every component is singular.
    options.lambda_rule = gls::LambdaRule::given;
    options.patches.smooth.barycenter_weight = 0;
    EXPECT_THROW(gls::smooth_file(path("in.ply"), path("o.ply"), options), gls::SolverError);
    EXPECT_FALSE(fs::exists(path("o.ply")));
    // All of them are gls::Error, whose message names the file.
    try {
        options.patches.smooth.barycenter_weight = 0.05;
        gls::smooth_file(path("bad.ply"), path("o.ply"), options);
        FAIL() << "no error";
    } catch (const gls::Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos) << e.what();
    }
}

}  // namespace

namespace {

// Every side of a closed, consistently oriented triangle mesh appears once in each direction.
void expect_closed_and_oriented(const gls::Mesh& mesh, const char* what) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> sides;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = mesh.face_indices[3 * f + k], b = mesh.face_indices[3 * f + (k + 1) % 3];
            ++sides[{a, b}];
        }
    for (const auto& [side, count] : sides) {
        ASSERT_EQ(count, 1) << what << ": side " << side.first << "-" << side.second << " used twice one way";
        ASSERT_EQ(sides.count({side.second, side.first}), 1u) << what << ": side without its twin";
    }
}

TEST(CadParts, AreClosedOrientedAndMostlyThinTriangles) {
    gls::SynthOptions options;
    options.vertices = 3000;
    options.noise = 0;
    options.shape = gls::SynthShape::plate;
    const gls::Mesh plate = gls::make_synthetic(options).clean;
    options.shape = gls::SynthShape::cylinder;
    const gls::Mesh cylinder = gls::make_synthetic(options).clean;
    expect_closed_and_oriented(plate, "plate");
    expect_closed_and_oriented(cylinder, "cylinder");
    // Volumes of the polygonal solids: the block less six prisms over 4k-gons, the cylinder a
    // prism over its polygon (to float rounding: the meshes hold float positions).
    const int plate_segments = static_cast<int>((plate.vertex_count() - 24) / 12);
    const double hole = 0.5 * plate_segments * 0.09 * std::sin(2 * M_PI / plate_segments) * 0.5;
    EXPECT_NEAR(gls::signed_volume(plate), 3.0 - 6 * hole, 1e-6);
    const int sides = static_cast<int>((cylinder.vertex_count() - 2) / 2);
    EXPECT_NEAR(gls::signed_volume(cylinder), 0.5 * sides * std::sin(2 * M_PI / sides) * 2.0, 1e-6);
    EXPECT_GT(gls::thin_faces(plate), 0.9 * static_cast<double>(plate.face_count()));
    EXPECT_GT(gls::thin_faces(cylinder), 0.9 * static_cast<double>(cylinder.face_count()));
    options.shape = gls::SynthShape::torus;
    EXPECT_EQ(gls::thin_faces(gls::make_synthetic(options).clean), 0u);
}

}  // namespace

// Out of core the noise estimate loads no patch: the read and route passes keep the faces of
// the samples' 2-rings. Above 40,000 vertices only every k-th vertex is a sample, so a fan's hub
// may sit beside samples without being one (the route pass keeps noise_crossed_faces + 1 of its
// faces, enough for the fits not to cross it); strips, polygons and faces listed before the
// vertices reach the passes through other decoders. The estimate is the in-core one, bit for bit.
TEST_F(RunLayer, TheNoiseEstimateOutOfCoreHasTheInCoreBitsOnFansStripsAndPolygons) {
    std::vector<std::string> files;
    for (const gls::SynthShape shape : {gls::SynthShape::cylinder, gls::SynthShape::plate, gls::SynthShape::torus}) {
        gls::SynthOptions synth;
        synth.shape = shape;
        synth.vertices = 45000;
        synth.noise = 0.3;
        files.push_back("shape" + std::to_string(static_cast<int>(shape)) + ".ply");
        gls::write_synthetic(synth, path(files.back()), "");
    }
    const int side = 220;
    std::ofstream(path("strips.ply")) << face_elements::strips_file(side, side);
    files.push_back("strips.ply");
    std::string quads, vertices = face_elements::vertex_lines(side, side, 0);
    for (int r = 0; r + 1 < side; ++r)
        for (int c = 0; c + 1 < side; ++c)
            quads += "4 " + std::to_string(r * side + c) + ' ' + std::to_string(r * side + c + 1) + ' ' +
                     std::to_string((r + 1) * side + c + 1) + ' ' + std::to_string((r + 1) * side + c) + '\n';
    const std::string face_element =
        "element face " + std::to_string((side - 1) * (side - 1)) + "\nproperty list uchar int vertex_indices\n";
    std::ofstream(path("quads.ply")) << face_elements::header("ascii", side * side, face_element) << vertices << quads;
    files.push_back("quads.ply");
    std::ofstream(path("faces-first.ply")) << "ply\nformat ascii 1.0\n"
                                           << face_element << "element vertex " << side * side
                                           << "\nproperty float x\nproperty float y\nproperty float z\n"
                                           << "end_header\n"
                                           << quads << vertices;
    files.push_back("faces-first.ply");
    for (const std::string& file : files) {
        gls::RunOptions options;
        // What the estimate does not read, for time (a fan's noise means little, and so its lambda).
        options.patches.smooth.smooth_fan_rims = false;
        options.patches.smooth.smooth_boundaries = false;
        options.lambda_rule = gls::LambdaRule::given;
        const gls::RunReport in_core = gls::smooth_file(path(file), path("a.ply"), options);
        options.mode = gls::RunMode::out_of_core;
        options.patches.patch_vertices = 5000;
        const gls::RunReport streamed = gls::smooth_file(path(file), path("b.ply"), options);
        EXPECT_GT(gls::noise_sample_stride(in_core.vertices), 1u) << file;
        EXPECT_TRUE(streamed.out_of_core);
        EXPECT_GT(in_core.noise_h, 0.0) << file;
        EXPECT_EQ(in_core.noise_h, streamed.noise_h) << file;
    }
}

// The warning for long thin triangles, with the same count in core and out of core; none on a
// scan-like mesh.
TEST_F(RunLayer, ThinTrianglesAreCountedAlikeAndWarnedAbout) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::plate;
    synth.vertices = 3000;
    synth.noise = 0.3;
    gls::write_synthetic(synth, path("plate.ply"), "");
    const auto [in_core, streamed] = both_modes("plate.ply", 500);
    EXPECT_GT(in_core.thin_faces, in_core.faces / 10);
    EXPECT_EQ(in_core.thin_faces, streamed.thin_faces);
    EXPECT_GT(in_core.noise_h, 0.0);
    EXPECT_DOUBLE_EQ(in_core.noise_h, streamed.noise_h);
    for (const gls::RunReport* report : {&in_core, &streamed}) {
        ASSERT_EQ(report->warnings.size(), 1u);
        EXPECT_NE(report->warnings[0].find("long thin triangles"), std::string::npos) << report->warnings[0];
        EXPECT_NE(gls::report_json(*report).find("\"thin_faces\":" + std::to_string(report->thin_faces)),
                  std::string::npos);
    }
    const gls::RunOptions automatic;
    const gls::RunReport torus = gls::smooth_file(path("in.ply"), path("c.ply"), automatic);
    EXPECT_EQ(torus.thin_faces, 0u);
    EXPECT_TRUE(torus.warnings.empty());
}

// The default weighting is chosen once for the whole scan from its thin faces: smoothed
// cotangent on a CAD-style part, where, without the rims held (which leaves the weights little
// to do there), it ends nearer the clean surface than the noisy input and uniform weights end
// further; uniform on a scan-like mesh. Out of core the same to 1e-4 h, on a part of thin
// triangles wide enough for 32+ patches (the plate's fans reach across it, so it stays one patch).
TEST_F(RunLayer, AutomaticWeightsFollowTheTriangulationAlikeInCoreAndOutOfCore) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::plate;
    synth.vertices = 3000;
    synth.noise = 0.3;
    gls::write_synthetic(synth, path("plate.ply"), path("plate_clean.ply"));
    auto mesh = [&](const char* name) { return gls::extract_mesh(gls::read_ply(path(name)), name); };
    const gls::Mesh clean = mesh("plate_clean.ply");
    gls::RunOptions unheld;
    unheld.patches.smooth.smooth_fan_rims = false;
    const gls::RunReport plate = gls::smooth_file(path("plate.ply"), path("a.ply"), unheld);
    EXPECT_EQ(plate.weights, gls::LaplacianWeights::smoothed_cotangent);
    const double input_rms = gls::compare_meshes(mesh("plate.ply"), clean).surface_rms_h;
    EXPECT_LT(gls::compare_meshes(mesh("a.ply"), clean).surface_rms_h, input_rms);
    gls::RunOptions uniform = unheld;
    uniform.patches.smooth.weights = gls::LaplacianWeights::uniform;
    EXPECT_EQ(gls::smooth_file(path("plate.ply"), path("u.ply"), uniform).weights, gls::LaplacianWeights::uniform);
    EXPECT_GT(gls::compare_meshes(mesh("u.ply"), clean).surface_rms_h, input_rms);
    EXPECT_EQ(gls::smooth_file(path("in.ply"), path("c.ply"), gls::RunOptions()).weights,
              gls::LaplacianWeights::uniform);

    // A noisy wavy sheet of 20:1 cells split into triangles, with double positions.
    const int columns = 900, rows = 45;
    std::vector<double> positions;
    std::vector<std::vector<std::uint32_t>> faces;
    std::uint64_t state = 12345;
    auto noise = [&] {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return 0.02 * (static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5);
    };
    for (int j = 0; j < rows; ++j)
        for (int i = 0; i < columns; ++i) {
            const double x = 0.05 * i, y = 1.0 * j;
            positions.insert(positions.end(), {x, y, 0.3 * std::sin(0.2 * x) * std::sin(0.2 * y) + noise()});
        }
    for (int j = 0; j + 1 < rows; ++j)
        for (int i = 0; i + 1 < columns; ++i) {
            const std::uint32_t a = j * columns + i, b = a + 1, c = a + columns, d = c + 1;
            faces.push_back({a, b, d});
            faces.push_back({a, d, c});
        }
    const gls::Mesh sheet = test_meshes::from(positions, faces);
    gls::write_ply(gls::ply_of_mesh(sheet, sheet.positions), path("sheet.ply"), gls::PlyFormat::binary_little_endian);
    const auto [in_core, streamed] = both_modes("sheet.ply", 600);
    EXPECT_EQ(in_core.weights, gls::LaplacianWeights::smoothed_cotangent);
    EXPECT_EQ(streamed.weights, gls::LaplacianWeights::smoothed_cotangent);
    EXPECT_GE(streamed.patches, 32u);
    const gls::Mesh a = mesh("a.ply"), b = mesh("b.ply");
    double worst = 0;
    for (std::size_t i = 0; i < a.positions.size(); ++i)
        worst = std::max(worst, std::abs(a.positions[i] - b.positions[i]));
    EXPECT_LT(worst, 1e-4 * gls::mean_edge_length(sheet));
}

// Where a patch's load radius cannot reach along long sides (a fine torus of thin faces beside a
// drum of radius 400 whose caps are fans), out of core holds those halo vertices, finds fewer
// fan rims than in core, and says so.
TEST_F(RunLayer, RimsBeyondThePatchesReachAreReported) {
    gls::Mesh mesh;
    mesh.face_offsets.push_back(0);
    const auto triangle = [&mesh](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        mesh.face_indices.insert(mesh.face_indices.end(), {a, b, c});
        mesh.face_offsets.push_back(mesh.face_indices.size());
    };
    const std::uint32_t around = 50, across = 1000, sides = 500;  // cells 1.26 x 0.019: all thin
    for (std::uint32_t i = 0; i < around; ++i)
        for (std::uint32_t j = 0; j < across; ++j) {
            const double u = 2 * M_PI * i / around, v = 2 * M_PI * j / across;
            mesh.positions.insert(mesh.positions.end(), {(10 + 3 * std::cos(v)) * std::cos(u),
                                                         (10 + 3 * std::cos(v)) * std::sin(u), 3 * std::sin(v)});
            const auto at = [&](std::uint32_t di, std::uint32_t dj) {
                return (i + di) % around * across + (j + dj) % across;
            };
            triangle(at(0, 0), at(1, 0), at(1, 1));
            triangle(at(0, 0), at(1, 1), at(0, 1));
        }
    const double radius = 400, centre = 420;
    const std::uint32_t hub = around * across, ring = hub + 2;
    mesh.positions.insert(mesh.positions.end(), {centre, 0, -25, centre, 0, 25});
    for (const double z : {-25.0, 25.0})
        for (std::uint32_t k = 0; k < sides; ++k)
            mesh.positions.insert(mesh.positions.end(), {centre + radius * std::cos(2 * M_PI * k / sides),
                                                         radius * std::sin(2 * M_PI * k / sides), z});
    for (std::uint32_t k = 0; k < sides; ++k) {
        const std::uint32_t next = (k + 1) % sides;
        triangle(hub, ring + next, ring + k);
        triangle(hub + 1, ring + sides + k, ring + sides + next);
        triangle(ring + k, ring + next, ring + sides + next);
        triangle(ring + k, ring + sides + next, ring + sides + k);
    }
    gls::write_ply(gls::ply_of_mesh(mesh, mesh.positions), path("drum.ply"), gls::PlyFormat::binary_little_endian);
    const auto [in_core, streamed] = both_modes("drum.ply", 2000);
    EXPECT_EQ(in_core.rim_vertices, 2u * sides);
    EXPECT_GT(streamed.truncated_vertices, 0u);
    EXPECT_LE(streamed.rim_vertices, in_core.rim_vertices);
    const bool said = std::any_of(streamed.warnings.begin(), streamed.warnings.end(), [](const std::string& w) {
        return w.find("fan rims that cross patches may have been missed") != std::string::npos &&
               w.find("--in-core") != std::string::npos;
    });
    EXPECT_TRUE(said);
}

// Fan rims are found at each side's home patch, so that out of core (here 16 noisy cylinders in
// a row, each cap a fan, cut into patches across them) holds the same curves as in core, to
// 1e-4 h.
TEST_F(RunLayer, FanRimsAreHeldAlikeInCoreAndOutOfCore) {
    gls::Mesh row;
    row.face_offsets.push_back(0);
    for (std::uint64_t k = 0; k < 16; ++k) {
        gls::SynthOptions synth;
        synth.shape = gls::SynthShape::cylinder;
        synth.vertices = 400;
        synth.noise = 0.3;
        synth.seed = k + 1;
        const gls::Mesh cylinder = gls::make_synthetic(synth).noisy;
        const auto first = static_cast<std::uint32_t>(row.vertex_count());
        for (std::uint64_t v = 0; v < cylinder.vertex_count(); ++v)
            for (int c = 0; c < 3; ++c)
                row.positions.push_back(cylinder.positions[3 * v + c] + (c == 0 ? 2.2 * static_cast<double>(k) : 0));
        for (const std::uint32_t v : cylinder.face_indices) row.face_indices.push_back(first + v);
        for (std::uint64_t f = 1; f < cylinder.face_offsets.size(); ++f)
            row.face_offsets.push_back(row.face_offsets.back() + 3);
    }
    gls::write_ply(gls::ply_of_mesh(row, row.positions), path("row.ply"), gls::PlyFormat::binary_little_endian);
    const auto [in_core, streamed] = both_modes("row.ply", 100);
    EXPECT_GE(streamed.patches, 4u);
    EXPECT_EQ(in_core.rim_vertices, row.vertex_count() - 32);  // all but the 16 cylinders' 2 cap centres
    EXPECT_EQ(streamed.rim_vertices, in_core.rim_vertices);
    EXPECT_EQ(streamed.boundary_curves, in_core.boundary_curves);
    const std::string json = gls::report_json(streamed);
    EXPECT_NE(json.find("\"rim_vertices\":" + std::to_string(in_core.rim_vertices)), std::string::npos) << json;
    auto mesh = [&](const char* name) { return gls::extract_mesh(gls::read_ply(path(name)), name); };
    const gls::Mesh a = mesh("a.ply"), b = mesh("b.ply");
    double worst = 0;
    for (std::size_t i = 0; i < a.positions.size(); ++i)
        worst = std::max(worst, std::abs(a.positions[i] - b.positions[i]));
    EXPECT_LT(worst, 1e-4 * gls::mean_edge_length(row));
}

// A CAD part's fans carry every halo across it, so it stays one patch whatever the budget: a
// run whose patch needed more than the budget says so; under the default budget it does not.
TEST_F(RunLayer, APatchAboveTheMemoryBudgetIsWarnedAbout) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::plate;
    synth.vertices = 3000;
    gls::write_synthetic(synth, path("plate.ply"), "");
    gls::RunOptions options;
    options.mode = gls::RunMode::out_of_core;
    auto budget_warnings = [](const gls::RunReport& report) {
        return std::count_if(report.warnings.begin(), report.warnings.end(), [](const std::string& w) {
            return w.find("more than the memory budget") != std::string::npos;
        });
    };
    EXPECT_EQ(budget_warnings(gls::smooth_file(path("plate.ply"), path("a.ply"), options)), 0);
    options.memory_budget = 1 << 20;
    const gls::RunReport tight = gls::smooth_file(path("plate.ply"), path("b.ply"), options);
    EXPECT_EQ(tight.patches, 1u);
    EXPECT_EQ(budget_warnings(tight), 1);
}

// An error inside the out-of-core passes' threads reaches the caller as the exception it is
// (one leaving an OpenMP region would end the process): IC(0) asked for on a fan's hub.
TEST_F(RunLayer, AnErrorInAPatchSolveReachesTheCaller) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::cylinder;
    synth.vertices = 16000;  // hubs of 7999 neighbours
    gls::write_synthetic(synth, path("cylinder.ply"), "");
    gls::RunOptions options;
    options.mode = gls::RunMode::out_of_core;
    options.patches.smooth.preconditioner = gls::Preconditioner::incomplete_cholesky;
    const std::string message = input_error([&] { gls::smooth_file(path("cylinder.ply"), path("out.ply"), options); });
    EXPECT_NE(message.find("fan's hub"), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(path("out.ply")));
}

// --lambda auto, the default: lambda from the noise estimate, the same in core, out of core
// (32+ patches) and staged, nearer the clean surface than the input.
TEST_F(RunLayer, LambdaAutoFollowsTheNoiseAlikeInEveryMode) {
    gls::SynthOptions synth;
    synth.vertices = 20000;
    synth.noise = 0.05;
    gls::write_synthetic(synth, path("light.ply"), path("light_clean.ply"));
    auto mesh = [&](const char* name) { return gls::extract_mesh(gls::read_ply(path(name)), name); };
    const auto [in_core, streamed] = both_modes("light.ply", 600);
    EXPECT_EQ(in_core.lambda_rule, gls::LambdaRule::noise);
    EXPECT_EQ(streamed.lambda_rule, gls::LambdaRule::noise);
    EXPECT_GE(streamed.patches, 32u);
    EXPECT_DOUBLE_EQ(in_core.lambda, gls::barycenter_weight_for_noise(in_core.noise_h));
    EXPECT_DOUBLE_EQ(streamed.lambda, in_core.lambda);
    EXPECT_GT(in_core.lambda, 0.15) << "noise " << in_core.noise_h << " h";
    const gls::Mesh a = mesh("a.ply"), b = mesh("b.ply"), clean = mesh("light_clean.ply");
    double worst = 0;
    for (std::size_t i = 0; i < a.positions.size(); ++i)
        worst = std::max(worst, std::abs(a.positions[i] - b.positions[i]));
    EXPECT_LT(worst, 1e-4 * gls::mean_edge_length(a));
    EXPECT_LT(gls::compare_meshes(a, clean).surface_rms_h, gls::compare_meshes(mesh("light.ply"), clean).surface_rms_h);
    EXPECT_NE(gls::report_json(in_core).find("\"lambda\":\"auto\""), std::string::npos);

    // Heavier noise keeps the paper's 0.05; a staged partition plans for it and can be rerun.
    synth.noise = 0.5;
    gls::write_synthetic(synth, path("heavy.ply"), "");
    const gls::RunReport heavy = gls::smooth_file(path("heavy.ply"), path("heavy_out.ply"), gls::RunOptions());
    EXPECT_GT(heavy.noise_h, 0.18);
    EXPECT_EQ(heavy.lambda, gls::SmoothOptions().barycenter_weight);
    gls::RunOptions paper;
    paper.lambda_rule = gls::LambdaRule::given;
    gls::partition_file(path("light.ply"), path("work"), gls::RunOptions());
    EXPECT_NO_THROW(gls::partition_file(path("light.ply"), path("work"), gls::RunOptions()));
    EXPECT_THROW(gls::partition_file(path("light.ply"), path("work"), paper), gls::InputError)
        << "a given lambda is another run";
}

// --lambda sure: chosen in core, reported (its options replay as sure), the same bytes as the
// number it chose given by hand; refused where the whole mesh is never in memory, with a
// message that says what to do.
TEST_F(RunLayer, LambdaSureIsChosenInCoreAndRefusedOutOfCore) {
    gls::RunOptions options;
    options.lambda_rule = gls::LambdaRule::risk;
    const gls::RunReport chosen = gls::smooth_file(path("in.ply"), path("sure.ply"), options);
    EXPECT_EQ(chosen.lambda_rule, gls::LambdaRule::risk);
    EXPECT_GE(chosen.lambda, gls::LambdaOptions().smallest);
    EXPECT_LE(chosen.lambda, gls::LambdaOptions().largest);
    EXPECT_NE(chosen.lambda, gls::SmoothOptions().barycenter_weight);
    const std::string json = gls::report_json(chosen);
    EXPECT_NE(json.find("\"lambda_rule\":\"sure\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"lambda\":\"sure\""), std::string::npos) << "the options replay as sure: " << json;
    options.lambda_rule = gls::LambdaRule::given;
    options.patches.smooth.barycenter_weight = chosen.lambda;
    const gls::RunReport given = gls::smooth_file(path("in.ply"), path("given.ply"), options);
    EXPECT_EQ(given.lambda_rule, gls::LambdaRule::given);
    EXPECT_EQ(given.lambda, chosen.lambda);
    EXPECT_EQ(read(path("sure.ply")), read(path("given.ply")));
    options.lambda_rule = gls::LambdaRule::risk;
    options.mode = gls::RunMode::out_of_core;
    const std::string message = input_error([&] { gls::smooth_file(path("in.ply"), path("ooc.ply"), options); });
    EXPECT_NE(message.find("--lambda sure"), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(path("ooc.ply")));
    EXPECT_THROW(gls::partition_file(path("in.ply"), path("work"), options), gls::InputError);
}

// A scan whose confidence marks a noisier half: weighting by it comes closer to the clean
// surface than ignoring it, in core and out of core alike.
TEST_F(RunLayer, ConfidenceMarkingANoisierHalfImprovesTheResult) {
    gls::SynthOptions synth;
    synth.vertices = 20000;
    synth.noise = 0.1;
    const gls::SynthMeshes quiet = gls::make_synthetic(synth);
    synth.noise = 0.5;
    synth.seed = 2;
    const gls::SynthMeshes loud = gls::make_synthetic(synth);
    const std::uint64_t n = quiet.noisy.vertex_count();
    gls::PlyFile ply;
    gls::PlyElement vertices;
    vertices.name = "vertex";
    vertices.count = n;
    for (const char* name : {"x", "y", "z", "quality"})
        vertices.properties.push_back({name, gls::PlyType::float32, false, gls::PlyType::uint8, "", ""});
    for (std::uint64_t v = 0; v < n; ++v) {
        const bool noisy_half = quiet.clean.positions[3 * v] < 0;
        const gls::Mesh& source = noisy_half ? loud.noisy : quiet.noisy;
        float record[4] = {static_cast<float>(source.positions[3 * v]), static_cast<float>(source.positions[3 * v + 1]),
                           static_cast<float>(source.positions[3 * v + 2]), noisy_half ? 0.1f : 1.0f};
        const auto* bytes = reinterpret_cast<const std::uint8_t*>(record);
        vertices.data.insert(vertices.data.end(), bytes, bytes + sizeof record);
    }
    gls::PlyElement faces;
    faces.name = "face";
    faces.count = quiet.clean.face_count();
    faces.properties.push_back({"vertex_indices", gls::PlyType::int32, true, gls::PlyType::uint8, "", ""});
    for (std::uint64_t f = 0; f < faces.count; ++f) {
        faces.data.push_back(3);
        const auto* bytes = reinterpret_cast<const std::uint8_t*>(&quiet.clean.face_indices[3 * f]);
        faces.data.insert(faces.data.end(), bytes, bytes + 12);
    }
    ply.elements = {vertices, faces};
    gls::write_ply(ply, path("mixed.ply"), gls::PlyFormat::binary_little_endian);

    auto rms = [&](const std::string& file) {
        return gls::compare_meshes(gls::extract_mesh(gls::read_ply(file), file), quiet.clean).surface_rms_h;
    };
    gls::RunOptions options;
    gls::smooth_file(path("mixed.ply"), path("plain.ply"), options);
    options.confidence = "quality";
    gls::smooth_file(path("mixed.ply"), path("weighted.ply"), options);
    options.mode = gls::RunMode::out_of_core;
    options.patches.patch_vertices = 500;
    const gls::RunReport streamed = gls::smooth_file(path("mixed.ply"), path("streamed.ply"), options);
    EXPECT_GE(streamed.patches, 32u);
    const gls::RunOptions defaults;
    const gls::RunReport in_core = gls::smooth_file(path("mixed.ply"), path("again.ply"), defaults);
    EXPECT_DOUBLE_EQ(in_core.noise_h, streamed.noise_h) << "the noise estimate out of core is the in-core one";
    EXPECT_GT(in_core.noise_h, 0.1);
    EXPECT_LT(in_core.noise_h, 0.5);
    const double plain = rms(path("plain.ply")), weighted = rms(path("weighted.ply"));
    std::printf("RMS to the clean surface: input %.4f h, plain %.4f h, weighted %.4f h, out of core %.4f h\n",
                rms(path("mixed.ply")), plain, weighted, rms(path("streamed.ply")));
    EXPECT_LT(weighted, 0.95 * plain);
    EXPECT_NEAR(rms(path("streamed.ply")), weighted, 1e-4);
    // A half whose confidence is 0 throughout is still held by its data (at the floor weight):
    // nothing collapses, in core and out of core alike.
    gls::PlyFile zero = gls::read_ply(path("mixed.ply"));
    for (std::uint64_t v = 0; v < n; ++v) {
        float c;
        std::memcpy(&c, zero.elements[0].data.data() + std::ptrdiff_t{16} * static_cast<std::ptrdiff_t>(v) + 12, 4);
        if (c < 0.5f) {
            c = 0;
            std::memcpy(zero.elements[0].data.data() + std::ptrdiff_t{16} * static_cast<std::ptrdiff_t>(v) + 12, &c, 4);
        }
    }
    gls::write_ply(zero, path("zero.ply"), gls::PlyFormat::binary_little_endian);
    gls::RunOptions floor = options;
    floor.mode = gls::RunMode::in_core;
    gls::smooth_file(path("zero.ply"), path("zero_core.ply"), floor);
    floor.mode = gls::RunMode::out_of_core;
    gls::smooth_file(path("zero.ply"), path("zero_stream.ply"), floor);
    EXPECT_LT(rms(path("zero_core.ply")), 0.5 * rms(path("mixed.ply")));
    EXPECT_NEAR(rms(path("zero_stream.ply")), rms(path("zero_core.ply")), 1e-4);
    // A negative confidence is refused, naming the file and the vertex, in both modes.
    gls::PlyFile bad = gls::read_ply(path("mixed.ply"));
    float minus = -1;
    std::memcpy(bad.elements[0].data.data() + std::ptrdiff_t{16} * 123 + 12, &minus, 4);
    gls::write_ply(bad, path("bad.ply"), gls::PlyFormat::binary_little_endian);
    for (auto mode : {gls::RunMode::in_core, gls::RunMode::out_of_core}) {
        options.mode = mode;
        const std::string message = input_error([&] { gls::smooth_file(path("bad.ply"), path("o.ply"), options); });
        EXPECT_NE(message.find("bad.ply: vertex 123 has confidence"), std::string::npos) << message;
    }
    EXPECT_FALSE(fs::exists(path("o.ply")));
}
