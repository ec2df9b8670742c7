#!/bin/bash
# Submits an experiment as a job array of one task per unfinished-or-not run (array.sbatch), then
# `mapless report` once the array is over, whatever became of its tasks (afterany: the report
# names the runs not finished). Run it from the repository root; extra arguments go to both sbatch
# calls (e.g. --partition=cpu --account=ACCOUNT).
#
#   scripts/slurm/submit_array.sh assets/experiments/examples/t_map_1.ron --partition=cpu
set -euo pipefail
CONFIG=${1:?usage: scripts/slurm/submit_array.sh CONFIG [sbatch options…]}
shift
MAPLESS=${MAPLESS_BIN:-target/release/mapless}
# `mapless runs` prints a header, then one line per run: run k is --shard k/N.
N=$("$MAPLESS" runs --config "$CONFIG" | tail -n +2 | wc -l)
array=$(sbatch --parsable "$@" --array="0-$((N - 1))" "$(dirname "$0")/array.sbatch" "$CONFIG")
sbatch --parsable "$@" --dependency="afterany:${array%%;*}" --job-name=mapless-report --cpus-per-task=1 \
    --wrap="$MAPLESS report --config $CONFIG"
echo "array job ${array%%;*}: $N runs of $CONFIG; then mapless report"
