#!/usr/bin/env bash
# Reads IN once and writes the work directory (a manifest, patches, the boundary solve).
# Memory: --memory-budget plus about 100 MB; time: about 1 s per million vertices, plus
# reading IN; disk in WORK: about 4x the binary size of IN.
#SBATCH --job-name=gls-partition
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
set -euo pipefail
# GLS_OPTIONS: smoothing options, e.g. "--lambda 0.03 --passes 2" (the same for every stage).
# shellcheck disable=SC2086
gls partition "$IN" --work "$WORK" --memory-budget 3G --threads "$SLURM_CPUS_PER_TASK" $GLS_OPTIONS
