#!/usr/bin/env bash
# Peak disk use of out-of-core runs against the input's size, by scan size: the spill
# directory is sampled every 20 ms while `gls smooth --out-of-core` runs (default budget and
# patches, and the spooled copy of standard input counted too), and the disk figure the
# run estimated beforehand is printed beside it.
#   bench/disk_usage.sh [BUILD_DIR] [DIR] [VERTEX COUNTS...]
# GLS_OPTIONS adds options to the smooth command (e.g. GLS_OPTIONS="--memory-budget 256M").
set -euo pipefail
build=${1:-build}
dir=${2:-/tmp}
shift 2 2>/dev/null || true
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(36000 100000 1000000 5000000)
echo "== machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
printf '%10s %12s %12s %8s %12s %8s\n' vertices input_bytes peak_bytes ratio estimated est/peak
for n in "${sizes[@]}"; do
    work=$(mktemp -d "$dir/gls-disk-XXXXXX")
    "$build/gls" synth torus --vertices "$n" --noise 0.2 --out "$work/in.ply" 2>/dev/null
    mkdir "$work/tmp"
    "$build/gls" smooth "$work/in.ply" "$work/out.ply" --out-of-core --quiet --tmp "$work/tmp" \
        --report "$work/report.json" ${GLS_OPTIONS:-} &
    pid=$!
    peak=0
    while kill -0 "$pid" 2>/dev/null; do
        used=$(du -sb "$work/tmp" 2>/dev/null | cut -f1 || true)  # files vanish while it counts
        [ "${used:-0}" -gt "$peak" ] && peak=$used
        sleep 0.02
    done
    wait "$pid"
    input=$(stat -c %s "$work/in.ply")
    estimated=$(grep -o '"disk_estimate_bytes":[0-9]*' "$work/report.json" | cut -d: -f2)
    awk -v n="$n" -v i="$input" -v p="$peak" -v e="${estimated:-0}" \
        'BEGIN { printf "%10d %12.0f %12.0f %8.2f %12.0f %8.2f\n", n, i, p, p / i, e, e / p }'
    rm -rf "$work"
done
