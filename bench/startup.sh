#!/usr/bin/env bash
# gls's fixed costs on this machine: whole-process wall time (median of RUNS runs, in ms) of
# `gls --version`, of a 5-vertex mesh smoothed file to file, of the same with the paper's
# point features (which loads the PCL module) and forced out of core (the OpenVDB module),
# and the dynamic loader's relocation count for `--version`. `true` (the program, started the
# same way, not the shell builtin) shows what the measurement itself costs.
#   bench/startup.sh [BUILD_DIR] [RUNS]
set -euo pipefail
build=${1:-build}
runs=${2:-21}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "== machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB, $(uname -r)"
# A square pyramid: 5 vertices, 6 triangles, closed.
cat > "$dir/five.ply" <<'PLY'
ply
format ascii 1.0
element vertex 5
property float x
property float y
property float z
element face 6
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
0.5 0.5 1
3 0 2 1
3 0 3 2
3 0 1 4
3 1 2 4
3 2 3 4
3 3 0 4
PLY
source "$(dirname "$0")/median.sh"
printf "%-40s %10s\n" run "median ms"
printf "%-40s %10s\n" "/bin/true (starting any process)" "$(median_ms /bin/true)"
printf "%-40s %10s\n" "gls --version" "$(median_ms "$build/gls" --version)"
printf "%-40s %10s\n" "5 vertices, in core" "$(median_ms "$build/gls" smooth "$dir/five.ply" "$dir/out.ply" -q)"
printf "%-40s %10s\n" "5 vertices, --features pinned-auto" \
    "$(median_ms "$build/gls" smooth "$dir/five.ply" "$dir/out.ply" -q --features pinned-auto)"
printf "%-40s %10s\n" "5 vertices, --out-of-core" \
    "$(median_ms "$build/gls" smooth "$dir/five.ply" "$dir/out.ply" -q --out-of-core)"
relocations=$(LD_DEBUG=statistics "$build/gls" --version 2>&1 >/dev/null | awk '/final number of relocations:/ {print $NF; exit}')
printf "%-40s %10s\n" "relocations at start (--version)" "$relocations"
