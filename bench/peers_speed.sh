#!/usr/bin/env bash
# gls against OpenMesh's Jacobi Laplace (20 iterations, gls_openmesh) on a noisy torus of N
# vertices (noise 0.3 h), both file to file, side by side in one run: median wall time and peak
# resident memory of RUNS runs each, and their ratio (issue 14 asks for gls <= 0.4x OpenMesh).
#   bench/peers_speed.sh [BUILD_DIR] [DIR] [N] [RUNS]
set -euo pipefail
build=${1:-build}
dir=${2:-/tmp}
vertices=${3:-1000000}
runs=${4:-5}
[[ -x $build/gls_openmesh ]] || { echo "peers_speed.sh: $build/gls_openmesh was not built (install libopenmesh-dev)" >&2; exit 1; }
echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
noisy="$dir/gls_peers_torus_$$.ply"
out="$dir/gls_peers_out_$$.ply"
times_file="$dir/gls_peers_time_$$.txt"
trap 'rm -f "$noisy" "$out" "$times_file"' EXIT
"$build/gls" synth torus --vertices "$vertices" --noise 0.3 --out "$noisy" > /dev/null 2>&1
declare -A times peak
seconds_of() { awk -F': ' '/Elapsed/ {n = split($2, t, ":"); s = 0; for (i = 1; i <= n; ++i) s = 60 * s + t[i]; print s}' "$1"; }
# The two alternate, so that a slow spell of the machine hits both alike.
for ((r = 0; r < runs; ++r)); do
    /usr/bin/time -v "$build/gls" smooth "$noisy" "$out" --quiet 2> "$times_file"
    times[gls]+="$(seconds_of "$times_file") "
    kib=$(awk -F': ' '/Maximum resident/ {print $2}' "$times_file")
    ((kib > ${peak[gls]:-0})) && peak[gls]=$kib
    /usr/bin/time -v "$build/gls_openmesh" "$noisy" "$out" --iterations 20 > /dev/null 2> "$times_file"
    times[openmesh]+="$(seconds_of "$times_file") "
    kib=$(awk -F': ' '/Maximum resident/ {print $2}' "$times_file")
    ((kib > ${peak[openmesh]:-0})) && peak[openmesh]=$kib
done
declare -A median
printf "%-34s %9s %9s\n" run seconds "peak MiB"
for run in gls openmesh; do
    median[$run]=$(printf "%s\n" ${times[$run]} | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
    label="gls smooth (defaults)"
    [[ $run == openmesh ]] && label="OpenMesh Jacobi Laplace, 20 its"
    printf "%-34s %9.2f %9d\n" "$label" "${median[$run]}" $((${peak[$run]} / 1024))
done
printf "gls / OpenMesh: %.2f (medians of %d)\n" "$(awk -v a="${median[gls]}" -v b="${median[openmesh]}" 'BEGIN {print a / b}')" "$runs"
