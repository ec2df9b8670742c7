"""The SB3 adapter (issue 26, item 3): same-step autoreset with the terminal observation, and an
SB3 PPO run on it with the shaped, fine-tuned reward. Skipped where stable-baselines3 is not
installed (CI does not install it: it pulls in PyTorch)."""

import numpy as np
import pytest

import mapless
from test_mn import tiny_mn  # noqa: F401  (the fixture)
from test_vector_rewards import DASH, HOVER

sb3 = pytest.importorskip("stable_baselines3", reason="the SB3 adapter's tests need stable-baselines3")


def test_the_sb3_adapter_resets_on_the_same_step_and_keeps_the_terminal_observation():
    from mapless.sb3 import NavSb3VecEnv

    env = NavSb3VecEnv(2, map="t_map_1")
    env.seed(3)
    obs = env.reset()
    reference = mapless.NavEnv("t_map_1")
    expected, _ = reference.reset(seed=3)
    np.testing.assert_array_equal(obs[0], expected)
    actions = np.stack([DASH, HOVER])
    rewards = []
    for _ in range(400):
        env.step_async(actions)
        obs, reward, dones, infos = env.step_wait()
        last, r_ref, terminated, truncated, _ = reference.step(DASH)
        rewards.append((reward[0], r_ref))
        if dones[0]:
            assert terminated and not infos[0]["TimeLimit.truncated"]
            np.testing.assert_array_equal(infos[0]["terminal_observation"], last)
            # Same-step: the next episode's first observation is already here.
            assert not np.array_equal(obs[0], last)
            break
    else:
        raise AssertionError("the dash never ended")
    np.testing.assert_allclose([r for r, _ in rewards], [r for _, r in rewards], rtol=1e-6, atol=1e-4)


def test_sb3_ppo_learns_on_the_adapter_with_the_shaped_reward(tiny_mn):  # noqa: F811
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecCheckNan

    from mapless.sb3 import NavSb3VecEnv

    checkpoint, pre = tiny_mn
    env = VecCheckNan(NavSb3VecEnv(4, map=["t_map_1", "t_map_2"], reward="ER+MNR", mn_checkpoint=str(checkpoint), pre_dataset=str(pre), fine_tune=True), raise_exception=True)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    assert env.venv.potential_updates >= 1
