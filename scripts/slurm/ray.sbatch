#!/bin/bash
# An experiment on Ray over a Slurm allocation: a Ray head on the first node, a Ray worker on each
# other node (srun), and `python -m mapless.cluster run CONFIG` as the driver on the first node,
# which balances the runs over every CPU as they finish, retries failed ones and reports at the end.
# Needs, on every node, the venv with `pip install './python[cluster]'` (activate it before sbatch:
# sbatch passes the environment on) and the repository at the same path on a shared file system.
#
#   sbatch --nodes=4 scripts/slurm/ray.sbatch assets/experiments/examples/t_map_1.ron
#
# Extra arguments after CONFIG go to `python -m mapless.cluster run` (e.g. --retries 3).
#SBATCH --job-name=mapless-ray
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
set -euo pipefail
CONFIG=${1:?usage: sbatch scripts/slurm/ray.sbatch CONFIG [mapless.cluster options…]}
shift
cd "${SLURM_SUBMIT_DIR:?not under Slurm}"
PYTHON=${PYTHON:-python}
PORT=${RAY_PORT:-6379}
CPUS=${SLURM_CPUS_PER_TASK:-1}

mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
head_ip=$(srun --nodes=1 --ntasks=1 -w "${nodes[0]}" hostname --ip-address | awk '{print $1}')
address="$head_ip:$PORT"
# The Ray nodes are background job steps: stopped (SIGTERM through srun) when this script ends.
trap 'kill $(jobs -p) 2>/dev/null || true; wait' EXIT

srun --nodes=1 --ntasks=1 -w "${nodes[0]}" \
    ray start --head --node-ip-address="$head_ip" --port="$PORT" --num-cpus="$CPUS" --include-dashboard=false --block &
"$PYTHON" - "$address" <<'PY'
# Waits (up to 2 min) until the head answers, rather than a fixed sleep.
import socket, sys, time
host, port = sys.argv[1].rsplit(":", 1)
for _ in range(120):
    try:
        socket.create_connection((host, int(port)), timeout=1).close()
        break
    except OSError:
        time.sleep(1)
else:
    sys.exit(f"error: the Ray head at {sys.argv[1]} did not start")
PY
for node in "${nodes[@]:1}"; do
    srun --nodes=1 --ntasks=1 -w "$node" ray start --address="$address" --num-cpus="$CPUS" --block &
done

"$PYTHON" -m mapless.cluster run "$CONFIG" --address "$address" "$@"
