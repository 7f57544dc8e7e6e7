#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy's checks) on the C++ sources changed since BASE (default: the
# previous commit), with the compile commands of BUILD_DIR. Fails on the checks that are errors.
#   scripts/tidy.sh [BUILD_DIR] [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
base=${2:-HEAD~1}
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not installed (apt-get install clang-tidy)"; exit 1; }
git rev-parse --verify -q "$base" >/dev/null || base=$(git rev-list --max-parents=0 HEAD)
mapfile -t files < <(git diff --name-only --diff-filter=AM "$base" -- '*.cpp' | grep -Ev '^tests/(fuzz|consumer)/' || true)
if [ ${#files[@]} -eq 0 ]; then
    echo "tidy: no C++ sources changed since $base"
    exit 0
fi
echo "tidy: ${#files[@]} files changed since $base"
clang-tidy -p "$build" --quiet "${files[@]}"
