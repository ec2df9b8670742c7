"""The learner benchmark of issue 24: SB3's PPO and `mapless train` (step-based rollouts) on the
same maps, world and ER reward, at equal env steps, measured in one run.

Both learners use the settings of the issue's SB3 figures: 8 envs x 256 steps per update,
minibatch 256, 10 epochs, lr 3e-4, gamma 0.96, GAE lambda 0.95, clip 0.2, tanh [64, 64], SB3's
initial sigma. `mapless train` keeps its reward scale 0.01 (SB3 sees raw rewards; raw rewards
break our learner, see docs/studies/learners.md). Each policy is evaluated after the PPO update that
crosses each mark, deterministically, on 100 fixed resets (seeds 10 000 + k) of the map in the
same world. Runs go two at a time, one thread each (torch too).

    python -m venv .venv-bench && .venv-bench/bin/pip install ./python stable-baselines3 matplotlib
    cargo build --release --bin mapless
    .venv-bench/bin/python python/benchmarks/learner_benchmark.py --out results/learner_benchmark

The second run (2026-12-22) changed one setting of the mapless arm after the one-factor pilots of
python/benchmarks/learner_gap.py: our Gaussian in the env's units, as SB3's (`--action-units env`).
Hypothesis, written before that run: with SB3's action units our learner is at or above SB3 at
every mark on T-MAP 1 v2 (IQM within or above SB3's 95 % CI) with no more runs at 0 % at 200k
than SB3, the issue's first two criteria; the speed criterion (20x) stays missed, the action units
change no arithmetic. The first run's results stay in docs/studies/learners.md beside it.

    .venv-bench/bin/python python/benchmarks/learner_benchmark.py --action-units env --out results/learner_benchmark_env_units

It writes OUT/runs.csv (one row per learner, map, seed and mark), OUT/summary.md (mean, IQM with
95 % bootstrap CIs, runs at 0 % at the last mark, wall time per run) and OUT/success.png (success
against env steps, with 95 % bootstrap bands of the mean). SB3 is needed only here, never in CI.
"""

import argparse
import csv
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np

EVAL_SEED = 10_000
EVAL_EPISODES = 100
N_ENVS, N_STEPS, BATCH = 8, 256, 256
GAMMA = 0.96


def nav_env(map_name, world):
    """The benchmark's env: `mapless.NavEnv` on the map, in the world (a picklable env factory with
    functools.partial)."""
    import mapless

    return mapless.NavEnv(map_name, world=world)


def evaluate(model, make_env):
    """Deterministic success, collision and time-out rates over the fixed resets of `make_env()`."""
    env = make_env()
    counts = {"arrived": 0, "collided": 0, "timed_out": 0}
    for k in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=EVAL_SEED + k)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                outcome = info["outcome"]
                counts[outcome if outcome in counts else "timed_out"] += 1
                break
    return {k: v / EVAL_EPISODES for k, v in counts.items()}


def train_sb3(make_env, seed, marks, setup=None):
    """One SB3 run on `make_env` (training and evaluation), with `setup(model)` applied before it
    learns. Evaluates at the first rollout start (after the update) at or past each mark. Returns
    the rows, one per mark, and the wall time without the evaluations."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    rows, pending = [], sorted(marks)
    eval_seconds = [0.0]

    def record(model):
        while pending and model.num_timesteps >= pending[0]:
            clock = time.perf_counter()
            rates = evaluate(model, make_env)
            eval_seconds[0] += time.perf_counter() - clock
            rows.append({"mark": pending.pop(0), "env_steps": model.num_timesteps, **rates})

    class Marks(BaseCallback):
        # A rollout starts right after the update on the previous one: the policy of that update.
        def _on_rollout_start(self):
            record(self.model)

        def _on_training_end(self):
            record(self.model)

        def _on_step(self):
            return True

    vec = make_vec_env(make_env, n_envs=N_ENVS, seed=seed)
    model = PPO("MlpPolicy", vec, gamma=GAMMA, n_steps=N_STEPS, batch_size=BATCH, learning_rate=3e-4, seed=seed,
                device="cpu", verbose=0)
    if setup is not None:
        setup(model)
    clock = time.perf_counter()
    model.learn(total_timesteps=max(marks), callback=Marks())
    return rows, time.perf_counter() - clock - eval_seconds[0]


def sb3_run(job):
    """One run of the benchmark's SB3 arm."""
    map_name, world, seed, marks = job
    rows, wall = train_sb3(partial(nav_env, map_name, world), seed, marks)
    return [{"learner": "sb3", "map": map_name, "seed": seed, "wall_s": wall, **r} for r in rows]


def mapless_config(map_names, world, seeds, marks, out, action_units="normalised"):
    """The experiment RON of the mapless arm (the pilot's settings, the benchmark's evaluation).
    `action_units="env"` puts our Gaussian in the env's units, as SB3's is (`ppo.action_units: Env`,
    SB3's initial sigma of 1 there: `log_std_init: 0.0`)."""
    units = "action_units: Env, log_std_init: 0.0" if action_units == "env" else "log_std_init: [0.916, 0.693]"
    return f"""(
    name: "learner_benchmark_mapless",
    maps: [{", ".join(f'"{m}"' for m in map_names)}],
    methods: [Er],
    seeds: [{", ".join(str(s) for s in seeds)}],
    jobs: 2,
    output: Some("{out}"),
    train: (
        max_iterations: 10000000,
        max_env_steps: Some({max(marks)}),
        policy_marks: [{", ".join(str(m) for m in marks)}],
        stop_when_solved: false,
        rollout: Steps(num_envs: {N_ENVS}, n_steps: {N_STEPS}),
        checkpoint_every: 0,
        gamma: {GAMMA},
        reward_scale: 0.01,
        ppo: (hidden: [64, 64], learning_rate: 3e-4, epochs: 10, minibatch_size: {BATCH}, activation: Tanh,
              {units}),
        eval: (episodes: {EVAL_EPISODES}, stochastic: false, seed: {EVAL_SEED}),
        world: (preset: {world.capitalize()}),
    ),
)
"""


def mapless_rows(out, map_names, seeds):
    rows = []
    for m in map_names:
        for s in seeds:
            run = Path(out) / m / "er" / f"seed_{s}"
            summary = (run / "summary.ron").read_text()
            wall = float(summary.split("wall_seconds:")[1].split(",")[0])
            with open(run / "marks.csv", newline="") as f:
                for r in csv.DictReader(f):
                    rows.append({"learner": "mapless", "map": m, "seed": s, "wall_s": wall, "mark": int(r["mark"]),
                                 "env_steps": int(r["env_steps"]), "arrived": float(r["success_rate"]),
                                 "collided": float(r["collision_rate"]), "timed_out": float(r["timeout_rate"])})
    return rows


def iqm(x):
    x = np.sort(np.asarray(x, dtype=float))
    n = len(x)
    lo, hi = int(np.floor(0.25 * n)), int(np.ceil(0.75 * n))
    return float(x[lo:hi].mean())


def bootstrap_ci(x, stat, resamples=10_000, seed=0):
    rng = np.random.default_rng(seed)
    x = np.asarray(x, dtype=float)
    stats = [stat(x[rng.integers(0, len(x), len(x))]) for _ in range(resamples)]
    return float(np.percentile(stats, 2.5)), float(np.percentile(stats, 97.5))


def summarise(rows, map_names, marks, learners, out):
    lines = ["| map | learner | env steps | mean [95 % CI] | IQM [95 % CI] | runs at 0 % |", "|---|---|---|---|---|---|"]
    walls = {}
    for m in map_names:
        for learner in learners:
            for mark in marks:
                x = [r["arrived"] for r in rows if r["map"] == m and r["learner"] == learner and r["mark"] == mark]
                if not x:
                    continue
                mlo, mhi = bootstrap_ci(x, np.mean)
                ilo, ihi = bootstrap_ci(x, iqm)
                zeros = sum(v == 0 for v in x)
                lines.append(f"| {m} | {learner} | {mark // 1000}k | {np.mean(x):.0%} [{mlo:.0%}, {mhi:.0%}] | "
                             f"{iqm(x):.0%} [{ilo:.0%}, {ihi:.0%}] | {zeros} / {len(x)} |")
            w = sorted({(r["seed"], r["wall_s"]) for r in rows if r["map"] == m and r["learner"] == learner})
            if w:
                walls[(m, learner)] = float(np.median([v for _, v in w]))
    lines += ["", "| map | learner | median wall per run (s, training only) |", "|---|---|---|"]
    lines += [f"| {m} | {learner} | {w:.1f} |" for (m, learner), w in walls.items()]
    for m in map_names:
        if (m, "sb3") in walls and (m, "mapless") in walls:
            lines.append(f"\n{m}: SB3 / mapless wall-time ratio {walls[(m, 'sb3')] / walls[(m, 'mapless')]:.1f}")
    text = "\n".join(lines) + "\n"
    (Path(out) / "summary.md").write_text(text)
    print(text)


def plot(rows, map_names, marks, learners, out):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot", file=sys.stderr)
        return
    fig, axes = plt.subplots(1, len(map_names), figsize=(5 * len(map_names), 3.6), squeeze=False)
    for ax, m in zip(axes[0], map_names):
        for learner in learners:
            means, los, his = [], [], []
            for mark in marks:
                x = [r["arrived"] for r in rows if r["map"] == m and r["learner"] == learner and r["mark"] == mark]
                means.append(np.mean(x))
                lo, hi = bootstrap_ci(x, np.mean)
                los.append(lo)
                his.append(hi)
            ax.plot(marks, means, marker="o", label=learner)
            ax.fill_between(marks, los, his, alpha=0.2)
        ax.set_xticks(marks, [f"{k // 1000}k" for k in marks])
        ax.set_title(m)
        ax.set_xlabel("env steps")
        ax.set_ylabel("success (mean action, 100 resets)")
        ax.set_ylim(-0.02, 1.02)
        ax.legend()
    fig.tight_layout()
    fig.savefig(Path(out) / "success.png", dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["t_map_1_v2", "t_map_2_v2"])
    ap.add_argument("--world", default="gazebo", choices=["ideal", "gazebo"])
    ap.add_argument("--seeds", type=int, default=8, help="seeds 0..N per learner and map")
    ap.add_argument("--marks", type=int, nargs="+", default=[25_000, 50_000, 100_000, 200_000])
    ap.add_argument("--learners", nargs="+", default=["mapless", "sb3"], choices=["mapless", "sb3"])
    ap.add_argument("--mapless-bin", default="target/release/mapless")
    ap.add_argument("--action-units", default="normalised", choices=["normalised", "env"],
                    help="where mapless's Gaussian lives (env: SB3's units, ppo.action_units: Env)")
    ap.add_argument("--out", default="results/learner_benchmark")
    ap.add_argument("--report-only", action="store_true", help="rewrite summary.md and success.png from OUT/runs.csv")
    args = ap.parse_args()
    out = Path(args.out)
    if args.report_only:
        with open(out / "runs.csv", newline="") as f:
            rows = [{**r, "seed": int(r["seed"]), "mark": int(r["mark"]), "arrived": float(r["arrived"]),
                     "wall_s": float(r["wall_s"])} for r in csv.DictReader(f)]
        learners = [x for x in args.learners if any(r["learner"] == x for r in rows)]
        summarise(rows, args.maps, sorted(args.marks), learners, out)
        plot(rows, args.maps, sorted(args.marks), learners, out)
        return
    out.mkdir(parents=True, exist_ok=True)
    seeds, marks = list(range(args.seeds)), sorted(args.marks)
    rows, phase_walls = [], {}
    if "mapless" in args.learners:
        config = out / "mapless.ron"
        config.write_text(mapless_config(args.maps, args.world, seeds, marks, (out / "mapless").resolve(), args.action_units))
        clock = time.perf_counter()
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        subprocess.run([args.mapless_bin, "train", "--config", str(config)], check=True, env=env)
        phase_walls["mapless"] = time.perf_counter() - clock
        rows += mapless_rows(out / "mapless", args.maps, seeds)
    if "sb3" in args.learners:
        clock = time.perf_counter()
        jobs = [(m, args.world, s, marks) for m in args.maps for s in seeds]
        with ProcessPoolExecutor(max_workers=2) as pool:
            for run_rows in pool.map(sb3_run, jobs):
                rows += run_rows
        phase_walls["sb3"] = time.perf_counter() - clock
    with open(out / "runs.csv", "w", newline="") as f:
        fields = ["learner", "map", "seed", "mark", "env_steps", "arrived", "collided", "timed_out", "wall_s"]
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(sorted(rows, key=lambda r: (r["learner"], r["map"], r["seed"], r["mark"])))
    summarise(rows, args.maps, marks, args.learners, out)
    print("phase wall time (s, evaluations included):", {k: round(v) for k, v in phase_walls.items()})
    plot(rows, args.maps, marks, args.learners, out)


if __name__ == "__main__":
    main()
