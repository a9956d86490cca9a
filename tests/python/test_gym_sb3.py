"""flexarm.gym.sb3: the Stable-Baselines3 adapter of the native vector
environment (docs/gym.md, "Stable-Baselines3"). Skipped without
stable-baselines3 (an optional extra, `flexarm[sb3]`: it pulls torch, too large
for the test requirements).

Checked: SB3's own VecEnv conventions against make_vec_env (DummyVecEnv over
the single environment, Monitor-wrapped) with the same seeds and actions:
observations, float32 rewards, dones, terminal observations and
TimeLimit.truncated equal to the bit across terminations, truncations and the
same-step resets; SB3's env checker on the single v1 env; a PPO update runs.
"""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip(
    "stable_baselines3", reason="stable-baselines3 is not installed (pip install 'flexarm[sb3]'): the SB3 adapter is not tested"
)

import flexarm.gym  # noqa: E402,F401
from flexarm.gym.sb3 import SB3VecEnv, make_sb3_vec_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

KEYS = ("reward_force", "reward_tracking", "normal_force", "tracking_error", "t", "in_contact", "lost_surface")


@pytest.mark.parametrize("env_id", ["flexarm/PressTrack-v0", "flexarm/PressTrack-v1"])
def test_the_adapter_equals_make_vec_env_to_the_bit_across_resets(env_id):
    n, kwargs = 4, {"episode_seconds": 0.3}
    ours = make_sb3_vec_env(env_id, n_envs=n, seed=7, max_episode_steps=30, **kwargs)
    theirs = make_vec_env(lambda: gym.make(env_id, max_episode_steps=30, **kwargs), n_envs=n, seed=7)
    assert ours.num_envs == theirs.num_envs == n
    assert ours.observation_space == theirs.observation_space and ours.action_space == theirs.action_space
    a, b = ours.reset(), theirs.reset()
    assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    assert [d["force_desired"] for d in ours.reset_infos] == [d["force_desired"] for d in theirs.reset_infos]
    rng = np.random.default_rng(3)
    ends = truncations = 0
    for _ in range(80):
        # Large random actions: some episodes end early (lost surface), the
        # others at the 30-step limit.
        act = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        oa, ra, da, ia = ours.step(act)
        ob, rb, db, ib = theirs.step(act)
        assert oa.tobytes() == ob.tobytes()
        assert ra.dtype == rb.dtype == np.float32 and ra.tobytes() == rb.tobytes()
        assert np.array_equal(da, db)
        for x, y in zip(ia, ib):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
            assert all(x[k] == y[k] for k in KEYS)
            assert ("terminal_observation" in x) == ("terminal_observation" in y)
            if "terminal_observation" in x:
                assert x["terminal_observation"].tobytes() == y["terminal_observation"].tobytes()
                ends += 1
                truncations += x["TimeLimit.truncated"]
    assert ends > n and 0 < truncations < ends, (ends, truncations)


def test_sb3_env_checker_and_a_ppo_update():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.vec_env import VecMonitor

    check_env(gym.make("flexarm/PressTrack-v1").unwrapped, warn=True)
    venv = VecMonitor(make_sb3_vec_env("flexarm/PressTrack-v1", n_envs=2, seed=0))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)
    assert model.num_timesteps == 128
    with pytest.raises(TypeError, match="PressTrackVectorEnv"):
        SB3VecEnv(gym.vector.SyncVectorEnv([lambda: gym.make("flexarm/PressTrack-v1")]))
