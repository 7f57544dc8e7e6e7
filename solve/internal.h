// Helpers shared by the solve stage's files; not part of its public header.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "gls.h"

namespace gls::detail {

/// An option's name in a table of {value, name} pairs ("unknown" if absent).
template <typename Value, std::size_t N>
const char* name_in(const std::pair<Value, const char*> (&table)[N], Value value) {
    for (const auto& [known, name] : table)
        if (known == value) return name;
    return "unknown";
}

/// The value named `name` in `table`; throws InputError "`option`: 'name' is not one of ...".
template <typename Value, std::size_t N>
Value value_in(const std::pair<Value, const char*> (&table)[N], const std::string& name, const char* option) {
    std::string choices;
    for (const auto& [value, known] : table) {
        if (name == known) return value;
        choices += std::string(choices.empty() ? "" : ", ") + known;
    }
    throw InputError(std::string(option) + ": '" + name + "' is not one of " + choices);
}

/// Per vertex, the least vertex of its connected component in `adjacency` (a vertex without
/// neighbours is its own).
std::vector<std::uint64_t> component_roots(const Adjacency& adjacency);

/// With lambda below `least` (min_barycenter_weight, or min_curve_weight for curves solved
/// directly) a connected component without a feature or fixed vertex has a (numerically)
/// singular system: throws gls::Error naming a vertex of it.
void check_components_constrained(const Mesh& mesh, const Adjacency& adjacency,
                                  const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                                  double omega, double lambda, double least);

/// Per vertex of `curves` (2-corner faces), the least lambda of the loop with nothing held (no
/// curve end, junction, fixed vertex or feature vertex with omega > 0) that it lies on, else 0.
/// Such a loop of N vertices keeps about 1 - (mu / (2 lambda))^2 of its size, mu = 1 - cos(2 pi
/// / N) (its positions are the Laplacian's eigenvectors there; measured on `gls synth
/// cylinder`'s caps, N = 4300: 0.28% smaller at lambda 1e-5, 0.03% at 3e-5), so the floor
/// 10 mu keeps it within about 0.25% (first order in 1 / N: a 16-gon loses 0.26%).
std::vector<double> free_loop_floors(const Mesh& curves, const Constraints& constraints, double omega);

/// choose_curve_weight() with the curves' free_loop_floors() given.
double choose_curve_weight(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                           const std::vector<std::uint32_t>& ids, const std::vector<double>& floors);

/// `constraints` with each vertex whose floor (free_loop_floors()) is above `lambda` weighted
/// by at least (floor / lambda)^2 (Constraints::confidence, raised where lower): its loop
/// solved at no less than its floor. Below min_curve_weight `constraints` as they are.
Constraints with_loop_floors(Constraints constraints, const std::vector<double>& floors, double lambda);

}  // namespace gls::detail
