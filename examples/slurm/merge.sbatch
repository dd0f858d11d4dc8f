#!/bin/bash
# The merge step after grade.sbatch: every shard's rows and pages into OUT/merged, as one grader would have
# written them (refused, naming the shard, if one is missing or a submission was graded twice).
#
#   sbatch --dependency=afterok:JOBID examples/slurm/merge.sbatch OUT
#
# Then, as on one machine: mark OUT/merged/written.csv, and flexlab gradebook OUT/merged --out ... .
#SBATCH --job-name=flexlab-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=flexlab-merge-%j.log
set -euo pipefail
out=${1:?usage: sbatch merge.sbatch OUT}
exec ${FLEXLAB:-flexlab} grade --merge "$out"/shard-* --out "$out/merged"
