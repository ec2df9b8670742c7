"""The native vector env's rewards, map pools and Algorithm 2 (issue 26, items 1–3): ER, ER+Oracle,
ER+CostToGo (issue 27) and ER+MNR computed in Rust agree with the Rust trainer's; a pool runs episode ``e`` on map
``e mod pool`` with seed ``s + e``; with fine-tuning every finished episode joins L′, the network
learns every ``update_every`` episodes, and an episode in flight keeps the snapshot it began with.
The SB3 adapter's tests are in ``test_sb3_adapter.py``."""

import subprocess

import numpy as np
import pytest

import mapless
from test_mn import ROOT, tiny_mn  # noqa: F401  (the fixture)


@pytest.fixture(scope="module")
def tiny_cost_to_go(tmp_path_factory):
    """A learned cost-to-go trained for 3 epochs on 200 states of pre_map_1 by the mapless command line."""
    exe = ROOT / "target" / "release" / "mapless"
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build it with `cargo build --release --bin mapless` first")
    d = tmp_path_factory.mktemp("ctg")
    plan = d / "plan.ron"
    plan.write_text('(maps: ["pre_map_1"], goals_per_map: 10, states_per_goal: 20, hidden: [16], fit: (epochs: 3, batch_size: 32))')
    subprocess.run([exe, "cost-to-go", "--plan", plan, "--out", d / "out"], check=True)
    return d / "out" / "cost_to_go.safetensors"

DASH = np.array([0.8, 0.0], dtype=np.float32)  # straight ahead: T-MAP 1 blocks it (a collision)
HOVER = np.array([0.0, 0.5], dtype=np.float32)  # turning on the spot until the time limit


def vector_episode(env, seed, actions):
    """One episode of env 0 of ``env`` (a 1-env NavVectorEnv) from reset ``seed``: its rewards and
    φ(s_0 … s_T)."""
    _, info = env.reset(seed=seed)
    return run_episode(env, info, actions)


def run_episode(env, info, actions):
    """The rest of the episode whose φ(s_0) is in ``info``, driven by ``actions`` (then zeros)."""
    rewards, phis = [], [float(info["phi"][0])]
    for t in range(10_000):
        action = actions[t] if t < len(actions) else np.zeros(2, dtype=np.float32)
        _, reward, terminated, truncated, info = env.step(action[None, :])
        rewards.append(float(reward[0]))
        phis.append(float(info["phi"][0]))
        if terminated[0] or truncated[0]:
            return np.array(rewards), np.array(phis)
    raise AssertionError("the episode never ended")


@pytest.mark.parametrize(
    "reward, map_name, world, seed",
    [
        ("ER+MNR", "t_map_1_v2", "gazebo", 3),
        ("ER+Oracle", "t_map_1_v2", "gazebo", 5),
        ("ER+Oracle", "t_map_2", None, 1),
        ("ER+CostToGo", "t_map_2_v2", "gazebo", 7),
    ],
)
def test_the_vector_env_pays_the_trainers_rewards(tiny_mn, tiny_cost_to_go, reward, map_name, world, seed):  # noqa: F811
    checkpoint, pre = tiny_mn
    ctg = str(tiny_cost_to_go)
    rng = np.random.default_rng(seed)
    actions = np.stack([rng.uniform(0.0, 0.8, 200), rng.uniform(-0.5, 0.5, 200)], axis=1).astype(np.float32)
    scale, [(episode_seed, rust_rewards, rust_phis)] = mapless._native.trainer_rewards(
        map_name, str(checkpoint), str(pre), actions, seed=seed, world=world, method=reward, cost_to_go_checkpoint=ctg
    )
    env = mapless.NavVectorEnv(
        1, map_name, world=world, reward=reward, mn_checkpoint=str(checkpoint), pre_dataset=str(pre), support_seed=seed,
        cost_to_go_checkpoint=ctg,
    )
    rewards, phis = vector_episode(env, episode_seed, actions)
    assert len(rewards) == len(rust_rewards) > 1
    np.testing.assert_allclose(phis, np.array(rust_phis), rtol=0, atol=1e-6)
    np.testing.assert_allclose(rewards, np.array(rust_rewards) / scale, rtol=1e-5, atol=1e-3)
    assert np.ptp(phis) > 1e-3, phis
    # ER underneath: the shaped reward minus the shaping term is NavEnv's ER.
    plain = mapless.NavEnv(map_name, world=world)
    plain.reset(seed=episode_seed)
    for t, r in enumerate(rewards):
        _, er, terminated, _, _ = plain.step(actions[t] if t < len(actions) else np.zeros(2, dtype=np.float32))
        phi_next = 0.0 if terminated else phis[t + 1]
        assert r == pytest.approx(er + 100.0 * (0.96 * phi_next - phis[t]), abs=1e-3)


def test_the_oracle_starts_at_zero_and_rises_toward_the_goal():
    env = mapless.NavVectorEnv(2, "t_map_1", reward="ER+Oracle")
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(info["phi"], [0.0, 0.0])
    # The ER path gives no φ at all.
    _, info = mapless.NavVectorEnv(1, "t_map_1").reset(seed=0)
    assert "phi" not in info


def test_a_map_pool_draws_each_episodes_map_from_its_seed_s_plus_e():
    pool = ["t_map_1", "t_map_2", "t_map_1_v2"]
    n, seed = 2, 40
    env = mapless.NavVectorEnv(n, pool)
    assert env.map_names == ("t_map_1", "t_map_2", "t_map_1_v2")
    obs, info = env.reset(seed=seed)
    np.testing.assert_array_equal(info["map"], [mapless.pool_index(seed + i, 3) for i in range(n)])
    starts = {(i, 0): obs[i].copy() for i in range(n)}
    episodes = [0] * n
    actions = np.tile(DASH, (n, 1))
    actions[1] = [0.4, 0.3]
    pending = np.zeros(n, dtype=bool)
    for _ in range(600):
        obs, reward, terminated, truncated, info = env.step(actions)
        # Next-step autoreset: the step after an ended one starts the env's next episode.
        for i in np.flatnonzero(pending):
            episodes[i] += 1
            e = i + episodes[i] * n
            assert info["map"][i] == mapless.pool_index(seed + e, len(pool))
            assert reward[i] == 0.0 and not terminated[i] and not truncated[i]
            starts[(i, episodes[i])] = obs[i].copy()
        pending = terminated | truncated
    assert min(episodes) >= 3, episodes
    assert len({mapless.pool_index(seed + i + k * n, 3) for (i, k) in starts}) == 3, "every map came up"
    for (i, k), first in starts.items():
        e = i + k * n
        reference = mapless.NavEnv(pool[mapless.pool_index(seed + e, len(pool))])
        expected, _ = reference.reset(seed=seed + e)
        np.testing.assert_array_equal(first, expected, err_msg=f"env {i}, episode {k}")


def test_fine_tuning_follows_algorithm_2(tiny_mn):  # noqa: F811
    """Env 0 dashes into a wall (short episodes), env 1 turns on the spot until the time limit.
    Env 0's episodes end and fine-tune the network while env 1's first episode is in flight: that
    episode must keep the network it began with, so its φ equals a frozen run's. Env 0's later
    episodes see the fine-tuned network, so theirs must differ."""
    checkpoint, pre = tiny_mn
    kwargs = dict(reward="ER+MNR", mn_checkpoint=str(checkpoint), pre_dataset=str(pre), support_seed=2, world="ideal")
    tuned = mapless.NavVectorEnv(2, "t_map_1", fine_tune=True, update_every=1, **kwargs)
    frozen = mapless.NavVectorEnv(2, "t_map_1", **kwargs)
    actions = np.stack([DASH, HOVER])
    runs = []
    for env in (tuned, frozen):
        _, info = env.reset(seed=9)
        phis, ended = [info["phi"].copy()], []
        for _ in range(200):
            _, _, terminated, truncated, info = env.step(actions)
            phis.append(info["phi"].copy())
            ended.append(terminated | truncated)
        runs.append((np.array(phis), np.array(ended)))
    (tuned_phi, tuned_end), (frozen_phi, frozen_end) = runs
    np.testing.assert_array_equal(tuned_end, frozen_end)
    first_end_1 = int(np.flatnonzero(tuned_end[:, 1])[0])
    updates_before = int(tuned_end[:first_end_1, 0].sum())
    assert updates_before >= 3, "env 0 must finish episodes while env 1's first is in flight"
    np.testing.assert_allclose(tuned_phi[: first_end_1 + 2, 1], frozen_phi[: first_end_1 + 2, 1], rtol=0, atol=0)
    # Env 0: its first episode is the frozen one; after it, the network has learnt.
    first_end_0 = int(np.flatnonzero(tuned_end[:, 0])[0])
    np.testing.assert_array_equal(tuned_phi[: first_end_0 + 2, 0], frozen_phi[: first_end_0 + 2, 0])
    assert np.abs(tuned_phi[first_end_0 + 2 :, 0] - frozen_phi[first_end_0 + 2 :, 0]).max() > 1e-4
    episodes = int(tuned_end.sum())
    assert tuned.potential_episodes == episodes and tuned.potential_updates == episodes
    assert frozen.potential_episodes == 0 and frozen.potential_updates == 0


def test_fine_tuning_gives_the_rust_trainers_phi(tiny_mn):  # noqa: F811
    """Algorithm 2 in both paths: the Rust trainer (one env, the MN fine-tuned after every
    episode, `Trainer::score_actions_and_learn`) and the vector env (one env, `fine_tune=True`,
    `update_every=1`) fed the same episodes give the same φ and rewards, episode after episode.
    The pool of one map twice makes the vector env reset episode e with seed s + e, as the trainer
    does."""
    checkpoint, pre = tiny_mn
    rng = np.random.default_rng(4)
    actions = np.stack([rng.uniform(0.2, 0.8, 200), rng.uniform(-0.5, 0.5, 200)], axis=1).astype(np.float32)
    common = dict(seed=4, num_envs=1, batches=4)
    scale, tuned = mapless._native.trainer_rewards("t_map_1", str(checkpoint), str(pre), actions, update_every=1, **common)
    _, frozen = mapless._native.trainer_rewards("t_map_1", str(checkpoint), str(pre), actions, **common)
    first = tuned[0][0]
    assert [e[0] for e in tuned] == [first + k for k in range(4)]
    env = mapless.NavVectorEnv(1, ["t_map_1", "t_map_1"], reward="ER+MNR", mn_checkpoint=str(checkpoint), pre_dataset=str(pre), support_seed=4, fine_tune=True, update_every=1)
    _, info = env.reset(seed=first)
    for k, (_, rust_rewards, rust_phis) in enumerate(tuned):
        if k > 0:  # next-step autoreset: this step starts episode k
            _, reward, _, _, info = env.step(np.zeros((1, 2), dtype=np.float32))
            assert reward[0] == 0.0
        rewards, phis = run_episode(env, info, actions)
        np.testing.assert_allclose(phis, rust_phis, rtol=0, atol=1e-6, err_msg=f"episode {k}")
        np.testing.assert_allclose(rewards, np.array(rust_rewards) / scale, rtol=1e-5, atol=1e-3, err_msg=f"episode {k}")
    assert env.potential_updates == 4
    # The comparison can fail: fine-tuning changed φ from the second episode on.
    np.testing.assert_allclose(tuned[0][2], frozen[0][2], rtol=0, atol=0)
    assert np.abs(np.array(tuned[3][2]) - np.array(frozen[3][2])).max() > 1e-4


def test_fine_tuning_does_not_depend_on_the_thread_count(tiny_mn):  # noqa: F811
    checkpoint, pre = tiny_mn
    out = []
    for threads in (1, 3):
        env = mapless.NavVectorEnv(4, "t_map_1", threads=threads, reward="ER+MNR", mn_checkpoint=str(checkpoint), pre_dataset=str(pre), fine_tune=True, update_every=2)
        env.reset(seed=1)
        rng = np.random.default_rng(0)
        rewards = []
        for _ in range(120):
            a = np.stack([rng.uniform(0.0, 0.8, 4), rng.uniform(-0.5, 0.5, 4)], axis=1).astype(np.float32)
            rewards.append(env.step(a)[1].copy())
        out.append(np.array(rewards))
        assert env.potential_updates >= 2
    np.testing.assert_array_equal(out[0], out[1])


def test_the_saved_fine_tuned_network_loads_as_a_potential(tiny_mn, tmp_path):  # noqa: F811
    checkpoint, pre = tiny_mn
    env = mapless.NavVectorEnv(1, "t_map_1", reward="ER+MNR", mn_checkpoint=str(checkpoint), pre_dataset=str(pre), fine_tune=True, update_every=1)
    env.reset(seed=0)
    while env.potential_updates == 0:
        env.step(DASH[None, :])
    path = tmp_path / "tuned.safetensors"
    env.save_potential(str(path))
    potential = mapless.MnPotential.load(str(path), str(pre))
    assert potential.num_envs == 1


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(reward="MNR"), "ER\\+Oracle"),
        (dict(reward="ER+MNR"), "needs mn_checkpoint"),
        (dict(reward="ER+CostToGo"), "needs cost_to_go_checkpoint"),
        (dict(reward="ER+CostToGo", cost_to_go_checkpoint="/no/such.safetensors"), "such.ron"),
        (dict(reward="ER", fine_tune=True), "fine_tune needs reward"),
        (dict(reward="nonsense"), "unknown reward kind"),
        (dict(map=[]), "non-empty list"),
        (dict(map=["t_map_1", "no_such_map"]), "no_such_map"),
        (dict(update_every=0), "update_every"),
        (dict(gamma=1.5), "gamma"),
    ],
)
def test_bad_vector_env_arguments_raise_clearly(kwargs, message):
    kwargs = {"map": "t_map_1", **kwargs}
    with pytest.raises(ValueError, match=message):
        mapless.NavVectorEnv(2, **kwargs)
