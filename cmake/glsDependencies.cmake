# The dependencies of gls's static libraries, found the same way when gls is built and when an
# installed gls is found (glsConfig.cmake includes this file), so that the exported targets
# name only imported targets, never a path of the machine that built them. Sets
# GLS_DEPENDENCIES_FOUND and, when something is missing, GLS_DEPENDENCIES_MISSING.
set(GLS_DEPENDENCIES_MISSING)

find_package(Eigen3 3.3 QUIET NO_MODULE)
if(NOT TARGET Eigen3::Eigen)
  list(APPEND GLS_DEPENDENCIES_MISSING "Eigen3 (libeigen3-dev)")
endif()
find_package(OpenMP QUIET COMPONENTS CXX)
if(NOT TARGET OpenMP::OpenMP_CXX)
  list(APPEND GLS_DEPENDENCIES_MISSING "OpenMP")
endif()

# OpenVDB installs its find module in a folder of its own: look for it on the usual prefixes,
# and keep it on the module path only while OpenVDB is found (its FindTBB and friends must not
# shadow a consumer's own).
if(NOT TARGET OpenVDB::openvdb)
  find_path(GLS_OPENVDB_MODULE_DIR FindOpenVDB.cmake
    PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB lib64/cmake/OpenVDB share/cmake/OpenVDB
    DOC "Folder of OpenVDB's FindOpenVDB.cmake")
  set(_gls_module_path ${CMAKE_MODULE_PATH})
  if(GLS_OPENVDB_MODULE_DIR)
    list(APPEND CMAKE_MODULE_PATH ${GLS_OPENVDB_MODULE_DIR})
  endif()
  find_package(OpenVDB QUIET)
  set(CMAKE_MODULE_PATH ${_gls_module_path})
endif()
if(NOT TARGET OpenVDB::openvdb)
  list(APPEND GLS_DEPENDENCIES_MISSING "OpenVDB (libopenvdb-dev)")
endif()

# PCL's CMake config drags in VTK and Qt; only four of its libraries are used, found directly.
# SuiteSparse 5 has no CMake package. Both become imported targets.
if(NOT TARGET gls_deps::pcl)
  find_path(GLS_PCL_INCLUDE_DIR pcl/point_types.h PATH_SUFFIXES pcl-1.13 pcl-1.12 pcl-1.11)
  set(_gls_pcl_libraries)
  foreach(component features search kdtree common)
    find_library(GLS_PCL_${component}_LIBRARY NAMES pcl_${component})
    list(APPEND _gls_pcl_libraries ${GLS_PCL_${component}_LIBRARY})
  endforeach()
  if(GLS_PCL_INCLUDE_DIR AND NOT _gls_pcl_libraries MATCHES "NOTFOUND")
    add_library(gls_deps::pcl INTERFACE IMPORTED)
    set_target_properties(gls_deps::pcl PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${GLS_PCL_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "${_gls_pcl_libraries}")
  endif()
endif()
if(NOT TARGET gls_deps::pcl)
  list(APPEND GLS_DEPENDENCIES_MISSING "PCL (libpcl-dev)")
endif()
if(NOT TARGET gls_deps::cholmod)
  find_path(GLS_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(GLS_CHOLMOD_LIBRARY cholmod)
  if(GLS_CHOLMOD_INCLUDE_DIR AND GLS_CHOLMOD_LIBRARY)
    add_library(gls_deps::cholmod INTERFACE IMPORTED)
    set_target_properties(gls_deps::cholmod PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${GLS_CHOLMOD_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "${GLS_CHOLMOD_LIBRARY}")
  endif()
endif()
if(NOT TARGET gls_deps::cholmod)
  list(APPEND GLS_DEPENDENCIES_MISSING "CHOLMOD (libsuitesparse-dev)")
endif()
if(NOT TARGET PkgConfig::FLANN)
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(FLANN QUIET IMPORTED_TARGET flann)
  endif()
endif()
if(NOT TARGET PkgConfig::FLANN)
  list(APPEND GLS_DEPENDENCIES_MISSING "FLANN (libflann-dev, pkg-config)")
endif()

if(GLS_DEPENDENCIES_MISSING)
  set(GLS_DEPENDENCIES_FOUND FALSE)
else()
  set(GLS_DEPENDENCIES_FOUND TRUE)
endif()
