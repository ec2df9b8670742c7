"""The Ray runner, `python -m mapless.cluster run` (issue 41): its runs equal `mapless train`'s, a
killed driver loses nothing finished and leaves no duplicate, failed runs are retried then named,
and a bad address or a missing extra is one clear line. The Ray tests are skipped where ray is not
installed (`pip install './python[cluster]'`; CI installs it) or no `mapless` binary is built."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mapless import cluster

REPO = Path(__file__).resolve().parents[2]
SMOKE = "assets/experiments/cluster/smoke.ron"
# Long enough (≈ 1 s a run, checkpoints every 100 iterations) for the driver to be killed mid-way.
LONG = """(name: "cluster_resume", maps: ["t_map_1"], methods: [Er], seeds: [0, 1, 2, 3], jobs: 1,
 output: "results/cluster_resume",
 train: (max_iterations: 3000, stop_when_solved: false, checkpoint_every: 100,
         ppo: (hidden: [16, 16], epochs: 1), eval: (episodes: 2)))"""


@pytest.fixture(scope="module")
def mapless_binary():
    try:
        return cluster.find_binary(None, REPO)
    except cluster.ClusterError as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def binary(mapless_binary):
    pytest.importorskip("ray", reason="the Ray runner's tests need ray (pip install './python[cluster]')")
    return mapless_binary


def make_root(path, config_text=None):
    """A working directory laid out like the repository root for one experiment config."""
    (path / "assets/experiments/cluster").mkdir(parents=True)
    if config_text is None:
        shutil.copy(REPO / SMOKE, path / SMOKE)
    else:
        (path / SMOKE).write_text(config_text)
    return path


def mapless_cli(binary, root, *args, **kwargs):
    return subprocess.run([binary, *args], cwd=root, capture_output=True, text=True, **kwargs)


def cluster_cli(binary, root, *args, **kwargs):
    env = dict(os.environ, MAPLESS_BIN=binary)
    return subprocess.run([sys.executable, "-m", "mapless.cluster", "run", SMOKE, *args], cwd=root,
                          env=env, capture_output=True, text=True, **kwargs)


def run_files(root, output):
    """Every file of every run directory, with what depends on the clock taken out.

    Two `mapless train` runs of the same seed differ only in `wall_seconds`: the last column of
    updates.csv and one field of summary.ron. Everything else (config.ron with its relative `dir`,
    metrics.csv, iterations.csv, the policy's weights, eval.ron, …) is compared byte for byte.
    experiment.ron, beside the runs, records the --jobs of whoever wrote it, and is not compared."""
    files = {}
    for path in sorted((root / output).rglob("*")):
        if not path.is_file() or path.parent == root / output:
            continue
        data = path.read_bytes()
        if path.name == "updates.csv":
            data = b"\n".join(line.rsplit(b",", 1)[0] for line in data.split(b"\n"))
        elif path.name == "summary.ron":
            data = re.sub(rb"\n\s*wall_seconds: [^\n]*", b"", data)
        files[str(path.relative_to(root / output))] = data
    return files


@pytest.fixture(scope="module")
def reference(mapless_binary, tmp_path_factory):
    """The smoke config's runs made by `mapless train --jobs 2`, the single-machine way."""
    root = make_root(tmp_path_factory.mktemp("reference"))
    proc = mapless_cli(mapless_binary, root, "train", "--config", SMOKE, "--jobs", "2")
    assert proc.returncode == 0, proc.stderr
    return run_files(root, "results/cluster_smoke")


@pytest.mark.parametrize("shared_fs", [True, False], ids=["shared-fs", "no-shared-fs"])
def test_a_local_ray_makes_the_runs_mapless_train_makes(binary, reference, tmp_path, shared_fs):
    root = make_root(tmp_path)
    flags = ["--num-cpus", "2"] + ([] if shared_fs else ["--no-shared-fs"])
    proc = cluster_cli(binary, root, *flags, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "4 runs, 0 finished, 4 to run" in proc.stdout and "[4/4 done, 0 running, 0 failed" in proc.stdout
    files = run_files(root, "results/cluster_smoke")
    assert sorted(files) == sorted(reference) and len(files) >= 4 * 7
    for name in reference:
        assert files[name] == reference[name], name
    # Then the protocol's analysis, over the runs it made.
    assert "$ mapless report --config" in proc.stdout and (root / "results/cluster_smoke/report.md").exists()
    # A second invocation finds them all finished and trains nothing.
    again = cluster_cli(binary, root, "--num-cpus", "2", "--no-report", timeout=120)
    assert again.returncode == 0 and "4 runs, 4 finished, 0 to run" in again.stdout, again.stdout


def trainers_of(config):
    """The `mapless train` processes still running on `config` (from /proc: Linux)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        if b"train" in args and str(config).encode() in args:
            found.append(cmdline.parent.name)
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_driver_loses_no_finished_run_and_the_next_one_finishes_without_duplicates(binary, tmp_path):
    root = make_root(tmp_path / "cluster", LONG)
    output = root / "results/cluster_resume"
    env = dict(os.environ, MAPLESS_BIN=binary)
    driver = subprocess.Popen([sys.executable, "-m", "mapless.cluster", "run", SMOKE, "--num-cpus", "2", "--no-report"],
                              cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    deadline = time.monotonic() + 240
    while not list(output.glob("*/*/*/summary.ron")):
        assert driver.poll() is None and time.monotonic() < deadline, "no run finished"
        time.sleep(0.05)
    # SIGKILL the driver and the local Ray it started (its process group).
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    # The trainers it left stop themselves (their raylet died), so nothing writes behind the next run.
    deadline = time.monotonic() + 30
    while trainers_of(root / SMOKE):
        assert time.monotonic() < deadline, f"trainers still running: {trainers_of(root / SMOKE)}"
        time.sleep(0.1)
    finished = {p.parent.name for p in output.glob("*/*/*/summary.ron")}
    assert 1 <= len(finished) < 4, finished

    proc = cluster_cli(binary, root, "--num-cpus", "2", "--no-report", timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"4 runs, {len(finished)} finished, {4 - len(finished)} to run" in proc.stdout, proc.stdout
    trained = re.findall(r"t_map_1/er/(seed_\d) done", proc.stdout)
    assert sorted(trained) == sorted({f"seed_{s}" for s in range(4)} - finished), proc.stdout
    # Each run once, whole, in its one directory; nothing half-made beside them.
    assert sorted(p.name for p in (output / "t_map_1/er").iterdir()) == [f"seed_{s}" for s in range(4)]
    assert not list(output.rglob("checkpoint")), "a finished run deletes its checkpoints"

    single = make_root(tmp_path / "single", LONG)
    assert mapless_cli(binary, single, "train", "--config", SMOKE, "--jobs", "2").returncode == 0
    assert run_files(root, "results/cluster_resume") == run_files(single, "results/cluster_resume")


def test_a_failing_run_is_retried_then_reported_by_name(binary, tmp_path):
    root = make_root(tmp_path)
    fake = tmp_path / "mapless-fails-run-1"
    fake.write_text(f"""#!/bin/sh
# `mapless`, except that run 1 of the smoke config always fails; each attempt leaves a line.
if [ "$1" = train ] && [ "$5" = 1/4 ]; then echo attempt >> "{tmp_path}/attempts"; echo "error: injected" >&2; exit 1; fi
exec "{binary}" "$@"
""")
    fake.chmod(0o755)
    proc = cluster_cli(str(fake), root, "--num-cpus", "2", "--retries", "1", timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert (tmp_path / "attempts").read_text().count("attempt") == 2, "one try and one retry"
    assert "1 of 4 runs failed after 1 retries:" in proc.stderr, proc.stderr
    assert "t_map_1/er/seed_1 (run 1, results/cluster_smoke/t_map_1/er/seed_1): exit 1: error: injected" in proc.stderr
    assert "[3/4 done, 0 running, 1 failed" in proc.stdout and "mapless report" not in proc.stdout
    assert len(list((root / "results/cluster_smoke").glob("*/*/*/summary.ron"))) == 3


def test_a_bad_address_is_one_clear_line_and_fails_fast(binary, tmp_path):
    root = make_root(tmp_path)
    start = time.monotonic()
    proc = cluster_cli(binary, root, "--address", "ray://127.0.0.1:1", timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.startswith("error: --address ray://127.0.0.1:1: cannot reach Ray there"), proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert time.monotonic() - start < 30


def test_without_ray_it_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    assert cluster.main(["run", SMOKE]) == 1
    assert capsys.readouterr().err == "error: ray is not installed: pip install './python[cluster]'\n"


def test_without_a_binary_it_says_where_it_looked(monkeypatch, tmp_path):
    monkeypatch.setenv("MAPLESS_BIN", str(tmp_path / "nowhere"))
    with pytest.raises(cluster.ClusterError, match="MAPLESS_BIN: .*nowhere is not an executable file"):
        cluster.find_binary(None, tmp_path)
