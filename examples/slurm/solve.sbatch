#!/usr/bin/env bash
# One shard of the patch solves: shard I of N comes from SLURM_ARRAY_TASK_ID, _MIN and _COUNT.
# Patches are up to 200k vertices (fewer with a smaller budget); at lambda 0.05 each takes
# about 0.5 s per 100k vertices on one core (4-5x that at lambda 0.01). A rerun skips
# finished patches, so a failed or preempted task is simply requeued.
#SBATCH --job-name=gls-solve
#SBATCH --cpus-per-task=2
#SBATCH --mem=3G
#SBATCH --time=01:00:00
#SBATCH --requeue
set -euo pipefail
gls solve-patches --work "$WORK" --memory-budget 2G --threads "$SLURM_CPUS_PER_TASK"
# With --passes K > 1: submit one array per pass with --pass P, each followed by
# "gls blend --work $WORK --pass P" (see blend.sbatch), the last blend writing OUT.
