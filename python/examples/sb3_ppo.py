"""SB3 PPO on NavEnv("t_map_1"), once with the paper's ER reward and once with the MN shaping
wrapper (ER+MNR), then the success rate of each trained policy over 100 episodes.

    pip install ./python stable-baselines3      # SB3 pulls in PyTorch
    cargo run --release --bin mapless -- collect  # the Pre-data set (data/pre_dataset)
    cargo run --release --example pretrain_mn     # results/pretrain/mn.safetensors
    python python/examples/sb3_ppo.py --steps 200000

The MN run needs the pre-trained network; without it (--er-only) only ER is trained.
"""

import argparse

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import mapless


def success_rate(model, make_env, episodes=100):
    env = make_env()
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


class SuccessEvery(BaseCallback):
    """Prints the success rate of the deterministic policy every `every` environment steps."""

    def __init__(self, label, make_env, every):
        super().__init__()
        self.label, self.make_env, self.every, self.next = label, make_env, every, every

    def _on_step(self):
        if self.num_timesteps >= self.next:
            self.next += self.every
            rate = success_rate(self.model, self.make_env)
            print(f"{self.label}: {self.num_timesteps} steps, success rate {100 * rate:.0f} %", flush=True)
        return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000, help="environment steps per run")
    ap.add_argument("--map", default="t_map_1")
    ap.add_argument("--world", default=None, choices=["ideal", "gazebo"])
    ap.add_argument("--mn", default="results/pretrain/mn.safetensors", help="the pre-trained MN")
    ap.add_argument("--pre-dataset", default="data/pre_dataset")
    ap.add_argument("--er-only", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-every", type=int, default=25_000, help="steps between success-rate evaluations (0: only at the end)")
    args = ap.parse_args()

    def er_env():
        return mapless.NavEnv(args.map, world=args.world)

    # Success is always judged on the plain env: the MN changes the reward, not the task.

    def mn_env():
        potential = mapless.MnPotential.load(args.mn, args.pre_dataset, seed=args.seed)
        return mapless.MnShaping(mapless.NavEnv(args.map, world=args.world), potential, gamma=0.96)

    runs = [("ER", er_env)] + ([] if args.er_only else [("ER+MNR", mn_env)])
    for label, make in runs:
        # The paper's discount; 8 envs per rollout.
        vec = make_vec_env(make, n_envs=8, seed=args.seed)
        model = PPO("MlpPolicy", vec, gamma=0.96, n_steps=256, batch_size=256, learning_rate=3e-4, seed=args.seed, verbose=0)
        callback = SuccessEvery(label, er_env, args.eval_every) if args.eval_every > 0 else None
        model.learn(total_timesteps=args.steps, callback=callback)
        rate = success_rate(model, er_env)
        print(f"{label}: success rate {100 * rate:.0f} % over 100 episodes after {args.steps} steps (seed {args.seed})")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
