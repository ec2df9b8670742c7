"""The same reward in both paths: one fixed action sequence through the Rust trainer's ER+MNR
reward (``mapless.train.Trainer``, frozen MN) and through ``mapless.MnShaping`` over a
``NavEnv``, with the same checkpoint, support-set seed, map, world and episode seed. Every
per-step reward must agree, up to the trainer's ``reward_scale``, and so must φ."""

import numpy as np
import pytest

import mapless
from test_mn import tiny_mn  # noqa: F401  (the fixture)


def shaped_episode(checkpoint, pre, map_name, world, support_seed, episode_seed, actions):
    env = mapless.MnShaping(
        mapless.NavEnv(map_name, world=world),
        mapless.MnPotential.load(str(checkpoint), str(pre), num_envs=1, seed=support_seed),
    )
    _, info = env.reset(seed=episode_seed)
    rewards, phis = [], [info["phi"]]
    for t in range(10_000):
        action = actions[t] if t < len(actions) else np.zeros(2, dtype=np.float32)
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        phis.append(info["phi"])
        if terminated or truncated:
            return np.array(rewards), np.array(phis)
    raise AssertionError("the episode never ended")


@pytest.mark.parametrize(
    "map_name, world, support_seed, script, num_envs",
    [
        ("t_map_1", "gazebo", 0, "hover", 1),  # slow turns until the time limit (truncated)
        ("t_map_1_v2", "gazebo", 3, "dash", 4),  # straight at the obstacle (terminated), 4 envs in lockstep
        ("t_map_2", None, 7, "random", 2),
    ],
)
def test_the_trainer_and_mn_shaping_give_the_same_rewards(tiny_mn, map_name, world, support_seed, script, num_envs):  # noqa: F811
    checkpoint, pre = tiny_mn
    rng = np.random.default_rng(support_seed)
    actions = {
        "hover": np.tile(np.array([[0.05, 0.5], [0.05, -0.5]], dtype=np.float32), (120, 1)),
        "dash": np.tile(np.array([[0.8, 0.0]], dtype=np.float32), (200, 1)),
        "random": np.stack([rng.uniform(0.0, 0.8, 200), rng.uniform(-0.5, 0.5, 200)], axis=1).astype(np.float32),
    }[script]
    scale, episodes = mapless._native.trainer_rewards(
        map_name, str(checkpoint), str(pre), actions, seed=support_seed, world=world, num_envs=num_envs
    )
    assert len(episodes) == num_envs
    for episode_seed, rust_rewards, rust_phis in episodes:
        rewards, phis = shaped_episode(checkpoint, pre, map_name, world, support_seed, episode_seed, actions)
        assert len(rust_rewards) == len(rewards) > 1
        np.testing.assert_allclose(np.array(rust_phis), phis, rtol=0, atol=1e-6)
        np.testing.assert_allclose(np.array(rust_rewards) / scale, rewards, rtol=1e-5, atol=1e-3)
        # φ moves along the episode, so a wrong φ or shaping scale would show.
        assert np.ptp(phis) > 1e-4, phis


def test_a_different_support_seed_changes_phi(tiny_mn):  # noqa: F811
    """The comparison above can fail: another support set gives other φ values."""
    checkpoint, pre = tiny_mn
    actions = np.tile(np.array([[0.4, 0.2]], dtype=np.float32), (30, 1))
    _, [(episode_seed, _, rust_phis)] = mapless._native.trainer_rewards("t_map_1", str(checkpoint), str(pre), actions, seed=0)
    _, phis = shaped_episode(checkpoint, pre, "t_map_1", None, 1, episode_seed, actions)
    assert np.abs(np.array(rust_phis) - phis).max() > 1e-4
