"""Stable-Baselines3's ``VecEnv`` over the native vector env, so that SB3's rollouts step in Rust.

>>> from stable_baselines3 import PPO                                  # doctest: +SKIP
>>> from mapless.sb3 import NavSb3VecEnv                               # doctest: +SKIP
>>> env = NavSb3VecEnv(8, map="t_map_1_v2", world="gazebo")          # doctest: +SKIP
>>> PPO("MlpPolicy", env, gamma=0.96, n_steps=256, batch_size=256).learn(100_000)  # doctest: +SKIP

Everything :class:`mapless.NavVectorEnv` offers is here (map pools, the rewards ER, ER+Oracle, ER+CostToGo and
ER+MNR computed in Rust, Algorithm 2's fine-tuning), with SB3's conventions instead of
Gymnasium's:

- autoreset is same-step, as SB3 and the Rust trainer do: when an episode ends, the returned
  observation is the next episode's first, ``infos[i]["terminal_observation"]`` the ended one's
  last, and ``infos[i]["TimeLimit.truncated"]`` says it hit the step limit without terminating;
- ``dones`` is ``terminated or truncated``;
- ``seed(s)`` then ``reset()`` seeds env ``i`` with ``s + i``;
- the arrays returned are copies (SB3 keeps the last observation across steps).

``infos[i]`` also holds ``"outcome"`` (one of :data:`mapless.OUTCOMES`), ``"goal_distance"``,
``"map"`` (the map's name) and, when the reward is shaped, ``"phi"``.

It needs stable-baselines3 (``pip install "./python[sb3]"``); importing this module without it
raises an ``ImportError`` that says so. ``python/examples/sb3_ppo.py --native`` uses it.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv as _Sb3VecEnv
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("mapless.sb3 needs stable-baselines3: pip install stable-baselines3") from e

from . import OUTCOMES, NavVectorEnv

__all__ = ["NavSb3VecEnv"]


class NavSb3VecEnv(_Sb3VecEnv):
    """``num_envs`` navsim envs stepped in Rust, as an SB3 ``VecEnv``.

    Args:
        num_envs: how many envs.
        map, world, beams, max_steps, threads, reward, mn_checkpoint, pre_dataset, support_seed,
            fine_tune, update_every, gamma, cost_to_go_checkpoint: as for :class:`mapless.NavVectorEnv`.
    """

    def __init__(self, num_envs: int, map: str | list[str] = "t_map_1", **kwargs: Any):
        # The Gymnasium vector env validates every argument; its native env, in same-step mode,
        # is what this class steps.
        self._env = NavVectorEnv(num_envs, map, _same_step=True, **kwargs)
        self._native = self._env._native
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self._env.single_observation_space, self._env.single_action_space)

    @property
    def map_names(self) -> tuple[str, ...]:
        return self._env.map_names

    @property
    def potential_updates(self) -> int:
        """How often ER+MNR's network has been fine-tuned."""
        return self._env.potential_updates

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]
        if seed is not None and any(s != seed + i for i, s in enumerate(self._seeds)):
            raise ValueError(f"NavSb3VecEnv seeds env i with seed + i; got per-env seeds {self._seeds}")
        obs, _ = self._env.reset(seed=seed)
        self._reset_seeds()
        self.reset_infos = [{"map": self.map_names[m]} for m in self._native.map_index]
        return obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.ascontiguousarray(np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1))

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() before step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, outcomes, distance, map_index, phi, final_obs = self._native.step(actions)
        dones = terminated | truncated
        shaped = self._env.reward != "ER"
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            info: dict[str, Any] = {"outcome": OUTCOMES[outcomes[i]], "goal_distance": float(distance[i]), "map": self.map_names[map_index[i]]}
            if shaped:
                info["phi"] = float(phi[i])
            if dones[i]:
                info["terminal_observation"] = final_obs[i].copy()
                info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos.append(info)
        return obs.copy(), rewards.astype(np.float32), dones.copy(), infos

    def close(self) -> None:
        pass

    def _indices(self, indices: None | int | Sequence[int]) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """The vector env's attribute, once per index (the envs share their settings)."""
        return [getattr(self._env, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"NavSb3VecEnv's envs live in Rust; {attr_name!r} cannot be set on them")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        raise AttributeError(f"NavSb3VecEnv's envs live in Rust and have no Python method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]
