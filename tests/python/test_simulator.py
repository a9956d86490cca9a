"""flexarm.Simulator: free vibration of the paper's arm (no controller, no surface)."""

import math
import sys
import threading

import numpy as np
import pytest

import flexarm
from conftest import paper_toml

THETA_DOT0 = [0.5, -0.3]
Q0 = [0.002, 0.0]


def free_vibration(duration: float = 1.0, log_rate_hz: float = 500.0, rate_hz: float = 1000.0,
                   integrator: str = "rk45") -> flexarm.Scenario:
    return flexarm.Scenario.from_toml(paper_toml(extra=f"""
[surface]
shape = "none"

[controller]
kind = "none"
rate_hz = {rate_hz}

[initial]
theta = [0.0, 0.0]
theta_dot = {THETA_DOT0}
q = {Q0}

[sim]
duration = {duration}
integrator = "{integrator}"
rtol = 1.0e-10
atol = 1.0e-12
dt = 1.0e-3
log_rate_hz = {log_rate_hz}
"""))


@pytest.fixture(scope="module")
def run_log():  # the log of a full run, shared by the tests that only read it
    return flexarm.Simulator(free_vibration()).run()


def test_free_vibration_conserves_energy(run_log):
    e = run_log["energy"]
    assert e[0] > 0.0
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    assert drift < 1e-7, f"relative energy drift {drift:.2e}"


def test_log_shapes(run_log):
    n_rows = round(1.0 * 500.0) + 1
    n = 2
    expected = {
        "t": (n_rows,),
        "theta": (n_rows, 2),
        "theta_dot": (n_rows, 2),
        "q": (n_rows, n),
        "q_dot": (n_rows, n),
        "tip": (n_rows, 2),
        "tip_deflection": (n_rows,),
        "strain_gauge_angle": (n_rows,),
        "link1_strain_gauge_angle": (n_rows,),
        "energy": (n_rows,),
        "tau": (n_rows, 2),
        "tau_cmd": (n_rows, 2),
        "theta_desired": (n_rows, 2),
        "lambda": (n_rows, 2),
        "lambda_desired": (n_rows, 2),
        "normal_force": (n_rows,),
        "radius_error": (n_rows,),
        "gap": (n_rows,),
        "tangential_force": (n_rows,),
        "slip_speed": (n_rows,),
        "work_torque": (n_rows,),
        "dissipation_modal": (n_rows,),
        "dissipation_friction": (n_rows,),
        "dissipation_impact": (n_rows,),
        "contact_potential": (n_rows,),
        "dissipation_contact": (n_rows,),
        "residual": (n_rows,),
    }
    assert set(run_log) == set(expected) | {"phase", "in_contact", "stick", "force_desired"}
    # The set normal force of the law: none without one (NaN).
    assert run_log["force_desired"].shape == (n_rows,) and run_log["force_desired"].dtype == np.float64
    assert np.isnan(run_log["force_desired"]).all()
    for key, shape in expected.items():
        assert isinstance(run_log[key], np.ndarray), key
        assert run_log[key].shape == shape, key
        assert run_log[key].dtype == np.float64, key
        assert np.all(np.isfinite(run_log[key])), key
    assert isinstance(run_log["phase"], list) and len(run_log["phase"]) == n_rows
    assert all(isinstance(p, str) for p in run_log["phase"])
    assert run_log["in_contact"].shape == (n_rows,) and run_log["in_contact"].dtype == np.bool_
    assert run_log["stick"].shape == (n_rows,) and run_log["stick"].dtype == np.bool_
    np.testing.assert_allclose(run_log["t"], np.arange(n_rows) / 500.0, rtol=0, atol=1e-12)


def test_free_run_has_no_controller_or_contact_signals(run_log):
    # No controller: phase "free", references and multipliers zero; no surface: never
    # in contact, no force, no radius error (the MCAP topics /arm/control, /arm/contact).
    assert set(run_log["phase"]) == {"free"}
    for key in ("theta_desired", "lambda", "lambda_desired", "normal_force", "radius_error", "gap",
                "tangential_force", "slip_speed"):
        np.testing.assert_array_equal(run_log[key], 0.0, err_msg=key)
    assert not run_log["in_contact"].any() and not run_log["stick"].any()


def test_log_after_steps_holds_the_new_fields_row_for_row():
    sim = flexarm.Simulator(free_vibration(duration=0.1, log_rate_hz=100.0))
    # Without a law step() takes one integrator step (at most the file's dt = 1 ms).
    while sim.t < 0.03:
        sim.step()
    part = sim.log()
    rows = len(part["t"])
    assert rows == 4  # t = 0, 0.01, 0.02, 0.03
    assert len(part["phase"]) == rows and part["in_contact"].shape == (rows,)
    assert part["lambda"].shape == part["theta_desired"].shape == (rows, 2)
    whole = sim.run()
    for key in whole:
        if key == "phase":
            assert whole[key][:rows] == part[key]
        else:
            np.testing.assert_array_equal(whole[key][:rows], part[key], err_msg=key)


def test_log_consistent_with_model(run_log):
    model = flexarm.Model(free_vibration())
    np.testing.assert_allclose(run_log["theta"][0], [0.0, 0.0])
    np.testing.assert_allclose(run_log["q"][0], Q0)
    np.testing.assert_allclose(run_log["theta_dot"][0], THETA_DOT0, rtol=1e-12)
    np.testing.assert_array_equal(run_log["tau"], 0.0)
    for k in (0, 137, len(run_log["t"]) - 1):
        a = np.concatenate([run_log["theta"][k], run_log["q"][k]])
        a_dot = np.concatenate([run_log["theta_dot"][k], run_log["q_dot"][k]])
        p = model.mass_matrix(a) @ a_dot
        assert run_log["energy"][k] == pytest.approx(model.hamiltonian(a, p), rel=1e-10)
        np.testing.assert_allclose(run_log["tip"][k], model.tip_position(a), rtol=1e-13, atol=1e-15)
        tip_deflection = sum(model.mode_shape(j, 0.5) * a[2 + j] for j in range(2))
        assert run_log["tip_deflection"][k] == pytest.approx(tip_deflection, rel=1e-12, abs=1e-15)


def test_step_advances_one_control_period():
    # A law in the loop (here one holding zero torque) makes control periods.
    sim = flexarm.Simulator(free_vibration(rate_hz=1000.0), controller=lambda s: (0.0, 0.0))
    assert sim.t == 0.0 and not sim.finished and sim.duration == 1.0
    np.testing.assert_allclose(sim.a, [0.0, 0.0, *Q0])
    np.testing.assert_allclose(sim.a_dot, [*THETA_DOT0, 0.0, 0.0], atol=1e-12)  # via p = M a_dot
    assert sim.a.shape == sim.a_dot.shape == sim.p.shape == (4,)
    sim.step()
    assert sim.t == pytest.approx(1e-3, rel=1e-12)
    sim.step()
    assert sim.t == pytest.approx(2e-3, rel=1e-12)
    assert sim.a[0] == pytest.approx(0.5 * 2e-3, rel=0.05)  # theta1 moves at about 0.5 rad/s


def test_step_without_a_law_takes_one_integrator_step():
    # controller.kind = "none": no periods, whatever rate_hz says; step() takes one
    # integrator step, uncut (the file's dt = 1 ms would be the largest step of an
    # old file: sim.max_step overrides it), and the log stays on its grid.
    for rate_hz in (1000.0, 0.0):
        sim = flexarm.Simulator(free_vibration(rate_hz=rate_hz).replace({"sim.max_step": 1.0}))
        assert sim.period == math.inf
        times = []
        while not sim.finished:
            sim.step()
            times.append(sim.t)
        assert len(times) == sim.stats()["steps"] and times[-1] == 1.0
        # Fewer steps than with 1 ms periods (a zero-torque law in the loop).
        cut = flexarm.Simulator(free_vibration(rate_hz=1000.0).replace({"sim.max_step": 1.0}),
                                controller=lambda s: (0.0, 0.0))
        cut.run()
        assert len(times) < cut.stats()["steps"]
        log = sim.log()
        np.testing.assert_allclose(log["t"], np.arange(len(log["t"])) / 500.0, rtol=0, atol=1e-12)


def test_run_after_steps_returns_whole_log():
    sim = flexarm.Simulator(free_vibration(duration=0.1, log_rate_hz=100.0))
    # The row at t = 0 is written by the first step, with the first torques.
    assert len(sim.log()["t"]) == 0
    sim.step()
    assert len(sim.log()["t"]) == 1
    for _ in range(24):
        sim.step()
    log = sim.run()
    assert sim.finished and sim.t == pytest.approx(0.1)
    assert len(log["t"]) == 11
    sim.step()  # no-op once finished
    assert sim.t == pytest.approx(0.1)
    stats = sim.stats()
    assert stats["samples"] == 11 and stats["steps"] > 0 and stats["rhs_evals"] > stats["steps"]


def test_run_releases_the_gil():
    # Events, not timing: with the interpreter's switch interval set to 100 s, a
    # run() that held the GIL would keep this thread out until it returned (and
    # `in_run` would read False by then); a run() that releases it lets this thread
    # in while it is still running, however fast or loaded the machine.
    sim = flexarm.Simulator(free_vibration(duration=30.0, log_rate_hz=10.0))
    state = {"in_run": False}
    started = threading.Event()

    def worker() -> None:
        state["in_run"] = True
        started.set()
        sim.run()
        state["in_run"] = False

    old = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    try:
        thread = threading.Thread(target=worker)
        thread.start()
        assert started.wait(timeout=60.0)
        seen_inside = state["in_run"]
        thread.join(timeout=120.0)
    finally:
        sys.setswitchinterval(old)
    assert not thread.is_alive()
    assert seen_inside, "this thread ran only after run() returned: run() holds the GIL"


def test_unknown_integrator_raises_scenario_error():
    text = free_vibration().text.replace('integrator = "rk45"', 'integrator = "euler"')
    with pytest.raises(flexarm.ScenarioError, match="sim.integrator"):
        flexarm.Simulator(flexarm.Scenario.from_toml(text))
