// Smooths IN.ply into OUT.ply with the installed library: what `gls smooth --in-core` does.
#include <gls/io/ply.h>
#include <gls/solve/gls.h>

#include <cstdio>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: app IN.ply OUT.ply\n");
        return 2;
    }
    try {
        gls::PlyFile ply = gls::read_ply(argv[1]);
        const gls::Mesh mesh = gls::extract_mesh(ply, argv[1]);
        const gls::SmoothResult result = gls::smooth(mesh, {}, gls::SmoothOptions{});
        gls::store_positions(ply, mesh, result.positions);
        gls::write_ply(ply, argv[2], ply.format);
    } catch (const gls::Error& e) {
        std::fprintf(stderr, "app: %s\n", e.what());
        return 1;
    }
    return 0;
}
