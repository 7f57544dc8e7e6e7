// Helpers shared by the solve stage's files; not part of its public header.
#pragma once

#include <string>
#include <utility>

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

/// With lambda below `least` (min_barycenter_weight, or min_curve_weight for curves solved
/// directly) a connected component without a feature or fixed vertex has a (numerically)
/// singular system: throws gls::Error naming a vertex of it.
void check_components_constrained(const Mesh& mesh, const Adjacency& adjacency,
                                  const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                                  double omega, double lambda, double least);

}  // namespace gls::detail
