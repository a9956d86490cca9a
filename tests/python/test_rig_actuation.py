"""Prescribed motion, the rig's actuation and its discrete controllers
(docs/scenario.md "Prescribed motion, state-space controllers and actuators",
docs/validation.md sections 4-6):

- the servo follows a smooth angle history with the error of the second-order
  loop it is on a rigid joint (closed form of J s^2 / (J s^2 + kd s + kp));
- bad angle files are refused naming the file, line and column;
- [actuator] clips the torques at Kt * I_max;
- the state-space law's torques equal a hand-computed discrete update, its
  filtered gauge signal the rig's filter recomputed here;
- (with the measurements) one replayed step correlates with the measured
  deflection.
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

flexarm = pytest.importorskip("flexarm")

ROOT = Path(__file__).resolve().parents[2]

# Joint 1 held by a huge link-1 inertia; link 2 light and stiff (first mode with
# the hub held near 44 Hz), so that joint 2 is a rigid rotor of inertia J2 at 1 Hz.
ARM = """
name = "rig-actuation-test"
[arm]
gravity = 0.0
[arm.link1]
mass = 1.0
length = 0.3
inertia = 1e6
[arm.link2]
length = 0.3
density = 2700
area = 1e-4
area_moment = 1e-9
youngs_modulus = 7e10
tip_mass = 0.1
hub_inertia = 0.01
modes = 2
[surface]
shape = "none"
"""
# Rigid link 2 about joint 2: hub + rho A l^3 / 3 + m_tip l^2.
J2 = 0.01 + 2700 * 1e-4 * 0.3**3 / 3 + 0.1 * 0.3**2


def write_history(path: Path, t: np.ndarray, th1: np.ndarray, th2: np.ndarray) -> None:
    with open(path, "w") as f:
        f.write("t,theta1,theta2\n")
        for a, b, c in zip(t, th1, th2):
            f.write(f"{float(a)!r},{float(b)!r},{float(c)!r}\n")


def servo_toml(ref: Path, kp: float, kd: float, duration: float, extra: str = "", theta_dot2: float = 0.0) -> str:
    return ARM + extra + f"""
[controller]
kind = "servo"
rate_hz = 2000.0
[controller.servo]
reference = "{ref}"
stiffness = [0.0, {kp!r}]
damping = [0.0, {kd!r}]
[initial]
theta_dot = [0.0, {theta_dot2!r}]
[sim]
duration = {duration!r}
log_rate_hz = 500.0
"""


def test_servo_follows_a_sine_with_the_second_order_loops_error(tmp_path: Path) -> None:
    amp, f = 0.1, 1.0
    w = 2 * np.pi * f
    t = np.arange(0, 3.0 + 1e-9, 0.002)
    ref = tmp_path / "sine.csv"
    write_history(ref, t, 0 * t, amp * np.sin(w * t))
    ws = 2 * np.pi * 20.0
    kp, kd = J2 * ws**2, 2 * J2 * ws
    log = flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, kp, kd, 3.0, theta_dot2=amp * w))).run()
    ts = np.asarray(log["t"])
    e = np.asarray(log["theta"])[:, 1] - amp * np.sin(w * ts)
    # Steady state (the start's transient decays with kd / 2 J = 126 /s):
    # |e| = J w^2 A / |kp - J w^2 + i kd w|.
    expect = J2 * w * w * amp / abs(kp - J2 * w * w + 1j * kd * w)
    late = ts > 1.0
    assert np.abs(e[late]).max() == pytest.approx(expect, rel=0.05)
    # And small against the motion: 0.25 % of the amplitude.
    assert np.abs(e[late]).max() < 3e-3 * amp
    # The log's theta_desired is the reference (cubic Hermite of the rows).
    np.testing.assert_allclose(np.asarray(log["theta_desired"])[:, 1], amp * np.sin(w * ts), atol=1e-8)


def test_bad_angle_files_name_file_line_and_column(tmp_path: Path) -> None:
    ref = tmp_path / "bad.csv"
    ref.write_text("t,theta1,theta2\n0,0,0\n0.5,zero,0\n1,0,0\n")
    with pytest.raises(flexarm.ScenarioError, match=r"bad\.csv:3:5: column `theta1`: must be a finite number"):
        flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, 1.0, 0.1, 1.0)))
    ref.write_text("t,theta1,theta2\n0.25,0,0\n0.5,0,0\n")
    with pytest.raises(flexarm.ScenarioError, match=r"bad\.csv:2:1: the history starts at t = 0.25 s"):
        flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, 1.0, 0.1, 1.0)))
    # A history that ends before the run is held at its last row (zero rate).
    ref.write_text("t,theta1,theta2\n0,0,0\n0.5,0,0.01\n")
    log = flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, 1.0, 0.1, 1.0))).run()
    ts = np.asarray(log["t"])
    np.testing.assert_array_equal(np.asarray(log["theta_desired"])[ts >= 0.5, 1], 0.01)
    with pytest.raises(flexarm.ScenarioError, match=r"controller\.servo\.stiffness"):
        flexarm.Scenario.from_toml(servo_toml(ref, -1.0, 0.1, 0.5))


def test_the_actuator_clips_torque_at_kt_times_the_current_limit(tmp_path: Path) -> None:
    t = np.arange(0, 0.5 + 1e-9, 0.002)
    ref = tmp_path / "step.csv"
    write_history(ref, t, 0 * t, 0.2 * np.ones_like(t))  # a step: far beyond the limit at first
    act = "[actuator]\ntorque_constant = [1.0, 2.0]\ncurrent_limit = [1.0, 0.5]\n"
    free = flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, 50.0, 1.0, 0.5))).run()
    assert np.abs(np.asarray(free["tau"])[:, 1]).max() > 5.0  # kp * 0.2 = 10 N m at the start
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(servo_toml(ref, 50.0, 1.0, 0.5, act)))
    clipped = unclipped = 0
    for _ in range(1000):
        s = sim.sensors()
        law = 50.0 * (0.2 - s.theta[1]) - 1.0 * s.theta_dot[1]
        sim.step()
        # Kt * I_max = 2 * 0.5 = 1 N m: the law's torque clipped there, unchanged below.
        assert sim.tau[1] == float(np.clip(law, -1.0, 1.0))
        clipped += abs(law) > 1.0
        unclipped += abs(law) < 1.0
    assert clipped > 10 and unclipped > 10


def test_state_space_equals_a_hand_computed_discrete_update(tmp_path: Path) -> None:
    from scipy.linalg import expm

    t = np.arange(0, 0.3 + 1e-9, 0.01)
    ref = tmp_path / "ref.csv"
    write_history(ref, t, 0 * t, 0.05 * np.ones_like(t))
    a = np.array([[0.9, 0.05], [-0.1, 0.8]])
    b = np.array([[0.1, -0.2, 0.0], [0.05, 0.3, 1.0]])
    c = np.array([[1.5, -0.5]])
    d = np.array([[-2.0, 3.0, 0.5]])
    x0 = np.array([0.01, -0.02])
    kt = 2.0
    rate = 100.0

    def m(x: np.ndarray) -> str:
        return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in r) + "]" for r in x) + "]"

    toml = ARM.replace("area_moment = 1e-9", "area_moment = 1e-10") + f"""
[actuator]
torque_constant = [1.0, {kt}]
current_limit = [1.0, 100.0]
[controller]
kind = "state-space"
rate_hz = {rate}
[controller.state_space]
a = {m(a)}
b = {m(b)}
c = {m(c)}
d = {m(d)}
inputs = ["theta2", "ref_theta2", "gauge_filtered"]
joints = [2]
reference = "{ref}"
initial_state = [{float(x0[0])!r}, {float(x0[1])!r}]
[initial]
q = [1e-4, 0.0]
[sim]
duration = 0.3
"""
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(toml))
    # The deflection filter (y, y'): y'' = wc^2 (u - y) - 2 zeta wc y', ZOH over 1/rate.
    wc, z, h = 2 * np.pi * 2.0, 0.9, 1.0 / rate
    aug = np.zeros((3, 3))
    aug[0, 1] = 1.0
    aug[1] = [-wc * wc, -2 * z * wc, wc * wc]
    e = expm(aug * h)
    x = x0.copy()
    filt = None
    for _ in range(20):
        s = sim.sensors()
        g = s.strain_gauge_angle
        if filt is None:
            filt = np.array([g, 0.0])
        u = np.array([s.theta[1], 0.05, filt[0]])
        expect = kt * float((c @ x + d @ u)[0])
        sim.step()
        assert sim.tau[1] == pytest.approx(expect, rel=1e-12, abs=1e-15)
        assert sim.tau[0] == 0.0
        x = a @ x + b @ u
        filt = e[:2, :2] @ filt + e[:2, 2] * g
    # The filter moved: the gauge signal is not constant here.
    assert abs(filt[0] - g) > 0


def test_state_space_refuses_wrong_sizes_and_unknown_signals() -> None:
    base = ARM + '[controller]\nkind = "state-space"\nrate_hz = 100.0\n[controller.state_space]\n'
    with pytest.raises(flexarm.ScenarioError, match=r"controller\.state_space\.b.*must be n x m = 1 x 1"):
        flexarm.Scenario.from_toml(base + 'a = [[0.5]]\nb = [[1.0, 2.0]]\nc = [[1.0]]\nd = [[0.0]]\ninputs = ["theta2"]\njoints = [2]\n')
    with pytest.raises(flexarm.ScenarioError, match=r"unknown signal \"hub\""):
        flexarm.Scenario.from_toml(base + 'a = []\nb = []\nc = [[]]\nd = [[1.0]]\ninputs = ["hub"]\njoints = [2]\n')
    with pytest.raises(flexarm.ScenarioError, match=r"ref_\* inputs need an angle file"):
        flexarm.Scenario.from_toml(base + 'a = []\nb = []\nc = [[]]\nd = [[1.0]]\ninputs = ["ref_theta2"]\njoints = [2]\n')
    with pytest.raises(flexarm.ScenarioError, match=r"actuator\.current_limit"):
        flexarm.Scenario.from_toml(ARM + "[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [1.0, 0.0]\n")


def test_a_replayed_measured_step_correlates_with_the_measured_deflection() -> None:
    path = ROOT / "scripts" / "validation" / "stage1_replay.py"
    sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location("stage1_replay", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    f = mod.q.data_dir() / "ctu2026_stage2locked" / "lqg" / "lqg_step_10deg_run01.mat"
    if not f.is_file():
        pytest.skip(f"Quanser 2DSFL measurements not found at {f.parent.parent} (set FLEXARM_VALIDATION_DIR)")
    pytest.importorskip("scipy")
    import tempfile

    seg = mod.load_segment(f)
    with tempfile.TemporaryDirectory() as td:
        sim = mod.servo_run(mod.base_toml(mod.q.params(), mod.J_FITTED), seg, Path(td), "t")
    r = mod.replay_metrics(seg, sim)
    # The servo imposes the hub angle to under 1 % of the step, and the model's
    # filtered deflection has the measured sign and timing (docs/validation.md, 5).
    assert r["servo_err_over_step"] < 0.01
    assert r["corr"] > 0.5
    assert abs(r["peak_t_sim"] - r["peak_t_meas"]) < 0.05
