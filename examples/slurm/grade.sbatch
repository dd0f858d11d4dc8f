#!/bin/bash
# Grade a class on a Slurm cluster: one array task per shard, each on a node of its own.
#
#   sbatch --array=1-8 examples/slurm/grade.sbatch DOWNLOAD OUT [flexlab grade options...]
#   sbatch --dependency=afterok:JOBID examples/slurm/merge.sbatch OUT
#
# DOWNLOAD is what flexlab grade takes (a folder of student folders, or an LMS's download with --lms and
# --roster among the options); every array task grades its shard K/N of it into OUT/shard-K. N is the array's
# size, so any --array=1-N works: the shards are disjoint and together the whole class, whatever N is.
# At the time limit Slurm sends SIGTERM: the grader stops its kernels, keeps every finished row and exits 143;
# the task is requeued (--requeue) or resubmitted, and --resume grades only what is missing.
#SBATCH --job-name=flexlab-grade
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=3G
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --output=flexlab-grade-%A_%a.log
set -euo pipefail
download=${1:?usage: sbatch --array=1-N grade.sbatch DOWNLOAD OUT [options]}
out=${2:?usage: sbatch --array=1-N grade.sbatch DOWNLOAD OUT [options]}
shift 2
shard=${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=1-N grade.sbatch ...}
count=${SLURM_ARRAY_TASK_COUNT:?run as a job array: sbatch --array=1-N grade.sbatch ...}
# the node's local disk for the sandboxes' scratch folders (Slurm's TMPDIR where the cluster sets one)
scratch=${TMPDIR:-/tmp}
# one secret for every shard, so that a student's rig variant does not depend on the shard that grades them:
# the first task makes it (complete before it appears: a hard link either lands whole or fails)
mkdir -p "$out"
if [ ! -e "$out/rig-secret" ]; then
    made=$(mktemp "$out/.rig-secret.XXXXXX")
    od -An -tx1 -N32 /dev/urandom | tr -d ' \n' > "$made"
    chmod 600 "$made"
    ln "$made" "$out/rig-secret" 2>/dev/null || true
    rm -f "$made"
fi
# FLEXLAB: how to call the pack (default: flexlab on the PATH, e.g. the course's venv activated)
exec ${FLEXLAB:-flexlab} grade "$download" --out "$out/shard-$shard" --shard "$shard/$count" \
    --jobs "${SLURM_CPUS_PER_TASK:-2}" --scratch "$scratch" --rig-secret "$out/rig-secret" --resume --no-progress "$@"
