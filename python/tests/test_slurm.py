"""The Slurm scripts of scripts/slurm (issue 41), run on this machine under stand-ins for Slurm's
commands: `srun` runs its command here, `scontrol show hostnames` names this one node, `sbatch`
records what it was asked. What they check is the scripts' own logic (shards, the report's
dependency, starting a Ray head and its driver); `bash -n` and, where Slurm is installed,
`sbatch --test-only` are run on them by .ci/run."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from test_cluster import SMOKE, make_root, mapless_binary, reference, run_files  # noqa: F401  (fixtures)

SLURM = Path(__file__).resolve().parents[2] / "scripts" / "slurm"
STAND_INS = {
    "srun": '#!/bin/bash\n# srun on one machine: drops its options, runs the command here.\n'
            'while [[ $# -gt 0 && $1 == -* ]]; do case $1 in -w) shift 2 ;; *) shift ;; esac; done\nexec "$@"\n',
    "scontrol": "#!/bin/sh\necho localhost\n",
    "hostname": "#!/bin/sh\necho 127.0.0.1\n",
    "sbatch": '#!/bin/sh\necho "$@" >> "$SBATCH_LOG"\necho 4242\n',
}


@pytest.fixture
def slurm_env(tmp_path, mapless_binary):
    bin_dir = tmp_path / "stand-ins"
    bin_dir.mkdir()
    for name, text in STAND_INS.items():
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    root = make_root(tmp_path / "root")
    path = os.pathsep.join([str(bin_dir), os.path.dirname(sys.executable), os.environ["PATH"]])
    env = dict(os.environ, PATH=path, MAPLESS_BIN=mapless_binary, PYTHON=sys.executable, SLURM_SUBMIT_DIR=str(root),
               SLURM_JOB_NODELIST="localhost", SBATCH_LOG=str(tmp_path / "sbatch.log"))
    return root, env


def test_a_job_array_of_two_tasks_makes_the_runs_mapless_train_makes(slurm_env, reference):
    root, env = slurm_env
    for task in range(2):
        task_env = dict(env, SLURM_ARRAY_TASK_ID=str(task), SLURM_ARRAY_TASK_COUNT="2", SLURM_CPUS_PER_TASK="2")
        proc = subprocess.run(["bash", SLURM / "array.sbatch", SMOKE], cwd=root, env=task_env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.count("t_map_1 ER seed") == 2, proc.stdout  # runs task, task + 2
    assert run_files(root, "results/cluster_smoke") == reference


def test_submit_array_asks_for_one_task_per_run_then_the_report_after_it(slurm_env):
    root, env = slurm_env
    proc = subprocess.run(["bash", SLURM / "submit_array.sh", SMOKE, "--partition=cpu"], cwd=root, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    array, report = Path(env["SBATCH_LOG"]).read_text().splitlines()
    assert array.startswith("--parsable --partition=cpu --array=0-3 ") and array.endswith(f"array.sbatch {SMOKE}")
    assert "--dependency=afterany:4242" in report and f"report --config {SMOKE}" in report


def test_ray_on_an_allocation_starts_a_head_runs_the_driver_and_stops_it(slurm_env, reference):
    pytest.importorskip("ray")
    root, env = slurm_env
    with socket.socket() as s:  # a free port for the head
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.run(["bash", SLURM / "ray.sbatch", SMOKE, "--no-report"], cwd=root,
                          env=dict(env, SLURM_CPUS_PER_TASK="2", RAY_PORT=str(port)),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"Ray: 2 CPUs (127.0.0.1:{port})" in proc.stdout and "[4/4 done, 0 running, 0 failed" in proc.stdout
    assert run_files(root, "results/cluster_smoke") == reference
    with socket.socket() as s:  # the head was stopped with the script
        assert s.connect_ex(("127.0.0.1", port)) != 0
