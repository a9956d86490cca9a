"""Stable-Baselines3 adapter of the native vector environment
(``pip install 'flexarm[sb3]'``; docs/gym.md, "Stable-Baselines3").

SB3's algorithms take their own :class:`stable_baselines3.common.vec_env.VecEnv`
type, not a Gymnasium vector environment. :class:`SB3VecEnv` wraps
:class:`flexarm.gym.PressTrackVectorEnv` (N simulators per Rust call) in it with
SB3's conventions: a sub-environment whose episode ends is reset *in the same
step* (its observation is the new episode's first, the last one is in
``info["terminal_observation"]``), ``info["TimeLimit.truncated"]`` marks a
truncation, rewards are float32, ``seed(s)`` seeds sub-environment i with
``s + i`` at the next reset. Its numbers equal, to the bit, those of
``make_vec_env(env_id, n_envs=N, seed=s)`` over the single environment
(``DummyVecEnv``) with the same actions (tests/python/test_gym_sb3.py)::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from flexarm.gym.sb3 import make_sb3_vec_env

    venv = VecMonitor(make_sb3_vec_env("flexarm/PressTrack-v1", n_envs=4, seed=0))
    PPO("MlpPolicy", venv, seed=0).learn(100_000)

(``VecMonitor`` adds the episode returns that SB3's logger prints, as
``make_vec_env``'s ``Monitor`` does.)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn  # type: ignore[import-not-found, unused-ignore]
except ImportError:  # pragma: no cover - depends on the installation
    raise ImportError(
        "flexarm.gym.sb3 needs stable-baselines3: pip install 'flexarm[sb3]' (or pip install stable-baselines3)"
    ) from None

import gymnasium

from .vector import PressTrackVectorEnv

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a :class:`~flexarm.gym.PressTrackVectorEnv`
    (``venv``), resetting ended sub-environments in the same step through the
    native env's ``reset(options={"reset_mask": ...})``."""

    def __init__(self, venv: PressTrackVectorEnv) -> None:
        if not isinstance(getattr(venv, "unwrapped", venv), PressTrackVectorEnv):
            raise TypeError(f"SB3VecEnv wraps a flexarm.gym.PressTrackVectorEnv, got {type(venv).__name__}")
        self.venv = venv
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._started = False

    # -- the VecEnv API ------------------------------------------------------

    def reset(self) -> np.ndarray:
        """Resets every sub-environment (with the seeds of :meth:`seed`, once)
        and returns the first observations; ``reset_infos`` holds the targets."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, infos = self.venv.reset(seed=seeds)
        self._started = True
        self.reset_infos = self._split(infos, range(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        assert self._actions is not None
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        out = self._split(infos, range(self.num_envs))
        for i in range(self.num_envs):
            out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if dones.any():
            ended = [int(j) for j in np.flatnonzero(dones)]
            for j in ended:
                out[j]["terminal_observation"] = obs[j]
            # The same-step reset SB3 expects (the native env would reset
            # them at the next step instead).
            new_obs, reset_infos = self.venv.reset(options={"reset_mask": dones})
            obs = obs.copy()
            obs[dones] = new_obs[dones]
            for j, info in zip(ended, self._split(reset_infos, ended)):
                self.reset_infos[j] = info
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The native env's attribute, once per sub-environment index (the
        sub-environments share one task and its settings)."""
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError("the sub-environments of the native vector env share their settings: make a new one")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    # -- helpers -------------------------------------------------------------

    def _split(self, infos: dict[str, Any], rows: Iterable[int]) -> list[dict[str, Any]]:
        """Per-row dicts (Python scalars, as a single env's) of the batched
        infos of ``rows``."""
        out: list[dict[str, Any]] = []
        for i in rows:
            d: dict[str, Any] = {}
            for key, values in infos.items():
                if key.startswith("_") or not infos.get(f"_{key}", np.zeros(0))[i:i + 1].any():
                    continue
                v = values[i]
                d[key] = v.item() if isinstance(v, np.generic) else v
            out.append(d)
        return out


def make_sb3_vec_env(
    env_id: str = "flexarm/PressTrack-v1",
    n_envs: int = 4,
    seed: int | None = None,
    threads: int = 1,
    **kwargs: Any,
) -> SB3VecEnv:
    """``n_envs`` sub-environments of ``env_id`` (a flexarm environment: its
    native vector env, ``threads`` worker threads) as an SB3 ``VecEnv``,
    seeded as ``make_vec_env(env_id, n_envs, seed=seed)`` seeds its own
    (sub-environment i: ``seed + i``). ``kwargs`` go to the environment."""
    venv = gymnasium.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", threads=threads, **kwargs)
    env = SB3VecEnv(venv)  # type: ignore[arg-type]
    if seed is not None:
        env.seed(seed)
    return env
