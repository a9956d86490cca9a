"""Link 1's strain gauge (issue 17, the two-stage rig) from Python and the CLI:
`arm.link1.gauge_position`, the logged and sensed `link1_strain_gauge_angle`
(its statics against the closed form: tests/flexible_link1.rs), the MCAP log in
both encodings and the CSV export carrying it, the state-space signals of link
1's gauge and the hub-rate filter against the rig's filters recomputed here, and
the refusals naming the key."""

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]
TWO = ROOT / "examples" / "two-flexible-links.toml"


def two_links(duration: float = 0.2, gauge: float = 0.05) -> flexarm.Scenario:
    return flexarm.Scenario.load(TWO).replace({"sim.duration": duration, "arm.link1.gauge_position": gauge})


def test_the_gauge_is_logged_sensed_and_linear_in_link1_modes() -> None:
    sc = two_links()
    assert sc.to_dict()["arm"]["link1"]["gauge_position"] == 0.05
    sim = flexarm.Simulator(sc)
    s0 = sim.sensors()
    assert s0.to_dict()["link1_strain_gauge_angle"] == s0.link1_strain_gauge_angle
    log = sim.run()
    g1 = np.asarray(log["link1_strain_gauge_angle"])
    q = np.asarray(log["q"])
    assert g1.shape == (len(log["t"]),)
    # Link 1 swings and rings: the gauge moves, and it is a fixed combination of
    # link 1's two modal coordinates only (q[:, :2]), row by row.
    assert np.ptp(g1) > 1e-4
    coef, *_ = np.linalg.lstsq(q[:, :2], g1, rcond=None)
    assert np.max(np.abs(q[:, :2] @ coef - g1)) < 1e-12 * np.max(np.abs(g1))
    # The first row is the initial state: the same reading as the first sensors.
    assert g1[0] == s0.link1_strain_gauge_angle
    # Moving the gauge towards the tip lowers the reading of a first-mode bend
    # (the calibration lever (l1 - x_g) and the curvature both fall).
    far = flexarm.Simulator(two_links(gauge=0.4)).sensors().link1_strain_gauge_angle
    assert 0 < far < s0.link1_strain_gauge_angle


def test_a_rigid_link1_reads_zero(make_scenario) -> None:
    log = flexarm.Simulator(make_scenario(extra='[sim]\nduration = 0.05\n[surface]\nshape = "none"\n')).run()
    assert np.all(np.asarray(log["link1_strain_gauge_angle"]) == 0.0)


def test_bad_gauge_positions_and_signals_name_the_key(make_scenario) -> None:
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.link1\.gauge_position.*\[0, arm\.link1\.length = 0\.5\)"):
        two_links(gauge=0.5)
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.link1\.gauge_position"):
        two_links(gauge=-0.01)
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.link1\.gauge_position.*give arm\.link1\.modes"):
        flexarm.Scenario.from_toml(
            """
[arm.link1]
mass = 1.0
length = 0.5
inertia = 0.1
gauge_position = 0.1
[arm.link2]
length = 0.5
density = 2800.0
area = 1.43e-4
area_moment = 4.77e-11
youngs_modulus = 70.0e9
tip_mass = 0.02
modes = 2
[surface]
shape = "none"
"""
        )
    ss = '[controller]\nkind = "state-space"\nrate_hz = 100.0\n[controller.state_space]\n'
    ss += 'a = []\nb = []\nc = [[]]\nd = [[1.0]]\ninputs = ["gauge1_filtered"]\njoints = [2]\n[surface]\nshape = "none"\n'
    with pytest.raises(flexarm.ScenarioError, match=r"controller\.state_space\.inputs.*needs a flexible link 1"):
        make_scenario(extra=ss)


def with_state_space(rate: float) -> str:
    """The two-flexible-link example up to its [controller] table, then a
    state-space law at `rate` Hz, its [controller.state_space] table opened."""
    base = TWO.read_text().split("[controller]")[0]
    return base + f'[controller]\nkind = "state-space"\nrate_hz = {rate}\n[controller.state_space]'


def _zoh(wc: float, zeta: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The filter (y, y'): y'' = wc^2 (u - y) - 2 zeta wc y', ZOH over h."""
    from scipy.linalg import expm

    aug = np.zeros((3, 3))
    aug[0, 1] = 1.0
    aug[1] = [-wc * wc, -2 * zeta * wc, wc * wc]
    e = expm(aug * h)
    return e[:2, :2], e[:2, 2]


def test_state_space_link1_gauge_and_hub_rate_filters_equal_the_rigs_recomputed() -> None:
    pytest.importorskip("scipy")
    rate = 500.0
    inputs = ["gauge1", "gauge1_filtered", "gauge1_rate_filtered", "theta1_dot_filtered", "theta2_dot_filtered", "theta1_dot"]
    d = np.array([[0.5, -2.0, 0.3, -0.02, 0.0, -0.01], [0.0, 0.4, 0.0, 0.0, -1e-3, 0.0]])
    rows = ", ".join("[" + ", ".join(repr(float(v)) for v in r) + "]" for r in d)
    toml = with_state_space(rate) + f"""
a = []
b = []
c = [[], []]
d = [{rows}]
inputs = {inputs!r}
joints = [1, 2]
rate_filter_hz = 25.0
[initial]
theta_dot = [1.0, -1.0]
q = [0.002, 0.0, 0.002, 0.0]
[sim]
duration = 0.2
dt = 1.0e-3
"""
    toml = toml.replace("'", '"')
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(toml))
    h = 1.0 / rate
    pd, gd = _zoh(2 * np.pi * 2.0, 0.9, h)  # the deflection filter (rig: 2 Hz, 0.9)
    pr, gr = _zoh(2 * np.pi * 25.0, 0.9, h)  # the rate filter, at the key's 25 Hz
    f_g1 = f_t1 = f_t2 = None
    moved = 0.0
    for _ in range(60):
        s = sim.sensors()
        g1, th = s.link1_strain_gauge_angle, s.theta
        if f_g1 is None:
            f_g1, f_t1, f_t2 = np.array([g1, 0.0]), np.array([th[0], 0.0]), np.array([th[1], 0.0])
        u = np.array([g1, f_g1[0], f_g1[1], f_t1[1], f_t2[1], s.theta_dot[0]])
        expect = d @ u
        sim.step()
        assert sim.tau[0] == pytest.approx(expect[0], rel=1e-11, abs=1e-14)
        assert sim.tau[1] == pytest.approx(expect[1], rel=1e-11, abs=1e-14)
        f_g1 = pd @ f_g1 + gd * g1
        f_t1 = pr @ f_t1 + gr * th[0]
        f_t2 = pr @ f_t2 + gr * th[1]
        moved = max(moved, abs(f_t1[1]))
    # The hub-rate filter tracks the hub's rate after its settling (25 Hz: a few ms).
    assert moved > 0.1
    assert f_t1[1] == pytest.approx(sim.sensors().theta_dot[0], abs=0.1)


@pytest.mark.parametrize("encoding", ["protobuf", "json"])
def test_the_cli_log_and_export_carry_link1_gauge(tmp_path: Path, encoding: str) -> None:
    from conftest import flexarm_bin

    sc = tmp_path / "two.toml"
    sc.write_text(two_links(duration=0.1).to_toml())
    out = tmp_path / "two.mcap"
    bin_ = str(flexarm_bin())
    done = subprocess.run([bin_, "run", str(sc), "-o", str(out), "--encoding", encoding], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    expect = flexarm.Simulator(two_links(duration=0.1)).run()
    back = flexarm.read_log(str(out))
    assert np.array_equal(np.asarray(back["link1_strain_gauge_angle"]), np.asarray(expect["link1_strain_gauge_angle"]))
    csv_path = tmp_path / "two.csv"
    done = subprocess.run([bin_, "export", str(out), "--csv", str(csv_path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    col = np.array([float(r["link1_strain_gauge_angle"]) for r in rows])
    assert np.array_equal(col, np.asarray(expect["link1_strain_gauge_angle"]))


def test_the_sampled_map_carries_the_laws_state_and_filters() -> None:
    """A state-space law that feeds nothing back (D = 0, C = 0) leaves the plant
    open-loop: the loop's one-period map then has, beside the plant's multipliers,
    A's eigenvalues and those of the two filters' ZOH maps, exp(lambda h) with
    lambda = wc (-zeta +- i sqrt(1 - zeta^2)) (each filter twice: two gauges, two
    joints), and the listed state names."""
    rate = 200.0
    a = np.array([[0.5, 0.1], [0.0, -0.3]])
    toml = with_state_space(rate) + """
a = [[0.5, 0.1], [0.0, -0.3]]
b = [[1.0], [0.0]]
c = [[0.0, 0.0]]
d = [[0.0]]
inputs = ["gauge1_filtered"]
joints = [1]
[sim]
duration = 0.1
dt = 1.0e-3
"""
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(toml))
    sim.step()  # the filters start at the first sample
    lin = sim.linearize()
    assert lin["kind"] == "sampled"
    assert lin["states"][-10:] == ["x[0]", "x[1]", "gauge_filtered (rad)", "gauge_rate_filtered (rad/s)",
                                   "gauge1_filtered (rad)", "gauge1_rate_filtered (rad/s)",
                                   "theta1 through the rate filter (rad)", "theta1_dot_filtered (rad/s)",
                                   "theta2 through the rate filter (rad)", "theta2_dot_filtered (rad/s)"]
    mult = np.asarray(lin["multipliers"])
    h = 1.0 / rate
    expect = list(np.linalg.eigvals(a))
    for wc in (2 * np.pi * 2.0, 2 * np.pi * 40.0):
        lam = wc * (-0.9 + 1j * np.sqrt(1 - 0.81))
        expect += [np.exp(lam * h), np.exp(np.conj(lam) * h)] * 2
    for z in expect:
        assert np.min(np.abs(mult - z)) < 1e-6, (z, mult)
