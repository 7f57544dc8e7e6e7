#!/usr/bin/env bash
# Thread scaling of gls's defaults on a noisy torus of N vertices (noise 0.3 h), file to file:
# median wall time of RUNS runs with --threads 1 and --threads 2, in core and forced out of
# core, with OpenMP's default (spinning) waits and with OMP_WAIT_POLICY=passive, alone and
# beside a process that keeps one core busy. Issue 14 asks for 2 threads >= 1.8x one.
#   bench/threads.sh [BUILD_DIR] [DIR] [N] [RUNS]
set -euo pipefail
build=${1:-build}
dir=${2:-/tmp}
vertices=${3:-1000000}
runs=${4:-3}
echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
noisy="$dir/gls_threads_torus_$$.ply"
out="$dir/gls_threads_out_$$.ply"
busy=
trap 'rm -f "$noisy" "$out"; [[ -n $busy ]] && kill "$busy" 2> /dev/null || true' EXIT
"$build/gls" synth torus --vertices "$vertices" --noise 0.3 --out "$noisy" > /dev/null 2>&1
source "$(dirname "$0")/median.sh"
median_s() { awk -v ms="$(median_ms "$@")" 'BEGIN {printf "%.2f", ms / 1000}'; }
printf "%-12s %-8s %-10s %8s %8s %8s\n" mode waits competing "1 thread" "2" speedup
for competing in no yes; do
    if [[ $competing == yes ]]; then
        (while :; do :; done) &
        busy=$!
    fi
    for mode in in-core out-of-core; do
        for waits in default passive; do
            policy=()
            [[ $waits == passive ]] && policy=(env OMP_WAIT_POLICY=passive)
            one=$(median_s "${policy[@]}" "$build/gls" smooth "$noisy" "$out" --quiet --"$mode" --threads 1)
            two=$(median_s "${policy[@]}" "$build/gls" smooth "$noisy" "$out" --quiet --"$mode" --threads 2)
            printf "%-12s %-8s %-10s %8s %8s %8s\n" "$mode" "$waits" "$competing" "$one" "$two" \
                "$(awk -v a="$one" -v b="$two" 'BEGIN {printf "%.2fx", a / b}')"
        done
    done
    if [[ -n $busy ]]; then
        kill "$busy"
        busy=
    fi
done
