#!/usr/bin/env bash
# Quick start: install dependencies, build, and smooth a synthetic noisy scan against its
# ground truth, printing the figures before and after.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -B build -S . -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
build/gls synth torus --vertices 1000000 --noise 0.3 --out "$work/noisy.ply" --clean "$work/clean.ply"
build/gls smooth "$work/noisy.ply" "$work/smoothed.ply"
echo "noisy    vs ground truth: $(build/gls compare "$work/noisy.ply" "$work/clean.ply")"
echo "smoothed vs ground truth: $(build/gls compare "$work/smoothed.ply" "$work/clean.ply")"
