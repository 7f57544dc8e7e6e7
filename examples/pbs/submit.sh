#!/usr/bin/env bash
# The same three stages on PBS Pro / OpenPBS: partition, an array of SHARDS solve tasks
# (PBS_ARRAY_INDEX = 0 .. SHARDS-1), blend. WORK must be on a shared file system.
#   examples/pbs/submit.sh IN.ply OUT.ply WORK_DIR [SHARDS]
set -euo pipefail
in=$1 out=$2 work=$3 shards=${4:-16}
here=$(dirname "$0")
partition=$(qsub -v IN="$in",WORK="$work" "$here/partition.pbs")
solve=$(qsub -W depend=afterok:"$partition" -J 0-$((shards - 1)) -v WORK="$work",SHARDS="$shards" "$here/solve.pbs")
qsub -W depend=afterok:"$solve" -v WORK="$work",OUT="$out" "$here/blend.pbs"
