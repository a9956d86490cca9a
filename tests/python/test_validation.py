"""The Quanser 2DSFL comparison's pieces (scripts/validation/, docs/validation.md):
the rig's deflection filter against the closed-form step response of its second-
order low-pass, the ringing estimators on known signals, the stage-1 model's
hub-held frequency against the lumped closed form of a massless strip carrying
the stage-2 body, and (when the measurements are present) one measured step."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import RIG_DATA

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def rig():
    path = ROOT / "scripts" / "validation" / "quanser_2dsfl.py"
    spec = importlib.util.spec_from_file_location("quanser_2dsfl", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["quanser_2dsfl"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_filter_is_the_rigs_second_order_low_pass(rig) -> None:
    dt = 0.002
    t = dt * np.arange(2000)
    # A unit step (held between samples, so the ZOH discretisation is exact):
    # y = 1 - e^(-z w t) (cos wd t + z / sqrt(1 - z^2) sin wd t).
    u = np.ones_like(t)
    u[0] = 0.0
    y = rig.deflection_filter(u, dt)
    w, z = rig.FILTER_WC, rig.FILTER_ZETA
    wd = w * np.sqrt(1 - z * z)
    ts = t[1:] - dt  # the step is applied from the first sample
    exact = 1 - np.exp(-z * w * ts) * (np.cos(wd * ts) + z / np.sqrt(1 - z * z) * np.sin(wd * ts))
    np.testing.assert_allclose(y[1:], exact, atol=1e-12)
    # Starts at rest at its input: a constant passes unchanged.
    np.testing.assert_allclose(rig.deflection_filter(np.full(100, 0.3), dt), 0.3, rtol=1e-12)
    # At wc the gain is 1 / (2 zeta) = 0.556 and the phase -90 degrees.
    s = np.sin(w * t)
    ys = rig.deflection_filter(s, dt)[1000:]
    assert np.abs(ys).max() == pytest.approx(1 / (2 * z), rel=2e-3)


def test_the_ringing_estimators_recover_a_known_damped_sine(rig) -> None:
    rng = np.random.default_rng(1)
    t = 0.002 * np.arange(1500)
    f, zeta = 1.83, 0.08
    wn = 2 * np.pi * f / np.sqrt(1 - zeta**2)
    y = np.exp(-zeta * wn * t) * np.sin(2 * np.pi * f * t + 0.4) + 0.01 * rng.standard_normal(t.size)
    fz, n = rig.zero_crossing_frequency(t, y, threshold=0.05)
    assert n >= 6 and fz == pytest.approx(f, rel=1e-2)
    fit = rig.damped_sine_fit(t, y, 1.5)
    assert fit["f"] == pytest.approx(f, rel=2e-3) and fit["zeta"] == pytest.approx(zeta, rel=5e-2)


def test_the_stage1_model_held_frequency_is_the_lumped_closed_form(rig) -> None:
    # With the strip's mass made negligible (1 kg/m^3: 1.5e-5 kg against 1.578 kg;
    # at 0.01 kg/m^3 the model's eigenproblem breaks down, see docs/validation.md),
    # the hub-held first mode is that of a
    # massless cantilever (stiffness EI/l^3 [[12, -6l], [-6l, 4l^2]] on tip
    # displacement and slope) carrying mass M and rotary inertia J at its tip.
    pytest.importorskip("flexarm")
    import json

    # The rig's stage 1 in params_2dsfl.json's layout (the values the model reads),
    # written here so that the check runs without the measurements.
    v = lambda x: {"value": x}  # noqa: E731
    p = {"material": {"E_Pa": v(2.068427e11), "density_kg_m3": v(1.0)},
         "link1": {"width_m": v(0.0762), "thickness_m": v(0.00127), "length_m": v(0.202)},
         "drive1": {"J11_hub_kgm2": v(0.06353616), "B11_Nms_rad": v(4.0)},
         "stage2_body_on_link1_tip": {"M12_kg": v(1.578), "J_tip_about_link1_tip_kgm2": v([0.1060, 0.1159])}}
    p = json.loads(json.dumps(p))
    jt = p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0]
    got = rig.stage1_frequencies(rig.stage1_scenario_toml(p, tip_inertia=jt, modes=4))["hub_held"]["f_hz"]
    l1 = p["link1"]
    b, h, l = l1["width_m"]["value"], l1["thickness_m"]["value"], l1["length_m"]["value"]
    ei = p["material"]["E_Pa"]["value"] * b * h**3 / 12
    k = ei / l**3 * np.array([[12, -6 * l], [-6 * l, 4 * l * l]])
    m = np.diag([p["stage2_body_on_link1_tip"]["M12_kg"]["value"], jt])
    from scipy.linalg import eigh

    w2 = eigh(k, m, eigvals_only=True)
    assert got == pytest.approx(np.sqrt(w2[0]) / (2 * np.pi), rel=1e-5)


def test_a_measured_step_rings_between_the_held_and_free_hub_frequencies(rig) -> None:
    base = rig.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir():
        pytest.skip(f"{base} missing: {RIG_DATA}")
    pytest.importorskip("flexarm")
    spec = importlib.util.spec_from_file_location("stage1_frequencies", ROOT / "scripts" / "validation" / "stage1_frequencies.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.measured_ringing(sorted((base / "lqr_quanser").glob("*_step_20deg_run01.mat"))[0])
    p = rig.params()
    # The bracket (docs/validation.md section 3): a collocated hub loop rings between
    # its infinitely stiff limit, the hub held, and its zero-gain limit, the hub
    # free; free without friction, so that the bound is the undamped 2.881 Hz (the
    # hub's viscous B11 pulls the free mode's frequency below the held one's).
    toml = rig.stage1_scenario_toml(p, tip_inertia=p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0],
                                    hub_friction=0.0)
    f = rig.stage1_frequencies(toml)
    held, free = f["hub_held"]["f_hz"], f["hub_free"]["f_hz"]
    assert r is not None and r["crossings"] >= 3
    # The two estimators agree on the measured frequency...
    assert abs(r["f_fit_hz"] - r["f_zero_crossings_hz"]) < 0.1 * r["f_fit_hz"]
    # ...and it lies between the held and free hub's (1.655 < 1.8.. < 2.881 Hz).
    assert held < free
    assert held < r["f_fit_hz"] < free, (held, r["f_fit_hz"], free)
    assert held < r["f_zero_crossings_hz"] < free, (held, r["f_zero_crossings_hz"], free)


# --- The rig's loop through flexarm's sensor and actuator chains (section 13) ---

def _load(name: str):
    sys.path.insert(0, str(ROOT / "scripts" / "validation"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / "validation" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture()
def stage1(rig):
    """The stage-1 records' folder and stage1_replay.py (skips without the data)."""
    base = rig.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir():
        pytest.skip(f"{base} missing: {RIG_DATA}")
    pytest.importorskip("scipy")
    return base, _load("stage1_replay")


def test_the_rigs_recorded_hub_rate_is_its_40_hz_filter_of_the_encoder_angle(rig, stage1) -> None:
    # The stage-1 records hold the encoder angle theta11 and the rate the law read,
    # rate11, both at 500 Hz. The rig's filter, s wr^2 / (s^2 + 2 zeta wr s + wr^2)
    # at 40 Hz, zeta 0.9 (the constants rig_chains uses), integrated by forward
    # Euler at the 2 ms step (the rig's fixed-step solver), reproduces the recorded
    # rate from the recorded angle to 1e-3 of it; its neighbours in
    # corner and damping, and flexarm's zero-order-hold discretisation of the same
    # filter (the chain's), do not.
    from scipy import signal

    base, s1 = stage1
    seg = s1.load_segment(base / "lqg" / "lqg_step_10deg_run01.mat")
    dt = float(seg["t"][1] - seg["t"][0])
    assert dt == pytest.approx(0.002)
    th, m = seg["theta11"] - seg["theta11"][0], seg["rate11"]

    def nrms(hz: float, zeta: float, method: str) -> float:
        w = 2 * np.pi * hz
        bd, ad, _ = signal.cont2discrete(([w * w, 0.0], [1.0, 2 * zeta * w, w * w]), dt, method=method)
        r = signal.lfilter(np.ravel(bd), ad, th)
        return float(np.sqrt(np.mean((r - m) ** 2) / np.mean(m ** 2)))

    best = nrms(rig.RATE_FILTER_HZ, rig.RATE_FILTER_ZETA, "euler")
    assert best < 1e-3
    for hz, zeta in ((35.0, 0.9), (45.0, 0.9), (40.0, 0.8), (40.0, 1.0)):
        assert nrms(hz, zeta, "euler") > 10 * best, (hz, zeta)
    assert nrms(rig.RATE_FILTER_HZ, rig.RATE_FILTER_ZETA, "zoh") > 10 * best
    rc = _load("rig_chains")
    np.testing.assert_allclose(rc.rate_filter_run(seg["theta11"], dt, "euler"),
                               signal.lfilter(*rc.rate_filter_tf(dt, "euler"), th), rtol=1e-12, atol=1e-15)
    # Against the true rate of a 1.8 Hz sine, the rig's filter reads 0.9996 of it
    # lagging 4.0 deg; flexarm's chain at 500 Hz 0.978 lagging 5.4 deg (the
    # one-period lag and the hold), at the LQG's 100 Hz 0.58.
    g_rig, lag_rig = rc.rate_filter_response(1.8, 1 / 500, "euler")
    g500, lag500 = rc.rate_filter_response(1.8, 1 / 500, "zoh")
    g100, _ = rc.rate_filter_response(1.8, 1 / 100, "zoh")
    t = np.arange(0, 20, 1 / 500)
    r = rc.rate_filter_run(np.sin(2 * np.pi * 1.8 * t), 1 / 500, "zoh")
    assert np.abs(r[t > 10]).max() / (2 * np.pi * 1.8) == pytest.approx(g500, rel=1e-4)
    assert abs(g_rig - 1) < 1e-3 and 3.5 < lag_rig < 4.5
    assert 0.97 < g500 < 0.99 and 5 < lag500 < 6 and g100 < 0.6


def test_stage_1s_closed_loop_through_the_chains(rig, stage1) -> None:
    # One LQR and one LQG segment through rig_chains' sensors and actuator: the law
    # reads whole encoder counts (2 pi / 4096 / 100 rad at the hub); the LQG, which
    # reads the hub angle and the gauge but no rate (its B and D are zero there),
    # runs as without the chains but for the counts; the LQR reads the differenced
    # 40 Hz rate and moves; with a period of delay the LQR's rate loop rings into the
    # current limit (docs/validation.md section 13).
    pytest.importorskip("flexarm")
    import tempfile

    base, s1 = stage1
    p = rig.params()
    res = rig.hub_resolution(p, "drive1")
    assert res == pytest.approx(p["sensors_and_signal_chain"]["KE_D1_rad_per_count"]["value"], rel=1e-6)
    ktg = p["drive1"]["Ktg_Nm_A"]["value"]
    toml0 = s1.base_toml(p, p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0])
    ctrls = s1.controllers(p)
    out = {}
    with tempfile.TemporaryDirectory() as td:
        for c, f in (("lqg", "lqg_step_10deg_run01.mat"), ("lqr_quanser", "lqr_step_10deg_run01.mat")):
            seg = s1.load_segment(base / c / f)
            for delay in (None, 0, 1):
                ch = None if delay is None else rig.rig_chains(p, resolution=res, torque_constant=[1.0, ktg],
                                                               current_limit=[1.0, s1.CURRENT_LIMIT],
                                                               delay_periods=delay)
                out[(c, delay)] = s1.closed_loop_run(toml0, ctrls[c], seg, Path(td), f"{c}{delay}", ktg, ch)
    for key, r in out.items():
        if key[1] is not None:
            np.testing.assert_allclose(r["hub_measured"] / res, np.round(r["hub_measured"] / res), rtol=0, atol=1e-6)
    assert np.abs(ctrls["lqg"]["B"][:, 2:4]).max() == 0 and np.abs(ctrls["lqg"]["D"][:, 2:4]).max() == 0
    d_lqg = np.abs(out[("lqg", 0)]["hub"] - out[("lqg", None)]["hub"]).max()
    d_lqr = np.abs(out[("lqr_quanser", 0)]["hub"] - out[("lqr_quanser", None)]["hub"]).max()
    assert d_lqg < 20 * res and d_lqr > 2 * d_lqg, (d_lqg / res, d_lqr / res)
    assert np.abs(out[("lqr_quanser", None)]["current"]).max() < 0.5
    assert np.abs(out[("lqr_quanser", 1)]["current"]).max() == pytest.approx(s1.CURRENT_LIMIT, rel=1e-9)
