"""The rig identification's pieces (scripts/validation/identify_rig.py,
docs/validation.md section 12), in seconds: mode B's estimator on a known
two-mode signal through the rig's filter, the identification's scenarios at the
nominal values against twostage.py's (the same frequencies), link 1's gauge gain
in the FSF law, and, with the measurements, mode B in both gauges of the 2011 PSF
run and the held hub of the stage-1 H-infinity windows. Tests that need the rig's
data skip naming the path."""


import numpy as np
import pytest
from conftest import RIG_DATA, validation_script

flexarm = pytest.importorskip("flexarm")
pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def ir():
    return validation_script("identify_rig")


@pytest.fixture(scope="module")
def p(ir):
    path = ir.q.data_dir() / "params_2dsfl.json"
    if not path.is_file():
        pytest.skip(f"{path} missing: {RIG_DATA}")
    return ir.q.params()


def test_mode_b_is_recovered_under_a_large_mode_a_through_the_rigs_filter(ir) -> None:
    # A 0.5 deg ringing at 1.8 Hz and a 20 mdeg one at 5.5 Hz (zeta 0.02 both), as
    # the PSF run's th22 after a stage-2 step, through the rig's 2 Hz filter (which
    # takes mode B down 8 times), band-passed over the whole record as the script
    # does; the window 1.5 s long, 1 s into the record.
    dt = 0.002
    t = dt * np.arange(3000)
    y = 0.0
    for a, f, z in ((np.radians(0.5), 1.8, 0.02), (np.radians(0.02), 5.5, 0.02)):
        wn = 2 * np.pi * f / np.sqrt(1 - z * z)
        y = y + a * np.exp(-z * wn * t) * np.sin(2 * np.pi * f * t + 0.3)
    yf = ir.q.deflection_filter(y, dt)
    run = {"t": t, "th12": yf, "th22": yf}
    bp = ir.band_passed(run)["th22"]
    k = slice(500, 1250)
    est = ir.ringing_estimate(t[k], bp[k], 5.5)
    assert ir.accepted(est, ir.BAND_B)
    assert est["f_fit_hz"] == pytest.approx(5.5, rel=2e-3)
    assert est["zeta_fit"] == pytest.approx(0.02, rel=0.15)
    # Mode A alone: what leaks through the band is no 5.5 Hz ringing, and the
    # estimate is not accepted.
    wa = 2 * np.pi * 1.8 / np.sqrt(1 - 0.02**2)
    ya = ir.q.deflection_filter(np.radians(0.5) * np.exp(-0.02 * wa * t) * np.sin(2 * np.pi * 1.8 * t + 0.3), dt)
    bpa = ir.band_passed({"t": t, "th12": ya, "th22": ya})["th12"]
    leak = ir.ringing_estimate(t[k], bpa[k], 5.5)
    assert leak["f_fit_hz"] == pytest.approx(1.8, rel=0.03) and leak["rms_mdeg"] < 0.2 * est["rms_mdeg"]
    assert not ir.accepted(leak, ir.BAND_B)


def test_the_identifications_scenarios_at_the_nominal_values_are_twostages(ir, p) -> None:
    rig = ir.Rig(p)
    mine = flexarm.Model(rig.plant(rig.nominal))
    theirs = ir.ts.model_of(ir.ts.scenario(p, {"housing": "link1"}, modes=ir.MODES))
    d = mine.dof
    for locked in ((True, True), (False, False)):
        a = mine.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=locked)["frequencies_hz"]
        b = theirs.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=locked)["frequencies_hz"]
        np.testing.assert_allclose(a, b, rtol=1e-12)
    # EI through the Young's modulus: doubling EI1 doubles link 1's modulus only.
    v = dict(rig.nominal, EI1=2 * rig.nominal["EI1"])
    arm = rig.scenario_dict(v)["arm"]
    assert arm["link1"]["youngs_modulus"] == pytest.approx(2 * p["material"]["E_Pa"]["value"], rel=1e-12)
    assert arm["link2"]["youngs_modulus"] == pytest.approx(p["material"]["E_Pa"]["value"], rel=1e-12)
    # The clamp offset lengthens both strips and puts both gauges at it.
    c = rig.scenario_dict(dict(rig.nominal, clamp=0.01))["arm"]
    assert c["link1"]["length"] == pytest.approx(p["link1"]["length_m"]["value"] + 0.01)
    assert c["link1"]["gauge_position"] == c["link2"]["gauge_position"] == 0.01


def test_link_1s_gauge_gain_scales_only_its_columns_of_the_fsf_law(ir, p) -> None:
    # The rig's law reads the gauge as the rig reports it: gain1 times the
    # physical angle, so link 1's gauge columns of D scale by it and nothing else.
    rig = ir.Rig(p)
    one = rig.loop(rig.nominal, "fsf", 1.0).to_dict()["controller"]["state_space"]
    two = rig.loop(rig.nominal, "fsf", 2.0).to_dict()["controller"]["state_space"]
    d1, d2 = np.asarray(one["d"]), np.asarray(two["d"])
    scale = np.array([2.0 if name.startswith("gauge1") else 1.0 for name in one["inputs"]])
    assert scale.sum() == len(scale) + 2  # gauge1_filtered and gauge1_rate_filtered
    np.testing.assert_array_equal(d2, d1 * scale)


def test_mode_b_rings_in_both_gauges_of_the_psf_run(ir, p) -> None:
    path = ir.q.data_dir() / ir.ts.RUNS["psf"]
    run = ir.q.read_twostage(path)
    rows = ir.mode_b(run, ir.ts.transitions(run), ir.ts.SKIP["psf"])
    both = [r for r in rows if ir.accepted(r["th12"], ir.BAND_B) and ir.accepted(r["th22"], ir.BAND_B)]
    assert len(both) >= 3
    for r in both:
        # One mode, seen by both strips' gauges, 5.3..5.6 Hz (the model's PSF loop:
        # 5.25 Hz nominal), th22 several times th12.
        assert 5.3 < r["th22"]["f_fit_hz"] < 5.6
        assert r["th12"]["f_fit_hz"] == pytest.approx(r["th22"]["f_fit_hz"], rel=0.02)
        assert r["th22"]["rms_mdeg"] > 2 * r["th12"]["rms_mdeg"]


def test_the_drives_stiction_holds_the_hub_in_the_h_infinity_ringing_windows(ir, p) -> None:
    base = ir.q.data_dir() / "ctu2026_stage2locked"
    segs = ir.s1.segments(base, quick=False)
    rows = [r for r in ir.stage1_windows({"hinf": segs["hinf"]})]
    still = [r for r in rows if r["hub_p2p_deg"] == 0.0]
    # The encoder reads one value for the whole window in most of them while the
    # gauge rings (section 12: the hub-held model is the right one there).
    assert len(still) >= 4
    assert all(r["peak_deg"] > 0.1 for r in still)


def test_the_identifications_loops_can_read_the_rigs_40_hz_rates(ir, p) -> None:
    # Rig(rates="filtered") (identify_rig.py --rates filtered, docs/validation.md
    # section 13): the loops' law reads theta1_dot_filtered, theta2_dot_filtered in
    # place of the true rates and nothing else changes; its modes are twostage's
    # loop with the 40 Hz filter (closed_loop_linear, rate_filter=True) on the same
    # plant, which the modal targets then see.
    true, filt = ir.Rig(p), ir.Rig(p, rates="filtered")
    for law in ("psf", "fsf"):
        a = true.loop(true.nominal, law).to_dict()["controller"]["state_space"]
        b = filt.loop(filt.nominal, law).to_dict()["controller"]["state_space"]
        assert [x.replace("_dot_filtered", "_dot") for x in b["inputs"]] == a["inputs"]
        assert sum(x.endswith("_dot_filtered") for x in b["inputs"]) == 2
        np.testing.assert_array_equal(np.asarray(a["d"]), np.asarray(b["d"]))
    mine = ir.model_modes(filt, filt.nominal)
    sc = ir.ts.scenario(p, {"housing": "link1"}, modes=ir.MODES)
    for law in ("psf", "fsf"):
        cl = ir.ts.closed_loop_linear(sc, p, law, rate_filter=True)
        ring = [(f, z) for f, z in cl["all"] if z < 0.3][:2]
        assert mine[law]["A"][0] == pytest.approx(ring[0][0], rel=1e-4), law
        assert mine[law]["B"][0] == pytest.approx(ring[1][0], rel=1e-4), law
    assert mine["psf"]["A"][0] != pytest.approx(ir.model_modes(true, true.nominal)["psf"]["A"][0], rel=1e-4)
