#!/usr/bin/env bash
# Issue 3's figures, side by side on this machine: 1M-vertex torus in core, out of core and
# direct at lambda 0.05 and 0.01 with 2 and 1 threads; 20M out of core; 30M within a 512 MiB
# budget, peak resident memory measured by /usr/bin/time -v. Needs about 15 GB in DIR.
#   bench/out_of_core.sh [BUILD_DIR] [DIR]
set -euo pipefail
build=${1:-build}
dir=${2:-/tmp}
echo "== machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
echo "== 1M vertices: in-core CG, out-of-core stream, direct"
"$build/gls_bench" --vertices 1000000 --modes cg,stream,direct --lambdas 0.05,0.01 --threads 2,1 --runs 3 --dir "$dir"
echo "== 20M vertices: out-of-core stream (default budget)"
"$build/gls_bench" --vertices 20000000 --modes stream --threads 2 --runs 1 --dir "$dir"
echo "== 30M vertices, --memory-budget 512M"
noisy="$dir/gls_bench_30m_$$.ply"
"$build/gls" synth torus --vertices 30000000 --noise 0.2 --out "$noisy"
ls -l "$noisy"
/usr/bin/time -v "$build/gls" smooth "$noisy" "$dir/gls_bench_30m_out_$$.ply" --memory-budget 512M \
    --report "$dir/gls_bench_30m_$$.json" --quiet 2> "$dir/gls_bench_30m_time_$$.txt"
grep -E "Maximum resident set size|Elapsed" "$dir/gls_bench_30m_time_$$.txt"
cat "$dir/gls_bench_30m_$$.json"
rm -f "$noisy" "$dir/gls_bench_30m_out_$$.ply" "$dir/gls_bench_30m_$$.json" "$dir/gls_bench_30m_time_$$.txt"
