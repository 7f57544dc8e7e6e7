// Helpers shared by the solve stage's files; not part of its public header.
#pragma once

#include "gls.h"

namespace gls::detail {

/// With lambda below min_barycenter_weight a connected component without a feature or fixed
/// vertex has a (numerically) singular system: throws gls::Error naming a vertex of it.
void check_components_constrained(const Mesh& mesh, const Adjacency& adjacency,
                                  const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                                  double omega, double lambda);

}  // namespace gls::detail
