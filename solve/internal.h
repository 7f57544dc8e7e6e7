// Helpers shared by the solve stage's files; not part of its public header.
#pragma once

#include "gls.h"

namespace gls::detail {

/// Vertex -> incident faces, one entry per corner occurrence (a face listing a vertex twice
/// appears twice).
void vertex_faces(const Mesh& mesh, std::vector<std::uint64_t>& offsets, std::vector<std::uint32_t>& faces);

/// With lambda = 0 a connected component without a feature or fixed vertex has a singular
/// system: throws gls::Error naming a vertex of it.
void check_components_constrained(const Mesh& mesh, const Adjacency& adjacency, const std::vector<std::uint8_t>& feature,
                                  const std::vector<std::uint8_t>& fixed, double omega);

}  // namespace gls::detail
