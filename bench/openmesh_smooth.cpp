// gls_openmesh: the peer most users know, OpenMesh's Jacobi Laplace smoother (uniform weights,
// tangential and normal component, C0, damping 0.5 per iteration), run file to file the way a
// user would, so that bench/quality.py and bench/peers_speed.sh measure it side by side with gls.
//   gls_openmesh IN.ply OUT.ply [--iterations 20]
// Prints one JSON line: read, smooth and write seconds. OUT keeps IN's vertex order and faces.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Smoother/JacobiLaplaceSmootherT.hh>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3 && !(argc == 5 && std::string(argv[3]) == "--iterations")) {
        std::fprintf(stderr, "usage: gls_openmesh IN.ply OUT.ply [--iterations N]\n");
        return 2;
    }
    const unsigned iterations = argc == 5 ? static_cast<unsigned>(std::strtoul(argv[4], nullptr, 10)) : 20;
    Mesh mesh;
    auto start = Clock::now();
    OpenMesh::IO::Options read_options;
    if (!OpenMesh::IO::read_mesh(mesh, argv[1], read_options)) {
        std::fprintf(stderr, "gls_openmesh: %s: cannot read\n", argv[1]);
        return 1;
    }
    const double read_seconds = since(start);
    start = Clock::now();
    OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh> smoother(mesh);
    smoother.initialize(OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh>::Tangential_and_Normal,
                        OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh>::C0);
    smoother.smooth(iterations);
    const double smooth_seconds = since(start);
    start = Clock::now();
    if (!OpenMesh::IO::write_mesh(mesh, argv[2], OpenMesh::IO::Options::Binary)) {
        std::fprintf(stderr, "gls_openmesh: %s: cannot write\n", argv[2]);
        return 1;
    }
    std::printf(
        "{\"vertices\": %zu, \"iterations\": %u, \"read_seconds\": %.4f, \"smooth_seconds\": %.4f, "
        "\"write_seconds\": %.4f}\n",
        mesh.n_vertices(), iterations, read_seconds, smooth_seconds, since(start));
    return 0;
}
