// gls tools: synthetic noisy scans with ground truth, and result-versus-reference figures.
#pragma once

#include <cstdint>
#include <string>

#include "../io/ply.h"

namespace gls {

enum class SynthShape : std::uint8_t {
    torus,     ///< closed, genus 1, radii 1 and 0.4
    sphere,    ///< closed, radius 1, a cube lattice projected onto the sphere
    cube,      ///< closed, edge 2, sharp edges and corners
    sheet,     ///< open height field over [0,1]^2 with one boundary loop
    eight,     ///< the paper's "8": closed genus-2 surface, meshed from an implicit with OpenVDB
    plate,     ///< closed block with six through-holes, triangulated like a CAD export (long thin fans)
    cylinder,  ///< closed cylinder, caps fanned from their centres, one row of tall side triangles
};

/// Parses "torus", "sphere", ...; throws gls::Error on an unknown name.
SynthShape parse_shape(const std::string& name);

struct SynthOptions {
    SynthShape shape = SynthShape::torus;
    std::uint64_t vertices = 100000;  ///< approximate vertex count (the grid rounds it)
    double noise = 0.2;               ///< sigma of Gaussian noise along the normal, in mean edge lengths
    std::uint64_t seed = 1;
    PlyFormat format = PlyFormat::binary_little_endian;
};

struct SynthMeshes {
    Mesh clean;
    Mesh noisy;
    double mean_edge_length = 0;  ///< of the clean mesh, over face sides
};

/// Builds the shape in memory (float-rounded, exactly what the files would hold).
SynthMeshes make_synthetic(const SynthOptions& options);

struct SynthReport {
    std::uint64_t vertices = 0;
    std::uint64_t faces = 0;
    double mean_edge_length = 0;
};

/// Writes the noisy scan to `noisy_path` and, unless `clean_path` is empty, the ground truth
/// to `clean_path` (float x y z, triangles). Grid shapes are generated and written in a
/// stream in constant memory, so any size fits; "eight" is meshed in memory.
SynthReport write_synthetic(const SynthOptions& options, const std::string& noisy_path, const std::string& clean_path);

/// The round holes of `SynthShape::plate` (or the rims of `cylinder`) of `result` against those
/// of `clean` (the same mesh without noise), each as a change (0.01 = 1% larger).
struct HoleSize {
    double radius = 0;       ///< the rim vertices' mean distance from the axis
    double loop_length = 0;  ///< the rim loops' length, vertices in their clean order
    double area_radius = 0;  ///< sqrt(area / pi) of the loops projected along the axis
};
HoleSize hole_size(SynthShape shape, const Mesh& clean, const Mesh& result);

}  // namespace gls
