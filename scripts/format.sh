#!/usr/bin/env bash
# clang-format (.clang-format) over the C++ sources changed since BASE (default: the previous
# commit; every source when there is none): rewrites them, or with --check lists those that
# differ and fails.
#   scripts/format.sh [--check] [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
check=false
if [ "${1:-}" = "--check" ]; then check=true; shift; fi
base=${1:-HEAD~1}
command -v clang-format >/dev/null || { echo "format: clang-format not installed (apt-get install clang-format)"; exit 1; }
git rev-parse --verify -q "$base^{commit}" >/dev/null || base=4b825dc642cb6eb9a060e54bf8d69288fbee4904
mapfile -t files < <(git diff --name-only --no-renames --diff-filter=d "$base" -- '*.cpp' '*.h')
[ ${#files[@]} -gt 0 ] || { echo "format: no C++ sources changed since $base"; exit 0; }
if ! $check; then
    clang-format -i "${files[@]}"
    exit 0
fi
differ=()
for f in "${files[@]}"; do
    clang-format "$f" | cmp -s - "$f" || differ+=("$f")
done
if [ ${#differ[@]} -gt 0 ]; then
    echo "format: not formatted (run scripts/format.sh): ${differ[*]}"
    exit 1
fi
echo "format: ${#files[@]} changed sources formatted"
