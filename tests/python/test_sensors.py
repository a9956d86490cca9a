"""The loop between the arm and its law from Python (docs/python.md): what the law
reads (`sensors()`) against the truth (`true_sensors()`), the encoder's whole
counts, the noise seed, the log's commanded torque and measured columns, and the
sensor keys in a sweep like any other dotted key."""

import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")
RIG = flexarm.Scenario.load(ROOT / "examples" / "rig-loop.toml")


def rig_without_delay(duration: float = 0.3) -> flexarm.Scenario:
    return RIG.replace({"sim.duration": duration, "actuator.delay_periods": 0})


def test_measured_angles_are_whole_counts_and_the_truth_is_separate():
    sim = flexarm.Simulator(rig_without_delay())
    res = 3.068e-5
    for _ in range(50):
        m, t = sim.sensors(), sim.true_sensors()
        counts = m.theta / res
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6, rtol=0)
        assert np.all(np.abs(m.theta - t.theta) <= 0.5 * res * (1 + 1e-9))
        sim.step()
    assert sim.measures


def test_sensors_is_one_sample_per_period():
    sim = flexarm.Simulator(rig_without_delay())
    sim.step()
    a, b = sim.sensors(), sim.sensors()
    assert a.strain_gauge_angle == b.strain_gauge_angle


def test_the_seed_gives_the_same_run_and_another_seed_another():
    def gauges(seed):
        sim = flexarm.Simulator(rig_without_delay())
        sim.set_sensor_seed(seed)
        out = []
        for _ in range(20):
            out.append(sim.sensors().strain_gauge_angle)
            sim.step()
        return out

    assert gauges(5) == gauges(5)
    assert gauges(5) != gauges(6)


def test_the_log_has_the_commanded_torque_and_what_the_law_read():
    log = flexarm.Simulator(rig_without_delay()).run()
    for key in ["tau_cmd", "theta_measured", "theta_dot_measured", "strain_gauge_angle_measured", "normal_force_measured"]:
        assert key in log, key
    assert np.all(np.abs(log["tau"]) <= np.array([12.0, 1.17]) * (1 + 1e-15))
    ideal = flexarm.Simulator(PAPER.replace({"sim.duration": 0.1})).run()
    assert "theta_measured" not in ideal
    np.testing.assert_array_equal(ideal["tau_cmd"], ideal["tau"])


def test_a_seed_without_sensors_is_an_error():
    sim = flexarm.Simulator(PAPER.replace({"sim.duration": 0.1}))
    with pytest.raises(ValueError, match="no \\[sensors\\]"):
        sim.set_sensor_seed(1)


def test_sweeps_take_the_sensor_keys():
    base = PAPER.replace({"sim.duration": 0.5})
    res = flexarm.sweep(base, flexarm.grid({"sensors.force.noise_std": [0.0, 0.05], "actuator": [{"torque_constant": [1.0, 1.0], "current_limit": [20.0, 5.0], "delay_periods": 0}]}), metrics=["tau1_peak_nm"])
    assert [r["ok"] for r in res] == [True, True]
    bad = flexarm.sweep(base, flexarm.grid({"sensors.force.noise_std": [-1.0]}), metrics=["tau1_peak_nm"])
    assert not bad[0]["ok"] and "sensors.force.noise_std" in bad[0]["error"]
