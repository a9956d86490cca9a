"""examples/python_controllers.py (the guide of docs/python.md): the PD law run as
a callback and as a step(tau) loop give the same run to the bit, the tip ends on
the circle pressing on it, and at rest the joint-2 torque balances the moment of
the logged contact force about joint 2."""

import importlib.util

import numpy as np
import pytest

import flexarm
from test_mcap_log import ROOT


def load_example():
    spec = importlib.util.spec_from_file_location("python_controllers", ROOT / "examples" / "python_controllers.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pd_guide_presses_on_the_circle_in_static_balance():
    ex = load_example()
    sc = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml").replace({"sim.duration": 5.0})
    a, b = ex.run_callback(sc), ex.run_steps(sc)
    for key in ("t", "theta", "theta_dot", "q", "q_dot", "tau", "normal_force", "energy"):
        assert np.array_equal(a[key], b[key]), key
    s = ex.summary(a)
    assert 0.2 < s["first_touch_s"] < 0.4
    assert abs(s["radius_error_final_m"]) < 1e-9
    # Settled: the last second's force is constant, and positive.
    last = a["t"] > 4.0
    f = a["normal_force"][last]
    assert f.min() > 0.3 and np.ptp(f) < 1e-6 * f.mean()
    tau2, moment = ex.static_balance(a)
    assert abs(tau2 - moment) < 1e-6 * abs(tau2)
    # The PD's own static torque: kp2 (theta2* - theta2), theta2_dot ~ 0.
    assert tau2 == pytest.approx(ex.KP[1] * (ex.TARGET[1] - a["theta"][-1, 1]), rel=1e-6)

