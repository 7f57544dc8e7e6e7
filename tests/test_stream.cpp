// The patch driver against the exact in-core solve: many small patches, boundaries, features
// and fixed vertices crossing patches, small lambda with Schwarz passes, determinism.
#include <gtest/gtest.h>
#include <omp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>
#include <thread>

#include <unistd.h>

#include "core/geometry.h"
#include "meshes.h"
#include "solve/gls.h"
#include "stream/detail/passes.h"
#include "stream/detail/spill.h"
#include "stream/stream.h"
#include "tools/synth.h"

namespace {

double max_distance_h(const gls::Mesh& mesh, const std::vector<double>& a, const std::vector<double>& b) {
    double worst = 0;
    for (std::size_t v = 0; 3 * v < a.size(); ++v)
        worst = std::max(worst, std::sqrt(std::pow(a[3 * v] - b[3 * v], 2) + std::pow(a[3 * v + 1] - b[3 * v + 1], 2) +
                                          std::pow(a[3 * v + 2] - b[3 * v + 2], 2)));
    return worst / gls::mean_edge_length(mesh);
}

gls::SmoothResult exact(const gls::Mesh& mesh, const gls::Constraints& constraints, double lambda) {
    gls::SmoothOptions options;
    options.barycenter_weight = lambda;
    options.solver = gls::SolverKind::direct;
    return gls::smooth(mesh, constraints, options);
}

gls::PatchOptions patched(double lambda, std::uint64_t patch_vertices, int passes = 1) {
    gls::PatchOptions options;
    options.smooth.barycenter_weight = lambda;
    options.patch_vertices = patch_vertices;
    options.passes = passes;
    return options;
}

using test_meshes::synthetic;

TEST(Patches, AgreeWithTheExactSolveAtDefaultSettings) {
    for (auto shape : {gls::SynthShape::torus, gls::SynthShape::sheet, gls::SynthShape::cube}) {
        const auto meshes = synthetic(shape, 60000);
        const auto reference = exact(meshes.noisy, {}, 0.05);
        gls::StreamReport report;
        const auto result = gls::smooth_patches(meshes.noisy, {}, patched(0.05, 1500), &report);
        EXPECT_GE(report.patches, 32u);
        const double error = max_distance_h(meshes.noisy, result.positions, reference.positions);
        EXPECT_LT(error, 1e-4) << "shape " << int(shape) << ", " << report.patches << " patches, " << report.halo_rings
                               << " rings";
        std::printf("shape %d: %llu patches, %d rings, max error %.2e h\n", int(shape),
                    static_cast<unsigned long long>(report.patches), report.halo_rings, error);
        EXPECT_EQ(result.boundary_vertices, reference.boundary_vertices);
    }
}

TEST(Patches, SmallLambdaConvergesWithSchwarzPasses) {
    const auto meshes = synthetic(gls::SynthShape::torus, 60000);
    const auto reference = exact(meshes.noisy, {}, 0.01);
    gls::StreamReport report;
    const auto one = gls::smooth_patches(meshes.noisy, {}, patched(0.01, 1500, 1), &report);
    const auto two = gls::smooth_patches(meshes.noisy, {}, patched(0.01, 1500, 2), &report);
    EXPECT_GE(report.patches, 32u);
    const double error_one = max_distance_h(meshes.noisy, one.positions, reference.positions);
    const double error_two = max_distance_h(meshes.noisy, two.positions, reference.positions);
    EXPECT_LT(error_one, 1e-4) << "default halo at lambda 0.01";
    EXPECT_LT(error_two, 1e-4) << "two passes";
    EXPECT_LE(error_two, error_one);
    // A halo far too small for one pass still converges with passes.
    gls::PatchOptions thin = patched(0.01, 1500, 1);
    thin.halo_rings = 6;
    const double thin1 =
        max_distance_h(meshes.noisy, gls::smooth_patches(meshes.noisy, {}, thin).positions, reference.positions);
    thin.passes = 6;
    const double thin6 =
        max_distance_h(meshes.noisy, gls::smooth_patches(meshes.noisy, {}, thin).positions, reference.positions);
    EXPECT_LT(thin6, 0.1 * thin1) << thin1 << " -> " << thin6;
    std::printf("lambda 0.01: default halo %.2e h, 2 passes %.2e h; 6 rings: 1 pass %.2e h, 6 passes %.2e h\n",
                error_one, error_two, thin1, thin6);
}

TEST(Patches, FeaturesFixedVerticesAndAbsurdlySmallPatches) {
    const auto meshes = synthetic(gls::SynthShape::sheet, 6000);
    const std::uint64_t n = meshes.noisy.vertex_count();
    gls::Constraints constraints;
    constraints.feature.assign(n, 0);
    constraints.fixed.assign(n, 0);
    for (std::uint64_t v = 0; v < n; v += 37) constraints.feature[v] = 1;
    for (std::uint64_t v = 5; v < n; v += 101) constraints.fixed[v] = 1;
    const auto reference = exact(meshes.noisy, constraints, 0.05);
    gls::StreamReport report;
    const auto result = gls::smooth_patches(meshes.noisy, constraints, patched(0.05, 40), &report);
    EXPECT_GE(report.patches, 100u);
    EXPECT_LT(max_distance_h(meshes.noisy, result.positions, reference.positions), 1e-4)
        << report.patches << " patches";
    for (std::uint64_t v = 0; v < n; ++v) {
        if (!constraints.fixed[v]) continue;
        for (int c = 0; c < 3; ++c) EXPECT_EQ(result.positions[3 * v + c], meshes.noisy.positions[3 * v + c]);
    }
}

TEST(Patches, NonManifoldInput) {
    const gls::Mesh mesh = test_meshes::non_manifold();
    const auto reference = exact(mesh, {}, 0.1);
    const auto result = gls::smooth_patches(mesh, {}, patched(0.1, 2));
    EXPECT_LT(max_distance_h(mesh, result.positions, reference.positions), 1e-4);
}

TEST(Patches, IdenticalForAnyThreadCount) {
    const auto meshes = synthetic(gls::SynthShape::eight, 30000);
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const auto serial = gls::smooth_patches(meshes.noisy, {}, patched(0.05, 2000));
    omp_set_num_threads(std::max(2, threads));
    const auto parallel = gls::smooth_patches(meshes.noisy, {}, patched(0.05, 2000));
    omp_set_num_threads(threads);
    EXPECT_EQ(serial.positions, parallel.positions);
}

TEST(Patches, RealScansAgreeWithTheExactSolve) {
    int found = 0;
    for (const std::string name : {"bunny_zipper_res2.ply", "raw_bunny_bun000.ply", "dragon_vrip_res3.ply"}) {
        const std::string path = std::string(GLS_SHARED_DATA) + "/" + name;
        if (!std::ifstream(path)) continue;
        ++found;
        const gls::Mesh mesh = gls::extract_mesh(gls::read_ply(path), path);
        const auto reference = exact(mesh, {}, 0.05);
        gls::StreamReport report;
        const auto result = gls::smooth_patches(mesh, {}, patched(0.05, mesh.vertex_count() / 40), &report);
        EXPECT_GE(report.patches, 32u);
        const double error = max_distance_h(mesh, result.positions, reference.positions);
        EXPECT_LT(error, 1e-4) << name;
        std::printf("%s: %llu patches, max error %.2e h\n", name.c_str(),
                    static_cast<unsigned long long>(report.patches), error);
    }
    if (found == 0) GTEST_SKIP() << "shared data not present in " << GLS_SHARED_DATA;
}

}  // namespace

namespace {

// Valid but hard input: every solver path must finish with finite positions.
TEST(HardInput, DegenerateButValidMeshesSmoothWithoutNaN) {
    using test_meshes::from;
    std::vector<std::pair<std::string, gls::Mesh>> meshes;
    meshes.push_back(
        {"duplicate vertices", from({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 1, 1, 0}, {{0, 1, 2}, {1, 4, 3}})});
    meshes.push_back({"zero-area and repeated faces",
                      from({0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0}, {{0, 1, 2}, {0, 1, 3}, {0, 1, 3}, {1, 2, 3}})});
    meshes.push_back(
        {"valence 1 (a face with a repeated corner)", from({0, 0, 0, 1, 0, 0, 0, 1, 0}, {{0, 1, 1}, {0, 1, 2}})});
    {
        std::vector<double> p = {0, 0, 0.1};
        std::vector<std::vector<std::uint32_t>> faces;
        for (int k = 0; k < 500; ++k) {
            p.push_back(std::cos(2 * M_PI * k / 500));
            p.push_back(std::sin(2 * M_PI * k / 500));
            p.push_back(0.01 * (k % 3));
            faces.push_back({0, static_cast<std::uint32_t>(1 + k), static_cast<std::uint32_t>(1 + (k + 1) % 500)});
        }
        meshes.push_back({"valence 500", from(p, faces)});
    }
    meshes.push_back({"lone vertex", from({1, 2, 3}, {})});
    meshes.push_back({"vertices without faces", from({1, 2, 3, 4, 5, 6}, {})});
    meshes.push_back({"one face", test_meshes::triangle()});
    meshes.push_back({"only boundary", test_meshes::strip(5)});
    meshes.push_back({"empty", from({}, {})});
    for (const auto& [name, mesh] : meshes)
        for (auto weights : {gls::LaplacianWeights::uniform, gls::LaplacianWeights::cotangent,
                             gls::LaplacianWeights::edge_length, gls::LaplacianWeights::smoothed_cotangent})
            for (int mode = 0; mode < 3; ++mode) {
                gls::PatchOptions options = patched(0.05, 2);
                options.smooth.weights = weights;
                options.smooth.solver = mode == 1 ? gls::SolverKind::direct : gls::SolverKind::conjugate_gradient;
                const auto result =
                    mode == 2 ? gls::smooth_patches(mesh, {}, options) : gls::smooth(mesh, {}, options.smooth);
                ASSERT_EQ(result.positions.size(), mesh.positions.size()) << name;
                for (double p : result.positions) ASSERT_TRUE(std::isfinite(p)) << name << " mode " << mode;
            }
}

}  // namespace

namespace {

// A PLY file of `mesh` with double positions (so the output holds the solve's bits), float
// normals to be recomputed, and a colour.
gls::PlyFile with_normals(const gls::Mesh& mesh) {
    gls::PlyFile ply;
    gls::PlyElement vertices;
    vertices.name = "vertex";
    vertices.count = mesh.vertex_count();
    for (const char* name : {"x", "y", "z", "nx", "ny", "nz"}) {
        gls::PlyProperty p;
        p.name = name;
        p.type = name[0] == 'n' ? gls::PlyType::float32 : gls::PlyType::float64;
        vertices.properties.push_back(p);
    }
    gls::PlyProperty red;
    red.name = "red";
    red.type = gls::PlyType::uint8;
    vertices.properties.push_back(red);
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v) {
        const auto* xyz = reinterpret_cast<const std::uint8_t*>(&mesh.positions[3 * v]);
        vertices.data.insert(vertices.data.end(), xyz, xyz + 3 * sizeof(double));
        vertices.data.insert(vertices.data.end(), 3 * sizeof(float), 0);
        vertices.data.push_back(static_cast<std::uint8_t>(v % 251));
    }
    gls::PlyElement faces;
    faces.name = "face";
    faces.count = mesh.face_count();
    gls::PlyProperty list;
    list.name = "vertex_indices";
    list.is_list = true;
    list.count_type = gls::PlyType::uint8;
    list.type = gls::PlyType::int32;
    faces.properties.push_back(list);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        faces.data.push_back(static_cast<std::uint8_t>(mesh.face_offsets[f + 1] - mesh.face_offsets[f]));
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
            const auto index = static_cast<std::int32_t>(mesh.face_indices[c]);
            const auto* bytes = reinterpret_cast<const std::uint8_t*>(&index);
            faces.data.insert(faces.data.end(), bytes, bytes + 4);
        }
    }
    ply.elements = {vertices, faces};
    return ply;
}

}  // namespace

// Buckets and FileWriter hand full buffers to a writing thread: each file must still get its
// records in the order they were added, across many flushes, and a write that fails must
// surface in the caller with the file's name (a full disk: SmallDisk in test_safety.cpp).
TEST(Stream, BucketsWriteEveryRecordInOrderAndReportTheirErrors) {
    namespace fs = std::filesystem;
    const fs::path directory = fs::temp_directory_path() / ("gls-buckets-" + std::to_string(::getpid()));
    fs::create_directories(directory);
    constexpr std::uint32_t buckets = 7, records = 200000;
    {
        gls::stream_detail::Buckets out(directory.string(), "rec", buckets, 4096);
        for (std::uint32_t r = 0; r < records; ++r) out.add(r * 2654435761u % buckets, &r, sizeof r);
        out.finish();
    }
    std::uint64_t seen = 0;
    for (std::uint32_t b = 0; b < buckets; ++b) {
        const std::vector<std::uint32_t> got = gls::stream_detail::read_records<std::uint32_t>(
            gls::stream_detail::patch_path(directory.string(), b, "rec"));
        std::vector<std::uint32_t> expected;
        for (std::uint32_t r = 0; r < records; ++r)
            if (r * 2654435761u % buckets == b) expected.push_back(r);
        EXPECT_EQ(got, expected) << "bucket " << b;
        seen += got.size();
    }
    EXPECT_EQ(seen, records);
    // A FileWriter's blocks (256 KiB) behind it likewise: written in uneven pieces, read back whole.
    const std::string file = (directory / "values.bin").string();
    std::vector<std::uint32_t> values(900001);
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<std::uint32_t>(i * 2654435761u);
    {
        gls::stream_detail::FileWriter out(file);
        for (std::size_t at = 0; at < values.size();) {
            const std::size_t take = std::min<std::size_t>(values.size() - at, 1 + at % 70001);
            out.write(&values[at], take * sizeof(std::uint32_t));
            at += take;
        }
        out.close();
    }
    EXPECT_EQ(gls::stream_detail::read_records<std::uint32_t>(file), values);
    fs::remove_all(directory);

    const std::string missing = (directory / "missing").string();
    try {
        gls::stream_detail::Buckets out(missing, "rec", 1, 4096);
        for (std::uint32_t r = 0; r < 10000; ++r) out.add(0, &r, sizeof r);
        out.finish();
        ADD_FAILURE() << "no error for a directory that does not exist";
    } catch (const gls::IoError& e) {
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    }
}

// Out of core, the noise sample keeps each sample's faces and enough of its neighbours' to give
// every residual the whole mesh's bits. On the fans, hubs of hundreds of faces sit beside
// samples without being ones; the route pass keeps noise_crossed_faces + 1 of their faces, which
// tells the fits not to cross them.
TEST(Stream, TheNoiseSampleGivesEachResidualTheWholeMeshsBits) {
    const auto file = std::filesystem::temp_directory_path() / ("gls-noise-" + std::to_string(::getpid()) + ".bin");
    std::vector<gls::Mesh> meshes;
    for (auto shape : {gls::SynthShape::cylinder, gls::SynthShape::plate, gls::SynthShape::torus})
        meshes.push_back(synthetic(shape, 45000).noisy);
    // A hub (vertex 1, 200 faces) of which only the first face holds a sample (vertex 0; every
    // other vertex of the fan is odd, and the stride is 2): the faces kept for it are the ones
    // counted for it, and with one fewer the fits would cross it.
    gls::Mesh fan;
    fan.positions.assign(std::size_t{3} * 45000, 0.0);
    auto place = [&fan](std::size_t v, double angle, double radius) {
        fan.positions[3 * v] = radius * std::cos(angle);
        fan.positions[3 * v + 1] = radius * std::sin(angle);
        fan.positions[3 * v + 2] = 0.01 * std::sin(7 * angle);
    };
    place(0, -0.02, 1.2);
    for (std::uint32_t k = 0; k <= 200; ++k) place(3 + 2 * k, 0.03 * k, 1.0);
    fan.face_offsets.push_back(0);
    for (std::uint32_t k = 0; k <= 200; ++k) {
        fan.face_indices.insert(fan.face_indices.end(), {1, k == 0 ? 0u : 1 + 2 * k, 3 + 2 * k});
        fan.face_offsets.push_back(fan.face_indices.size());
    }
    meshes.push_back(fan);
    std::uint64_t hubs_beside_samples = 0;
    for (std::size_t shape = 0; shape < meshes.size(); ++shape) {
        const gls::Mesh& mesh = meshes[shape];
        const std::uint64_t n = mesh.vertex_count(), stride = gls::noise_sample_stride(n);
        ASSERT_GT(stride, 1u);
        const gls::VertexFaces incidence = gls::vertex_faces(mesh);
        auto corners = [&mesh](std::uint64_t f) { return &mesh.face_indices[mesh.face_offsets[f]]; };
        auto count = [&mesh](std::uint64_t f) {
            return static_cast<std::uint32_t>(mesh.face_offsets[f + 1] - mesh.face_offsets[f]);
        };
        for (std::uint64_t v = 0; v < n; ++v) {
            const std::uint64_t begin = incidence.offsets[v], end = incidence.offsets[v + 1];
            if (v % stride == 0 || end - begin <= gls::noise_crossed_faces) continue;
            bool beside = false;
            for (std::uint64_t k = begin; k < end; ++k)
                for (std::uint32_t c = 0; c < count(incidence.faces[k]); ++c)
                    beside = beside || corners(incidence.faces[k])[c] % stride == 0;
            hubs_beside_samples += beside;
        }
        gls::stream_detail::NoiseSampler sampler(n);
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f) sampler.read_face(corners(f), count(f));
        sampler.end_of_read();
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f) sampler.route_face(corners(f), count(f));
        std::ofstream(file, std::ios::binary)
            .write(reinterpret_cast<const char*>(mesh.positions.data()),
                   static_cast<std::streamsize>(mesh.positions.size() * sizeof(double)));
        const auto residuals = sampler.residuals(file.string());
        std::size_t k = 0, mismatches = 0;
        for (std::uint32_t v = 0; v < n; v += static_cast<std::uint32_t>(stride)) {
            if (incidence.offsets[v + 1] == incidence.offsets[v]) continue;
            ASSERT_LT(k, residuals.size());
            ASSERT_EQ(residuals[k].first, v);
            const double expected = gls::noise_residual(mesh, incidence, v), found = residuals[k++].second;
            mismatches += !(found == expected || (std::isnan(found) && std::isnan(expected)));
        }
        EXPECT_EQ(k, residuals.size());
        EXPECT_EQ(mismatches, 0u) << "mesh " << shape << ", of " << k << " samples";
    }
    std::filesystem::remove(file);
    EXPECT_GT(hubs_beside_samples, 1u);
}

// The stream passes read one chunk ahead on a thread of their own: the faces must come in file
// order, decoded as append_faces() decodes them, and a bad face must stop the reading where
// it is, after every chunk before it was handed out.
TEST(Stream, ChunksReadAheadComeInOrderAndStopAtABadFace) {
    gls::Mesh mesh = synthetic(gls::SynthShape::sphere, 80000).noisy;
    const std::uint64_t faces = mesh.face_count(), bad = 150000;
    ASSERT_GT(faces, bad + 1);
    const auto directory = std::filesystem::temp_directory_path() / ("gls-chunks-" + std::to_string(::getpid()));
    std::filesystem::create_directories(directory);
    const std::string good = (directory / "good.ply").string(), broken = (directory / "broken.ply").string();
    gls::write_ply(with_normals(mesh), good, gls::PlyFormat::binary_little_endian);
    mesh.face_indices[3 * bad + 1] = static_cast<std::uint32_t>(mesh.vertex_count() + 5);
    gls::write_ply(with_normals(mesh), broken, gls::PlyFormat::binary_little_endian);
    mesh.face_indices[3 * bad + 1] = static_cast<std::uint32_t>(0);

    const gls::Mesh expected = gls::extract_mesh(gls::read_ply(good), good);
    std::vector<std::uint32_t> corners;
    std::uint64_t vertices_seen = 0;
    gls::stream_detail::for_each_chunk(good, 1, mesh.vertex_count(), good, [&](const gls::stream_detail::ReadChunk& c) {
        if (c.element == 0) vertices_seen += c.records.count;
        auto take = [&](const std::uint32_t* f, std::uint32_t k) { corners.insert(corners.end(), f, f + k); };
        if (c.element == 1) gls::stream_detail::visit_faces(c, take);
    });
    EXPECT_EQ(vertices_seen, mesh.vertex_count());
    EXPECT_EQ(corners, expected.face_indices);

    std::uint64_t before_error = 0;
    try {
        gls::stream_detail::for_each_face(broken, 1, broken, mesh.vertex_count(),
                                          [&](const std::uint32_t*, std::uint32_t) { ++before_error; });
        ADD_FAILURE() << "no error for face " << bad;
    } catch (const gls::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("face " + std::to_string(bad) + " refers to vertex"), std::string::npos)
            << e.what();
    }
    EXPECT_EQ(before_error, bad / gls::stream_detail::chunk_records * gls::stream_detail::chunk_records);
    std::filesystem::remove_all(directory);
}

// In-core = out-of-core with absurdly small buffers: a 64 KiB budget makes every cache one
// block, every bucket buffer 4 KiB, and the blend and normal passes run over hundreds of
// vertex ranges; the output bytes must not change, and the normals must be exactly those the
// in-core writer computes from the same positions.
TEST(Stream, TinyBuffersGiveTheSameBytes) {
    const auto meshes = synthetic(gls::SynthShape::sheet, 20000);
    const auto directory = std::filesystem::temp_directory_path() / ("gls-tiny-" + std::to_string(::getpid()));
    std::filesystem::create_directories(directory);
    const std::string in = (directory / "in.ply").string();
    const gls::PlyFile input = with_normals(meshes.noisy);
    gls::write_ply(input, in, gls::PlyFormat::binary_little_endian);
    std::vector<std::string> outputs;
    for (std::uint64_t budget : {0ull, 64ull << 10}) {
        gls::StreamOptions options;
        options.patches = patched(0.05, 500);
        options.memory_budget = budget;
        options.work_directory = directory.string();
        outputs.push_back((directory / ("out-" + std::to_string(budget) + ".ply")).string());
        const gls::StreamReport report = gls::smooth_stream(in, outputs.back(), options);
        EXPECT_GE(report.patches, 32u);
        EXPECT_GT(report.boundary_vertices, 0u);
    }
    std::ifstream a(outputs[0], std::ios::binary), b(outputs[1], std::ios::binary);
    const std::string bytes_a((std::istreambuf_iterator<char>(a)), {}),
        bytes_b((std::istreambuf_iterator<char>(b)), {});
    EXPECT_EQ(bytes_a, bytes_b);
    const gls::PlyFile output = gls::read_ply(outputs[0]);
    gls::PlyFile expected = input;
    const gls::Mesh mesh = gls::extract_mesh(input, "in");
    gls::store_positions(expected, mesh, gls::extract_mesh(output, "out").positions);
    EXPECT_EQ(output.elements[0].data, expected.elements[0].data)
        << "normals and colours as the in-core writer has them";
    EXPECT_EQ(output.elements[1].data, input.elements[1].data);
    const auto reference = exact(meshes.noisy, {}, 0.05);
    EXPECT_LT(max_distance_h(meshes.noisy, gls::extract_mesh(output, "out").positions, reference.positions), 1e-4);
    std::filesystem::remove_all(directory);
}

namespace {

// Confidence weights and features crossing 32+ patches: the exact solve's result.
// The crease rows are not in the direct solver: the reference is CG in core at 1e-12.
TEST(Patches, CreasesAgreeWithTheInCoreSolve) {
    const auto meshes = synthetic(gls::SynthShape::cube, 20000);
    gls::SmoothOptions in_core;
    in_core.smooth_creases = true;
    in_core.tolerance = 1e-12;
    const auto reference = gls::smooth(meshes.noisy, {}, in_core);
    ASSERT_GT(reference.crease_sides, 0u);
    gls::PatchOptions options = patched(0.05, 2500);
    options.smooth.smooth_creases = true;
    gls::StreamReport report;
    const auto result = gls::smooth_patches(meshes.noisy, {}, options, &report);
    EXPECT_GE(report.patches, 8u);
    EXPECT_EQ(report.halo_rings, gls::default_halo_rings(0.05) + gls::crease_rings(options.smooth.creases) + 1);
    EXPECT_LT(max_distance_h(meshes.noisy, result.positions, reference.positions), 1e-4);
}

TEST(Patches, ConfidenceAndFeaturesAgreeWithTheExactSolve) {
    const auto meshes = synthetic(gls::SynthShape::torus, 40000);
    const std::uint64_t n = meshes.noisy.vertex_count();
    gls::Constraints constraints;
    constraints.confidence.resize(n);
    constraints.feature.assign(n, 0);
    std::mt19937 random(5);
    std::uniform_real_distribution<double> spread(0.2, 2.0);
    double sum = 0;
    for (std::uint64_t v = 0; v < n; ++v) sum += constraints.confidence[v] = spread(random);
    for (double& c : constraints.confidence) c /= sum / static_cast<double>(n);
    for (std::uint64_t v = 0; v < n; v += 50) constraints.feature[v] = 1;
    const auto reference = exact(meshes.noisy, constraints, 0.05);
    gls::StreamReport report;
    const auto result = gls::smooth_patches(meshes.noisy, constraints, patched(0.05, 1200), &report);
    EXPECT_GE(report.patches, 32u);
    EXPECT_LT(max_distance_h(meshes.noisy, result.positions, reference.positions), 1e-4);
    // The weights change the result: this is not the unweighted solve.
    const auto unweighted = exact(meshes.noisy, {{}, constraints.feature, {}, {}}, 0.05);
    EXPECT_GT(max_distance_h(meshes.noisy, unweighted.positions, reference.positions), 1e-3);
}

}  // namespace

TEST(Stream, PatchMemoryKeepsPatchesWithinItsLimitWithoutDeadlock) {
    using namespace std::chrono_literals;
    gls::stream_detail::PatchMemory memory(100);
    const std::uint64_t first = memory.admit(150);  // alone: larger than the limit, it still runs
    std::atomic<int> stage{0};
    auto second = std::async(std::launch::async, [&] {
        const std::uint64_t ticket = memory.admit(30);
        stage = 1;
        memory.resize(ticket, 30, 60);
        stage = 2;
        memory.release(ticket, 60);
    });
    std::this_thread::sleep_for(50ms);
    EXPECT_EQ(stage, 0) << "150 + 30 bytes are over the limit";
    memory.resize(first, 150, 60);  // 60 held: 30 more fit
    while (stage == 0) std::this_thread::yield();
    std::this_thread::sleep_for(50ms);
    EXPECT_EQ(stage, 1) << "60 + 60 bytes do not fit beside the first's 60";
    EXPECT_EQ(memory.held(), 90u);
    // Both want more than fits: the oldest goes past the limit, so neither waits for the other.
    memory.resize(first, 60, 90);
    EXPECT_EQ(memory.held(), 120u);
    memory.release(first, 90);
    ASSERT_EQ(second.wait_for(10s), std::future_status::ready) << "deadlock";
    EXPECT_EQ(stage, 2);
    EXPECT_EQ(memory.held(), 0u);

    // The oldest waits while another patch runs that will release room.
    const std::uint64_t a = memory.admit(50), b = memory.admit(40);
    auto grow = std::async(std::launch::async, [&] { memory.resize(a, 50, 80); });
    EXPECT_EQ(grow.wait_for(50ms), std::future_status::timeout) << "90 + 30 bytes are over the limit";
    memory.release(b, 40);
    ASSERT_EQ(grow.wait_for(10s), std::future_status::ready) << "deadlock";
    EXPECT_EQ(memory.held(), 80u);
    memory.release(a, 80);
}

TEST(Stream, RoutedVerticesPerPatchHoldEachCoreAndSplitsCanBeRedone) {
    const auto meshes = synthetic(gls::SynthShape::torus, 20000);
    const std::vector<double>& p = meshes.noisy.positions;
    double lo[3] = {p[0], p[1], p[2]}, hi[3] = {p[0], p[1], p[2]};
    for (std::size_t i = 0; i < p.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], p[i]);
        hi[i % 3] = std::max(hi[i % 3], p[i]);
    }
    const double h = gls::mean_edge_length(meshes.noisy);
    gls::SpatialPartition partition(lo, hi, 20000, 5000, 3 * h, 6 * h);
    partition.count(p.data(), 20000);
    for (const std::uint64_t size : {5000u, 2000u}) {
        const std::uint32_t patches = partition.split(size);
        EXPECT_EQ(patches, 20000 / size);
        partition.set_halo(12 * h);
        const std::vector<std::uint64_t> routed = partition.routed_per_patch();
        ASSERT_EQ(routed.size(), patches);
        // What routing copies to each patch: every vertex to every patch near its voxel.
        std::vector<std::uint64_t> cores(patches, 0), copies(patches, 0);
        for (std::size_t v = 0; v < 20000; ++v) {
            const std::uint32_t voxel = partition.voxel_of(&p[3 * v]);
            ++cores[partition.patch_of_voxel(voxel)];
            const auto [near, count] = partition.near(voxel);
            for (std::size_t j = 0; j < count; ++j) ++copies[near[j]];
        }
        EXPECT_EQ(routed, copies);
        for (std::uint32_t q = 0; q < patches; ++q) EXPECT_GT(routed[q], cores[q]) << "patch " << q << " has a halo";
    }
}

TEST(Stream, DefaultPatchesUnderATightBudgetFitTwoAtATime) {
    const auto meshes = synthetic(gls::SynthShape::torus, 60000);
    const auto directory = std::filesystem::temp_directory_path() / ("gls-fit-" + std::to_string(::getpid()));
    std::filesystem::create_directories(directory);
    const std::string in = (directory / "in.ply").string();
    gls::write_ply(with_normals(meshes.noisy), in, gls::PlyFormat::binary_little_endian);
    gls::StreamOptions options;
    options.patches.smooth.barycenter_weight = 0.5;  // a halo of 7 rings
    options.memory_budget = 48ull << 20;
    options.work_directory = directory.string();
    options.keep_work = true;
    const gls::StreamReport report = gls::smooth_stream(in, (directory / "out.ply").string(), options);
    const gls::stream_detail::Manifest manifest = gls::stream_detail::load_manifest(report.work_directory);
    const gls::stream_detail::WorkBudget budget(options.memory_budget, manifest.settings.smooth);
    // Without halos 48M would hold patches of 60000 / 4; with them they are smaller.
    EXPECT_GT(report.patches, 4u);
    EXPECT_LT(report.patch_vertices, 15000u);
    EXPECT_GT(report.patch_vertices, 1000u);
    EXPECT_TRUE(budget.fits_two_patches(manifest.settings.patch_bytes)) << manifest.settings.patch_bytes;
    EXPECT_LT(max_distance_h(meshes.noisy,
                             gls::extract_mesh(gls::read_ply((directory / "out.ply").string()), "out").positions,
                             exact(meshes.noisy, {}, 0.5).positions),
              1e-4);
    std::filesystem::remove_all(directory);
    std::filesystem::remove_all(report.work_directory);
}
