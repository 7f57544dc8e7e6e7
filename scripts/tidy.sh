#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy's checks) on the C++ sources changed since BASE (default: the
# previous commit; every source when there is none, as in a shallow clone), with the compile
# commands of BUILD_DIR. Fails on the checks that are errors.
#   scripts/tidy.sh [BUILD_DIR] [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
base=${2:-HEAD~1}
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not installed (apt-get install clang-tidy)"; exit 1; }
[ -f "$build/compile_commands.json" ] || { echo "tidy: no $build/compile_commands.json: configure first"; exit 1; }
# Git's empty tree: with no earlier commit to compare with, every file counts as changed.
git rev-parse --verify -q "$base^{commit}" >/dev/null || base=4b825dc642cb6eb9a060e54bf8d69288fbee4904
changed=$(git diff --name-only --no-renames --diff-filter=d "$base" -- '*.cpp')
mapfile -t files < <(printf '%s\n' "$changed" | grep -Ev '^(tests/(fuzz|consumer)/|$)' || true)
if [ ${#files[@]} -eq 0 ]; then
    echo "tidy: no C++ sources changed since $base"
    exit 0
fi
echo "tidy: ${#files[@]} files changed since $base"
clang-tidy -p "$build" --quiet "${files[@]}"
