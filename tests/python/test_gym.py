"""flexarm.gym: the Gymnasium environment flexarm/PressTrack-v0 and its native
vector environment (docs/gym.md).

Checked: Gymnasium's own env checker; same seed and actions give the same
trajectory to the bit; the native vector environment and SyncVectorEnv give the
same observations, rewards, flags and infos for the same seeds and actions,
across autoresets (terminations and truncations); the residual action is the
base law's torque plus the scaled action (against Simulator(residual=True)
stepped by hand); the termination rules; the drawing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import flexarm  # noqa: E402
import flexarm.gym as fgym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

ENV = "flexarm/PressTrack-v0"


def rollout(env, seed, actions):
    """Observations, rewards, flags and info floats of a rollout, until done."""
    obs, _ = env.reset(seed=seed)
    out = [obs.tobytes()]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.tobytes(), r, term, trunc, tuple(sorted((k, str(v)) for k, v in info.items()))))
        if term or trunc:
            break
    return out


def test_registered_and_env_checker_passes():
    assert ENV in gym.registry
    spec = gym.spec(ENV)
    assert spec.vector_entry_point is not None
    env = gym.make(ENV, episode_seconds=0.5, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_spaces_and_observation_table():
    env = gym.make(ENV)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert env.observation_space.shape == (len(fgym.OBSERVATION),)
    assert np.all(env.observation_space.low == -1) and np.all(env.observation_space.high == 1)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    names = [name for name, *_ in fgym.OBSERVATION]
    raw = {name: float(v) * scale for (name, _, scale, _), v in zip(fgym.OBSERVATION, obs)}
    # The targets are in the observation, scaled by the table's scales.
    assert raw["force_desired"] == pytest.approx(info["force_desired"], rel=1e-6)
    assert raw["speed_desired"] == pytest.approx(info["speed_desired"], rel=1e-6)
    assert raw["surface_radius"] == pytest.approx(info["surface_radius"], rel=1e-6)
    # At rest, off the surface by the drawn gap, on the reference.
    assert raw["gap"] == pytest.approx(info["initial_gap"], rel=1e-5)
    assert raw["tracking_error"] == 0.0 and raw["in_contact"] == 0.0
    assert raw["force_error"] == pytest.approx(-info["force_desired"], rel=1e-6)
    assert names.index("time_fraction") == 17


def test_targets_come_from_the_ranges():
    env = gym.make(ENV, force_range=(1.0, 1.5), speed_range=(0.2, 0.2), radius_range=(0.5, 0.55))
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert 1.0 <= info["force_desired"] <= 1.5
        assert info["speed_desired"] == 0.2
        assert 0.5 <= info["surface_radius"] <= 0.55
        assert 0.002 <= info["initial_gap"] <= 0.02


def test_same_seed_and_actions_give_the_same_trajectory_to_the_bit():
    actions = np.random.default_rng(7).uniform(-1, 1, (40, 2)).astype(np.float32)
    a = rollout(gym.make(ENV, episode_seconds=0.4), 11, actions)
    b = rollout(gym.make(ENV, episode_seconds=0.4), 11, actions)
    assert a == b
    c = rollout(gym.make(ENV, episode_seconds=0.4), 12, actions)
    assert a[0] != c[0]
    # Resetting the same env with the seed again replays it too.
    env = gym.make(ENV, episode_seconds=0.4)
    assert rollout(env, 11, actions) == rollout(env, 11, actions) == a


def test_residual_action_is_the_base_law_plus_the_scaled_action():
    env = gym.make(ENV, episode_seconds=0.2, residual_scale=(1.5, 0.25)).unwrapped
    obs, _ = env.reset(seed=2)
    sc = env.task.episode_scenario(env.targets)
    sim = flexarm.Simulator(sc, residual=True)
    actions = np.random.default_rng(1).uniform(-1.2, 1.2, (20, 2))
    for a in actions:
        obs, _, term, trunc, info = env.step(a)
        tau = np.clip(a, -1, 1) * (1.5, 0.25)
        # As many periods as the env ran (fewer when the step ended the episode).
        while sim.t < info["t"]:
            s = sim.step(tau)
        # The same simulator, stepped through the Python API: the same state.
        state = env._batch.render_state(0)
        assert np.array_equal(state["a"], s.a)
        assert info["normal_force"] == s.normal_force
        assert info["t"] == s.t
        if term or trunc:
            break
    assert s.t >= 0.1


def test_torque_mode_is_the_external_law():
    env = gym.make(ENV, action_mode="torque", torque_scale=(4.0, 1.0), episode_seconds=0.1).unwrapped
    env.reset(seed=4)
    sim = flexarm.Simulator(env.task.episode_scenario(env.targets))
    for a in [(0.5, -0.5), (1.0, 0.2), (-0.3, 0.0)]:
        env.step(np.array(a))
        for _ in range(10):
            s = sim.step((4.0 * a[0], 1.0 * a[1]))
        assert np.array_equal(env._batch.render_state(0)["a"], s.a)


def test_reward_parts_sum_to_the_reward_and_truncation_at_the_time_limit():
    env = gym.make(ENV, episode_seconds=0.25, control_hz=50.0)
    env.reset(seed=0)
    steps = 0
    while True:
        _, r, term, trunc, info = env.step(np.array([0.2, -0.1]))
        steps += 1
        parts = [info[k] for k in ("reward_force", "reward_tracking", "reward_effort", "reward_vibration")]
        assert all(p <= 0 for p in parts)
        assert math.isclose(r, sum(parts) + info["termination_penalty"], rel_tol=1e-12, abs_tol=1e-15)
        # The effort part is the weight times |action|^2 / 2.
        assert info["reward_effort"] == pytest.approx(-0.1 * (0.2**2 + 0.1**2) / 2, rel=1e-12)
        if term or trunc:
            break
    # round(0.25 s * 50 Hz) = 12 steps of 20 periods: 0.24 s.
    assert trunc and not term and steps == 12
    assert info["t"] == pytest.approx(steps * 0.02)
    with pytest.raises(ValueError, match="episode has ended"):
        env.step(np.zeros(2))


def test_losing_the_surface_terminates_with_the_penalty():
    # Torque mode pulling the elbow open after the touch: the tip leaves the circle.
    env = gym.make(ENV, action_mode="torque", episode_seconds=2.0, gap_limit=0.01, loss_time=0.05)
    env.reset(seed=0)
    pushed = False
    for i in range(200):
        a = np.array([0.0, -0.3]) if not pushed else np.array([0.0, 0.8])
        _, r, term, trunc, info = env.step(a)
        pushed = pushed or info["in_contact"]
        if term or trunc:
            break
    assert term and info["lost_surface"], info
    steps_left = 200 - (i + 1)
    assert info["termination_penalty"] == pytest.approx(-(1.0 + 1.0 + 0.1 + 0.1) * steps_left)
    assert "error" not in info


def test_a_failed_simulation_terminates_with_its_message():
    # Torques far beyond the arm's: the beam bends past its length.
    env = gym.make(ENV, action_mode="torque", torque_scale=(5000.0, 5000.0), episode_seconds=1.0, termination_penalty=5.0)
    env.reset(seed=0)
    for _ in range(100):
        _, r, term, trunc, info = env.step(np.array([1.0, -1.0]))
        if term or trunc:
            break
    assert term, info
    assert "simulation stopped" in info["error"]
    assert info["termination_penalty"] == -5.0
    assert np.isfinite(r)


def test_bad_kwargs_raise_value_errors():
    with pytest.raises(ValueError, match="control_hz"):
        gym.make(ENV, control_hz=300.0)
    with pytest.raises(ValueError, match="action_mode"):
        gym.make(ENV, action_mode="torques")
    with pytest.raises(ValueError, match="force_range"):
        gym.make(ENV, force_range=(2.0, 1.0))
    with pytest.raises(ValueError, match="reach"):
        gym.make(ENV, radius_range=(0.9, 1.2))
    with pytest.raises(flexarm.ScenarioError):
        gym.make(ENV, base_controller="nonsense")


def _assert_same_step(a, b, where):
    for x, y, name in zip(a[:4], b[:4], ("obs", "reward", "terminated", "truncated")):
        assert x.dtype == y.dtype, (where, name)
        assert np.array_equal(x, y), (where, name, x, y)
    assert set(a[4]) == set(b[4]), (where, set(a[4]) ^ set(b[4]))
    for k in a[4]:
        assert a[4][k].dtype == b[4][k].dtype, (where, k)
        assert np.array_equal(a[4][k], b[4][k]), (where, k, a[4][k], b[4][k])


@pytest.mark.parametrize("threads", [1, 2])
def test_native_vector_env_equals_sync_vector_env_across_autoresets(threads):
    n = 4
    kwargs = dict(episode_seconds=0.3, residual_scale=(3.0, 1.0))
    native = gym.make_vec(ENV, num_envs=n, vectorization_mode="vector_entry_point", threads=threads, **kwargs)
    sync = gym.make_vec(ENV, num_envs=n, vectorization_mode="sync", **kwargs)
    assert isinstance(native.unwrapped, fgym.PressTrackVectorEnv)
    assert native.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert native.single_observation_space == sync.single_observation_space
    assert native.action_space == sync.action_space
    oa, ia = native.reset(seed=5)
    ob, ib = sync.reset(seed=5)
    assert np.array_equal(oa, ob)
    assert set(ia) == set(ib) and all(np.array_equal(ia[k], ib[k]) for k in ia)
    rng = np.random.default_rng(0)
    terminations = truncations = autoresets = 0
    done = np.zeros(n, bool)
    for step in range(75):
        act = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        a, b = native.step(act), sync.step(act)
        _assert_same_step(a, b, step)
        autoresets += int(done.sum())
        done = a[2] | a[3]
        terminations += int(a[2].sum())
        truncations += int(a[3].sum())
    # The run covered both ends of an episode and the resets after them.
    assert terminations > 0 and truncations > 0 and autoresets > 0
    # Sub-environment i was seeded with 5 + i: a single env with that seed starts alike.
    single = gym.make(ENV, **kwargs)
    for i in range(n):
        assert np.array_equal(single.reset(seed=5 + i)[0], oa[i])


def test_vector_reset_seeds_lists_and_masks():
    n = 3
    env = gym.make_vec(ENV, num_envs=n, vectorization_mode="vector_entry_point", episode_seconds=0.2)
    obs, _ = env.reset(seed=[10, 11, 12])
    again, _ = env.reset(seed=10)
    assert np.array_equal(obs, again)
    env.step(np.zeros((n, 2)))
    mask = np.array([False, True, False])
    partial, info = env.reset(seed=[None, 11, None], options={"reset_mask": mask})
    assert np.array_equal(partial[1], obs[1])
    assert list(info["_force_desired"]) == [False, True, False]
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(n, bool)})


def test_render_draws_the_arm_and_it_moves():
    env = gym.make(ENV, render_mode="rgb_array", render_size=128)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (128, 128, 3) and first.dtype == np.uint8
    # The drawing has the surface's grey and the links' blues on white.
    colours = {tuple(c) for c in first.reshape(-1, 3)}
    from flexarm.gym import render as r

    assert {r.BACKGROUND, r.SURFACE, r.LINK1, r.LINK2} <= colours
    for _ in range(60):
        env.step(np.zeros(2))
    later = env.render()
    link = np.all(first == r.LINK1, axis=-1)
    moved = np.all(later == r.LINK1, axis=-1)
    # The tracking moved link 1: its pixels are not where they were.
    assert link.sum() > 20 and (link != moved).sum() > 20
    vec = gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array", render_size=64)
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and frames[0].shape == (64, 64, 3)
    plain = gym.make(ENV)
    plain.reset(seed=0)
    assert plain.render() is None


def test_the_time_limit_is_registered_and_agrees_with_the_episode():
    # The registered limit is the default episode's length: 3 s at 100 Hz.
    assert gym.spec(ENV).max_episode_steps == fgym.MAX_EPISODE_STEPS == 300
    env = gym.make(ENV)
    assert env.spec.max_episode_steps == 300
    assert env.unwrapped.task.episode_steps == 300
    # A TimeLimit shorter than the episode truncates it (Gymnasium's semantics),
    # at its step, with the env's own numbers up to there.
    short = gym.make(ENV, max_episode_steps=3)
    short.reset(seed=0)
    flags = [short.step(np.zeros(2, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]
    # The native vector env applies no TimeLimit: make_vec passes it the
    # registered limit, and a limit shorter than its episodes is refused.
    envs = gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point")
    assert envs.spec.max_episode_steps == 300
    with pytest.raises(ValueError, match="max_episode_steps=500"):
        gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=5.0)
    longer = gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=5.0, max_episode_steps=500)
    assert longer.unwrapped.task.episode_steps == 500


V1 = "flexarm/PressTrack-v1"


def test_v1_is_registered_with_its_spaces_and_passes_the_env_checker():
    spec = gym.spec(V1)
    assert spec.max_episode_steps == 300 and spec.vector_entry_point is not None and spec.kwargs == {"version": 1}
    env = gym.make(V1, episode_seconds=0.5, max_episode_steps=50, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    assert env.observation_space == gym.spaces.Box(-5.0, 5.0, (len(fgym.OBSERVATION_V1),), np.float32)
    task = env.unwrapped.task
    assert task.action_scale == (2.0, 2.0) and task.alive_reward == 1.0 and task.termination_penalty == 0.0
    assert sum(task.weights) == pytest.approx(1.0)
    # v0 keeps its numbers' settings.
    v0 = gym.make(ENV).unwrapped.task
    assert v0.action_scale == (2.0, 0.5) and v0.alive_reward == 0.0 and v0.termination_penalty is None
    assert v0.observation_clip == 1.0 and set(v0.observation_offsets) == {0.0}


def test_v1_observation_is_centred_and_scaled_and_its_targets_span_minus_one_to_one():
    env = gym.make(V1)
    obs, info = env.reset(seed=5)
    entry = {name: float(v) for (name, *_), v in zip(fgym.OBSERVATION_V1, obs)}
    assert entry["force_desired"] == pytest.approx((info["force_desired"] - 1.25) / 0.75, rel=1e-6)
    assert entry["speed_desired"] == pytest.approx((info["speed_desired"] - 0.2) / 0.1, rel=1e-6)
    assert entry["surface_radius"] == pytest.approx((info["surface_radius"] - 0.525) / 0.075, rel=1e-6)
    assert entry["time_fraction"] == -1.0 and entry["in_contact"] == -1.0  # t = 0, not touching yet
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
    entry = {name: float(v) for (name, *_), v in zip(fgym.OBSERVATION_V1, obs)}
    # 1 mm of tracking error reads 0.1 (v0: 0.01), still far from the bound.
    assert entry["tracking_error"] == pytest.approx(info["tracking_error"] / 0.01, rel=1e-5)
    assert entry["force_error"] == pytest.approx((info["normal_force"] - env.unwrapped.targets.force_desired) / 0.5, rel=1e-5)
    assert entry["time_fraction"] == pytest.approx(2 * 100 / 300 - 1, abs=1e-6)


def test_v1_reward_is_one_less_the_costs_and_its_return_orders_episodes_as_v0s():
    """v1's step reward is alive_reward + the (negative) parts, in [0, 1], no
    termination penalty. With v0's weights and alive_reward equal to their sum
    the return is v0's (which charges the worst rest at a termination) plus the
    constant sum * 300 steps, to rounding, across a termination: the two rank
    policies alike, and ending early never pays in either."""
    w = dict(force_weight=1.0, tracking_weight=1.0, effort_weight=0.1, vibration_weight=0.1)
    actions = np.random.default_rng(4).uniform(-1, 1, (300, 2)).astype(np.float32)
    for seed in (0, 3):
        a = gym.make(ENV, action_mode="torque", **w)
        b = gym.make(V1, action_mode="torque", alive_reward=2.2, **w)
        ra = rb = 0.0
        a.reset(seed=seed)
        b.reset(seed=seed)
        for act in actions:
            _, x, ta, tra, ia = a.step(act)
            _, y, tb, trb, ib = b.step(act)
            ra, rb = ra + x, rb + y
            assert (ta, tra) == (tb, trb) and y >= 0 and ib["termination_penalty"] == 0
            assert y == pytest.approx(2.2 + sum(ib[k] for k in ("reward_force", "reward_tracking", "reward_effort", "reward_vibration")), abs=1e-12)
            if ta or tra:
                break
        assert ta, "the torque-mode random actions lose the surface"
        assert rb == pytest.approx(ra + 2.2 * 300, rel=1e-9)
    # The defaults: every step's reward in [0, 1].
    env = gym.make(V1)
    env.reset(seed=1)
    rewards = [env.step(np.zeros(2, np.float32))[1] for _ in range(300)]
    assert 0.0 <= min(rewards) and max(rewards) <= 1.0


def test_the_drawing_fills_most_of_the_frame():
    env = gym.make(V1, render_mode="rgb_array", render_size=128)
    env.reset(seed=0)
    frame = env.render()
    rows, cols = np.nonzero(np.any(frame != 255, axis=-1))
    # The circle (radius 0.456 m) and the arm on it span about 70 % of the frame.
    assert (cols.max() - cols.min()) / 128 > 0.6 and (rows.max() - rows.min()) / 128 > 0.6


def test_v1_ends_an_episode_whose_tip_never_touches_by_the_deadline():
    env = gym.make(V1, residual_scale=(10.0, 5.0), touch_deadline=0.05)
    env.reset(seed=0)
    for step in range(1, 20):
        _, reward, term, trunc, info = env.step(np.array([-1.0, -1.0], np.float32))
        if term or trunc:
            break
    assert term and info["lost_surface"] and not info["in_contact"]
    assert step == 6 and info["t"] == pytest.approx(0.051)
    assert info["termination_penalty"] == 0.0 and reward >= 0.0
    # v0 has no deadline: the same actions play on.
    v0 = gym.make(ENV, residual_scale=(10.0, 5.0))
    v0.reset(seed=0)
    assert not any(v0.step(np.array([-1.0, -1.0], np.float32))[2] for _ in range(6))


# The paper case with a noisy loop: encoder counts, a noisy gauge and force sensor.
SENSORS = """
[sensors]
seed = 1
[sensors.joint_angle]
resolution = 1.534e-5
[sensors.strain_gauge]
noise_std = 1.0e-4
[sensors.force]
noise_std = 0.05
"""


def _noisy(**kwargs):
    sc = flexarm.Scenario.from_toml(fgym.PAPER_CASE + SENSORS)
    return gym.make(ENV, scenario=sc, episode_seconds=0.3, **kwargs)


def _episode(env, seed, sensor_seed, steps=20):
    """Observations, rewards and infos of `steps` zero-action steps (or until done)."""
    obs, _ = env.reset(seed=seed, options=None if sensor_seed is None else {"sensor_seed": sensor_seed})
    out = [(obs, None, None)]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


def test_sensor_seed_option_same_seed_same_episode_another_seed_another():
    env = _noisy()
    a, b, c = (_episode(env, 3, s) for s in (7, 7, 8))
    assert len(a) == len(b)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
        assert oa.tobytes() == ob.tobytes() and ra == rb and ia == ib
    # Another seed, another noise: the observations differ from the first on.
    assert a[0][0].tobytes() != c[0][0].tobytes()
    assert sum(x[0].tobytes() != y[0].tobytes() for x, y in zip(a, c)) == min(len(a), len(c))
    # Without the option: the scenario's sensors.seed (1), every episode alike.
    d, e = _episode(env, 3, None), _episode(env, 3, 1)
    assert all(x[0].tobytes() == y[0].tobytes() for x, y in zip(d, e))


def test_with_sensors_the_env_observes_the_measurement_and_rewards_the_truth():
    # Torque mode, zero action: no law reads the sensors, so the arm's motion (and
    # with it the reward, the termination and the info, which judge the truth) is
    # the same whatever the noise, while the observed (measured) signals are not.
    env = _noisy(action_mode="torque")
    a, b = _episode(env, 4, 11), _episode(env, 4, 12)
    assert len(a) == len(b) > 5
    names = [name for name, *_ in fgym.OBSERVATION]
    scale = {name: sc for name, _, sc, _ in fgym.OBSERVATION}
    f = names.index("force_error")
    for (oa, ra, ia), (ob, rb, ib) in list(zip(a, b))[1:]:
        assert ra == rb and ia == ib
        assert oa[f] != ob[f]
        # The observed force error is the measured force's; the info's force the truth's.
        measured = float(oa[f]) * scale["force_error"] + env.unwrapped.targets.force_desired
        assert ia["normal_force"] == 0.0 and measured != pytest.approx(0.0, abs=1e-6)
    # The true force is 0 before the touch; the measured one scatters by its 0.05 N.
    forces = [float(o[f]) * scale["force_error"] + env.unwrapped.targets.force_desired for o, _, _ in b]
    assert 0.01 < np.std(forces) < 0.2


def test_sensor_seed_option_errors():
    plain = gym.make(ENV, episode_seconds=0.2)
    with pytest.raises(ValueError, match=r"\[sensors\]"):
        plain.reset(seed=0, options={"sensor_seed": 3})
    env = _noisy()
    with pytest.raises(TypeError, match="sensor_seed"):
        env.reset(options={"sensor_seed": 1.5})
    with pytest.raises(ValueError, match="sensor_seed"):
        env.reset(options={"sensor_seed": -1})


def test_vector_env_sensor_seeds_per_sub_env_and_with_a_reset_mask():
    n = 3
    sc = flexarm.Scenario.from_toml(fgym.PAPER_CASE + SENSORS)
    env = gym.make_vec(ENV, num_envs=n, vectorization_mode="vector_entry_point", scenario=sc, episode_seconds=0.3)
    zero = np.zeros((n, 2), np.float32)

    def run(seed, options, steps=5):
        out = [env.reset(seed=seed, options=options)[0]]
        out += [env.step(zero)[0] for _ in range(steps)]
        return np.array(out)

    # Same targets (seed 3 each), sensor seeds 7, 8, 7: sub-envs 0 and 2 alike, 1 not.
    r = run([3, 3, 3], {"sensor_seed": [7, 8, 7]})
    assert np.array_equal(r[:, 0], r[:, 2]) and not np.array_equal(r[:, 0], r[:, 1])
    # An int N gives sub-env i the seed N + i, as a single env with those seeds.
    r = run(5, {"sensor_seed": 20})
    single = _noisy()
    for i in range(n):
        obs, _ = single.reset(seed=5 + i, options={"sensor_seed": 20 + i})
        assert np.array_equal(obs, r[0, i])
        for k in range(1, 6):
            obs, *_ = single.step(np.zeros(2, np.float32))
            assert np.array_equal(obs, r[k, i]), (i, k)
    # A masked reset re-seeds only the sub-envs it resets.
    env.reset(seed=[3, 3, 3], options={"sensor_seed": [7, 7, 7]})
    env.step(zero)
    obs, _ = env.reset(seed=[None, 3, None], options={"sensor_seed": [None, 8, None], "reset_mask": np.array([False, True, False])})
    fresh = run([3, 3, 3], {"sensor_seed": [8, 8, 8]}, steps=0)
    assert np.array_equal(obs[1], fresh[0, 1])
    with pytest.raises(ValueError, match="num_envs"):
        env.reset(options={"sensor_seed": [1, 2]})
