find_package(GTest REQUIRED)
set(GLS_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
  "Real scans for the tests (shared/data beside the checkout); tests that need them skip when absent")
add_executable(gls_tests test_ply.cpp test_solve.cpp test_stream.cpp test_patch.cpp test_run.cpp test_cli.cpp test_safety.cpp test_compare.cpp test_formats.cpp test_render.cpp)
target_link_libraries(gls_tests PRIVATE gls_run gls_stream gls_solve gls_tools GTest::gtest GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(gls_tests PRIVATE GLS_BINARY="$<TARGET_FILE:gls>" GLS_SHARED_DATA="${GLS_TEST_DATA_DIR}"
  GLS_FUZZ_CORPUS="${PROJECT_BINARY_DIR}/fuzz-corpus" GLS_MPIRUN="$<IF:$<BOOL:${GLS_MPI}>,${MPIEXEC_EXECUTABLE},>")
add_dependencies(gls_tests gls)
gls_warnings(gls_tests)
include(GoogleTest)
gtest_discover_tests(gls_tests DISCOVERY_TIMEOUT 60)

# The Python module with pytest (not in sanitized builds: the interpreter is not sanitized).
if(GLS_PYTHON AND NOT GLS_SANITIZE)
  add_test(NAME Python.Pytest COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.Pytest PROPERTIES ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;GLS_BINARY=$<TARGET_FILE:gls>"
    TIMEOUT 600)
endif()

# The package as a consumer sees it: installed into a temporary prefix, found with
# find_package(gls CONFIG REQUIRED), linked as gls::gls, smoothing a mesh. Not for sanitized
# builds: a consumer of sanitized static libraries would need the sanitizers too.
if(GLS_SANITIZE OR NOT GLS_INSTALL)
  return()
endif()
add_test(NAME Package.InstallAndBuildAConsumer
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DROOT=${PROJECT_SOURCE_DIR}
          -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer
          -DGENERATOR=${CMAKE_GENERATOR} -DCOMPILER=${CMAKE_CXX_COMPILER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.cmake)
set_tests_properties(Package.InstallAndBuildAConsumer PROPERTIES TIMEOUT 600)
# gls itself configures with its tests off where GoogleTest cannot be found.
add_test(NAME Package.ConfiguresWithoutGoogleTest
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR} -B ${CMAKE_CURRENT_BINARY_DIR}/without-gtest -G ${CMAKE_GENERATOR}
          -DGLS_BUILD_TESTS=OFF -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON)
