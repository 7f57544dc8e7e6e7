// gls: the errors every stage throws. Callers that need to tell them apart catch the derived
// types; every one is a gls::Error, whose what() names the file and the place
// ("scan.ply: header line 7: unknown type 'float16'").
#pragma once

#include <stdexcept>
#include <string>

namespace gls {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// The input is wrong: a malformed or unsupported file, an index out of range, options that
/// contradict each other or the data. Fix the input or the options, then run again.
class InputError : public Error {
public:
    using Error::Error;
};

/// A file operation failed: cannot open, read, write, rename, out of disk space. The input
/// may be fine; the environment is not.
class IoError : public Error {
public:
    using Error::Error;
};

/// The solve failed on valid input: a singular system, a factorisation that broke down, an
/// iteration that did not reach a usable residual.
class SolverError : public Error {
public:
    using Error::Error;
};

}  // namespace gls
