"""SB3 PPO on a navsim map from Python: ER, and ER+MNR with the matching network fine-tuned online
(Algorithm 2), each over several seeds; then each policy's deterministic success over 100 fixed
resets and each run's wall time.

    pip install "./python[sb3]"                         # SB3 pulls in PyTorch
    cargo run --release --bin mapless -- collect         # the Pre-data set (data/pre_dataset)
    cargo run --release --bin mapless -- pretrain        # results/pretrain/mn.safetensors
    python python/examples/sb3_ppo.py --map t_map_1_v2 --world gazebo --steps 100000 --seeds 0 1 2

The rollouts step in Rust through :class:`mapless.sb3.NavSb3VecEnv` (8 envs), which also computes
the reward and fine-tunes the MN; ``--python-envs`` steps SB3's ``DummyVecEnv`` of
:class:`mapless.NavEnv` s instead (ER, or ER+MNR through :class:`mapless.MnShaping`, frozen).
``--speed`` measures SB3's ER rollouts on both paths in one run: PPO for ``--speed-steps`` env
steps each, ``--repeats`` times, and the VecEnv alone under random actions, and prints the median
env steps per second of each and their ratio.

Measured on 2026-12-22 (2-core VM, SB3 2.9.2, PyTorch 2.16 on the CPU; ``--speed``, t_map_1_v2,
gazebo, 8 envs, 20 000 steps, median of 3): SB3 PPO learning ran at 3,632 env steps/s on the
Python envs and 3,853 on the adapter (1.06×), because PPO's own work takes 95–98 % of a step. The
VecEnv alone ran at 78,235 and 208,718 steps/s (2.67×). python/README.md has the training results.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import mapless

# The learner of the project's SB3 comparisons (docs/studies/learners.md): 8 envs × 256 steps, batch 256.
PPO_SETTINGS = dict(gamma=0.96, n_steps=256, batch_size=256, learning_rate=3e-4)


def success_rate(model, map_name, world, episodes=100):
    """Deterministic success of `model` on the plain env, resets 10 000 + k."""
    env = mapless.NavEnv(map_name, world=world)
    arrived = 0
    for k in range(episodes):
        obs, _ = env.reset(seed=10_000 + k)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                arrived += info["outcome"] == "arrived"
                break
    return arrived / episodes


def make_env(args, reward, seed, python_envs=False):
    """SB3's vector env of 8 envs with `reward` ("ER" or "ER+MNR")."""
    if python_envs:
        from stable_baselines3.common.env_util import make_vec_env

        def one():
            env = mapless.NavEnv(args.map, world=args.world)
            if reward == "ER":
                return env
            potential = mapless.MnPotential.load(args.mn, args.pre_dataset, seed=seed)
            return mapless.MnShaping(env, potential, gamma=PPO_SETTINGS["gamma"])

        return make_vec_env(one, n_envs=8, seed=seed)
    from mapless.sb3 import NavSb3VecEnv

    network = {} if reward == "ER" else dict(mn_checkpoint=args.mn, pre_dataset=args.pre_dataset, support_seed=seed, fine_tune=not args.frozen)
    env = NavSb3VecEnv(8, map=args.map, world=args.world, reward=reward, threads=1, gamma=PPO_SETTINGS["gamma"], **network)
    env.seed(seed)
    return env


def train(args, reward, seed, steps, python_envs=False):
    from stable_baselines3 import PPO

    env = make_env(args, reward, seed, python_envs)
    model = PPO("MlpPolicy", env, seed=seed, verbose=0, **PPO_SETTINGS)
    clock = time.perf_counter()
    model.learn(total_timesteps=steps)
    return model, time.perf_counter() - clock, env


def env_only_rate(args, python_envs):
    """Env steps per second through SB3's VecEnv API alone: random actions, no policy, no learning."""
    env = make_env(args, "ER", 0, python_envs)
    env.reset()
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    actions = rng.uniform(low, high, size=(256, env.num_envs, 2)).astype(np.float32)
    clock = time.perf_counter()
    for k in range(args.speed_steps // env.num_envs):
        env.step(actions[k % 256])
    return (args.speed_steps // env.num_envs) * env.num_envs / (time.perf_counter() - clock)


def speed(args):
    """Median env steps per second on both paths, measured in one run: SB3 PPO learning with ER,
    and the VecEnv alone under random actions."""
    paths = (("NavEnv in DummyVecEnv (Python)", True), ("NavSb3VecEnv (Rust)", False))
    rates = {(loop, label): [] for loop in ("PPO", "env") for label, _ in paths}
    for _ in range(args.repeats):
        for label, python_envs in paths:
            _, wall, _ = train(args, "ER", 0, args.speed_steps, python_envs)
            rates[("PPO", label)].append(args.speed_steps / wall)
            rates[("env", label)].append(env_only_rate(args, python_envs))
    medians = {k: statistics.median(v) for k, v in rates.items()}
    print(f"{args.map} ({args.world}), 8 envs, {args.speed_steps} env steps per measurement, median of {args.repeats}:\n")
    print("| loop | NavEnv in DummyVecEnv (Python) | NavSb3VecEnv (Rust) | ratio |")
    print("|---|---|---|---|")
    for loop, name in (("PPO", "SB3 PPO learning (ER)"), ("env", "the VecEnv alone, random actions")):
        python_rate, native_rate = (medians[(loop, label)] for label, _ in paths)
        print(f"| {name} | {python_rate:,.0f} steps/s | {native_rate:,.0f} steps/s | {native_rate / python_rate:.2f}× |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000, help="environment steps per run")
    ap.add_argument("--map", default="t_map_1_v2")
    ap.add_argument("--world", default="gazebo", choices=["ideal", "gazebo"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--mn", default="results/pretrain/mn.safetensors", help="the pre-trained MN")
    ap.add_argument("--pre-dataset", default="data/pre_dataset")
    ap.add_argument("--er-only", action="store_true", help="train ER only (no MN needed)")
    ap.add_argument("--frozen", action="store_true", help="ER+MNR with the pre-trained MN frozen (no Algorithm 2)")
    ap.add_argument("--python-envs", action="store_true", help="step Python NavEnvs in SB3's DummyVecEnv (MN frozen)")
    ap.add_argument("--speed", action="store_true", help="only measure SB3's env steps per second on both paths")
    ap.add_argument("--speed-steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.speed:
        speed(args)
        return
    rewards = ["ER"] + ([] if args.er_only else ["ER+MNR"])
    mn_label = "frozen" if args.frozen or args.python_envs else "fine-tuned"
    print("| reward | seed | success (100 resets, deterministic) | wall time (s) | MN updates |")
    print("|---|---|---|---|---|")
    results = {}
    for reward in rewards:
        for seed in args.seeds:
            model, wall, env = train(args, reward, seed, args.steps, args.python_envs)
            rate = success_rate(model, args.map, args.world)
            updates = getattr(env, "potential_updates", 0)
            label = reward if reward == "ER" else f"ER+MNR ({mn_label})"
            results.setdefault(label, []).append((rate, wall))
            print(f"| {label} | {seed} | {100 * rate:.0f} % | {wall:.0f} | {updates} |", flush=True)
    print(f"\n{args.steps} env steps per run on {args.map} ({args.world}); mean over seeds {args.seeds}:")
    for label, runs in results.items():
        rates, walls = zip(*runs)
        print(f"- {label}: success {100 * np.mean(rates):.0f} %, median wall time {statistics.median(walls):.0f} s")


if __name__ == "__main__":
    main()
