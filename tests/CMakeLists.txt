find_package(GTest REQUIRED)
add_executable(gls_tests test_ply.cpp test_solve.cpp test_stream.cpp test_cli.cpp test_safety.cpp test_compare.cpp)
target_link_libraries(gls_tests PRIVATE gls_stream gls_solve gls_tools GTest::gtest GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(gls_tests PRIVATE GLS_BINARY="$<TARGET_FILE:gls>" GLS_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data"
  GLS_FUZZ_CORPUS="${CMAKE_BINARY_DIR}/fuzz-corpus" GLS_MPIRUN="$<IF:$<BOOL:${GLS_MPI}>,${MPIEXEC_EXECUTABLE},>")
add_dependencies(gls_tests gls)
include(GoogleTest)
gtest_discover_tests(gls_tests DISCOVERY_TIMEOUT 60)
