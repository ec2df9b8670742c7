"""What `python -m mapless.cluster run` costs against `mapless train --jobs 2` (issue 41).

    python python/benchmarks/cluster_overhead.py [--config assets/experiments/cluster/overhead.ron] [--repeats 3]

Run from the repository root, with ray installed (`pip install './python[cluster]'`) and the
binary found as mapless.cluster finds it (MAPLESS_BIN, target/release/mapless, PATH). Each repeat
makes the config's runs twice, each time into a fresh scratch copy of the root's layout (the config
only): once with `mapless train --config C --jobs 2`, once with the Ray runner on a local Ray of 2
CPUs (`--num-cpus 2 --no-report`), alternating which goes first. The Ray time is the whole
invocation: starting Ray, submitting, the runs, shutting down. It prints each wall time, the
medians, their ratio and the overhead per task ((Ray − jobs 2) / runs), split into the fixed cost
of starting the driver and its Ray (until it prints `Ray: …`) and the rest per task, and checks that both ways
wrote the same metrics.csv and eval.ron for every run.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mapless import cluster


def scratch_root(config):
    root = Path(tempfile.mkdtemp(prefix="cluster-overhead-"))
    (root / config).parent.mkdir(parents=True)
    shutil.copy(config, root / config)
    return root


def timed(cmd, root, env):
    """(wall time, time until the Ray runner printed `Ray: …`, i.e. had its Ray started; None for mapless train)."""
    start = time.perf_counter()
    ray_up = None
    with subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
        for line in proc.stdout:
            if ray_up is None and line.startswith("Ray: "):
                ray_up = time.perf_counter() - start
        stderr = proc.stderr.read()
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"error: {' '.join(map(str, cmd))} exited {proc.returncode}: {cluster.last_line(stderr)}")
    return seconds, ray_up


def outputs(root, runs):
    """The deterministic files both ways must agree on, per run."""
    return {r.dir: [(root / r.dir / f).read_bytes() for f in ("metrics.csv", "eval.ron", "iterations.csv")] for r in runs}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="assets/experiments/cluster/overhead.ron")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    binary = cluster.find_binary(None, Path.cwd())
    runs = cluster.list_runs(binary, args.config, Path.cwd())
    env = dict(os.environ, MAPLESS_BIN=binary)
    ways = {
        "mapless train --jobs 2": [binary, "train", "--config", args.config, "--jobs", "2"],
        "mapless.cluster, local Ray, --num-cpus 2": [sys.executable, "-m", "mapless.cluster", "run", args.config,
                                                     "--num-cpus", "2", "--no-report"],
    }
    times = {name: [] for name in ways}
    startup = []
    for repeat in range(args.repeats):
        order = list(ways) if repeat % 2 == 0 else list(reversed(ways))
        made = {}
        for name in order:
            root = scratch_root(args.config)
            seconds, ray_up = timed(ways[name], root, env)
            times[name].append(seconds)
            if ray_up is not None:
                startup.append(ray_up)
            made[name] = outputs(root, runs)
            shutil.rmtree(root)
            print(f"repeat {repeat + 1}: {name}: {times[name][-1]:.2f} s", flush=True)
        if len({repr(m) for m in made.values()}) != 1:
            sys.exit("error: the two ways wrote different runs")
    jobs, ray = (statistics.median(times[name]) for name in ways)
    print(f"\n{len(runs)} runs of {args.config}, {args.repeats} repeats, alternating; medians:\n")
    print("| way | wall times (s) | median (s) |")
    print("|---|---|---|")
    for name in ways:
        print(f"| `{name}` | {', '.join(f'{t:.2f}' for t in times[name])} | {statistics.median(times[name]):.2f} |")
    up = statistics.median(startup)
    print(f"\nRay / jobs 2: {ray / jobs:.2f}× the wall time (speed-up {jobs / ray:.2f}×); "
          f"overhead per task: {(ray - jobs) / len(runs):.2f} s ((Ray − jobs 2) / {len(runs)} runs), of which "
          f"starting the driver and its local Ray is {up:.2f} s in all (median; {', '.join(f'{t:.2f}' for t in startup)}), "
          f"which leaves {(ray - up - jobs) / len(runs):.2f} s per task")
    print("every run's metrics.csv, iterations.csv and eval.ron were the same both ways")


if __name__ == "__main__":
    main()
