// The paper's "8" test shape, meshed with OpenVDB (kept out of every other file).
#pragma once

#include <cstdint>
#include <vector>

namespace gls {

/// Meshes a closed genus-2 surface (the union of two tori of radii 1 and 0.4 centred at
/// x = -1 and x = 1) with about `target_vertices` vertices. Returns positions (3n), unit outward
/// normals (3n, from the implicit's gradient) and outward-oriented triangles (3m).
void mesh_eight(std::uint64_t target_vertices, std::vector<double>& positions, std::vector<double>& normals,
                std::vector<std::uint32_t>& triangles);

}  // namespace gls
