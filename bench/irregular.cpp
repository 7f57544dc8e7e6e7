// gls_irregular: how the weightings cope with CAD-style triangulations (issue 13's figures).
// For `gls synth plate` (a block with six through-holes, fans of long thin triangles) and
// `gls synth cylinder` (fanned caps, one row of tall side triangles), noise 0.3 h along the
// normals: RMS distance to the clean surface, mean signed offset (negative = shrinkage), the
// holes' (or the cylinder's) size against the clean ones (mean radius, the radius of the rim
// loops' area, the loops' length), and time, per weighting.
//   gls_irregular [--vertices 8600] [--noise 0.3] [--seed 1]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry.h"
#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

void row(const char* shape, const char* variant, const gls::SynthMeshes& meshes, gls::SynthShape kind,
         const gls::Mesh& result, double seconds) {
    const gls::Comparison c = gls::compare_meshes(result, meshes.clean);
    const gls::HoleSize hole = gls::hole_size(kind, meshes.clean, result);
    std::printf("%-9s %-27s %9.4f %+10.4f %+9.2f %+9.2f %+9.1f %8.3f\n", shape, variant, c.surface_rms_h,
                c.mean_signed_offset_h, 100 * hole.radius, 100 * hole.area_radius, 100 * hole.loop_length, seconds);
}

}  // namespace

int main(int argc, char** argv) {
    gls::SynthOptions synth;
    synth.vertices = 8600;
    synth.noise = 0.3;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--vertices") synth.vertices = std::strtoull(argv[i + 1], nullptr, 10);
        else if (a == "--noise") synth.noise = std::strtod(argv[i + 1], nullptr);
        else if (a == "--seed") synth.seed = std::strtoull(argv[i + 1], nullptr, 10);
        else {
            std::fprintf(stderr, "usage: gls_irregular [--vertices N] [--noise SIGMA] [--seed S]\n");
            return 2;
        }
    }
    std::printf("gls_irregular: %llu vertices, noise %.2f h along the normals, seed %llu\n",
                static_cast<unsigned long long>(synth.vertices), synth.noise,
                static_cast<unsigned long long>(synth.seed));
    std::printf("%-9s %-27s %9s %10s %9s %9s %9s %8s\n", "shape", "weights", "rms_h", "offset_h", "radius_%",
                "area_r_%", "loop_%", "seconds");
    for (const auto& [name, kind] :
         {std::pair{"plate", gls::SynthShape::plate}, {"cylinder", gls::SynthShape::cylinder}}) {
        synth.shape = kind;
        const gls::SynthMeshes meshes = gls::make_synthetic(synth);
        std::printf(
            "%-9s thin faces: %.1f%% of %llu (clean %.1f%%)\n", name,
            100.0 * static_cast<double>(gls::thin_faces(meshes.noisy)) / static_cast<double>(meshes.noisy.face_count()),
            static_cast<unsigned long long>(meshes.noisy.face_count()),
            100.0 * static_cast<double>(gls::thin_faces(meshes.clean)) /
                static_cast<double>(meshes.clean.face_count()));
        row(name, "input", meshes, kind, meshes.noisy, 0);
        {
            // The energy's own bound: the clean part with its exact cotangent weights still moves
            // wherever L x is not harmonic (its sharp rims), whatever the noise.
            gls::SmoothOptions options;
            options.weights = gls::LaplacianWeights::cotangent;
            const auto start = std::chrono::steady_clock::now();
            gls::Mesh result = meshes.clean;
            result.positions = gls::smooth(meshes.clean, {}, options).positions;
            row(name, "clean input, cotangent", meshes, kind, result, gls::seconds_since(start));
        }
        {
            // Before the rims were held: GLS pulls the fans' rims along the surface.
            gls::SmoothOptions options;
            options.smooth_fan_rims = false;
            const auto start = std::chrono::steady_clock::now();
            gls::Mesh result = meshes.noisy;
            result.positions = gls::smooth(meshes.noisy, {}, options).positions;
            row(name, "auto, rims not held", meshes, kind, result, gls::seconds_since(start));
        }
        for (const bool creases : {false, true})
            for (const gls::LaplacianWeights weights :
                 {gls::LaplacianWeights::automatic, gls::LaplacianWeights::uniform, gls::LaplacianWeights::cotangent,
                  gls::LaplacianWeights::edge_length, gls::LaplacianWeights::smoothed_cotangent}) {
                const char* label = gls::weights_name(weights);
                gls::SmoothOptions options;
                options.weights = weights;
                options.smooth_creases = creases;
                const auto start = std::chrono::steady_clock::now();
                gls::Mesh result = meshes.noisy;
                const gls::SmoothResult solved = gls::smooth(meshes.noisy, {}, options);
                result.positions = solved.positions;
                const std::string variant = std::string(label) + (creases ? "+creases" : "");
                row(name, variant.c_str(), meshes, kind, result, gls::seconds_since(start));
                if (creases) std::printf("%-9s %llu crease sides\n", "", (unsigned long long)solved.crease_sides);
            }
    }
    return 0;
}
