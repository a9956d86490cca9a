"""The two-stage Quanser 2DSFL comparison's pieces (scripts/validation/twostage.py,
docs/validation.md sections 8-11), in seconds: the scenario built from
params_2dsfl.json against the independent FE model's frequencies of section 7,
the script's own assembly of the rig's sampled LQR loop against flexarm's
Simulator.linearize(), the motor-2 housing moved onto link 1's tip against what
physics fixes about it, and the measured ringing seen by both gauges. Each test
skips, naming the path, where the rig's data are absent."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import RIG_DATA

ROOT = Path(__file__).resolve().parents[2]
flexarm = pytest.importorskip("flexarm")
pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def ts():
    sys.path.insert(0, str(ROOT / "scripts" / "validation"))
    spec = importlib.util.spec_from_file_location("twostage", ROOT / "scripts" / "validation" / "twostage.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def p(ts):
    path = ts.q.data_dir() / "params_2dsfl.json"
    if not path.is_file():
        pytest.skip(f"{path} missing: {RIG_DATA}")
    return ts.q.params()


# docs/validation.md section 7, "Two flexible links": the FE model (64 elements a
# link, tests/support/fe.rs, no code shared with flexarm) at elbow 0, no joint friction.
FE_ELBOW0 = {(True, True): [1.5759199, 5.2965155, 8.9820983], (True, False): [3.7251639, 5.7639017, 62.3556636],
             (False, True): [2.8756593, 5.3141952, 9.8051294], (False, False): [4.8902628, 6.2624884, 62.3556926]}


def test_the_two_stage_scenario_has_the_fe_models_frequencies(ts, p) -> None:
    # twostage_scenario derives the motor-2 housing from the stage-2 lump as the FE
    # comparison does; with 5 modes a link its first three frequencies are the
    # FE's within 1e-6 (the FE's own mesh error is 1.6e-7 at 64 elements).
    m = ts.model_of(ts.scenario(p, friction=False))
    d = m.dof
    for locked, fe in FE_ELBOW0.items():
        f = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=locked)["frequencies_hz"][:3]
        np.testing.assert_allclose(f, fe, rtol=1e-6, err_msg=str(locked))


@pytest.mark.parametrize("law", ["psf", "fsf"])
def test_the_scripts_sampled_loop_is_flexarms_own_linearisation(ts, p, law) -> None:
    # flexarm's sampled map (central differences of the simulator's step, the LQR
    # as controller.kind = "state-space" with its filter states) against the loop
    # the script assembles from Model.linearize's continuous plant, the exact ZOH,
    # the deflection filters, the gauge rows read from flexarm's sensors and the
    # gains (FSF: both gauges fed back through the filters).
    if law == "fsf" and not ts.HAS_GAUGE1:
        pytest.skip("this flexarm has no link-1 gauge")
    sc = ts.scenario(p, modes=(2, 2))
    mine = ts.closed_loop_linear(sc, p, law)
    theirs = ts.closed_loop_sampled_map(sc, p, law)
    keep = [k for k, z in enumerate(mine["zeta"]) if abs(z - 0.9) > 1e-6]  # the idle filters' poles
    np.testing.assert_allclose([mine["f_hz"][k] for k in keep][:2], theirs["f_hz"][:2], rtol=1e-5)
    np.testing.assert_allclose([mine["zeta"][k] for k in keep][:2], theirs["zeta"][:2], atol=1e-5)
    assert theirs["spectral_radius"] == pytest.approx(mine["spectral_radius"], abs=1e-6)


def test_the_housing_on_link_1s_tip_changes_only_what_turns_joint_2(ts, p) -> None:
    # Moving the housing's rotary inertia from link 2 (flexarm's hub_inertia) to
    # link 1's tip slope changes nothing while joint 2 is locked (it then turns with
    # link 1's tip either way) and lowers what joint 2's motor must turn: the
    # free-joint-2 frequencies (joint 1 locked, no friction) rise.
    nominal = ts.open_loop_frequencies(ts.scenario(p, friction=False))
    _, _, sc, mkd = ts.housing_on_link1(p, friction=False)
    for name, locked in (("locked", (True, True)), ("joint2_locked", (False, True))):
        np.testing.assert_allclose(ts.plant_frequencies(mkd, locked)["f_hz"], nominal[name]["f_hz"], rtol=1e-9)
    assert ts.plant_frequencies(mkd, (True, False))["f_hz"][1] > nominal["joint1_locked"]["f_hz"][1]
    # The slopes psi'(l1) read from the tip's kinematics are the rank-one term the
    # hub inertia adds to M in a load-independent (clamped-free) basis.
    scs = {}
    for h in ("hub", "omit"):
        scs[h] = ts.scenario(p, {"housing": h}, modes=(4, 2))
        scs[h]["arm"]["link1"]["boundary"] = "clamped-free"
    dM = np.asarray(ts.model_of(scs["hub"]).mass_matrix(np.zeros(8))) - np.asarray(
        ts.model_of(scs["omit"]).mass_matrix(np.zeros(8)))
    jh = ts.q.twostage_mapping(p)["housing_inertia"]
    np.testing.assert_allclose(ts.link1_tip_slopes(scs["hub"]), dM[2:6, 1] / jh, rtol=1e-7)


def test_flexarms_housing_on_link_1_is_the_scripts_linear_plant(ts, p) -> None:
    # arm.link1.tip_inertia (the key this comparison asked for) against the plant the
    # script assembles outside flexarm from the nominal mapping's matrices
    # (housing_on_link1): the same M at rest, the same linearised A and B, and
    # flexarm's own sampled loop of the FSF law at the script's ringing mode.
    sc = ts.scenario(p, {"housing": "link1"})
    m = ts.model_of(sc)
    d = m.dof
    At, Bt, _, (Mt, _, _) = ts.housing_on_link1(p)
    # The script's psi'(l1) are central differences of the tip (1e-8 of them).
    np.testing.assert_allclose(np.asarray(m.mass_matrix(np.zeros(d))), Mt, rtol=1e-7, atol=1e-10)
    lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
    np.testing.assert_allclose(np.asarray(lin["A"]), At, rtol=1e-6, atol=1e-6 * np.abs(At).max())
    np.testing.assert_allclose(np.asarray(lin["B"]), Bt, rtol=1e-6, atol=1e-9 * np.abs(Bt).max())
    f, z = ts.ringing_mode(ts.closed_loop_sampled_map(sc, p, "fsf"))
    f0, z0 = ts.ringing_mode(ts.closed_loop_linear(sc, p, "fsf", plant=(At, Bt)))
    assert abs(f / f0 - 1) < 1e-4 and abs(z - z0) < 1e-4, (f, z, f0, z0)


def test_both_gauges_ring_in_one_mode_after_the_psf_runs_transitions(ts, p) -> None:
    path = ts.q.data_dir() / ts.RUNS["psf"]
    if not path.is_file():
        pytest.skip(f"{path} missing: {RIG_DATA}")
    run = ts.q.read_twostage(path)
    tr = ts.transitions(run)
    # The square waves: stage 1 at 0, 5, 10, 15 s, stage 2 at 2.5, 7.5, .. s.
    assert [x["stage"] for x in tr] == [1, 2] * 4
    np.testing.assert_allclose([run["t"][x["i0"]] for x in tr], 2.5 * np.arange(8), atol=0.003)
    rows = ts.ringing(run, tr, ts.SKIP["psf"])
    assert len(rows) == 7
    for r in rows:
        # One lightly damped mode of the whole arm, read by both strips' gauges.
        assert r["th12"]["f_fit_hz"] == pytest.approx(r["th22"]["f_fit_hz"], rel=0.02)
        assert 0.0 < r["th22"]["zeta_fit"] < 0.1


# --- The loops through the rig's sensor and actuator chains (docs/validation.md section 13) ---

@pytest.mark.parametrize("law", ["psf", "fsf"])
def test_the_scripts_loop_with_the_rigs_40_hz_rates_is_flexarms_linearisation(ts, p, law) -> None:
    # The hub rates through the rig's 40 Hz filter: assembled by the script
    # (closed_loop_linear, rate_filter=True) and read by flexarm's law as
    # theta1_dot_filtered, theta2_dot_filtered (its filter states in the sampled
    # map): the same loop, the loop's modes moved from the true-rate loop's.
    if law == "fsf" and not ts.HAS_GAUGE1:
        pytest.skip("this flexarm has no link-1 gauge")
    sc = ts.scenario(p, modes=(2, 2))
    mine = ts.closed_loop_linear(sc, p, law, rate_filter=True)
    theirs = ts.closed_loop_sampled_map(sc, p, law, rate="filtered")
    keep = [k for k, z in enumerate(mine["zeta"]) if abs(z - 0.9) > 1e-6]
    np.testing.assert_allclose([mine["f_hz"][k] for k in keep][:2], theirs["f_hz"][:2], rtol=1e-5)
    np.testing.assert_allclose([mine["zeta"][k] for k in keep][:2], theirs["zeta"][:2], atol=1e-5)
    true_rates = ts.closed_loop_sampled_map(sc, p, law)
    assert abs(theirs["f_hz"][0] - true_rates["f_hz"][0]) > 1e-4


def _delayed_law(ts, p, law: str) -> dict:
    # The LQR with a one-period delay written into the law itself: two states
    # holding last period's command (x+ = D u, y = x), so that flexarm's
    # Simulator.linearize(), which has the law's state but not the actuator's
    # delay line, linearises the delayed loop.
    d = ts.state_space_law(p, law, reference=None)
    ss = d["controller"]["state_space"]
    ss.update({"a": [[0.0, 0.0], [0.0, 0.0]], "b": ss["d"], "c": [[1.0, 0.0], [0.0, 1.0]],
               "d": [[0.0] * len(ss["inputs"])] * 2})
    return d


def test_the_scripts_delay_line_is_a_one_period_delay_in_the_law(ts, p) -> None:
    sc = ts.scenario(p, modes=(2, 2))
    mine = ts.closed_loop_linear(sc, p, "psf", delay_periods=1)
    s = dict(sc)
    s.update(_delayed_law(ts, p, "psf"))
    s["sim"] = {"duration": 1.0, "rtol": 1e-11, "atol": 1e-14}
    lin = flexarm.Simulator(flexarm.Scenario.from_toml(ts.q.to_toml(s))).linearize()
    theirs = sorted((f, z) for f, z in zip(lin["frequencies_hz"], lin["damping_ratios"])
                    if not (abs(z - 0.9) < 1e-6 and min(abs(f - 2.0), abs(f - 40.0)) < 1e-6))
    keep = [(f, z) for f, z in mine["all"] if abs(z - 0.9) > 1e-6]
    np.testing.assert_allclose([f for f, _ in keep[:2]], [f for f, _ in theirs[:2]], rtol=1e-5)
    np.testing.assert_allclose([z for _, z in keep[:2]], [z for _, z in theirs[:2]], atol=1e-5)
    assert float(lin["spectral_radius"]) == pytest.approx(mine["spectral_radius"], abs=1e-6)
    # and the delay moves the loop (the true-rate loop without it differs)
    assert abs(ts.closed_loop_linear(sc, p, "psf")["f_hz"][0] - keep[0][0]) > 1e-4


def test_the_actuators_delay_is_the_laws_one_period_delay_in_time(ts, p) -> None:
    # flexarm's [actuator] delay_periods = 1 (the time runs' chain) and the delay
    # written into the law (the linearisation's, above) apply the same torques.
    sc = ts.scenario(p, modes=(2, 2))
    logs = []
    for how in ("actuator", "law"):
        s = dict(sc)
        if how == "actuator":
            s.update(ts.state_space_law(p, "psf", reference=None))
            s["actuator"] = dict(s["actuator"], delay_periods=1)
        else:
            s.update(_delayed_law(ts, p, "psf"))
        s["initial"] = {"theta": [0.05, -0.02]}
        s["sim"] = {"duration": 0.2, "log_rate_hz": 500.0}
        logs.append(flexarm.Simulator(flexarm.Scenario.from_toml(ts.q.to_toml(s))).run())
    tau = [np.asarray(g["tau"]) for g in logs]
    assert np.abs(tau[0]).max() > 0.1
    np.testing.assert_allclose(tau[0], tau[1], rtol=0, atol=1e-12 * np.abs(tau[0]).max())


def test_the_rig_loop_reads_encoder_counts_and_clips_at_the_readmes_current(ts, p) -> None:
    # twostage.rig_loop: the law's hub angles are whole counts of 2 pi / 4096 / 50
    # rad (joint 2's encoder: flexarm has one resolution for both joints), its
    # rates the counts differenced through the 40 Hz filter, the currents clipped
    # at 0.94 A on both motors.
    res = 2 * np.pi / 4096 / 50
    d = ts.rig_loop(p, "psf", reference=None)
    assert d["sensors"]["joint_angle"]["resolution"] == pytest.approx(res, rel=1e-12)
    assert d["sensors"]["joint_rate"] == {"source": "difference", "cutoff_hz": 40.0, "damping": 0.9}
    assert d["actuator"]["current_limit"] == [0.94, 0.94]
    s = dict(ts.scenario(p, modes=(2, 2)))
    s.update(d)
    s["initial"] = {"theta": [0.3, -0.2]}  # far from the reference 0: the currents clip
    s["sim"] = {"duration": 0.3, "log_rate_hz": 500.0}
    log = flexarm.Simulator(flexarm.Scenario.from_toml(ts.q.to_toml(s))).run()
    th = np.asarray(log["theta_measured"])
    np.testing.assert_allclose(th / res, np.round(th / res), rtol=0, atol=1e-6)
    ktg = np.array(d["actuator"]["torque_constant"])
    cur = np.abs(np.asarray(log["tau"])) / ktg
    assert cur.max(axis=0) == pytest.approx([0.94, 0.94], rel=1e-12)
    # the measured rate is the counts' rate, not the true one
    assert np.abs(np.asarray(log["theta_dot_measured"]) - np.asarray(log["theta_dot"])).max() > 1e-3


def test_the_scripts_fractional_delay_runs_from_none_to_one_period(ts, p) -> None:
    # closed_loop_linear's exact fractional delay: at 0 the loop without delay, as
    # the fraction tends to 1 the loop with one whole period (the delay line's), and
    # with whole periods added on top, the same continuity one period further.
    sc = ts.scenario(p, modes=(2, 2))

    def modes(**kw):
        cl = ts.closed_loop_linear(sc, p, "psf", rate_filter=True, **kw)
        return np.array([f for f, z in cl["all"] if z < 0.3][:3]), cl["spectral_radius"]

    for a, b in (({"delay_fraction": 1e-12}, {}), ({"delay_fraction": 1 - 1e-9}, {"delay_periods": 1}),
                 ({"delay_periods": 1, "delay_fraction": 1 - 1e-9}, {"delay_periods": 2})):
        (fa, ra), (fb, rb) = modes(**a), modes(**b)
        np.testing.assert_allclose(fa, fb, rtol=1e-6)
        assert ra == pytest.approx(rb, abs=1e-6)
    half = modes(delay_fraction=0.5)[0]
    assert not np.allclose(half, modes()[0], rtol=1e-6) and not np.allclose(half, modes(delay_periods=1)[0], rtol=1e-6)
    with pytest.raises(ValueError, match="delay_fraction"):
        ts.closed_loop_linear(sc, p, "psf", delay_fraction=1.0)
