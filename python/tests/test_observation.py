"""Observations that carry motion (issue 40) in NavEnv, NavVectorEnv and the SB3 adapter."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mapless

BEAMS = 90
MOTION = {"past_scans": 2, "scan_difference": True, "movers": 1}
WIDTH = BEAMS + 4 + 3 * BEAMS + 5


def block(obs, k):
    """The k-th block of BEAMS values after the paper's BEAMS + 4 (the earlier scans, then the difference)."""
    start = BEAMS + 4 + k * BEAMS
    return obs[..., start : start + BEAMS]


def test_a_motion_observation_passes_gymnasiums_env_checker():
    check_env(mapless.NavEnv("dynamic_map_v2", observation=MOTION))
    env = mapless.NavEnv("dynamic_map_v2", world="gazebo", observation=MOTION)
    assert env.observation_space.shape == (WIDTH,)
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(60):
        assert env.observation_space.contains(obs), "every value inside the declared bounds"
        action = np.array([rng.uniform(0, 0.8), rng.uniform(-0.5, 0.5)], dtype=np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()


def test_the_stack_starts_with_the_first_scan_and_shifts_newest_first():
    env = mapless.NavEnv("dynamic_map_v2", observation=MOTION)
    obs, _ = env.reset(seed=5)
    np.testing.assert_array_equal(block(obs, 0), obs[:BEAMS])
    np.testing.assert_array_equal(block(obs, 1), obs[:BEAMS])
    assert not block(obs, 2).any(), "no scan difference on the first step"
    scans = [obs[:BEAMS].copy()]
    for t in range(1, 4):
        obs, *_ = env.step(np.array([0.6, 0.2], dtype=np.float32))
        np.testing.assert_array_equal(block(obs, 0), scans[-1])
        np.testing.assert_array_equal(block(obs, 1), scans[max(t - 2, 0)])
        np.testing.assert_array_equal(block(obs, 2), obs[:BEAMS] - scans[-1])
        scans.append(obs[:BEAMS].copy())
    # the mover slot: present, and the box moves
    mover = obs[BEAMS + 4 + 3 * BEAMS :]
    assert mover[0] == 1.0 and np.hypot(mover[3], mover[4]) > 0.5


def test_the_default_is_the_papers_observation():
    assert mapless.NavEnv("dynamic_map_v2").observation_space.shape == (BEAMS + 4,)
    a, _ = mapless.NavEnv("t_map_1").reset(seed=2)
    b, _ = mapless.NavEnv("t_map_1", observation={}).reset(seed=2)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("same_step", [False, True])
def test_a_vector_env_restarts_the_stack_when_it_autoresets(same_step):
    n = 4
    venv = mapless.NavVectorEnv(n, "dynamic_map_v2", observation={"past_scans": 3}, threads=1, _same_step=same_step)
    assert venv.single_observation_space.shape == (BEAMS + 4 + 3 * BEAMS,)
    obs, _ = venv.reset(seed=11)
    fresh = 0
    ended = np.zeros(n, dtype=bool)
    for t in range(300):
        action = np.tile(np.array([0.8, 0.4 if t % 20 < 10 else -0.4], dtype=np.float32), (n, 1))
        obs, _, terminated, truncated, _ = venv.step(action)
        done = terminated | truncated
        # next-step autoreset: the step after an end starts the next episode; same-step: at once
        starts = done if same_step else ended
        for i in np.flatnonzero(starts):
            for k in range(3):
                np.testing.assert_array_equal(block(obs[i], k), obs[i, :BEAMS])
            fresh += 1
        ended = done
    assert fresh >= 4, f"episodes must end and autoreset ({fresh})"


@pytest.mark.parametrize(
    "observation, message",
    [
        ({"past_scans": -1}, "observation['past_scans']"),
        ({"past_scans": 65}, "observation['past_scans']"),
        ({"movers": 1.5}, "observation['movers']"),
        ({"scan_difference": 1}, "observation['scan_difference']"),
        ({"stack": 2}, "unknown option"),
        ([2, True, 0], "must be a dict"),
    ],
)
def test_bad_options_are_value_errors_that_name_the_option(observation, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        mapless.NavEnv("t_map_1", observation=observation)
