// The "8" shape, meshed by module libgls-vdb.so (synth_eight_vdb.cpp), loaded on first use.
#include "synth_eight.h"

#include "core/module.h"

namespace gls {

void mesh_eight(std::uint64_t target_vertices, std::vector<double>& positions, std::vector<double>& normals,
                std::vector<std::uint32_t>& triangles) {
    using MeshEight = void (*)(std::uint64_t, std::vector<double>*, std::vector<double>*, std::vector<std::uint32_t>*);
    static const auto mesh =
        reinterpret_cast<MeshEight>(module_function("vdb", "gls_mesh_eight", "the \"8\" test shape (OpenVDB)"));
    mesh(target_vertices, &positions, &normals, &triangles);
}

}  // namespace gls
