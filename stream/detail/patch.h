// gls stream, internal: the per-patch decomposition, in memory and without files, so that it
// is tested directly. A patch is its core (the vertices whose home it is) and every loaded
// vertex within `rings` + 1 rings of it; its system is the global one with the outer two
// rings held (every row touching a free vertex is then complete), and the blend uses its
// result within `blend_rings` of the core, weighted by a half cosine that falls to zero one
// ring further out: a partition of unity once the weights are normalised.
#pragma once

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "../../core/mesh.h"
#include "../../solve/gls.h"
#include "records.h"

namespace gls::stream_detail {

/// How the patches are solved: the same for every patch and every process of a run.
struct Settings {
    std::uint32_t patches = 0;
    int rings = 0;        ///< R: halo rings around each core
    int blend_rings = 0;  ///< rings of each patch that the blend uses (R / 4, at least 1)
    bool any_feature = false;
    /// The mean of the input's confidence property, which every confidence is divided by; 0: none.
    double confidence_mean = 0;
    /// PatchOptions::lambda_from_noise: smooth.barycenter_weight is set from the noise pass.
    bool lambda_from_noise = false;
    /// Every face is a triangle: patches/P.fac holds 3 corners per face and no corner count (a
    /// quarter fewer bytes to write and read).
    bool triangle_records = false;
    /// The largest patch's resident bytes, read or solved, as WorkBudget::patch_bytes()
    /// plans them from its vertices: how many patches the budget lets solve at once.
    std::uint64_t patch_bytes = 0;
    SmoothOptions smooth;
};

/// Positions of the boundary vertices after the curve solve, held by every patch.
struct Boundary {
    std::vector<std::uint32_t> ids;  // ascending
    std::vector<double> positions;
    std::uint64_t curves = 0;
    /// The held position of vertex `id`, or null if it is not on a boundary.
    const double* find(std::uint32_t id) const;
};

/// A patch as loaded: its vertices (ascending ids) and the faces routed to it with corners
/// as indices into `vertices`; faces with a corner that was not loaded are dropped and their
/// loaded corners marked in `truncated`.
struct PatchInput {
    std::vector<VertexRecord> vertices;
    std::vector<double> confidence;  ///< per vertex, as in the input; empty: none
    Mesh mesh;
    std::vector<std::uint8_t> truncated;
};

/// Ring of each vertex of `mesh` (whose faces around each vertex are `incidence`): 0 for the
/// core (`core[v]` non-zero), r for vertices r face-steps from it up to `max_ring`, -1
/// beyond.
std::vector<std::int32_t> patch_rings(const Mesh& mesh, const VertexFaces& incidence,
                                      const std::vector<std::uint8_t>& core, int max_ring);

/// Weight of a patch's result at ring `ring` in the blend: 1 at the core, a half cosine down
/// to 0 at `blend_rings` + 1.
double blend_weight(int ring, int blend_rings);

/// A patch's GLS system over its region (the vertices with a ring), with what the blend and
/// the report need.
struct PatchSystem {
    std::vector<std::uint32_t> region;  ///< indices into PatchInput::vertices, ascending
    Mesh mesh;                          ///< over the region
    Constraints constraints;
    std::vector<std::uint8_t> exact;  ///< held where the result must be copied exactly (fixed, boundary)
    ResultHeader stats;               ///< truncated, features, fixed (of the core)
};

/// Where a patch's rim vertex is held in pass > 1 (the previous pass's blended position, by
/// global id); empty in pass 1 (the input position).
using PreviousPositions = std::function<const double*(std::uint32_t id)>;

/// Builds the system of `input` with rings `ring`: fixed vertices, boundary vertices (at
/// `boundary`'s positions) and the outer two rings (and truncated vertices) held.
PatchSystem patch_system(const PatchInput& input, const VertexFaces& incidence, const std::vector<std::int32_t>& ring,
                         const Boundary& boundary, const PreviousPositions& previous, const Settings& settings);

/// What a solved patch gives the blend: a record per region vertex within `blend_rings` of
/// the core, with its ring and solved position (3 per region vertex, in region order).
std::vector<ResultRecord> patch_contributions(const PatchInput& input, const PatchSystem& system,
                                              const std::vector<std::int32_t>& ring, const std::vector<double>& solved,
                                              int blend_rings);

/// Blends the contributions to vertices [first, first + count): the mean of each vertex's
/// contributions weighted by blend_weight() of their rings, or the exact position of one that
/// holds it.
class BlendRange {
public:
    BlendRange(std::uint64_t first, std::uint64_t count, int blend_rings);
    std::uint64_t end() const { return first_ + weight_.size(); }
    /// One contribution; its id must lie in the range.
    void add(const ResultRecord& record);
    /// The blended positions (3 per vertex); throws if a vertex received nothing.
    const std::vector<double>& finish();

private:
    std::uint64_t first_;
    std::vector<double> sum_, weight_, held_, ring_weight_;
    std::vector<std::uint8_t> is_held_;
};

/// Sides used by exactly one face whose smaller end is in the core of `input`, as pairs of
/// indices into input.vertices (smaller first, ascending): a patch's share of the scan's open
/// boundary.
std::vector<std::pair<std::uint32_t, std::uint32_t>> core_boundary_sides(const PatchInput& input);

}  // namespace gls::stream_detail
