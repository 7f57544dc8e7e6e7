# The dependencies of gls's static libraries, found the same way when gls is built and when an
# installed gls is found (glsConfig.cmake includes this file), so that the exported targets
# name only imported targets, never a path of the machine that built them. Sets
# GLS_DEPENDENCIES_FOUND and, when something is missing, GLS_DEPENDENCIES_MISSING.
set(GLS_DEPENDENCIES_MISSING)

find_package(Eigen3 3.3 QUIET NO_MODULE)
if(NOT TARGET Eigen3::Eigen)
  list(APPEND GLS_DEPENDENCIES_MISSING "Eigen3 (libeigen3-dev)")
endif()
find_package(ZLIB QUIET)
if(NOT TARGET ZLIB::ZLIB)
  list(APPEND GLS_DEPENDENCIES_MISSING "zlib (zlib1g-dev)")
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
# gls_deps::NAME from a header (found with `header_suffixes`) and libraries found by name;
# `package` names what to install when they are missing.
function(gls_imported_library name header header_suffixes package)
  if(TARGET gls_deps::${name})
    return()
  endif()
  find_path(GLS_${name}_INCLUDE_DIR ${header} PATH_SUFFIXES ${header_suffixes})
  set(libraries)
  foreach(library IN LISTS ARGN)
    find_library(GLS_${library}_LIBRARY NAMES ${library})
    list(APPEND libraries ${GLS_${library}_LIBRARY})
  endforeach()
  if(NOT GLS_${name}_INCLUDE_DIR OR libraries MATCHES "NOTFOUND")
    set(GLS_DEPENDENCIES_MISSING ${GLS_DEPENDENCIES_MISSING} "${package}" PARENT_SCOPE)
    return()
  endif()
  add_library(gls_deps::${name} INTERFACE IMPORTED)
  set_target_properties(gls_deps::${name} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${GLS_${name}_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${libraries}")
endfunction()
gls_imported_library(pcl pcl/point_types.h "pcl-1.13;pcl-1.12;pcl-1.11" "PCL (libpcl-dev)"
  pcl_features pcl_search pcl_kdtree pcl_common)
gls_imported_library(cholmod cholmod.h suitesparse "CHOLMOD (libsuitesparse-dev)" cholmod)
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
