"""mapless for Python: navsim as a Gymnasium env and vector env, and the matching-network reward.

>>> import mapless
>>> env = mapless.NavEnv("t_map_1")
>>> obs, info = env.reset(seed=0)
>>> obs.shape
(94,)
>>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
>>> info["outcome"] in mapless.OUTCOMES
True

The simulation runs in Rust (``mapless._native``); bad input raises ``ValueError`` with the Rust
error message, or naming the argument out of range; ``step`` before ``reset`` raises Gymnasium's
``ResetNeeded``, as its ``OrderEnforcing`` wrapper does.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._native import builtin_maps, pool_index, rust_rollout, shaping_term

__all__ = [
    "OUTCOMES",
    "REWARDS",
    "NavEnv",
    "NavVectorEnv",
    "MnPotential",
    "MnShaping",
    "builtin_maps",
    "pool_index",
    "rust_rollout",
    "shaping_term",
]

#: The rewards :class:`NavVectorEnv` computes in Rust.
REWARDS = ("ER", "ER+Oracle", "ER+CostToGo", "ER+MNR")

#: What an episode step can end in; ``info["outcome"]`` is one of these.
OUTCOMES = ("running", "arrived", "collided", "timed_out")


def _spaces(native) -> tuple[spaces.Box, spaces.Box]:
    obs = spaces.Box(native.observation_low(), native.observation_high(), dtype=np.float32)
    (lo, hi) = native.action_bounds()
    act = spaces.Box(np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32), dtype=np.float32)
    return obs, act


#: The most Rust threads a vector env may ask for.
MAX_THREADS = 1024


def _check_int(name: str, value, lo: int, hi: int | None = None, optional: bool = True):
    """``value`` (``None`` when optional) as an int in ``[lo, hi]``, else a ``ValueError`` naming
    ``name``: out-of-range numbers never reach Rust, where they would be an ``OverflowError``."""
    if value is None and optional:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        bound = f"in {lo}..={hi}" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be {bound}, got {value}")
    return value


OBSERVATION_OPTIONS = ("past_scans", "scan_difference", "movers")


def _observation_arg(observation):
    """An ``observation`` dict (see :class:`NavEnv`) as the native ``(past_scans, scan_difference,
    movers)``, or ``None`` for the paper's observation; a ``ValueError`` names a bad key or value."""
    if observation is None:
        return None
    if not isinstance(observation, dict):
        raise ValueError(f"observation must be a dict with keys {OBSERVATION_OPTIONS}, got {observation!r}")
    unknown = sorted(set(observation) - set(OBSERVATION_OPTIONS))
    if unknown:
        raise ValueError(f"observation: unknown option(s) {unknown}; the options are {OBSERVATION_OPTIONS}")
    difference = observation.get("scan_difference", False)
    if not isinstance(difference, (bool, np.bool_)):
        raise ValueError(f"observation['scan_difference'] must be a bool, got {difference!r}")
    return (
        _check_int("observation['past_scans']", observation.get("past_scans", 0), 0, 64, optional=False),
        bool(difference),
        _check_int("observation['movers']", observation.get("movers", 0), 0, 64, optional=False),
    )


def _check_seed(seed):
    return _check_int("seed", seed, 0, 2**64 - 1)


def _first_seed(env, seed: int | None) -> int | None:
    """`seed`, or for an env never seeded a seed drawn from its Gymnasium generator."""
    if seed is None and not getattr(env, "_seeded", False):
        seed = int(env.np_random.integers(0, 2**63 - 1))
    env._seeded = True
    return seed


class NavEnv(gym.Env):
    """A navsim map as a Gymnasium env.

    The observation is ``[scan (beams, m), goal distance (m), goal bearing (rad), previous v,
    previous w]``; the action is ``(v, w)`` in the robot's box (``[0, 0.8] × [-0.5, 0.5]`` for the
    paper's robot). The reward is the paper's ER: +100 on arrival, −50 on collision, and
    100 · (d_{t−1} − d_t). ``terminated`` is arrival or collision, ``truncated`` the step limit.

    Args:
        map: a built-in map (``"t_map_1"``, see :func:`builtin_maps`), a RON map file, or a ROS
            map_server YAML file with its task file.
        world: ``"ideal"`` or ``"gazebo"`` (laser noise, acceleration limits, step jitter,
            start-pose noise); ``None`` keeps the map's own.
        beams: laser beams (default: the map's, 90).
        max_steps: the step limit (default 200).
        render_mode: ``None`` or ``"rgb_array"``.
        observation: what the observation carries beyond the paper's (default ``None``: nothing),
            a dict of ``past_scans`` (earlier scans appended, newest first, each in the robot
            frame as it was seen; an episode starts with copies of its first scan),
            ``scan_difference`` (scan_t − scan_{t−1}, zero at the start) and ``movers``
            (privileged: the nearest moving obstacles' ``[present, x, y, vx, vy]`` in the robot
            frame, the velocity relative to the robot's), appended in that order; the Rust
            trainer's ``train.observation``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        map: str = "t_map_1",
        world: str | None = None,
        beams: int | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        observation: dict | None = None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        beams, max_steps = _check_int("beams", beams, 1), _check_int("max_steps", max_steps, 1, 2**32 - 1)
        self._native = _native.NativeEnv(map, world, beams, max_steps, _observation_arg(observation))
        self._needs_reset = True
        self.observation_space, self.action_space = _spaces(self._native)
        self.render_mode = render_mode
        self.beams = self._native.beams
        self.map_name = self._native.map_name

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = _check_seed(seed)
        super().reset(seed=seed)
        self._needs_reset = False
        # navsim seeds itself: a seed restarts its stream, None continues it. The first reset
        # without a seed draws one from Gymnasium's generator (OS entropy), as Gymnasium envs do.
        seed = _first_seed(self, seed)
        obs = self._native.reset(seed)
        return obs, {}

    def step(self, action):
        if self._needs_reset:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        action = np.asarray(action, dtype=np.float32).reshape(-1)
        obs, reward, terminated, truncated, code, d, d_prev = self._native.step(action)
        info = {"outcome": OUTCOMES[code], "goal_distance": d, "prev_goal_distance": d_prev}
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self._native.render()
        return None


# `gymnasium.make("mapless/Nav-v0", map="t_map_1")` builds a NavEnv (with Gymnasium's wrappers).
gym.register(id="mapless/Nav-v0", entry_point="mapless:NavEnv")


class NavVectorEnv(VectorEnv):
    """``num_envs`` navsim envs stepped in Rust, as a Gymnasium vector env, on one map or a pool,
    with the reward computed in Rust.

    Autoreset is Gymnasium's default, next-step: the step after an episode ends resets that env
    and returns its first observation with reward 0 (its action is ignored). ``reset(seed=s)``
    seeds env ``i`` with ``s + i``, as ``gymnasium.vector.SyncVectorEnv`` does; on one map, ER
    gives exactly the numbers of a ``SyncVectorEnv`` of :class:`NavEnv` s.

    **Map pools.** With a list of maps, episode ``e`` of the vector (env ``i``'s ``k``-th episode
    since the last seeded reset is ``e = i + k · num_envs``) is reset with seed ``s + e`` on the
    map that the Rust trainer's map pools draw for that seed (:func:`pool_index`), so every
    episode draws its map afresh. ``info["map"]`` holds each env's index into :attr:`map_names`.

    **Rewards,** in the paper's units: ``"ER"`` (as :class:`NavEnv`), ``"ER+Oracle"`` (the
    privileged geodesic potential of the Rust trainer: it reads the map and the pose),
    ``"ER+CostToGo"`` (the learned cost-to-go of ``cost_to_go_checkpoint``, from
    ``mapless cost-to-go``: the oracle's form from the robot's own observation) or ``"ER+MNR"`` (the matching network of ``mn_checkpoint``, its support set drawn with
    ``support_seed`` from ``pre_dataset``). Shaped rewards add ``100 · (γ·φ(s′) − φ(s))`` with
    φ = 0 at arrival and collision, through the Rust trainer's own ``shaping::RewardFunction``;
    ``info["phi"]`` is φ(s′). With ``fine_tune=True`` this is Algorithm 2 as the trainer's
    step-based rollouts run it: every finished episode joins L′ (labelled by its arrival), the
    network is fine-tuned every ``update_every`` finished episodes (in env order within a step),
    and each env's episode is scored by the network as it was when that env's previous episode
    ended, so no episode mixes two networks.

    The arrays returned by :meth:`step` and :meth:`reset` are buffers that the env overwrites on
    its next call (no copy per step); copy them to keep them. ``info`` holds ``"outcome"`` (codes
    into :data:`OUTCOMES`), ``"goal_distance"``, ``"map"`` and, when shaped, ``"phi"``.

    Args:
        num_envs: how many envs.
        map: a map as for :class:`NavEnv`, or a list of them (a pool; one robot, laser and world,
            the first map's, for all).
        world, beams, max_steps, observation: as for :class:`NavEnv` (an autoreset starts the
            next episode's stack of earlier scans afresh).
        threads: Rust threads that step the envs, 1 to :data:`MAX_THREADS` (default: the
            machine's cores).
        reward: ``"ER"``, ``"ER+Oracle"``, ``"ER+CostToGo"`` or ``"ER+MNR"``.
        mn_checkpoint, pre_dataset, support_seed: ER+MNR's network (``mn.safetensors``), the
            Pre-data set its support set is drawn from, and the draw's seed.
        fine_tune, update_every: ER+MNR's online fine-tuning (default off; ``update_every``
            defaults to the trainer's, 3).
        gamma: the learner's discount γ of the shaping term (default 0.96, the trainer's).
        cost_to_go_checkpoint: ER+CostToGo's network (``cost_to_go.safetensors``).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        map: str | list[str] = "t_map_1",
        world: str | None = None,
        beams: int | None = None,
        max_steps: int | None = None,
        threads: int | None = None,
        reward: str = "ER",
        mn_checkpoint: str | None = None,
        pre_dataset: str = "data/pre_dataset",
        support_seed: int = 0,
        fine_tune: bool = False,
        update_every: int | None = None,
        gamma: float = 0.96,
        cost_to_go_checkpoint: str | None = None,
        observation: dict | None = None,
        _same_step: bool = False,
    ):
        num_envs = _check_int("num_envs", num_envs, 1, optional=False)
        beams, max_steps = _check_int("beams", beams, 1), _check_int("max_steps", max_steps, 1, 2**32 - 1)
        threads = _check_int("threads", threads, 1, MAX_THREADS)
        support_seed = _check_int("support_seed", support_seed, 0, 2**64 - 1, optional=False)
        update_every = _check_int("update_every", update_every, 1, 2**32 - 1)
        maps = [map] if isinstance(map, str) else list(map)
        if not maps or not all(isinstance(m, str) for m in maps):
            raise ValueError(f"map must be a map name or path, or a non-empty list of them, got {map!r}")
        if not isinstance(fine_tune, (bool, np.bool_)):
            raise ValueError(f"fine_tune must be a bool, got {fine_tune!r}")
        if not (isinstance(gamma, (int, float, np.floating)) and 0.0 < float(gamma) <= 1.0):
            raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
        self._native = _native.NativeVecEnv(
            maps, num_envs, world, beams, max_steps, threads, reward, mn_checkpoint, pre_dataset,
            support_seed, bool(fine_tune), update_every, float(gamma), _same_step, cost_to_go_checkpoint,
            _observation_arg(observation),
        )
        self._needs_reset = True
        single = _native.NativeEnv(maps[0], world, beams, max_steps, _observation_arg(observation))
        self.num_envs = num_envs
        self.reward = reward
        self.map_names = tuple(self._native.map_names)
        self.single_observation_space, self.single_action_space = _spaces(single)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._mask = np.ones(num_envs, dtype=bool)
        self._shaped = reward != "ER"

    @property
    def potential_updates(self) -> int:
        """How often ER+MNR's network has been fine-tuned (0 without fine-tuning)."""
        return self._native.potential_updates

    @property
    def potential_episodes(self) -> int:
        """How many finished episodes have joined L′ (0 without fine-tuning)."""
        return self._native.potential_episodes

    def save_potential(self, path: str) -> None:
        """Writes ER+MNR's network as it is now (``path`` = ``….safetensors``, its RON beside)."""
        self._native.save_potential(path)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = _check_seed(seed)
        super().reset(seed=seed)
        self._needs_reset = False
        obs = self._native.reset(_first_seed(self, seed))
        return obs, self._reset_info()

    def _reset_info(self) -> dict:
        info = {"map": self._native.map_index, "_map": self._mask}
        if self._shaped:
            info["phi"], info["_phi"] = self._native.phi, self._mask
        return info

    def step(self, actions):
        if self._needs_reset:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        actions = np.ascontiguousarray(actions, dtype=np.float32)
        obs, rewards, terminated, truncated, outcomes, distance, map_index, phi, _ = self._native.step(actions)
        m = self._mask
        info = {"outcome": outcomes, "_outcome": m, "goal_distance": distance, "_goal_distance": m, "map": map_index, "_map": m}
        if self._shaped:
            info["phi"], info["_phi"] = phi, m
        return obs, rewards, terminated, truncated, info


class MnPotential:
    """The pre-trained matching network as a potential φ ∈ (0, 1) of the trajectory so far.

    Load it with :meth:`load`; feed it every state of an episode with :meth:`step` after
    :meth:`reset_env`. It is frozen: Python learners get the pre-trained network's φ.
    """

    def __init__(self, native):
        self._native = native

    @classmethod
    def load(cls, checkpoint: str, pre_dataset: str = "data/pre_dataset", num_envs: int = 1, seed: int = 0) -> "MnPotential":
        """The network of ``checkpoint`` (``mn.safetensors``, its ``mn.ron`` beside it), with its
        support set drawn from the Pre-data set at ``pre_dataset`` (``mapless collect`` makes it)."""
        num_envs = _check_int("num_envs", num_envs, 1, optional=False)
        seed = _check_int("seed", seed, 0, 2**64 - 1, optional=False)
        return cls(_native.NativeMnPotential(checkpoint, pre_dataset, num_envs, seed))

    @property
    def num_envs(self) -> int:
        return self._native.num_envs

    def reset_env(self, env: int = 0) -> None:
        self._native.reset_env(_check_int("env", env, 0, self.num_envs - 1, optional=False))

    def step(self, observations: np.ndarray, beams: int) -> np.ndarray:
        """φ after feeding ``observations`` (``(num_envs, obs_len)`` NavEnv observations)."""
        obs = np.atleast_2d(np.asarray(observations, dtype=np.float32))
        scans = np.ascontiguousarray(obs[:, :beams])
        extras = np.ascontiguousarray(obs[:, beams : beams + 2])
        return self._native.step(scans, extras)


class MnShaping(gym.Wrapper):
    """Adds the paper's MN shaping term to a :class:`NavEnv`'s reward:
    ``scale · (γ·φ(s′) − φ(s))``, with φ = 0 at terminal states (arrival, collision), so the
    optimal policy is unchanged (Ng et al. 1999). With ER underneath this is the paper's ER+MNR.

    ``info["phi"]`` is φ(s′) and ``info["shaping"]`` the term added.
    """

    def __init__(self, env: gym.Env, potential: MnPotential, gamma: float = 0.96, scale: float = 100.0):
        super().__init__(env)
        if potential.num_envs != 1:
            raise ValueError(f"MnShaping wraps one env; the potential scores {potential.num_envs}")
        if not 0.0 < float(gamma) <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if not np.isfinite(float(scale)):
            raise ValueError(f"scale must be finite, got {scale}")
        self.potential = potential
        self.gamma = float(gamma)
        self.scale = float(scale)
        self._beams = env.unwrapped.beams
        self._phi = 0.0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.potential.reset_env(0)
        self._phi = float(self.potential.step(obs, self._beams)[0])
        info["phi"] = self._phi
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi_next = float(self.potential.step(obs, self._beams)[0])
        term = self.scale * shaping_term(self._phi, phi_next, bool(terminated), self.gamma)
        self._phi = phi_next
        info["phi"] = phi_next
        info["shaping"] = term
        return obs, reward + term, terminated, truncated, info
