#!/usr/bin/env bash
# Smooths one scan on a Slurm cluster as three dependent jobs:
#   partition (1 task) -> solve (a job array of SHARDS tasks) -> blend (1 task).
# WORK must be on a file system every node sees. Usage:
#   examples/slurm/submit.sh IN.ply OUT.ply WORK_DIR [SHARDS] [extra gls smooth options...]
set -euo pipefail
in=$1 out=$2 work=$3 shards=${4:-16}
shift $(( $# < 4 ? $# : 4 ))
here=$(dirname "$0")
partition=$(sbatch --parsable --export=ALL,IN="$in",WORK="$work",GLS_OPTIONS="$*" "$here/partition.sbatch")
solve=$(sbatch --parsable --dependency=afterok:"$partition" --array=0-$((shards - 1)) \
        --export=ALL,WORK="$work" "$here/solve.sbatch")
blend=$(sbatch --parsable --dependency=afterok:"$solve" --export=ALL,WORK="$work",OUT="$out" "$here/blend.sbatch")
echo "partition $partition, solve $solve (array of $shards), blend $blend"
echo "progress: gls status --work $work"
