#!/bin/bash
# An experiment as a Slurm job array, no software beyond the mapless binary: task i of an array of
# n runs `mapless train --shard i/n --resume` (runs k with k mod n = i), all into the experiment's
# output directory on the shared file system. Submit it with submit_array.sh (one task per run,
# then `mapless report`), or by hand from the repository root:
#
#   sbatch --array=0-7 scripts/slurm/array.sbatch assets/experiments/examples/t_map_1.ron
#
# The array must be 0..n-1. A requeued or pre-empted task resumes from its runs' checkpoints, and
# finished runs are skipped, so resubmitting the same array finishes what is left.
#SBATCH --job-name=mapless-array
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --requeue
set -euo pipefail
CONFIG=${1:?usage: sbatch --array=0-N1 scripts/slurm/array.sbatch CONFIG  (N1 = shards - 1)}
MAPLESS=${MAPLESS_BIN:-target/release/mapless}
# Runs write paths relative to the repository root, where sbatch was called.
cd "${SLURM_SUBMIT_DIR:?not under Slurm}"
: "${SLURM_ARRAY_TASK_ID:?not an array task: sbatch --array=0-N1}" "${SLURM_ARRAY_TASK_COUNT:?}"
# One run at a time per CPU the task was given; each run on one thread, as mapless.cluster's tasks.
export RAYON_NUM_THREADS=1
exec "$MAPLESS" train --config "$CONFIG" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" --resume
