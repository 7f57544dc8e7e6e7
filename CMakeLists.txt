cmake_minimum_required(VERSION 3.25)
project(gls VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GLS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(GLS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
# PCL's CMake config drags in VTK and Qt; only four of its libraries are used, found directly.
find_path(PCL_INCLUDE_DIR pcl/point_types.h PATH_SUFFIXES pcl-1.13 pcl-1.12 pcl-1.11 REQUIRED)
set(PCL_LIBRARIES)
foreach(component features search kdtree common)
  find_library(PCL_${component}_LIBRARY NAMES pcl_${component} REQUIRED)
  list(APPEND PCL_LIBRARIES ${PCL_${component}_LIBRARY})
endforeach()
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FLANN REQUIRED IMPORTED_TARGET flann)

add_compile_options(-Wall -Wextra)

# io: PLY reading and writing, the mesh arrays every stage exchanges.
add_library(gls_io STATIC io/ply.cpp io/files.cpp)
target_include_directories(gls_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# solve: the GLS system and its solvers. PCL stays inside solve/features.cpp.
add_library(gls_solve STATIC solve/assemble.cpp solve/operator.cpp solve/cg.cpp solve/precondition.cpp solve/direct.cpp solve/smooth.cpp solve/features.cpp)
target_link_libraries(gls_solve PUBLIC gls_io OpenMP::OpenMP_CXX PRIVATE Eigen3::Eigen ${PCL_LIBRARIES} PkgConfig::FLANN ${CHOLMOD_LIBRARY})
target_include_directories(gls_solve PRIVATE ${PCL_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR})

# partition: sparse-grid spatial patches (OpenVDB stays inside partition/partition.cpp).
add_library(gls_partition STATIC partition/partition.cpp)
target_link_libraries(gls_partition PUBLIC gls_io PRIVATE OpenVDB::openvdb)

# stream: the patch driver over partition and solve.
add_library(gls_stream STATIC stream/patches.cpp stream/outofcore.cpp stream/memory.cpp)
target_link_libraries(gls_stream PUBLIC gls_solve PRIVATE gls_partition OpenMP::OpenMP_CXX)
target_compile_definitions(gls_stream PRIVATE GLS_VERSION="${PROJECT_VERSION}")

# tools: synthetic scans (OpenVDB stays inside tools/synth_eight.cpp) and result comparison.
add_library(gls_tools STATIC tools/synth.cpp tools/synth_eight.cpp tools/compare.cpp)
target_link_libraries(gls_tools PUBLIC gls_io gls_solve PRIVATE OpenVDB::openvdb OpenMP::OpenMP_CXX)

# MPI (Open MPI from Debian): `mpirun -n N gls smooth` over the staged out-of-core functions.
find_package(MPI COMPONENTS CXX QUIET)
option(GLS_MPI "Build gls with MPI (on when MPI is found)" ${MPI_CXX_FOUND})

add_executable(gls cli/main.cpp cli/mpi.cpp)
target_link_libraries(gls PRIVATE gls_stream gls_solve gls_tools)
if(GLS_MPI)
  target_link_libraries(gls PRIVATE MPI::MPI_CXX)
  target_compile_definitions(gls PRIVATE GLS_MPI=1)
endif()
target_compile_definitions(gls PRIVATE GLS_VERSION="${PROJECT_VERSION}")
set_target_properties(gls PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_executable(gls_bench bench/bench.cpp)
target_link_libraries(gls_bench PRIVATE gls_stream gls_solve gls_tools)

# Fuzzing the PLY reader: clang only, see tests/fuzz/README.
option(GLS_FUZZ "Build the libFuzzer target fuzz_ply (needs clang)" OFF)
if(GLS_FUZZ)
  add_executable(fuzz_ply tests/fuzz/fuzz_ply.cpp io/ply.cpp io/files.cpp)
  target_include_directories(fuzz_ply PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_ply PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_ply PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

enable_testing()
add_subdirectory(tests)
