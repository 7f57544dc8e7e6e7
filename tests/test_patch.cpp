// The per-patch mathematics of the out-of-core driver, in memory, without spill files: rings,
// the held rim, blend weights and the boundary sides each patch finds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <set>

#include "meshes.h"
#include "stream/detail/patch.h"
#include "stream/stream.h"

namespace {

using namespace gls::stream_detail;
using namespace test_meshes;

// A patch holding the whole of `mesh`, with the vertices in [core_begin, core_end) as core.
PatchInput whole(const gls::Mesh& mesh, std::uint32_t core_begin, std::uint32_t core_end) {
    PatchInput input;
    input.mesh = mesh;
    for (std::uint32_t v = 0; v < mesh.vertex_count(); ++v) {
        VertexRecord record{v, v >= core_begin && v < core_end ? home_flag : 0u, {}};
        for (int c = 0; c < 3; ++c) record.position[c] = mesh.positions[3 * v + c];
        input.vertices.push_back(record);
    }
    input.truncated.assign(mesh.vertex_count(), 0);
    return input;
}

std::vector<std::uint8_t> core_of(const PatchInput& input) {
    std::vector<std::uint8_t> core;
    for (const VertexRecord& v : input.vertices) core.push_back((v.flags & home_flag) != 0);
    return core;
}

// Graph distance from the core, vertices adjacent when they share a face: what the rings are.
std::vector<int> distances(const gls::Mesh& mesh, const std::vector<std::uint8_t>& core) {
    const std::uint64_t n = mesh.vertex_count();
    std::vector<std::set<std::uint32_t>> next(n);
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
        for (std::uint64_t a = mesh.face_offsets[f]; a < mesh.face_offsets[f + 1]; ++a)
            for (std::uint64_t b = mesh.face_offsets[f]; b < mesh.face_offsets[f + 1]; ++b)
                next[mesh.face_indices[a]].insert(mesh.face_indices[b]);
    std::vector<int> distance(n, -1);
    std::deque<std::uint32_t> queue;
    for (std::uint32_t v = 0; v < n; ++v)
        if (core[v]) {
            distance[v] = 0;
            queue.push_back(v);
        }
    while (!queue.empty()) {
        const std::uint32_t v = queue.front();
        queue.pop_front();
        for (std::uint32_t u : next[v])
            if (distance[u] < 0) {
                distance[u] = distance[v] + 1;
                queue.push_back(u);
            }
    }
    return distance;
}

TEST(PatchMath, RingsAreFaceStepDistancesFromTheCore) {
    for (const gls::Mesh& mesh : {strip(60), mixed_grid(12), non_manifold()}) {
        const std::uint32_t n = static_cast<std::uint32_t>(mesh.vertex_count());
        const PatchInput input = whole(mesh, n / 3, n / 3 + std::max(1u, n / 6));
        const std::vector<int> expected = distances(mesh, core_of(input));
        for (int max_ring : {0, 1, 3, 7}) {
            const auto ring = patch_rings(mesh, gls::vertex_faces(mesh), core_of(input), max_ring);
            for (std::uint32_t v = 0; v < n; ++v)
                EXPECT_EQ(ring[v], expected[v] >= 0 && expected[v] <= max_ring ? expected[v] : -1)
                    << "vertex " << v << " max_ring " << max_ring;
        }
    }
}

TEST(PatchMath, BlendWeightsFallFromOneAtTheCoreToZeroBeyondTheBlendRings) {
    for (int blend_rings : {1, 2, 5, 12}) {
        EXPECT_DOUBLE_EQ(blend_weight(0, blend_rings), 1.0);
        EXPECT_NEAR(blend_weight(blend_rings + 1, blend_rings), 0.0, 1e-15);
        for (int r = 1; r <= blend_rings; ++r) {
            EXPECT_GT(blend_weight(r, blend_rings), 0.0);
            EXPECT_LT(blend_weight(r, blend_rings), blend_weight(r - 1, blend_rings));
        }
    }
}

// Overlapping patches on a strip, as the driver makes them: every vertex receives weight, the
// normalised weights sum to one, and a field every patch agrees on is blended exactly.
TEST(PatchMath, BlendIsAPartitionOfUnityOverOverlappingPatchesOnAStrip) {
    const gls::Mesh mesh = strip(100);
    const std::uint32_t n = static_cast<std::uint32_t>(mesh.vertex_count());
    Settings settings;
    settings.rings = 8;
    settings.blend_rings = 2;
    const std::vector<std::uint32_t> cuts = {0, 50, 90, 140, n};
    std::map<std::uint32_t, std::vector<double>> weights;  // vertex -> one weight per patch reaching it
    BlendRange range(0, n, settings.blend_rings);
    for (std::size_t q = 0; q + 1 < cuts.size(); ++q) {
        const PatchInput input = whole(mesh, cuts[q], cuts[q + 1]);
        const gls::VertexFaces incidence = gls::vertex_faces(input.mesh);
        const auto ring = patch_rings(input.mesh, incidence, core_of(input), settings.rings + 1);
        const PatchSystem system = patch_system(input, incidence, ring, Boundary{}, {}, settings);
        // Every patch "solves" to the same field: the blend must give it back exactly.
        std::vector<double> field(3 * system.region.size());
        for (std::size_t k = 0; k < system.region.size(); ++k)
            for (int c = 0; c < 3; ++c) field[3 * k + c] = std::sin(system.region[k] + c);
        for (const ResultRecord& record : patch_contributions(input, system, ring, field, settings.blend_rings)) {
            weights[record.id].push_back(blend_weight(record.ring(), settings.blend_rings));
            EXPECT_EQ(record.ring(), ring[record.id]);
            EXPECT_LE(record.ring(), settings.blend_rings);
            range.add(record);
        }
    }
    ASSERT_EQ(weights.size(), n);
    for (const auto& [v, list] : weights) {
        double total = 0;
        for (double w : list) total += w;
        double normalised = 0;
        for (double w : list) normalised += w / total;
        EXPECT_NEAR(normalised, 1.0, 1e-15) << v;
        EXPECT_GE(total, 1.0) << "vertex " << v << " has its home patch at weight 1";
    }
    const std::vector<double>& blended = range.finish();
    for (std::uint32_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(blended[3 * v + c], std::sin(v + c), 1e-15) << v;
}

TEST(PatchMath, BlendRefusesAVertexNoPatchReached) {
    BlendRange range(10, 3, 1);
    range.add(ResultRecord{10, ResultRecord::pack(0, false), {1, 2, 3}});
    range.add(ResultRecord{12, ResultRecord::pack(1, false), {1, 2, 3}});
    EXPECT_THROW(range.finish(), gls::Error);
    // A ring past the blend's is refused, not read past its weights.
    BlendRange fresh(10, 3, 1);
    EXPECT_THROW(fresh.add(ResultRecord{11, ResultRecord::pack(2, false), {1, 2, 3}}), gls::Error);
}

// Patches that disagree: each contribution weighs the half cosine of its ring, 1 at the core
// (ring 0), 3/4 one ring out and 1/4 two rings out of a 2-ring blend.
TEST(PatchMath, BlendWeighsEachContributionByItsRing) {
    BlendRange range(0, 2, 2);
    range.add(ResultRecord{0, ResultRecord::pack(0, false), {1, 1, 1}});
    range.add(ResultRecord{0, ResultRecord::pack(1, false), {4, 4, 4}});
    range.add(ResultRecord{1, ResultRecord::pack(2, false), {8, 8, 8}});
    range.add(ResultRecord{1, ResultRecord::pack(1, false), {0, 0, 0}});
    const std::vector<double>& blended = range.finish();
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(blended[c], (1 * 1 + 0.75 * 4) / 1.75, 1e-15);
        EXPECT_NEAR(blended[3 + c], (0.25 * 8 + 0.75 * 0) / 1.0, 1e-15);
    }
}

TEST(PatchMath, HeldPositionsAreCopiedExactlyAndOutweighTheMean) {
    BlendRange range(0, 1, 2);
    range.add(ResultRecord{0, ResultRecord::pack(0, false), {5, 5, 5}});
    range.add(ResultRecord{0, ResultRecord::pack(2, true), {1, 2, 3}});
    const std::vector<double>& blended = range.finish();
    EXPECT_EQ(blended, (std::vector<double>{1, 2, 3}));
}

// The rim (rings R and R + 1) is held at the previous pass's positions, fixed vertices at
// their own and boundary vertices at the boundary solve's; those two are copied exactly.
TEST(PatchMath, TheRimFixedAndBoundaryVerticesAreHeldWhereTheyBelong) {
    const gls::Mesh mesh = strip(40);
    PatchInput input = whole(mesh, 30, 50);
    input.vertices[40].flags |= fixed_flag;
    input.vertices[44].flags |= feature_flag;
    Settings settings;
    settings.rings = 4;
    settings.blend_rings = 1;
    settings.any_feature = true;
    Boundary boundary;
    boundary.ids = {42};
    boundary.positions = {7, 8, 9};
    const double previous_position[3] = {-1, -2, -3};
    const PreviousPositions previous = [&](std::uint32_t) { return previous_position; };
    const gls::VertexFaces incidence = gls::vertex_faces(input.mesh);
    const auto ring = patch_rings(input.mesh, incidence, core_of(input), settings.rings + 1);
    const PatchSystem system = patch_system(input, incidence, ring, boundary, previous, settings);
    ASSERT_FALSE(system.region.empty());
    int rim = 0;
    for (std::size_t k = 0; k < system.region.size(); ++k) {
        const std::uint32_t v = system.region[k];
        const double* held = &system.constraints.fixed_positions[3 * k];
        if (v == 40) {
            EXPECT_TRUE(system.constraints.fixed[k] && system.exact[k]);
            EXPECT_EQ(held[0], mesh.positions[3 * std::size_t{v}]);
        } else if (v == 42) {
            EXPECT_TRUE(system.constraints.fixed[k] && system.exact[k]);
            EXPECT_EQ(held[0], 7);
        } else if (ring[v] >= settings.rings) {
            EXPECT_TRUE(system.constraints.fixed[k] && !system.exact[k]) << v;
            EXPECT_EQ(held[2], -3) << v;
            ++rim;
        } else {
            EXPECT_FALSE(system.constraints.fixed[k]) << v;
        }
        EXPECT_EQ(system.constraints.feature[k], v == 44) << v;
    }
    EXPECT_EQ(rim, 8) << "two rings on each side, two vertices a column";
    EXPECT_EQ(system.stats.fixed, 1u);
    EXPECT_EQ(system.stats.features, 1u);
    // Every face of the region, and no other, renumbered.
    std::uint64_t inside = 0;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        bool all = true;
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            all = all && ring[mesh.face_indices[c]] >= 0;
        inside += all;
    }
    EXPECT_EQ(system.mesh.face_count(), inside);
    EXPECT_EQ(system.mesh.vertex_count(), system.region.size());
}

// Each open side is found by exactly one patch: the home patch of its smaller end.
TEST(PatchMath, EveryBoundarySideIsFoundOnceAcrossThePatches) {
    const gls::Mesh mesh = mixed_grid(10);
    const std::uint32_t n = static_cast<std::uint32_t>(mesh.vertex_count());
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
            std::uint32_t a = mesh.face_indices[c];
            std::uint32_t b = mesh.face_indices[c + 1 < mesh.face_offsets[f + 1] ? c + 1 : mesh.face_offsets[f]];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    std::set<std::pair<std::uint32_t, std::uint32_t>> expected, found;
    for (const auto& [side, count] : uses)
        if (count == 1) expected.insert(side);
    for (std::uint32_t first = 0; first < n; first += 17) {
        const PatchInput input = whole(mesh, first, std::min(n, first + 17));
        for (const auto& [a, b] : core_boundary_sides(input)) {
            EXPECT_TRUE(found.insert({input.vertices[a].id, input.vertices[b].id}).second) << "found twice";
            EXPECT_TRUE(input.vertices[a].flags & home_flag);
        }
    }
    EXPECT_EQ(found, expected);
    EXPECT_FALSE(expected.empty());
}

TEST(Shards, EveryPatchIsDealtToExactlyOneShardAndTheLoadsBalance) {
    std::vector<std::uint64_t> sizes;
    for (std::uint64_t q = 0; q < 37; ++q) sizes.push_back(1000 + (q * 7919) % 5000);
    for (std::uint32_t shards : {1u, 2u, 5u, 40u}) {
        std::vector<int> dealt(sizes.size(), 0);
        std::uint64_t lightest = ~0ull, heaviest = 0;
        for (std::uint32_t s = 0; s < shards; ++s) {
            const auto mine = gls::shard_patches(sizes, s, shards);
            EXPECT_TRUE(std::is_sorted(mine.begin(), mine.end()));
            std::uint64_t load = 0;
            for (std::uint32_t q : mine) {
                ++dealt[q];
                load += sizes[q];
            }
            lightest = std::min(lightest, load);
            heaviest = std::max(heaviest, load);
        }
        for (int d : dealt) EXPECT_EQ(d, 1);
        if (shards <= sizes.size()) {
            EXPECT_LE(heaviest - lightest, *std::max_element(sizes.begin(), sizes.end())) << shards << " shards";
        }
    }
}

}  // namespace
