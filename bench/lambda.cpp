// gls_lambda: the barycenter weight that brings a noisy scan closest to its clean surface, per
// noise level, on synthetic shapes with known noise, against the one --lambda sure chooses.
// Prints the RMS distance to the clean surface (in h) for each lambda of a grid, the best
// lambda per shape and noise, the noise each scan's estimate gives, and the lambda
// choose_barycenter_weight() picks without the clean surface, with its distance.
//   gls_lambda [--vertices 40000]
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

int main(int argc, char** argv) {
    std::uint64_t vertices = 40000;
    if (argc == 3 && std::string(argv[1]) == "--vertices") vertices = std::strtoull(argv[2], nullptr, 10);
    const std::vector<double> lambdas = {0.01, 0.015, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0};
    const std::vector<double> noises = {0.02, 0.05, 0.1, 0.2, 0.3, 0.5};
    std::printf("gls_lambda: %llu vertices; RMS distance to the clean surface in h per lambda\n",
                static_cast<unsigned long long>(vertices));
    std::printf("%-7s %5s %8s", "shape", "noise", "estimate");
    for (double lambda : lambdas) std::printf(" %7g", lambda);
    std::printf("   best   sure  sure_rms\n");
    const char* names[] = {"torus", "sphere", "cube", "sheet", "eight"};
    for (auto shape :
         {gls::SynthShape::torus, gls::SynthShape::sphere, gls::SynthShape::sheet, gls::SynthShape::eight}) {
        for (double noise : noises) {
            gls::SynthOptions synth;
            synth.shape = shape;
            synth.vertices = vertices;
            synth.noise = noise;
            const gls::SynthMeshes meshes = gls::make_synthetic(synth);
            const gls::NoiseEstimate estimate = gls::estimate_noise(meshes.noisy);
            std::printf("%-7s %5.2f %8.4f", names[static_cast<int>(shape)], noise, estimate.sigma_h());
            double best = 1e300, best_lambda = 0;
            for (double lambda : lambdas) {
                gls::SmoothOptions options;
                options.barycenter_weight = lambda;
                gls::Mesh result = meshes.noisy;
                result.positions = gls::smooth(meshes.noisy, {}, options).positions;
                const double rms = gls::compare_meshes(result, meshes.clean).surface_rms_h;
                std::printf(" %7.4f", rms);
                if (rms < best) {
                    best = rms;
                    best_lambda = lambda;
                }
            }
            gls::SmoothOptions chosen;
            chosen.barycenter_weight =
                gls::choose_barycenter_weight(meshes.noisy, estimate, gls::LaplacianWeights::automatic).lambda;
            gls::Mesh result = meshes.noisy;
            result.positions = gls::smooth(meshes.noisy, {}, chosen).positions;
            std::printf("   %-5g %6.4f %7.4f\n", best_lambda, chosen.barycenter_weight,
                        gls::compare_meshes(result, meshes.clean).surface_rms_h);
            std::fflush(stdout);
        }
    }
    return 0;
}
