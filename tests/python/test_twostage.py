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
