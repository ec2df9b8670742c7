"""The matching-network potential and the shaping wrapper: φ is a probability of the trajectory
so far, and the wrapper adds exactly scale · (γ·φ′ − φ) with φ′ = 0 at terminal states."""

import pathlib
import subprocess

import numpy as np
import pytest

import mapless

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tiny_mn(tmp_path_factory):
    """A Pre-data set and an MN pre-trained for 3 steps by the mapless command line (what CI built)."""
    exe = ROOT / "target" / "release" / "mapless"
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build it with `cargo build --release --bin mapless` first")
    d = tmp_path_factory.mktemp("mn")
    pre, out = d / "pre", d / "pretrain"
    subprocess.run([exe, "collect", "--out", pre, "--maps", "pre_map_1,pre_map_2", "--positives", "20", "--negatives", "20"], check=True)
    subprocess.run([exe, "pretrain", "--data", pre, "--out", out, "--mn-iterations", "3", "--caml-iterations", "1"], check=True)
    return out / "mn.safetensors", pre


def test_phi_is_a_probability_and_resets_per_episode(tiny_mn):
    checkpoint, pre = tiny_mn
    potential = mapless.MnPotential.load(str(checkpoint), str(pre), num_envs=1, seed=0)
    env = mapless.NavEnv("t_map_1")
    obs, _ = env.reset(seed=0)
    potential.reset_env(0)
    phis = [potential.step(obs, env.beams)[0]]
    for _ in range(10):
        obs, *_ = env.step(np.array([0.4, 0.1], dtype=np.float32))
        phis.append(potential.step(obs, env.beams)[0])
    assert all(0.0 < p < 1.0 for p in phis)
    # A new episode forgets the old history: the same first state scores the same.
    obs, _ = env.reset(seed=0)
    potential.reset_env(0)
    assert potential.step(obs, env.beams)[0] == pytest.approx(phis[0], abs=1e-6)


def test_the_wrapper_adds_the_shaping_term_and_zeroes_phi_at_terminal_states(tiny_mn):
    checkpoint, pre = tiny_mn
    potential = mapless.MnPotential.load(str(checkpoint), str(pre))
    plain = mapless.NavEnv("t_map_1")
    shaped = mapless.MnShaping(mapless.NavEnv("t_map_1"), potential, gamma=0.96, scale=100.0)
    plain.reset(seed=4)
    _, info = shaped.reset(seed=4)
    phi = info["phi"]
    for _ in range(200):
        a = np.array([0.8, 0.0], dtype=np.float32)  # straight ahead: T-MAP 1 blocks it, so it collides
        _, r_plain, term, trunc, _ = plain.step(a)
        _, r_shaped, term2, trunc2, info = shaped.step(a)
        assert (term, trunc) == (term2, trunc2)
        phi_next = 0.0 if term else info["phi"]
        assert r_shaped == pytest.approx(r_plain + 100.0 * (0.96 * phi_next - phi), abs=1e-3)
        phi = info["phi"]
        if term or trunc:
            break
    assert term, "driving straight into T-MAP 1's obstacle ends the episode"


def test_bad_potential_input_raises(tiny_mn):
    checkpoint, pre = tiny_mn
    with pytest.raises(ValueError, match="no_such"):
        mapless.MnPotential.load("no_such.safetensors", str(pre))
    potential = mapless.MnPotential.load(str(checkpoint), str(pre), num_envs=2)
    with pytest.raises(ValueError, match="env must be in 0..=1, got 5"):
        potential.reset_env(5)
    with pytest.raises(ValueError, match="num_envs"):
        mapless.MnPotential.load(str(checkpoint), str(pre), num_envs=0)
    with pytest.raises(ValueError, match="seed"):
        mapless.MnPotential.load(str(checkpoint), str(pre), seed=-1)
    with pytest.raises(ValueError):
        potential.step(np.zeros((1, 94), dtype=np.float32), 90)
    bad = np.zeros((2, 94), dtype=np.float32)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        potential.step(bad, 90)
    with pytest.raises(ValueError):
        mapless.MnShaping(mapless.NavEnv(), potential)
    one = mapless.MnPotential.load(str(checkpoint), str(pre))
    with pytest.raises(ValueError, match="gamma"):
        mapless.MnShaping(mapless.NavEnv(), one, gamma=1.5)
    with pytest.raises(ValueError, match="scale"):
        mapless.MnShaping(mapless.NavEnv(), one, scale=float("inf"))
    with pytest.raises(ValueError):
        mapless.shaping_term(0.5, np.nan, False)
