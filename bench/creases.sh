#!/usr/bin/env bash
# What --features auto (creases) costs next to plain GLS, side by side on this machine: a
# torus (no crease to find) and a cube (12 edges) of N vertices, noise 0.3 h, in core and out of
# core; median wall time of RUNS runs, peak resident memory (/usr/bin/time -v) and the ratio.
#   bench/creases.sh [BUILD_DIR] [DIR] [N] [RUNS]
set -euo pipefail
build=${1:-build}
dir=${2:-/tmp}
vertices=${3:-1000000}
runs=${4:-3}
echo "== machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
printf "%-6s %-12s %-8s %9s %9s %9s\n" shape mode features seconds "peak MiB" ratio
for shape in torus cube; do
    noisy="$dir/gls_creases_${shape}_$$.ply"
    "$build/gls" synth "$shape" --vertices "$vertices" --noise 0.3 --out "$noisy" > /dev/null 2>&1
    for mode in --in-core --out-of-core; do
        plain=""
        for features in none auto; do
            times=()
            peak=0
            for ((r = 0; r < runs; ++r)); do
                /usr/bin/time -v "$build/gls" smooth "$noisy" "$dir/gls_creases_out_$$.ply" "$mode" \
                    --features "$features" --quiet 2> "$dir/gls_creases_time_$$.txt"
                times+=("$(awk -F': ' '/Elapsed/ {n = split($2, t, ":"); s = 0; for (i = 1; i <= n; ++i) s = 60 * s + t[i]; print s}' "$dir/gls_creases_time_$$.txt")")
                kib=$(awk -F': ' '/Maximum resident/ {print $2}' "$dir/gls_creases_time_$$.txt")
                ((kib > peak)) && peak=$kib
            done
            median=$(printf "%s\n" "${times[@]}" | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
            [[ -z $plain ]] && plain=$median
            printf "%-6s %-12s %-8s %9.2f %9d %9.2f\n" "$shape" "${mode#--}" "$features" "$median" $((peak / 1024)) \
                "$(awk -v a="$median" -v b="$plain" 'BEGIN {print a / b}')"
        done
    done
    rm -f "$noisy" "$dir/gls_creases_out_$$.ply" "$dir/gls_creases_time_$$.txt"
done
