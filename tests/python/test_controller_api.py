"""Bring your own controller from Python: `Simulator.step(tau)` with
`controller.kind = "external"`, `Simulator(sc, controller=f)`, `sensors()`,
`reset()`; bad input raises, the state untouched."""

import math
import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = (ROOT / "examples" / "choi1998.toml").read_text()
FREE = (ROOT / "examples" / "free-vibration.toml").read_text()

# The plant's signals: identical to the bit between a run and its replay. The
# law's own (theta_desired, lambda_desired, phase) are the external law's defaults.
PLANT = ["t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "strain_gauge_angle", "energy", "tau",
         "lambda", "in_contact", "normal_force", "radius_error"]


def scenario(text: str, **edits: str) -> flexarm.Scenario:
    for old, new in edits.items():
        assert text.count(old) >= 1, old
        text = text.replace(old, new, 1)
    return flexarm.Scenario.from_toml(text)


def paper(duration: float = 15.0, kind: str = "hamiltonian") -> flexarm.Scenario:
    return scenario(PAPER, **{'kind = "hamiltonian"': f'kind = "{kind}"',
                              "duration = 15.0": f"duration = {duration}"})


def free(duration: float = 1.0, kind: str = "none") -> flexarm.Scenario:
    return scenario(FREE, **{'kind = "none"': f'kind = "{kind}"', "duration = 5.0": f"duration = {duration}"})


def assert_same_plant(a: dict, b: dict) -> None:
    for key in PLANT:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.shape == y.shape, key
        if x.dtype == bool:
            assert np.array_equal(x, y), key
        else:
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), f"{key} differs"


def test_paper_case_replayed_through_step_tau_is_identical_to_the_bit():
    sim = flexarm.Simulator(paper())
    torques = []
    while not sim.finished:
        sim.step()
        torques.append(sim.tau.copy())
    log = sim.log()
    assert len(torques) == 15000
    ext = flexarm.Simulator(paper(kind="external"))
    for tau in torques:
        ext.step(tau)
    replay = ext.log()
    assert_same_plant(log, replay)
    assert ext.stats()["contact_events"] == sim.stats()["contact_events"] > 0
    assert set(replay["phase"]) == {"free"} and not replay["theta_desired"].any()
    assert {"approach", "contact"} <= set(log["phase"])


def test_step_returns_the_sensors_after_the_period():
    sim = flexarm.Simulator(free(kind="external"))
    before = sim.sensors()
    assert before.t == 0.0 and before.in_contact is False and before.normal_force == 0.0
    np.testing.assert_array_equal(before.theta, [0.0, 0.0])
    np.testing.assert_allclose(before.theta_dot, [0.5, -0.3], rtol=1e-12)  # a_dot = M^-1 (M a_dot)
    np.testing.assert_array_equal(before.q, [0.002, 0.0])
    s = sim.step([0.3, -0.01])
    assert isinstance(s, flexarm.Sensors)
    assert s.t == pytest.approx(1e-3, rel=1e-12) == sim.t
    np.testing.assert_array_equal(s.a, sim.a)
    np.testing.assert_allclose(s.a_dot, sim.a_dot, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(np.concatenate([s.theta, s.q]), sim.a)
    np.testing.assert_array_equal(np.concatenate([s.theta_dot, s.q_dot]), s.a_dot)
    model = flexarm.Model(sim.scenario)
    np.testing.assert_array_equal(s.tip, model.tip_position(sim.a))
    assert s.tip_deflection == pytest.approx(float(model.mode_shape(0, [0.5])[0] * s.q[0]
                                                    + model.mode_shape(1, [0.5])[0] * s.q[1]), rel=1e-12)
    np.testing.assert_array_equal(sim.tau, [0.3, -0.01])
    d = s.to_dict()
    assert set(d) == {"t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "strain_gauge_angle",
                      "link1_strain_gauge_angle", "in_contact", "normal_force"}
    again = sim.sensors()
    assert again.t == s.t and np.array_equal(again.a, s.a)


def test_sensors_in_contact_report_the_normal_force():
    sim = flexarm.Simulator(paper(duration=6.0))
    sim.run()
    s = sim.sensors()
    assert s.in_contact is True
    assert s.normal_force == pytest.approx(sim.log()["normal_force"][-1], rel=1e-6)
    assert math.hypot(*s.tip) == pytest.approx(0.5, abs=1e-9)


def test_held_torque_accelerates_joint_1_as_the_inertia_says():
    # At rest and undeformed, a small torque on joint 1 alone gives, over the first
    # period, theta1_ddot = (M^-1 tau)_1 to first order.
    sc = scenario(FREE, **{'kind = "none"': 'kind = "external"', "theta_dot = [0.5, -0.3]": "theta_dot = [0.0, 0.0]",
                           "q = [0.002, 0.0]": "q = [0.0, 0.0]"})
    sim = flexarm.Simulator(sc)
    model = flexarm.Model(sc)
    tau = np.array([0.2, 0.0, 0.0, 0.0])
    acc = np.linalg.solve(model.mass_matrix(sim.a), tau)
    s = sim.step(tau[:2])
    assert s.theta_dot[0] == pytest.approx(acc[0] * 1e-3, rel=1e-3)


@pytest.mark.parametrize("bad, exc", [
    (None, TypeError), ("ab", TypeError), (b"ab", TypeError), ([1.0], ValueError), ([1.0, 2.0, 3.0], ValueError),
    ([math.nan, 0.0], ValueError), ([0.0, math.inf], ValueError), (np.zeros((2, 2)), ValueError),
    ({"a": 1}, ValueError), (object(), ValueError),
])
def test_external_step_refuses_bad_tau_state_untouched(bad, exc):
    sim = flexarm.Simulator(free(kind="external"))
    sim.step([0.1, 0.0])
    t, a = sim.t, sim.a.copy()
    with pytest.raises(exc):
        sim.step(bad) if bad is not None else sim.step()
    assert sim.t == t and np.array_equal(sim.a, a)
    sim.step((0.1, 0.0))  # still usable
    assert sim.t > t


def test_tau_is_refused_by_a_law_that_computes_its_own():
    sim = flexarm.Simulator(paper(duration=1.0))
    with pytest.raises(TypeError, match="computes its own torques"):
        sim.step([0.0, 0.0])
    assert sim.t == 0.0
    sim.step()
    assert sim.t > 0.0


def test_external_run_without_torques_raises():
    sim = flexarm.Simulator(free(kind="external"))
    with pytest.raises(TypeError, match="step\\(tau\\)"):
        sim.run()
    assert sim.t == 0.0


def test_external_with_rate_zero_is_refused():
    with pytest.raises(flexarm.ScenarioError, match="controller.rate_hz"):
        scenario(FREE, **{'kind = "none"': 'kind = "external"\nrate_hz = 0.0'})


# --- controller=f ---------------------------------------------------------------

def pd(target=(0.8, 0.6), kp=(20.0, 0.5), kd=(8.0, 0.1)):
    def f(s):
        return (kp[0] * (target[0] - s.theta[0]) - kd[0] * s.theta_dot[0],
                kp[1] * (target[1] - s.theta[1]) - kd[1] * s.theta_dot[1])
    return f


def test_python_pd_reaches_the_pose():
    sim = flexarm.Simulator(free(duration=5.0), controller=pd())
    log = sim.run()
    np.testing.assert_allclose(log["theta"][-1], [0.8, 0.6], atol=1e-3)
    np.testing.assert_allclose(log["theta_dot"][-1], [0.0, 0.0], atol=1e-3)


def test_callback_equals_step_tau_with_the_same_law():
    f = pd()
    a = flexarm.Simulator(free(), controller=f).run()
    ext = flexarm.Simulator(free(kind="external"))
    s = ext.sensors()
    while not ext.finished:
        s = ext.step(f(s))
    assert_same_plant(a, ext.log())


def test_callback_is_called_once_per_period_with_the_period_start():
    times = []

    def f(s):
        times.append(s.t)
        return (0.0, 0.0)

    sim = flexarm.Simulator(free(duration=0.5), controller=f)
    sim.step()
    sim.step()
    assert times == [0.0, pytest.approx(1e-3, rel=1e-12)]
    sim.run()
    assert len(times) == 500
    np.testing.assert_allclose(np.diff(times), 1e-3, rtol=1e-9)
    assert sim.scenario.text == free(duration=0.5).text


def test_callback_exception_propagates_with_the_state_at_the_period_start():
    calls = {"n": 0, "fail_at": 300}
    law = pd()

    def f(s):
        calls["n"] += 1
        if calls["n"] == calls["fail_at"]:
            raise KeyError("sensor dropout")
        return law(s)

    sim = flexarm.Simulator(free(), controller=f)
    with pytest.raises(KeyError, match="sensor dropout"):
        sim.run()
    # 299 periods done; the 300th not started.
    assert sim.t == pytest.approx(0.299, rel=1e-12)
    rows = len(sim.log()["t"])
    # Carrying on (the next call succeeds) gives exactly the run without the failure.
    log = sim.run()
    ref = flexarm.Simulator(free(), controller=law).run()
    assert rows < len(ref["t"])
    assert_same_plant(ref, log)


@pytest.mark.parametrize("ret, exc", [
    ((1.0,), ValueError), ((math.nan, 0.0), ValueError), ("ab", ValueError), (None, ValueError),
    ((1.0, 2.0, 3.0), ValueError),
])
def test_callback_bad_return_raises_state_untouched(ret, exc):
    sim = flexarm.Simulator(free(), controller=lambda s: ret)
    with pytest.raises(exc):
        sim.step()
    assert sim.t == 0.0


def test_callback_accepts_lists_tuples_and_arrays():
    for ret in ([0.1, 0.0], (0.1, 0.0), np.array([0.1, 0.0]), np.array([1, 0]), [np.float32(0.1), 0]):
        sim = flexarm.Simulator(free(duration=0.01), controller=lambda s, r=ret: r)
        sim.run()
        np.testing.assert_array_equal(sim.tau, np.asarray(ret, dtype=float))


def test_callback_needs_a_sampled_rate_and_a_callable():
    with pytest.raises(flexarm.ScenarioError, match="rate_hz"):
        flexarm.Simulator(scenario(FREE, **{'kind = "none"': 'kind = "none"\nrate_hz = 0.0'}), controller=pd())
    with pytest.raises(TypeError, match="callable"):
        flexarm.Simulator(free(), controller=3.0)
    sim = flexarm.Simulator(free(), controller=pd())
    with pytest.raises(TypeError):
        sim.step([0.0, 0.0])


# --- reset ----------------------------------------------------------------------

def test_reset_runs_like_a_new_simulator():
    sc = paper(duration=6.0)
    fresh = flexarm.Simulator(sc).run()
    sim = flexarm.Simulator(sc)
    for _ in range(4000):
        sim.step()
    a_mid, v_mid = sim.a.copy(), sim.a_dot.copy()
    sim.reset()
    assert sim.t == 0.0 and len(sim.log()["t"]) == 0 and sim.stats()["steps"] == 0
    again = sim.run()
    assert_same_plant(fresh, again)
    assert again["phase"] == fresh["phase"]
    assert np.array_equal(again["theta_desired"], fresh["theta_desired"])

    # From a given state at a given time: like a simulator whose scenario starts
    # there (the law's phase restarts in the approach).
    sim.reset(a_mid, v_mid, t=2.0)
    assert sim.t == 2.0
    sim.step()
    assert sim.log()["t"][0] == 2.0 and sim.log()["phase"][0] == "approach"


@pytest.mark.parametrize("kwargs, match", [
    ({"a": [0.0, 0.0, 0.0]}, "length 4"),
    ({"a": [math.nan, 0.0, 0.0, 0.0]}, "finite"),
    ({"a_dot": [0.0] * 5}, "length 4"),
    ({"a": "abcd"}, "a must"),
    ({"t": 6.0}, "t must"),
    ({"t": -1.0}, "t must"),
    ({"t": math.nan}, "t must"),
    ({"a": [1.5, 2.6, 0.0, 0.0]}, "wrong side"),
])
def test_reset_refuses_bad_states_and_leaves_the_simulator(kwargs, match):
    sim = flexarm.Simulator(paper(duration=6.0))
    for _ in range(10):
        sim.step()
    before = (sim.t, sim.a.copy(), len(sim.log()["t"]))
    with pytest.raises((ValueError, TypeError), match=match):
        sim.reset(**kwargs)
    assert (sim.t, len(sim.log()["t"])) == (before[0], before[2]) and np.array_equal(sim.a, before[1])
    sim.step()
    assert sim.t > before[0]


def test_reset_with_a_python_controller_restarts_the_loop():
    sim = flexarm.Simulator(free(duration=0.5), controller=pd())
    first = sim.run()
    sim.reset()
    assert_same_plant(first, sim.run())


def test_a_simulators_scenario_pickles_and_reruns_identically():
    import pickle

    sc = paper(duration=4.0)
    sim = flexarm.Simulator(sc)
    for _ in range(100):
        sim.step()
    sc2 = pickle.loads(pickle.dumps(sim.scenario))
    assert sc2 == sc
    sim.run()
    assert_same_plant(sim.log(), flexarm.Simulator(sc2).run())
    sc3 = pickle.loads(pickle.dumps(sim.scenario))  # finished
    assert sc3 == sc
