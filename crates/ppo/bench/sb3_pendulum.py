"""Stable-Baselines3 PPO on Pendulum-v1 with the same rl-zoo settings as `ppo`'s throughput example,
for the speed comparison in crates/ppo/README.md.

    pip install stable-baselines3 gymnasium torch
    python3 crates/ppo/bench/sb3_pendulum.py [--envs 1|4] [--updates 4]

Prints env steps/s of rollout + update (the median of the per-update wall times), on one thread
(torch.set_num_threads(1)), so it compares with `RAYON_NUM_THREADS=1 cargo run --release -p ppo
--example throughput`.
"""
import argparse
import statistics
import time

import gymnasium as gym
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env


class Timer(BaseCallback):
    """Wall time of each rollout + update cycle."""

    def __init__(self):
        super().__init__()
        self.starts, self.durations = [], []

    def _on_rollout_start(self):
        if self.starts:
            self.durations.append(time.perf_counter() - self.starts[-1])
        self.starts.append(time.perf_counter())

    def _on_step(self):
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--updates", type=int, default=4)
    a = p.parse_args()
    torch.set_num_threads(1)
    env = make_vec_env("Pendulum-v1", n_envs=a.envs, seed=0)
    n_steps = 1024
    model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=64, n_epochs=10, gamma=0.9, gae_lambda=0.95,
                learning_rate=1e-3, clip_range=0.2, ent_coef=0.0, policy_kwargs=dict(net_arch=[64, 64]),
                seed=0, device="cpu", verbose=0)
    timer = Timer()
    per_update = n_steps * a.envs
    model.learn(total_timesteps=per_update * (a.updates + 1) + 1, callback=timer)
    durations = timer.durations[1:] or timer.durations  # the first cycle includes warm-up
    med = statistics.median(durations)
    print(f"SB3 {__import__('stable_baselines3').__version__}, torch {torch.__version__}: envs {a.envs}, "
          f"{per_update} steps per update, median {med * 1000:.0f} ms per rollout+update = {per_update / med:.0f} env steps/s")


if __name__ == "__main__":
    main()
