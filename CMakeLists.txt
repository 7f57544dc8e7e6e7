cmake_minimum_required(VERSION 3.25)
project(gls VERSION 0.2.0 DESCRIPTION "Global Laplacian Smoothing of huge triangle-mesh scans" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# The optional parts; tests and benchmarks only by default when gls is the project being built.
option(GLS_BUILD_TESTS "Build the test suite (needs GoogleTest)" ${PROJECT_IS_TOP_LEVEL})
option(GLS_BUILD_BENCH "Build the benchmark gls_bench" ${PROJECT_IS_TOP_LEVEL})
option(GLS_INSTALL "Install the gls binary, libraries, headers and CMake package" ${PROJECT_IS_TOP_LEVEL})
option(GLS_WERROR "Treat compiler warnings as errors" OFF)
option(GLS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GLS_FUZZ "Build the libFuzzer target fuzz_ply (needs clang)" OFF)
if(GLS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Python: the module gls (pybind11 and NumPy from Debian), on when pybind11 is found. Debian's
# interpreter is the one with python3-numpy, whatever else is first on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
find_package(pybind11 CONFIG QUIET)
set(gls_python_default OFF)
if(Python3_FOUND AND pybind11_FOUND)
  set(gls_python_default ON)
endif()
option(GLS_PYTHON "Build the Python module gls (on when pybind11 and Python are found)" ${gls_python_default})
if(GLS_PYTHON)
  # The static libraries go into the module, a shared object. Without semantic interposition
  # the compiler still inlines across functions as in position-dependent code (the 1M solve
  # took 25% longer without it).
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options(-fno-semantic-interposition)
endif()

include(cmake/glsDependencies.cmake)
if(NOT GLS_DEPENDENCIES_FOUND)
  message(FATAL_ERROR "gls needs: ${GLS_DEPENDENCIES_MISSING} (scripts/install-deps.sh installs them on Debian)")
endif()

# Warnings for gls's own targets only, never for a project that builds gls as a part.
function(gls_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra $<$<BOOL:${GLS_WERROR}>:-Werror>)
endfunction()

# Users include <gls/io/ply.h>, in the tree as well as installed: a "gls" link to the sources in
# the build tree stands for the installed include/gls. Headers include each other relatively.
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/include)
file(CREATE_LINK ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/include/gls SYMBOLIC)

# A library stage: gls_NAME, exported and aliased as gls::NAME.
function(gls_library name)
  add_library(gls_${name} STATIC ${ARGN})
  add_library(gls::${name} ALIAS gls_${name})
  set_target_properties(gls_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(gls_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(gls_${name} PUBLIC cxx_std_17)
  gls_warnings(gls_${name})
endfunction()

# Modules: the code behind heavy libraries, loaded on first use (core/module.h), so that
# programs do not pay those libraries' start-up. Built into modules/ of the build tree, where
# the programs built here look for them; installed into lib/gls.
set(GLS_MODULE_DIR ${PROJECT_BINARY_DIR}/modules)
set(CMAKE_BUILD_RPATH ${GLS_MODULE_DIR})
function(gls_module name)
  add_library(gls_module_${name} MODULE ${ARGN})
  set_target_properties(gls_module_${name} PROPERTIES OUTPUT_NAME gls-${name} LIBRARY_OUTPUT_DIRECTORY ${GLS_MODULE_DIR})
  target_include_directories(gls_module_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_features(gls_module_${name} PRIVATE cxx_std_17)
  gls_warnings(gls_module_${name})
endfunction()
# pcl: the paper's point features. vdb: spatial partitioning and the "8" test shape. cholmod:
# direct solves of surfaces (METIS, LAPACK, BLAS and Fortran's runtime come with it).
gls_module(pcl solve/features_pcl.cpp)
target_link_libraries(gls_module_pcl PRIVATE gls_deps::pcl PkgConfig::FLANN Eigen3::Eigen OpenMP::OpenMP_CXX)
gls_module(vdb partition/partition_vdb.cpp tools/synth_eight_vdb.cpp)
target_link_libraries(gls_module_vdb PRIVATE OpenVDB::openvdb)
gls_module(cholmod solve/direct_cholmod.cpp)
target_link_libraries(gls_module_cholmod PRIVATE Eigen3::Eigen gls_deps::cholmod)

# core: the mesh arrays and errors every stage exchanges, small geometry, module loading.
gls_library(core core/geometry.cpp core/module.cpp core/pages.cpp)
target_link_libraries(gls_core PUBLIC ${CMAKE_DL_LIBS} OpenMP::OpenMP_CXX)
# A program built against the installed package finds the modules through its run path.
target_link_options(gls_core INTERFACE $<INSTALL_INTERFACE:-Wl,-rpath,$<INSTALL_PREFIX>/${CMAKE_INSTALL_LIBDIR}/gls>)
add_dependencies(gls_core gls_module_pcl gls_module_vdb gls_module_cholmod)
target_compile_definitions(gls_core PRIVATE GLS_BUILD_MODULE_DIR="${GLS_MODULE_DIR}")

# io: PLY reading and writing, output files and temporaries.
gls_library(io io/ply.cpp io/ply_header.cpp io/ply_decode.cpp io/ply_encode.cpp io/ply_mesh.cpp io/files.cpp io/mesh_formats.cpp)
target_link_libraries(gls_io PUBLIC gls_core PRIVATE ZLIB::ZLIB)

# solve: the GLS system and its solvers (the point features' PCL part in module pcl).
gls_library(solve solve/assemble.cpp solve/operator.cpp solve/cg.cpp solve/precondition.cpp solve/direct.cpp solve/smooth.cpp solve/features.cpp solve/noise.cpp solve/lambda.cpp solve/creases.cpp)
target_link_libraries(gls_solve PUBLIC gls_core OpenMP::OpenMP_CXX PRIVATE Eigen3::Eigen)

# partition: sparse-grid spatial patches (the OpenVDB grid in module vdb).
gls_library(partition partition/partition.cpp)
target_link_libraries(gls_partition PUBLIC gls_core)

# stream: the patch driver over partition and solve.
gls_library(stream stream/memory.cpp stream/spill.cpp stream/work.cpp stream/patch.cpp stream/pass_read.cpp
  stream/pass_partition.cpp stream/pass_noise.cpp stream/pass_boundary.cpp stream/pass_solve.cpp stream/pass_blend.cpp stream/pass_write.cpp
  stream/driver.cpp stream/staged.cpp stream/patches.cpp)
find_package(Threads REQUIRED)
target_link_libraries(gls_stream PUBLIC gls_io gls_solve PRIVATE gls_partition OpenMP::OpenMP_CXX Threads::Threads)
target_compile_definitions(gls_stream PRIVATE GLS_VERSION="${PROJECT_VERSION}")

# run: file in, file out, in core or out of core, with one report (the CLI, the benchmark and
# the MPI driver call it).
gls_library(run run/run.cpp)
target_link_libraries(gls_run PUBLIC gls_stream gls_io gls_solve PRIVATE OpenMP::OpenMP_CXX)

# tools: synthetic scans (the "8" in module vdb), result comparison and pictures.
gls_library(tools tools/synth.cpp tools/synth_eight.cpp tools/synth_cad.cpp tools/compare.cpp tools/render.cpp)
target_link_libraries(gls_tools PUBLIC gls_io gls_solve PRIVATE OpenMP::OpenMP_CXX)

# gls::gls: every stage.
add_library(gls_all INTERFACE)
add_library(gls::gls ALIAS gls_all)
set_target_properties(gls_all PROPERTIES EXPORT_NAME gls)
target_link_libraries(gls_all INTERFACE gls_core gls_io gls_solve gls_partition gls_stream gls_run gls_tools)

# MPI (Open MPI from Debian): `mpirun -n N gls smooth` over the staged out-of-core functions.
find_package(MPI COMPONENTS CXX QUIET)
option(GLS_MPI "Build gls with MPI (on when MPI is found)" ${MPI_CXX_FOUND})

# The commit `gls --version` names, looked up at every build.
add_custom_target(gls_commit BYPRODUCTS ${PROJECT_BINARY_DIR}/commit.cpp
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${PROJECT_BINARY_DIR}/commit.cpp -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake)
add_executable(gls cli/main.cpp cli/options.cpp cli/mpi.cpp cli/replay.cpp ${PROJECT_BINARY_DIR}/commit.cpp)
add_dependencies(gls gls_commit)
target_link_libraries(gls PRIVATE gls_run gls_tools)
if(GLS_MPI)
  gls_module(mpi cli/mpi_module.cpp)
  target_link_libraries(gls_module_mpi PRIVATE MPI::MPI_CXX)
  add_dependencies(gls gls_module_mpi)
  target_compile_definitions(gls PRIVATE GLS_MPI=1)
endif()
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(gls PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(gls PRIVATE GLS_VERSION="${PROJECT_VERSION}" $<$<BOOL:${GLS_PYTHON}>:GLS_PYTHON=1>)
set_target_properties(gls PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}/gls")

gls_warnings(gls)

if(GLS_BUILD_BENCH)
  add_executable(gls_bench bench/bench.cpp)
  target_link_libraries(gls_bench PRIVATE gls_run gls_tools)
  gls_warnings(gls_bench)
  add_executable(gls_irregular bench/irregular.cpp)
  target_link_libraries(gls_irregular PRIVATE gls_solve gls_tools)
  gls_warnings(gls_irregular)
  add_executable(gls_lambda bench/lambda.cpp)
  target_link_libraries(gls_lambda PRIVATE gls_solve gls_tools)
  gls_warnings(gls_lambda)
  # The peer that bench/quality.py and bench/peers_speed.sh measure gls against (libopenmesh-dev).
  find_package(OpenMesh CONFIG QUIET)
  if(OpenMesh_FOUND)
    add_executable(gls_openmesh bench/openmesh_smooth.cpp)
    target_link_libraries(gls_openmesh PRIVATE OpenMeshCore OpenMeshTools)
    gls_warnings(gls_openmesh)
    # OpenMesh's own property headers trip GCC 12's uninitialised-value analysis.
    target_compile_options(gls_openmesh PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()

# gls for Python: python/gls (the API) over gls._gls (module.cpp), usable from the build tree
# with PYTHONPATH=build/python, installed into the interpreter's dist-packages under the prefix.
if(GLS_PYTHON)
  pybind11_add_module(gls_python MODULE NO_EXTRAS python/module.cpp)
  set_target_properties(gls_python PROPERTIES OUTPUT_NAME _gls LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/gls
    INSTALL_RPATH "$ORIGIN/../../../gls")
  target_link_libraries(gls_python PRIVATE gls_run gls_tools)
  target_compile_definitions(gls_python PRIVATE GLS_VERSION="${PROJECT_VERSION}")
  gls_warnings(gls_python)
  configure_file(python/gls/__init__.py ${PROJECT_BINARY_DIR}/python/gls/__init__.py COPYONLY)
  set(GLS_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where the Python package gls is installed, under the prefix")
endif()

# Fuzzing the PLY reader: clang only, see tests/fuzz/README.
if(GLS_FUZZ)
  add_executable(fuzz_ply tests/fuzz/fuzz_ply.cpp core/geometry.cpp core/pages.cpp io/ply.cpp io/ply_header.cpp io/ply_decode.cpp
    io/ply_encode.cpp io/ply_mesh.cpp io/files.cpp)
  target_include_directories(fuzz_ply PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_ply PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_ply PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

# Installed: the gls binary, the libraries with their headers under <gls/...>, and a CMake
# package (find_package(gls CONFIG) and target_link_libraries(app gls::gls)).
if(GLS_INSTALL)
  install(TARGETS gls RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(TARGETS gls_module_pcl gls_module_vdb gls_module_cholmod LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/gls)
  if(GLS_MPI)
    install(TARGETS gls_module_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/gls)
  endif()
  if(GLS_PYTHON)
    install(TARGETS gls_python LIBRARY DESTINATION ${GLS_PYTHON_INSTALL_DIR}/gls)
    install(FILES python/gls/__init__.py DESTINATION ${GLS_PYTHON_INSTALL_DIR}/gls)
  endif()
  install(TARGETS gls_core gls_io gls_solve gls_partition gls_stream gls_run gls_tools gls_all EXPORT glsTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY core io solve partition stream run tools DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/gls
    FILES_MATCHING PATTERN "*.h" PATTERN "internal.h" EXCLUDE PATTERN "detail" EXCLUDE)
  install(EXPORT glsTargets NAMESPACE gls:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gls)
  configure_package_config_file(cmake/glsConfig.cmake.in ${PROJECT_BINARY_DIR}/glsConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gls)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/glsConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/glsConfig.cmake ${PROJECT_BINARY_DIR}/glsConfigVersion.cmake
    cmake/glsDependencies.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gls)
endif()

if(GLS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
