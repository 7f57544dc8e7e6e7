#!/usr/bin/env bash
# Lists the library's longest functions (lines, clang-tidy's count) and those above the
# project's limits: 120 lines, cognitive complexity 60. Exit status 1 if any is above.
#   scripts/function_sizes.sh [BUILD_DIR] [TOP]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
top=${2:-10}
mapfile -t files < <(git ls-files 'core/*.cpp' 'io/*.cpp' 'solve/*.cpp' 'partition/*.cpp' 'stream/*.cpp' 'run/*.cpp' 'tools/*.cpp' 'cli/*.cpp' 'bench/*.cpp')
out=$(clang-tidy -p "$build" --quiet \
    --checks='-*,readability-function-size,readability-function-cognitive-complexity' \
    --config="{CheckOptions: [{key: readability-function-size.LineThreshold, value: 40},
               {key: readability-function-cognitive-complexity.Threshold, value: 60}]}" \
    "${files[@]}" 2>/dev/null || true)
echo "Longest functions (lines):"
printf '%s\n' "$out" | awk '
    /warning: function .* exceeds recommended size/ { match($0, /function \x27[^\x27]*\x27/); name = substr($0, RSTART + 10, RLENGTH - 11); file = $1; sub(/:[0-9]+:[0-9]+:$/, "", file); next_lines = 1; next }
    next_lines && /note: [0-9]+ lines including/ { split($0, a, "note: "); split(a[2], b, " "); print b[1] "\t" name "\t" file; next_lines = 0 }' |
    sort -rn | head -n "$top"
over=$(printf '%s\n' "$out" | grep -E 'note: (1[2-9][0-9]|[2-9][0-9]{2}|[0-9]{4,}) lines including' || true)
complex=$(printf '%s\n' "$out" | grep -E 'cognitive complexity of [0-9]+' || true)
if [ -n "$complex" ]; then echo "Above cognitive complexity 60:"; printf '%s\n' "$complex"; fi
if [ -n "$over" ] || [ -n "$complex" ]; then exit 1; fi
echo "none above 120 lines or cognitive complexity 60"
