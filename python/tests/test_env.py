"""NavEnv and NavVectorEnv against Gymnasium's API and against the Rust env itself."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mapless


def test_nav_env_passes_gymnasiums_env_checker():
    check_env(mapless.NavEnv("t_map_1", render_mode="rgb_array"), skip_render_check=False)
    # Registered: built through gymnasium.make, the checker also builds its other render modes.
    check_env(gym.make("mapless/Nav-v0", map="t_map_2", world="gazebo", render_mode="rgb_array").unwrapped)


def test_spaces_have_the_papers_bounds():
    env = mapless.NavEnv("t_map_1")
    assert env.observation_space.shape == (94,)
    np.testing.assert_allclose(env.action_space.low, [0.0, -0.5])
    np.testing.assert_allclose(env.action_space.high, [0.8, 0.5])
    assert env.observation_space.high[0] == pytest.approx(10.0)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


def test_step_reports_outcome_distance_and_the_er_reward():
    env = mapless.NavEnv("t_map_1")
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
    assert info["outcome"] == "running" and not terminated and not truncated
    # ER while running: 100 · (d_{t−1} − d_t).
    assert reward == pytest.approx(100.0 * (info["prev_goal_distance"] - info["goal_distance"]), abs=1e-3)
    assert info["goal_distance"] == pytest.approx(obs[env.beams])


def test_an_episode_ends_terminated_or_truncated_never_both():
    env = mapless.NavEnv("t_map_1", max_steps=30)
    env.reset(seed=1)
    for _ in range(30):
        _, _, terminated, truncated, info = env.step(np.array([0.3, 0.05], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated != truncated
    assert info["outcome"] in ("arrived", "collided") if terminated else info["outcome"] == "timed_out"


def test_the_same_seed_gives_the_rust_envs_trajectory():
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(0, 0.8, 60), rng.uniform(-0.5, 0.5, 60)], axis=1).astype(np.float32)
    for world in ("ideal", "gazebo"):
        env = mapless.NavEnv("dynamic_map", world=world)
        rows = [env.reset(seed=11)[0]]
        for a in actions:
            obs, _, terminated, truncated, _ = env.step(a)
            rows.append(obs)
            if terminated or truncated:
                break
        expected = mapless.rust_rollout("dynamic_map", 11, actions[: len(rows) - 1], world=world)
        np.testing.assert_array_equal(np.array(rows), expected)


def test_render_returns_an_rgb_array():
    env = mapless.NavEnv("t_map_2", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[1] == 480
    assert (frame == 255).mean() > 0.3, "mostly white background"


def test_maps_load_from_ron_and_map_server_yaml(tmp_path):
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    env = mapless.NavEnv(str(root / "assets/maps/t_map_1_v2.ron"))
    assert env.map_name == "t_map_1_v2"
    env = mapless.NavEnv(str(root / "assets/map_server/office.yaml"))
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all()
    assert "t_map_1" in mapless.builtin_maps()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: mapless.NavEnv("no_such_map"), "no_such_map"),
        (lambda: mapless.NavEnv("t_map_1", world="mars"), "world"),
        (lambda: mapless.NavEnv("t_map_1", beams=0), "beams"),
        (lambda: mapless.NavVectorEnv(0), "num_envs"),
        (lambda: mapless.NavVectorEnv(2, threads=0), "threads must be in 1..=1024, got 0"),
        (lambda: mapless.NavVectorEnv(2, threads=10**6), "threads"),
        (lambda: mapless.NavVectorEnv(-1), "num_envs"),
        (lambda: mapless.NavVectorEnv(2.5), "num_envs must be an integer"),
        (lambda: mapless.NavEnv("t_map_1", beams=-3), "beams"),
        (lambda: mapless.NavEnv("t_map_1", max_steps=0), "max_steps"),
        (lambda: mapless.NavEnv("t_map_1", max_steps=2**40), "max_steps"),
        (lambda: mapless.NavEnv("t_map_1").reset(seed=-1), "seed"),
        (lambda: mapless.NavVectorEnv(2).reset(seed=2**64), "seed"),
    ],
)
def test_bad_construction_raises_with_the_rust_message(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_actions_raise_and_the_interpreter_survives(tmp_path):
    env = mapless.NavEnv("t_map_1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([0.1, 0.0, 0.3], dtype=np.float32))
    venv = mapless.NavVectorEnv(4)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.full((4, 2), np.inf, dtype=np.float32))
    bad = tmp_path / "bad.ron"
    bad.write_text("(name: \"x\", boundary: [(0.0, 0.0)], task: Fixed(start: (x: 1.0, y: 1.0), goal: (x: 2.0, y: 2.0)))")
    with pytest.raises(ValueError, match="bad.ron"):
        mapless.NavEnv(str(bad))
    # Still alive and usable.
    assert env.step(np.array([0.1, 0.0], dtype=np.float32))[4]["outcome"] in mapless.OUTCOMES


def _sync_reference(num_envs, **kwargs):
    return gym.vector.SyncVectorEnv(
        [lambda: mapless.NavEnv(**kwargs) for _ in range(num_envs)], autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP
    )


@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_gymnasiums_sync_vector_env_with_next_step_autoreset(threads):
    n = 6
    ours = mapless.NavVectorEnv(n, map="dynamic_map", world="gazebo", max_steps=40, threads=threads)
    reference = _sync_reference(n, map="dynamic_map", world="gazebo", max_steps=40)
    assert ours.single_observation_space == reference.single_observation_space
    assert ours.action_space == reference.action_space
    assert ours.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    o1, _ = ours.reset(seed=5)
    o2, _ = reference.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(150):
        actions = np.stack([rng.uniform(0, 0.8, n), rng.uniform(-0.5, 0.5, n)], axis=1).astype(np.float32)
        a = ours.step(actions)
        b = reference.step(actions)
        for x, y in zip(a[:4], b[:4]):
            np.testing.assert_array_equal(x, y)
        assert ours.observation_space.contains(a[0])
        ended += int(np.sum(a[2] | a[3]))
    assert ended > n, "episodes must end and autoreset during the check"


def test_vector_env_reuses_its_buffers():
    venv = mapless.NavVectorEnv(8)
    obs, _ = venv.reset(seed=0)
    step_obs = venv.step(np.zeros((8, 2), dtype=np.float32))[0]
    assert np.shares_memory(obs, step_obs), "no per-step copy: the same buffer is returned"


def test_vector_env_works_under_gymnasiums_vector_wrappers():
    # Gymnasium 1.x ships no vector-env checker; its own vector wrappers are the users' check.
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    venv = RecordEpisodeStatistics(mapless.NavVectorEnv(4, map="t_map_1", max_steps=30))
    venv.reset(seed=0)
    episodes = 0
    for _ in range(100):
        _, _, _, _, info = venv.step(venv.action_space.sample())
        if "episode" in info:
            episodes += int(info["_episode"].sum())
            assert (info["episode"]["l"][info["_episode"]] <= 30).all()
    assert episodes >= 4


def test_unseeded_envs_differ_and_seeded_ones_repeat():
    starts = {tuple(mapless.NavEnv("t_map_1_v2", world="gazebo").reset()[0][-4:-2]) for _ in range(4)}
    assert len(starts) > 1, "unseeded gazebo envs draw their own start noise"
    a, b = mapless.NavEnv("t_map_1_v2", world="gazebo"), mapless.NavEnv("t_map_1_v2", world="gazebo")
    np.testing.assert_array_equal(a.reset(seed=9)[0], b.reset(seed=9)[0])
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])
    venv = mapless.NavVectorEnv(4, map="t_map_1_v2", world="gazebo")
    rows = venv.reset()[0]
    assert len({tuple(r[-4:-2]) for r in rows}) == 4, "every sub-env gets its own seed"


def test_the_package_docstring_example_runs():
    import doctest

    result = doctest.testmod(mapless)
    assert result.attempted >= 5 and result.failed == 0, result


@pytest.mark.parametrize("make", [lambda: mapless.NavEnv("t_map_1"), lambda: mapless.NavVectorEnv(2)])
def test_step_before_reset_raises_as_gymnasiums_envs_do(make):
    env = make()
    with pytest.raises(gym.error.ResetNeeded):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    env.step(env.action_space.sample())


def test_the_native_vector_env_refuses_zero_threads():
    with pytest.raises(ValueError, match="threads must be at least 1"):
        mapless._native.NativeVecEnv(["t_map_1"], 2, None, None, None, 0)
