// Smooths IN.ply into OUT.ply with the installed library: what `gls smooth --in-core` does.
#include <gls/io/ply.h>
#include <gls/solve/gls.h>
#include <gls/stream/stream.h>
#include <gls/tools/compare.h>

#include <cstdio>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: app IN.ply OUT.ply\n");
        return 2;
    }
    try {
        gls::PlyFile ply = gls::read_ply(argv[1]);
        const gls::Mesh mesh = gls::extract_mesh(ply, argv[1]);
        // gls smooth's default lambda, from the noise (the sphere has no CAD fans).
        gls::SmoothOptions options;
        options.barycenter_weight = gls::barycenter_weight_for_noise(gls::estimate_noise(mesh).sigma_h());
        const gls::SmoothResult result = gls::smooth(mesh, {}, options);
        gls::store_positions(ply, mesh, result.positions);
        gls::write_ply(ply, argv[2], ply.format);
        // The other stages link too: the out-of-core driver on the same mesh, and the comparison.
        gls::PatchOptions patches;
        patches.smooth = options;
        patches.patch_vertices = 500;
        const gls::SmoothResult streamed = gls::smooth_patches(mesh, {}, patches);
        gls::Mesh in_core = mesh, out_of_core = mesh;
        in_core.positions = result.positions;
        out_of_core.positions = streamed.positions;
        const gls::Comparison difference = gls::compare_meshes(out_of_core, in_core);
        std::printf("out of core vs in core: %.2e mean edge lengths at most\n", difference.max_h);
        if (!(difference.max_h < 1e-3)) return 1;
    } catch (const gls::Error& e) {
        std::fprintf(stderr, "app: %s\n", e.what());
        return 1;
    }
    return 0;
}
