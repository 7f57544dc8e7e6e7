#!/usr/bin/env bash
# Builds the unit tests with AddressSanitizer and UndefinedBehaviorSanitizer and runs them
# (all but the few that solve 200k-vertex meshes or real scans, which take minutes there, and
# the MPI test: Open MPI's own runtime leaks at exit, which LeakSanitizer reports). The package
# tests are not registered in a sanitized build.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -B build-sanitize -S . -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGLS_SANITIZE=ON -DGLS_BUILD_TESTS=ON >/dev/null
cmake --build build-sanitize -j"$(nproc)" --target gls gls_tests
# LeakSanitizer's tracer crashed reading the dynamic TLS of the dlopen'ed module libgls-vdb.so
# at exit (RunLayer.APatchAboveTheMemoryBudgetIsWarnedAbout, every run: "Tracer caught signal
# 11"), so it does not follow __tls_get_addr; heap leaks are still reported.
export ASAN_OPTIONS=detect_leaks=1:intercept_tls_get_addr=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-sanitize --output-on-failure --no-tests=error -j2 --timeout 900 \
  -E "CgAgreesWithDirectSolveOnNoisyShapes|RealScans|SmallLambda|Interrupted|Mpi"
