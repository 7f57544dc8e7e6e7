#!/usr/bin/env bash
# Blends the patch results and writes OUT (refused, naming the missing patches, if any
# shard has not finished). Time: about the time to read and write the scan.
#SBATCH --job-name=gls-blend
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=01:00:00
set -euo pipefail
gls blend --work "$WORK" "$OUT" --memory-budget 3G --report "$OUT.json"
gls status --work "$WORK"
