// gls: the error type every stage throws.
#pragma once

#include <stdexcept>
#include <string>

namespace gls {

/// Error in input data or in a file operation. `what()` names the file and the place
/// ("scan.ply: header line 7: unknown type 'float16'").
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace gls
