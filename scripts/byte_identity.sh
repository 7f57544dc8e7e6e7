#!/usr/bin/env bash
# Writes a fixed set of gls outputs (three real scans; in core, out of core with small patches,
# staged in shards, MPI) and prints one SHA-256 per output, so two builds can be compared:
#   scripts/byte_identity.sh GLS_BINARY OUT_DIR [DATA_DIR]      then diff the two listings.
# A refactoring that keeps the bytes prints the same listing.
set -euo pipefail
gls=$(realpath "$1")
out=$2
data=${3:-$(dirname "$0")/../../shared/data}
mkdir -p "$out"
meshes=(bunny_zipper raw_bunny_bun000 dragon_vrip_res3)
for m in "${meshes[@]}"; do
    in=$data/$m.ply
    [ -f "$in" ] || { echo "byte_identity: $in missing" >&2; exit 1; }
    "$gls" smooth "$in" "$out/$m.incore.ply" --in-core --quiet --threads 2
    "$gls" smooth "$in" "$out/$m.outofcore.ply" --out-of-core --patch-vertices 3000 --quiet --threads 2
    "$gls" smooth "$in" "$out/$m.passes.ply" --out-of-core --patch-vertices 2000 --halo-rings 4 --passes 3 --quiet --threads 1
    work=$out/$m.work
    rm -rf "$work"
    "$gls" partition "$in" --work "$work" --patch-vertices 3000 --quiet > /dev/null
    for s in 2 0 1; do "$gls" solve-patches --work "$work" --shard "$s/3" --quiet; done
    "$gls" blend --work "$work" "$out/$m.staged.ply" --quiet
    rm -rf "$work"
    if command -v mpirun > /dev/null; then
        mpirun --allow-run-as-root --oversubscribe -n 3 "$gls" smooth "$in" "$out/$m.mpi.ply" \
            --out-of-core --patch-vertices 3000 --quiet --threads 1
    fi
done
(cd "$out" && sha256sum -- *.ply)
