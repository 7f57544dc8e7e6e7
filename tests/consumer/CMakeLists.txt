# A project that uses gls as a user would: through its installed CMake package.
cmake_minimum_required(VERSION 3.25)
project(gls_consumer LANGUAGES CXX)
find_package(gls CONFIG REQUIRED)
message(STATUS "gls from ${gls_DIR}")
add_executable(app app.cpp)
target_link_libraries(app gls::gls)
