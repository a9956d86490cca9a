"""flexarm.Simulator(sc, residual=True): the law controller.kind names plus the
torques of step(tau), period by period (docs/python.md; the core's checks are
tests/residual.rs)."""

import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]


def scenario(kind, duration=0.5):
    sc = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")
    # Start near the circle so that the run touches within the second.
    return sc.replace({"controller.kind": kind, "sim.duration": duration, "initial.theta": [0.0, 2.085]})


def test_zero_residual_is_the_law_and_a_residual_adds_to_its_torques():
    sc = scenario("hybrid", 1.5)
    base = flexarm.Simulator(sc).run()
    sim = flexarm.Simulator(sc, residual=True)
    while not sim.finished:
        sim.step((0.0, 0.0))
    log = sim.log()
    assert log["in_contact"].any()
    for key in ("theta", "q", "tau", "normal_force"):
        assert np.array_equal(base[key], log[key]), key
    # A residual on the zero-torque law is the external law with those torques.
    res = flexarm.Simulator(scenario("none", 0.2), residual=True)
    ext = flexarm.Simulator(scenario("external", 0.2))
    while not res.finished:
        tau = (0.3 * np.sin(20 * res.t), -0.05)
        a, b = res.step(tau), ext.step(tau)
        assert np.array_equal(a.a, b.a)
        assert np.array_equal(res.tau, tau)


def test_residual_errors():
    with pytest.raises(flexarm.ScenarioError, match="controller.kind"):
        flexarm.Simulator(scenario("external"), residual=True)
    with pytest.raises(flexarm.ScenarioError, match="controller.rate_hz"):
        flexarm.Simulator(scenario("hybrid").replace({"controller.rate_hz": 0.0}), residual=True)
    with pytest.raises(TypeError, match="controller=f"):
        flexarm.Simulator(scenario("hybrid"), lambda s: (0.0, 0.0), residual=True)
    sim = flexarm.Simulator(scenario("hybrid"), residual=True)
    with pytest.raises(TypeError, match="residual"):
        sim.step()
    with pytest.raises(ValueError):
        sim.step((np.nan, 0.0))
    assert sim.t == 0.0
