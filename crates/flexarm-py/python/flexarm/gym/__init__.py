"""Gymnasium environments of flexarm (``pip install flexarm[gym]``).

``import flexarm.gym`` registers ``flexarm/PressTrack-v0``: press the tip of the
flexible arm on a circle with a set force while tracking a motion along it
(:class:`PressTrackEnv`), with a native vector environment as its
``vector_entry_point`` (:class:`PressTrackVectorEnv`: N simulators stepped in one
Rust call)::

    import gymnasium as gym
    import flexarm.gym

    env = gym.make("flexarm/PressTrack-v0")
    envs = gym.make_vec("flexarm/PressTrack-v0", num_envs=16, vectorization_mode="vector_entry_point")

docs/gym.md defines the environment (action, observation, reward, termination).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError:  # pragma: no cover - depends on the installation
    raise ImportError("flexarm.gym needs gymnasium: pip install 'flexarm[gym]' (or pip install gymnasium)") from None

from .press_track import (
    INFO_KEYS,
    OBSERVATION,
    OBSERVATION_CLIP,
    OBSERVATION_V1,
    PAPER_CASE,
    VERSION_DEFAULTS,
    PressTrackEnv,
    PressTrackTask,
    Targets,
)
from .vector import PressTrackVectorEnv

ENV_ID = "flexarm/PressTrack-v0"

#: Steps of an episode with the default settings (3 s at 100 Hz): registered as
#: ``max_episode_steps`` so that wrappers and libraries see the limit (the
#: environments truncate themselves there too).
MAX_EPISODE_STEPS = 300

#: The second version: limits and scales chosen for a default learner (issue 29;
#: docs/gym.md, "Versions"). v0 stays as it was.
ENV_ID_V1 = "flexarm/PressTrack-v1"

for _id, _version in ((ENV_ID, 0), (ENV_ID_V1, 1)):
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="flexarm.gym.press_track:PressTrackEnv",
            vector_entry_point="flexarm.gym.vector:PressTrackVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"version": _version},
        )

__all__ = [
    "ENV_ID",
    "ENV_ID_V1",
    "INFO_KEYS",
    "MAX_EPISODE_STEPS",
    "OBSERVATION",
    "OBSERVATION_CLIP",
    "OBSERVATION_V1",
    "PAPER_CASE",
    "PressTrackEnv",
    "PressTrackTask",
    "PressTrackVectorEnv",
    "Targets",
    "VERSION_DEFAULTS",
]
