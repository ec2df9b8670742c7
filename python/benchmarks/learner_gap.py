"""Issue 24's one-factor pilots on the gap of the learner benchmark: each difference between SB3's
PPO and `mapless train` that is still open, swapped one at a time in both directions, in one run.

The learner benchmark (docs/studies/learners.md, 2026-12-21) ran both learners with the same PPO settings
and found SB3 ahead at 200k env steps on T-MAP 1 v2 (82 % against 49 % mean success, 1 against 4
of 8 runs at 0 %). Three conventions still differed, and this script swaps each one:

- observations: SB3 sees the env's units (scan and goal distance in m, bearing in rad, previous
  action in m/s and rad/s); ours are divided by fixed constants (mapless::rollout::policy_input);
- action units: SB3's Gaussian lives in the env's units and is clipped (zero mean = standstill);
  ours lives in the box scaled to [-1, 1] (zero mean = v 0.4 m/s);
- the value loss: SB3 weighs the mean squared error by vf_coef, ours half of it (CleanRL);
- the reward scale: ours 0.01, SB3 raw (raw rewards broke ours in the step-based pilot).

Arms (seeds 100-107, pilot seeds outside the protocol's; T-MAP 1 v2, gazebo, ER; 200k env steps;
evaluation as in the benchmark: policy mean, 100 fixed resets, seeds 10 000 + k, at 25k/50k/100k/200k):

    mapless            the benchmark's mapless arm (its baseline here)
    mapless_env_units  + SB3's action units (ppo.action_units: Env, log_std_init 0)
    mapless_vf_mse     + SB3's value-loss weight (vf_coef 1.0 on our half MSE)
    sb3                the benchmark's SB3 arm (its baseline here)
    sb3_scaled_obs     + our observation scaling (a wrapper dividing by our constants)
    sb3_box_actions    + our action units (actions rescaled to [-1, 1], SB3's initial sigma kept)
    sb3_reward_scale   + our reward scale (rewards x 0.01)

Hypothesis, written before the run: a factor explains the gap if swapping it moves each learner
toward the other. That is, SB3 with our convention falls to a mean at 200k of at most 60 % or has at
least 3 of 8 runs at 0 %, and ours with SB3's convention rises to at least 75 % with at most 1 of 8
at 0 %. Our guess is the action units: SB3 starts at a standstill and moves its mean 2-2.5x faster
per unit of the head, so it explores near the obstacle instead of driving into it. With 8 seeds and
no test, whatever this shows is a pointer for the next pre-registered run, not a finding.

    cargo build --release --bin mapless
    .venv-bench/bin/python python/benchmarks/learner_gap.py --out results/learner_gap
"""

import argparse
import csv
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import learner_benchmark as bench  # noqa: E402

SEEDS = list(range(100, 108))
MARKS = [25_000, 50_000, 100_000, 200_000]
MAP, WORLD = "t_map_1_v2", "gazebo"
MAPLESS_ARMS = {
    "mapless": "",
    "mapless_env_units": "action_units: Env, log_std_init: 0.0,",
    "mapless_vf_mse": "vf_coef: 1.0,",
}
SB3_ARMS = ["sb3", "sb3_scaled_obs", "sb3_box_actions", "sb3_reward_scale"]


def mapless_config(arm, out):
    """The benchmark's mapless config, with the arm's change to `ppo` (SB3's defaults for each)."""
    text = bench.mapless_config([MAP], WORLD, SEEDS, MARKS, out)
    text = text.replace('name: "learner_benchmark_mapless"', f'name: "learner_gap_{arm}"')
    ppo = "ppo: (hidden: [64, 64], learning_rate: 3e-4, epochs: 10, minibatch_size: 256, activation: Tanh,"
    assert ppo in text, "the benchmark's ppo line changed"
    extra = MAPLESS_ARMS[arm]
    if "log_std_init: 0.0" in extra:
        text = text.replace("log_std_init: [0.916, 0.693]", "")
    return text.replace(ppo, f"{ppo} {extra}")


def make_env(arm):
    """A NavEnv with the arm's SB3-side change."""
    import gymnasium as gym

    import mapless

    env = mapless.NavEnv(MAP, world=WORLD)
    if arm == "sb3_scaled_obs":
        beams = env.observation_space.shape[0] - 4
        # mapless::rollout::policy_input: scan / range_max, d / 10 m, bearing / pi, v / v_max, w / w_max.
        range_max = float(env.observation_space.high[0])
        v_max, w_max = float(env.action_space.high[0]), float(env.action_space.high[1])
        scale = np.array([1 / range_max] * beams + [1 / 10, 1 / np.pi, 1 / v_max, 1 / w_max], dtype=np.float32)
        space = gym.spaces.Box(env.observation_space.low * scale, env.observation_space.high * scale, dtype=np.float32)
        env = gym.wrappers.TransformObservation(env, lambda o: (o * scale).astype(np.float32), space)
    elif arm == "sb3_box_actions":
        env = gym.wrappers.RescaleAction(env, -1.0, 1.0)
    elif arm == "sb3_reward_scale":
        env = gym.wrappers.TransformReward(env, lambda r: 0.01 * r)
    return env


def box_action_sigma(model):
    """SB3's sigma of 1 in the env's units, as log sigma in the [-1, 1] box: ln(1 / half-width)."""
    import torch

    with torch.no_grad():
        model.policy.log_std.copy_(torch.tensor([np.log(1 / 0.4), np.log(1 / 0.5)]))


def sb3_run(job):
    """One SB3 run of `arm`: bench.train_sb3 on the arm's env (its observation, action and reward
    wrappers; the evaluation sees the same wrappers, and rewards do not count there)."""
    arm, seed = job
    setup = box_action_sigma if arm == "sb3_box_actions" else None
    rows, wall = bench.train_sb3(partial(make_env, arm), seed, MARKS, setup)
    return [{"learner": arm, "map": MAP, "seed": seed, "wall_s": wall, **r} for r in rows]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=list(MAPLESS_ARMS) + SB3_ARMS,
                    choices=list(MAPLESS_ARMS) + SB3_ARMS)
    ap.add_argument("--mapless-bin", default="target/release/mapless")
    ap.add_argument("--out", default="results/learner_gap")
    ap.add_argument("--report-only", action="store_true", help="rewrite summary.md and success.png from OUT/runs.csv")
    args = ap.parse_args()
    out = Path(args.out)
    if args.report_only:
        with open(out / "runs.csv", newline="") as f:
            rows = [{**r, "seed": int(r["seed"]), "mark": int(r["mark"]), "arrived": float(r["arrived"]),
                     "wall_s": float(r["wall_s"])} for r in csv.DictReader(f)]
    else:
        out.mkdir(parents=True, exist_ok=True)
        rows = []
        for arm in [a for a in args.arms if a in MAPLESS_ARMS]:
            config = out / f"{arm}.ron"
            config.write_text(mapless_config(arm, (out / arm).resolve()))
            env = dict(os.environ, RAYON_NUM_THREADS="1")
            subprocess.run([args.mapless_bin, "train", "--config", str(config)], check=True, env=env)
            rows += [{**r, "learner": arm} for r in bench.mapless_rows(out / arm, [MAP], SEEDS)]
        jobs = [(arm, s) for arm in args.arms if arm in SB3_ARMS for s in SEEDS]
        with ProcessPoolExecutor(max_workers=2) as pool:
            for run_rows in pool.map(sb3_run, jobs):
                rows += run_rows
        with open(out / "runs.csv", "w", newline="") as f:
            fields = ["learner", "map", "seed", "mark", "env_steps", "arrived", "collided", "timed_out", "wall_s"]
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(sorted(rows, key=lambda r: (r["learner"], r["seed"], r["mark"])))
    arms = [a for a in list(MAPLESS_ARMS) + SB3_ARMS if any(r["learner"] == a for r in rows)]
    bench.summarise(rows, [MAP], MARKS, arms, out)
    bench.plot(rows, [MAP], MARKS, arms, out)


if __name__ == "__main__":
    main()
