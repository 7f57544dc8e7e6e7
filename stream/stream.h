// gls stream: the patch driver. Partitions a scan into overlapping patches, solves each
// patch's GLS system with its outer rim held (hard constraints), in parallel, and blends the
// patches back with weights that fall to zero towards each rim (a partition of unity).
// Repeating the solves with rims taken from the blended result is additive Schwarz
// (H. A. Schwarz 1870; P.-L. Lions 1988) and converges to the global solution.
//
// A patch's system is exactly the global one with its outer two rings held: the region is
// the core plus `halo_rings` + 1 rings, so every row that touches a free vertex is complete.
// The error at a free vertex decays geometrically with its distance from the rim (see the
// spec's halo table), so the blend only uses each patch within `halo_rings` / 4 rings of its
// core.
#pragma once

#include <cstdint>

#include "solve/gls.h"

namespace gls {

struct PatchOptions {
    SmoothOptions smooth;
    std::uint64_t patch_vertices = 100000;  ///< core vertices per patch (about)
    int halo_rings = 0;                     ///< R; 0 = default_halo_rings(lambda)
    int passes = 1;                         ///< additive Schwarz passes (>= 1)
};

/// Halo width for about 1e-4 mean edge lengths after one pass: ceil(4.8 / sqrt(lambda)) rings
/// (the spec's 3.6 / sqrt(lambda) plus the quarter of the halo used for blending), at least 4.
int default_halo_rings(double lambda);

struct PatchReport {
    std::uint64_t patches = 0;
    int halo_rings = 0;
    int passes = 0;
    std::int64_t max_iterations = 0;
    double mean_iterations = 0;
    double max_residual = 0;
    std::uint64_t max_patch_vertices = 0;  ///< largest region (core + halo)
    double partition_seconds = 0, solve_seconds = 0, blend_seconds = 0;
};

/// Smooths `mesh` patch by patch (in memory). Same inputs and result as gls::smooth(); the
/// result agrees with it to the halo's accuracy and is identical for any thread count.
SmoothResult smooth_patches(const Mesh& mesh, const Constraints& constraints, const PatchOptions& options,
                            PatchReport* report = nullptr);

}  // namespace gls
