"""The native vector environment of ``flexarm/PressTrack-v0``
(``gymnasium.make_vec("flexarm/PressTrack-v0", N, vectorization_mode="vector_entry_point")``):
N simulators stepped in one Rust call with the GIL released.

It behaves as ``gymnasium.vector.SyncVectorEnv`` over N ``PressTrackEnv`` does,
to the bit (tests/python/test_gym.py): next-step autoreset (a sub-environment
whose episode ended in the last step is reset in this step instead of stepped,
with reward 0 and both flags False, the reset's info), ``reset(seed=s)`` seeds
sub-environment i with ``s + i`` (a list gives each its own), and the infos are
batched as ``SyncVectorEnv`` batches them (a key's array and its ``_key`` mask).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .press_track import INFO_KEYS, OBSERVATION, PressTrackTask, Targets, _BOOL_INFO, as_actions, reset_info
from .render import draw_frame

_RESET_KEYS = ("force_desired", "speed_desired", "surface_radius", "initial_gap")


class PressTrackVectorEnv(VectorEnv[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[Any]]):
    """``num_envs`` copies of ``flexarm/PressTrack-v0`` in one Rust batch.

    Takes the kwargs of :class:`flexarm.gym.PressTrackEnv` (shared by all the
    sub-environments), ``threads`` (default 1): worker threads over which
    one step's simulators are split (the results do not depend on it), and
    ``max_episode_steps`` (``make_vec`` passes the registered one), which must
    equal the episode's own length in steps."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        threads: int = 1,
        render_mode: str | None = None,
        render_size: int = 256,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f'render_mode must be None or "rgb_array", got {render_mode!r}')
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.task = PressTrackTask(**kwargs)
        # make_vec passes the registered limit; the episode truncates itself there.
        self.task.check_time_limit(max_episode_steps)
        self.metadata = dict(self.metadata, render_fps=self.task.control_hz)
        self.single_observation_space = self.task.observation_space()
        self.single_action_space = self.task.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._batch = self.task.batch(self.num_envs, threads=int(threads))
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._targets: list[Targets | None] = [None] * self.num_envs
        self._obs = np.zeros((self.num_envs, len(OBSERVATION)), np.float32)
        self._autoreset = np.zeros(self.num_envs, np.bool_)
        self._reset_done = False

    def _reset_slot(self, i: int, seed: int | None, sensor_seed: int | None = None) -> Targets:
        rng = self._rngs[i]
        if seed is not None or rng is None:
            rng, _ = seeding.np_random(seed)
            self._rngs[i] = rng
        targets = self.task.draw(rng)
        self._targets[i] = targets
        self._obs[i] = self._batch.reset(i, self.task.episode_scenario(targets, sensor_seed))
        return targets

    def _sensor_seeds(self, options: Mapping[str, Any] | None) -> list[int | None]:
        """``options["sensor_seed"]`` per sub-environment: None (the scenario's
        ``sensors.seed``), an int N (sub-environment i gets N + i) or a list of
        num_envs ints or Nones."""
        value = None if options is None else options.get("sensor_seed")
        if value is None:
            return [None] * self.num_envs
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            return [self.task.check_sensor_seed(int(value) + i) for i in range(self.num_envs)]
        seeds = list(value)
        if len(seeds) != self.num_envs:
            raise ValueError(f"options['sensor_seed'] as a list must have num_envs = {self.num_envs} entries, got {len(seeds)}")
        return [None if s is None else self.task.check_sensor_seed(s) for s in seeds]

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: Mapping[str, Any] | None = None,
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Resets every sub-environment (or those of ``options["reset_mask"]``, a
        bool array of shape (num_envs,)); ``seed``: None, an int (sub-environment i
        gets seed + i) or a list of num_envs ints or Nones. ``options["sensor_seed"]``
        (a scenario with ``[sensors]``): the noise of the episodes reset, the same
        forms as ``seed`` (None: the scenario's ``sensors.seed``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"a list of seeds must have num_envs = {self.num_envs} entries, got {len(seeds)}")
        sensor_seeds = self._sensor_seeds(options)
        mask = np.ones(self.num_envs, np.bool_)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) with a True, got {mask!r}"
                )
            if not self._reset_done:
                raise ValueError("reset() with a reset_mask needs a full reset() first")
        self._reset_done = True
        infos: dict[str, Any] = {}
        reset = np.flatnonzero(mask)
        for i in reset:
            self._reset_slot(int(i), seeds[i], sensor_seeds[i])
        self._autoreset[mask] = False
        self._reset_infos(infos, reset)
        return self._obs.copy(), infos

    def _reset_infos(self, infos: dict[str, Any], rows: npt.NDArray[np.intp]) -> None:
        """Adds the reset infos of ``rows`` to ``infos`` as SyncVectorEnv would."""
        if len(rows) == 0:
            return
        for key in _RESET_KEYS:
            values = infos.setdefault(key, np.zeros(self.num_envs, np.float64))
            present = infos.setdefault(f"_{key}", np.zeros(self.num_envs, np.bool_))
            for i in rows:
                targets = self._targets[int(i)]
                assert targets is not None
                values[i] = reset_info(targets)[key]
                present[i] = True

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        """One step of every sub-environment: ``actions`` of shape (num_envs, 2).
        Sub-environments whose episode ended at the last step are reset instead
        (next-step autoreset)."""
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        acts = as_actions(actions, self.num_envs)
        stepped = ~self._autoreset
        infos: dict[str, Any] = {}
        if stepped.any():
            obs, rewards, terminated, truncated, info, errors = self._batch.step(acts, stepped)
            if stepped.all():
                self._obs = obs
            else:
                self._obs[stepped] = obs[stepped]
            # One array per key (rows of one transposed copy), and one mask each.
            columns = np.ascontiguousarray(info.T)
            masks = np.repeat(stepped[None, :], len(INFO_KEYS), axis=0)
            for j, key in enumerate(INFO_KEYS):
                infos[key] = columns[j] != 0.0 if key in _BOOL_INFO else columns[j]
                infos[f"_{key}"] = masks[j]
            failed = [i for i, e in enumerate(errors) if e is not None]
            if failed:
                messages = np.full(self.num_envs, None, dtype=object)
                present = np.zeros(self.num_envs, np.bool_)
                for i in failed:
                    messages[i] = errors[i]
                    present[i] = True
                infos["error"] = messages
                infos["_error"] = present
        else:
            rewards = np.zeros(self.num_envs, np.float64)
            terminated = np.zeros(self.num_envs, np.bool_)
            truncated = np.zeros(self.num_envs, np.bool_)
        rows = np.flatnonzero(self._autoreset)
        for row in rows:
            self._reset_slot(int(row), None)
        self._reset_infos(infos, rows)
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def render(self) -> tuple[npt.NDArray[np.uint8], ...] | None:
        """One frame per sub-environment (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(draw_frame(self._batch.render_state(i), self.task, self.render_size) for i in range(self.num_envs))
