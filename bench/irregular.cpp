// gls_irregular: how the weightings cope with CAD-style triangulations (issue 13's figures).
// For `gls synth plate` (a block with six through-holes, fans of long thin triangles) and
// `gls synth cylinder` (fanned caps, one row of tall side triangles), noise 0.3 h along the
// normals: RMS distance to the clean surface, mean signed offset (negative = shrinkage), the
// holes' (or the cylinder's) size against the clean ones (mean radius, the radius of the rim
// loops' area, the loops' length), and time, per weighting.
//   gls_irregular [--vertices 8600] [--noise 0.3] [--seed 1]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry.h"
#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

// The axis of the round hole (or cylinder) a clean position lies on, and its radius; false
// for a position on no circle.
bool circle_of(gls::SynthShape shape, const double* p, double centre[2], double& radius) {
    if (shape == gls::SynthShape::plate) {
        if (p[0] >= 3 || p[1] >= 2) return false;
        centre[0] = std::floor(p[0]) + 0.5;
        centre[1] = std::floor(p[1]) + 0.5;
        radius = 0.3;
    } else {
        centre[0] = centre[1] = 0;
        radius = 1;
    }
    return std::abs(std::hypot(p[0] - centre[0], p[1] - centre[1]) - radius) < 1e-4;
}

struct HoleSize {
    double radius = 0;       // mean distance of the circle vertices from the axis, over the clean one, minus 1
    double loop_length = 0;  // length of the circle loops (vertices in their clean order), same
    double area_radius = 0;  // sqrt(area / pi) of the loops projected along the axis, same
};

// The circles (hole rims, cylinder rims) of `result`, measured against the clean ones.
HoleSize hole_size(gls::SynthShape shape, const gls::Mesh& clean, const gls::Mesh& result) {
    std::map<std::array<double, 3>, std::vector<std::pair<double, std::uint64_t>>> loops;
    double distance = 0, truth = 0;
    for (std::uint64_t v = 0; v < clean.vertex_count(); ++v) {
        double centre[2], radius;
        const double* p = &clean.positions[3 * v];
        if (!circle_of(shape, p, centre, radius)) continue;
        const double* q = &result.positions[3 * v];
        distance += std::hypot(q[0] - centre[0], q[1] - centre[1]);
        truth += radius;
        loops[{centre[0], centre[1], p[2]}].push_back({std::atan2(p[1] - centre[1], p[0] - centre[0]), v});
    }
    double length[2] = {0, 0}, area[2] = {0, 0};
    for (auto& [key, loop] : loops) {
        std::sort(loop.begin(), loop.end());
        for (int which = 0; which < 2; ++which) {
            const gls::Mesh& mesh = which ? result : clean;
            for (std::size_t k = 0; k < loop.size(); ++k) {
                const double* a = &mesh.positions[3 * loop[k].second];
                const double* b = &mesh.positions[3 * loop[(k + 1) % loop.size()].second];
                length[which] += std::hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
                area[which] += 0.5 * ((a[0] - key[0]) * (b[1] - key[1]) - (b[0] - key[0]) * (a[1] - key[1]));
            }
        }
    }
    HoleSize size;
    if (truth == 0) return size;
    size.radius = distance / truth - 1;
    size.loop_length = length[1] / length[0] - 1;
    size.area_radius = std::sqrt(std::abs(area[1] / area[0])) - 1;
    return size;
}

void row(const char* shape, const char* variant, const gls::SynthMeshes& meshes, gls::SynthShape kind,
         const gls::Mesh& result, double seconds) {
    const gls::Comparison c = gls::compare_meshes(result, meshes.clean);
    const HoleSize hole = hole_size(kind, meshes.clean, result);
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
