#!/usr/bin/env bash
# Issue 4's figures on one machine, side by side on one 5M-vertex noisy torus (out of core):
# one process with 2 threads; mpirun -n 2 with 1 thread per rank; the staged commands with 2
# shards run at the same time (1 thread each). Wall time and peak resident memory per
# process (/usr/bin/time), and whether all three outputs are byte-identical.
#   bench/cluster.sh [BUILD_DIR] [DIR] [VERTICES]
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
dir=${2:-/tmp}/gls_cluster_$$
vertices=${3:-5000000}
gls=$build/gls
mkdir -p "$dir"
trap 'rm -rf "$dir"' EXIT
echo "== machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB; $vertices vertices"
"$gls" synth torus --vertices "$vertices" --noise 0.2 --out "$dir/in.ply"
timed() { /usr/bin/time -f "%e s wall, %M KiB peak" "$@"; }

echo "-- one process, 2 threads"
timed "$gls" smooth "$dir/in.ply" "$dir/one.ply" --out-of-core --threads 2 --quiet --tmp "$dir"

echo "-- mpirun -n 2, 1 thread per rank (a line per rank, then the whole run)"
start=$(date +%s.%N)
OMP_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -n 2 \
    /usr/bin/time -f "rank: %e s wall, %M KiB peak" "$gls" smooth "$dir/in.ply" "$dir/mpi.ply" --out-of-core --quiet --tmp "$dir"
echo "mpirun: $(awk "BEGIN {print $(date +%s.%N) - $start}") s wall"

echo "-- staged: partition, 2 shards side by side (1 thread each), blend"
start=$(date +%s.%N)
timed "$gls" partition "$dir/in.ply" --work "$dir/work" --quiet > /dev/null
( timed "$gls" solve-patches --work "$dir/work" --shard 0/2 --threads 1 --quiet ) &
( timed "$gls" solve-patches --work "$dir/work" --shard 1/2 --threads 1 --quiet ) &
wait
timed "$gls" blend --work "$dir/work" "$dir/staged.ply" --quiet
echo "staged: $(awk "BEGIN {print $(date +%s.%N) - $start}") s wall"

cmp "$dir/one.ply" "$dir/mpi.ply" && cmp "$dir/one.ply" "$dir/staged.ply" && echo "outputs byte-identical"
