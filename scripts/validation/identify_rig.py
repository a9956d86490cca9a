"""The Quanser 2DSFL's parameters identified from its measurements with
flexarm.identify (docs/validation.md, section 12; issue 28).

1. Mode B: link 2's own mode (5.4-5.7 Hz), measured in both gauges (th12, th22) of
   every ringing window of the two-stage runs (2011 PSF and FSF, CTU's 2026 FSF
   window), beside mode A (the 1.8-2.0 Hz mode of sections 9-11): the window of
   twostage.py, the signal band-passed (3.5-12 Hz, zero phase) and measured by zero
   crossings and a damped-sine fit. The estimators are run on the model's own
   closed-loop traces too, against its eigenvalues. The model's modes A and B:
   the PSF and FSF loops (flexarm, housing on link 1), both joints locked.
2. Stage 1 (stage 2 locked, CTU 2026): the ringing windows of section 3 where the
   hub does not move (the drive's stiction holds it: the encoder reads one value
   in most H-infinity windows), compared with the two-stage model with both joints
   locked (link 2 is still a flexible strip with stage 2's motor locked: its own
   mode shows in the stage-1 gauge at 5.5-5.8 Hz).
3. The joint identification: J_tip (the stage-2 body's rotary inertia about link
   1's tip), EI1, EI2 (the strips' bending stiffnesses), the clamp offset c (both
   strips c longer than the sources' L, the gauges at c from the clamps) and the
   structural damping ratio zeta_s of both strips, from mode A and mode B of the
   2011 PSF run (closed loop), the stage-1 locked mode (frequency and damping) and
   the stage-1 time series (the hub's measured motion replayed by the servo law,
   joint 2 held, link 1's gauge through the rig's filter against th12, every other
   one of the 18 segments of the LQG and H-infinity runs). Four fits: the modal
   targets alone, with the clamp at the gauge (4 parameters, 4 residuals) and with
   its offset free (5 for 4: what the modes cannot fix), with the stage-1 time
   series, and with link 1's gauge calibration free too.
4. Held out (validation): the FSF runs (the other controller: 2011 and CTU's 2026,
   the other year) and the stage-1 lqr_quanser runs (whether stage 2 was locked is
   not stated): the identified model's modes with their 95 % prediction intervals
   against the measured, the linear closed loops of twostage.py on flexarm's
   plant at the identified values against the measured time histories, and the
   replays of the 9 stage-1 segments left out of the fit and of the LQR's 9.

Usage: python scripts/validation/identify_rig.py [--json out.json] [--plot-dir docs/figures/validation]
       [--quick] (the modal fits only: seconds) [--no-variant] (no fit with the gauge gain free)
       [--plot-from out.json --plot-dir DIR] (the figure from a saved run; needs matplotlib)
       [--rates filtered] (the loops' law reads the hub rates through the rig's 40 Hz filter: section 13)
Reads the data where quanser_2dsfl.data_dir() says ($FLEXARM_VALIDATION_DIR sets it).
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quanser_2dsfl as q  # noqa: E402
import stage1_replay as s1  # noqa: E402
import twostage as ts  # noqa: E402

#: Mode B's band: above mode A (1.5-2.1 Hz) and the filter's corner, below the
#: third mode (9 Hz in the model); zero-phase 4th-order Butterworth over the whole
#: run, so that the windows have no edge transient (its leak of a 0.5 deg mode A
#: at 1.8 Hz is 0.005 of it, about 2 mdeg).
BAND_B = (3.5, 12.0)
#: A window's fit counts in the summaries when its RMS residual is below this
#: share of the window's RMS (twostage.py's rule for mode A) and the zero
#: crossings agree with it within AGREE (a weak window's fit can lock onto
#: leakage or the band's edge: the model's own traces show it, estimator_check).
FIT_OK = 0.3
AGREE = 0.05


def accepted(x: dict, band: tuple[float, float] | None = None) -> bool:
    """A gauge's estimate in one window counts: a good fit, confirmed by the
    zero crossings, and (mode B) inside the band (what a band-pass lets through
    of a large mode A below it is a ringing too, at mode A's frequency)."""
    return bool(x["fit_residual"] < FIT_OK and np.isfinite(x["f_zero_hz"])
                and abs(x["f_zero_hz"] - x["f_fit_hz"]) <= AGREE * x["f_fit_hz"]
                and (band is None or band[0] < x["f_fit_hz"] < band[1]))
#: Stage 1: a window's hub counts as held when its encoder moves less than this
#: peak to peak (about 11 counts of 1.5e-5 rad).
HELD_P2P_DEG = 0.01
#: Modes per strip in the identification (3 + 3: modes A and B to 1e-4 Hz and the
#: filtered gauge's first peak to 1e-4 of 6 + 6; rk4 at 0.5 ms stays stable, omega
#: dt < 1, up to three times the nominal stiffness).
MODES = (3, 3)
#: The stage-1 time series: 2.5 s from each ramp's start, one sample in 50 (10 Hz),
#: about the model error's correlation time (a 1.8 Hz misfit decorrelates in 0.1 s:
#: lag-1 correlation cos(2 pi 1.8 0.1) = 0.43), so that the residuals are nearly
#: independent, as the intervals assume.
TS_SPAN = 2.5
TS_STEP = 50
#: The replay's servo: 30 Hz critically damped on J11 (joint 1) and on the inertia
#: joint 2 turns with the housing on link 1 (J21 + link 2 + tip body, 0.0102 kg
#: m^2), which holds joint 2 (stage 2 locked) to 1e-4 rad; 2 kHz, as section 4's.
SERVO_HZ = 30.0
SERVO_RATE_HZ = 2000.0
J2_LOCK = 0.0102
NAMES = ("J_tip", "EI1", "EI2", "clamp", "zeta_s")


# -- measured modes ------------------------------------------------------------------


def band_passed(run: dict) -> dict:
    from scipy import signal

    dt = run["t"][1] - run["t"][0]
    sos = signal.butter(4, BAND_B, btype="band", fs=1.0 / dt, output="sos")
    return {g: signal.sosfiltfilt(sos, run[g]) for g in ("th12", "th22")}


def windows(run: dict, tr: list[dict], skip: float) -> list[tuple[int, int, dict]]:
    """twostage.py's ringing windows: from WINDOW_DELAY after a ramp's end to the
    next transition, at least 0.8 s, after `skip`."""
    t = run["t"]
    dt = t[1] - t[0]
    out = []
    for k, x in enumerate(tr):
        a = x["i1"] + int(round(ts.WINDOW_DELAY / dt))
        b = tr[k + 1]["i0"] if k + 1 < len(tr) else len(t)
        if b - a >= int(0.8 / dt) and t[a] >= skip:
            out.append((a, b, x))
    return out


def ringing_estimate(t: np.ndarray, y: np.ndarray, f0: float) -> dict:
    """One window's frequency (Hz) by zero crossings (hysteresis 0.3 standard
    deviations) and by a damped-sine fit (started at the crossings' frequency, or
    f0), its damping ratio, the fit's relative RMS residual and the window's RMS."""
    fz, n = q.zero_crossing_frequency(t, y, threshold=0.3 * float(np.std(y)))
    fit = q.damped_sine_fit(t, y, fz if np.isfinite(fz) else f0)
    return {"f_zero_hz": fz, "crossings": n, "f_fit_hz": fit["f"], "zeta_fit": fit["zeta"],
            "fit_residual": fit["rms_residual"] / fit["rms"] if fit["rms"] else float("nan"),
            "rms_mdeg": float(np.degrees(np.std(y)) * 1e3)}


def mode_b(run: dict, tr: list[dict], skip: float) -> list[dict]:
    """Mode B in every ringing window, both gauges, on the band-passed signal."""
    t = run["t"]
    bp = band_passed(run)
    rows = []
    for a, b, x in windows(run, tr, skip):
        row = {"stage": x["stage"], "t_start": float(t[x["i0"]])}
        for g in ("th12", "th22"):
            row[g] = ringing_estimate(t[a:b], bp[g][a:b], 5.5)
        rows.append(row)
    return rows


def summary(rows: list[dict], stage: int | None = None, band: tuple[float, float] | None = None) -> dict:
    """Per gauge and over both: the mean, sample standard deviation, standard
    error of the mean and count of the accepted fits (`accepted`), and their
    damping ratios. Both gauges see one mode: a window counts once, with the
    mean of its accepted gauges."""
    out: dict = {}
    per_window, per_window_z = [], []
    for g in ("th12", "th22"):
        f = [r[g]["f_fit_hz"] for r in rows if (stage is None or r["stage"] == stage) and accepted(r[g], band)]
        amp = [r[g]["rms_mdeg"] if "rms_mdeg" in r[g] else 1e3 * r[g]["rms_deg"] for r in rows
               if stage is None or r["stage"] == stage]
        out[g] = {"mean": float(np.mean(f)) if f else float("nan"), "n": len(f),
                  "min": float(np.min(f)) if f else float("nan"), "max": float(np.max(f)) if f else float("nan"),
                  "rms_mdeg": float(np.mean(amp)) if amp else float("nan")}
    for r in rows:
        if stage is not None and r["stage"] != stage:
            continue
        ok = [g for g in ("th12", "th22") if accepted(r[g], band)]
        if ok:
            per_window.append(np.mean([r[g]["f_fit_hz"] for g in ok]))
            per_window_z.append(np.mean([r[g]["zeta_fit"] for g in ok]))
    n = len(per_window)
    out["windows"] = n
    out["mean"] = float(np.mean(per_window)) if n else float("nan")
    out["std"] = float(np.std(per_window, ddof=1)) if n > 1 else float("nan")
    out["sem"] = out["std"] / np.sqrt(n) if n > 1 else float("nan")
    out["zeta_mean"] = float(np.mean(per_window_z)) if n else float("nan")
    out["zeta_std"] = float(np.std(per_window_z, ddof=1)) if n > 1 else float("nan")
    return out


def stage1_windows(segs: dict) -> list[dict]:
    """Section 3's stage-1 ringing windows (1 s after the ramp's end to the
    segment's end), with the hub's peak-to-peak motion in them."""
    import stage1_frequencies as sf

    rows = []
    base = q.data_dir() / "ctu2026_stage2locked"
    for c in segs:
        for name, seg in segs[c]:
            r = sf.measured_ringing(base / c / name)
            if r is None:
                continue
            i0 = int(np.searchsorted(seg["t"], r["t_window"]))
            r["controller"] = c
            r["hub_p2p_deg"] = float(np.degrees(np.ptp(seg["theta11"][i0:])))
            r["held"] = r["hub_p2p_deg"] <= HELD_P2P_DEG
            rows.append(r)
    return rows


# -- the model -----------------------------------------------------------------------


class Rig:
    """The two-stage rig as flexarm scenarios at parameter values (the builders
    of the identification): twostage.py's mapping with the housing on link 1
    (`arm.link1.tip_inertia`), EI1 and EI2 set through the Young's moduli, the
    clamp offset on both strips with the gauges at it, zeta_s on both strips."""

    def __init__(self, p: dict, nominal_clamp: float = 0.0, rates: str = "true") -> None:
        self.p = p
        #: what the loops' law reads as the hub rates: "true" (section 12) or
        #: "filtered", the rig's 40 Hz filter on the hub angles (section 13)
        self.rates = rates
        l1, l2 = p["link1"], p["link2"]
        self.i1 = l1["width_m"]["value"] * l1["thickness_m"]["value"] ** 3 / 12.0
        self.i2 = l2["width_m"]["value"] * l2["thickness_m"]["value"] ** 3 / 12.0
        e = p["material"]["E_Pa"]["value"]
        self.nominal = {"J_tip": p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0],
                        "EI1": e * self.i1, "EI2": e * self.i2, "clamp": nominal_clamp, "zeta_s": 0.0}

    def scenario_dict(self, v: dict, modes: tuple[int, int] = MODES) -> dict:
        # A fit without the clamp offset keeps the sources' L: the clamp at the gauge.
        c = float(v.get("clamp", 0.0))
        sc = ts.scenario(self.p, {"housing": "link1", "j_tip": float(v["J_tip"]), "clamp": (c, c),
                                  "gauge_positions": (c, c)}, modes=modes, damping_ratio=float(v["zeta_s"]))
        sc["arm"]["link1"]["youngs_modulus"] = float(v["EI1"]) / self.i1
        sc["arm"]["link2"]["youngs_modulus"] = float(v["EI2"]) / self.i2
        if c > 0:
            sc["arm"]["link1"]["gauge_position"] = c
        return sc

    def plant(self, v: dict):
        import flexarm

        return flexarm.Scenario.from_toml(q.to_toml(self.scenario_dict(v)))

    def loop(self, v: dict, law: str, gain1: float = 1.0):
        """The closed loop with the rig's LQR (twostage.state_space_law, no
        reference: the linearisation's) at tight tolerances; link 1's gauge read
        `gain1` times the physical angle (its calibration)."""
        import flexarm

        d = self.scenario_dict(v)
        law_d = ts.state_space_law(self.p, law, reference=None, rate=self.rates)
        ss = law_d["controller"]["state_space"]
        if gain1 != 1.0:
            for j, name in enumerate(ss["inputs"]):
                if name.startswith("gauge1"):
                    for row in ss["d"]:
                        row[j] *= gain1
        d.update(law_d)
        d["sim"] = {"duration": 1.0, "rtol": 1e-11, "atol": 1e-14}
        return flexarm.Scenario.from_toml(q.to_toml(d))

    def replay(self, v: dict):
        """The stage-1 replay: the servo on both joints (joint 2 held at 0), rk4
        at the servo's period, logged at the rig's 500 Hz."""
        import flexarm

        d = self.scenario_dict(v)
        d["sim"] = {"duration": 1.0, "integrator": "rk4", "dt": 1.0 / SERVO_RATE_HZ, "log_rate_hz": 500.0}
        return flexarm.Scenario.from_toml(q.to_toml(d))


def servo_gains(j11: float) -> dict:
    w = 2 * np.pi * SERVO_HZ
    j = [j11, J2_LOCK]
    return {"stiffness": [ji * w * w for ji in j], "damping": [2.0 * ji * w for ji in j], "rate_hz": SERVO_RATE_HZ}


def rig_filter(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The rig's deflection filter on the model's gauge angle (section 2)."""
    return q.deflection_filter(y, float(t[1] - t[0]))


def model_modes(rig: Rig, v: dict, gain1: float = 1.0) -> dict:
    """Modes A and B of the PSF and FSF loops (the ringing pairs, zeta < 0.3) and
    of the plant with both joints locked."""
    import flexarm

    out = {}
    for law in ("psf", "fsf"):
        lin = flexarm.Simulator(rig.loop(v, law, gain1)).linearize()
        pairs = sorted((float(f), float(z)) for f, z in zip(lin["frequencies_hz"], lin["damping_ratios"]) if z < 0.3)
        out[law] = {"A": pairs[0], "B": pairs[1], "spectral_radius": float(lin["spectral_radius"])}
    sc = rig.plant(v)
    d = flexarm.Model(sc).dof
    lin = flexarm.Model(sc).linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=(True, True))
    out["locked"] = {"A": (float(lin["frequencies_hz"][0]), float(lin["damping_ratios"][0])),
                     "B": (float(lin["frequencies_hz"][1]), float(lin["damping_ratios"][1]))}
    return out


def estimator_check(p: dict, runs: dict, trs: dict) -> dict:
    """Modes A and B measured by this script's estimators on the model's own
    linear closed-loop traces (twostage.py's plant with the housing on link 1,
    its 2 Hz-filtered gauges), against the loop's eigenvalues."""
    plants = ts.linear_plants(p)["housing on link 1 (linear)"]
    sc = ts.scenario(p, {"housing": "hub"})
    out = {}
    for rk in ("psf", "fsf"):
        run = runs[rk]
        cl = ts.linear_closed_loop(plants["plant"], np.nan_to_num(plants["G"]), p, ts.LAW[rk], run)
        sim = dict(run, th12=cl["gauge1_filtered"], th22=cl["gauge2_filtered"])
        a_rows = ts.ringing(sim, trs[rk], ts.SKIP[rk])
        b_rows = mode_b(sim, trs[rk], ts.SKIP[rk])
        eig = ts.closed_loop_linear(sc, p, ts.LAW[rk], plant=plants["plant"])
        ring = [(f, z) for f, z in zip(eig["f_hz"], eig["zeta"]) if z < 0.3]
        out[rk] = {"A": summary(a_rows), "B": summary(b_rows, band=BAND_B), "eig_A": ring[0], "eig_B": ring[1]}
    return out


# -- the identification ----------------------------------------------------------------


def build_problem(rig: Rig, meas: dict, segs_fit: list, with_ts: bool, ts_noise: float, gain_free: bool,
                  clamp_free: bool = True):
    """params, data and modal targets of flexarm.identify."""
    v0 = rig.nominal
    # J_tip from what link 2 and its tip body alone give about link 1's tip (0.0072
    # kg m^2, no housing) to three times the sources' 0.106; EI1 and EI2 over a
    # decade about the nominal.
    params = {"J_tip": {"bounds": (0.01, 0.3), "initial": v0["J_tip"]},
              "EI1": {"bounds": (0.8, 8.0), "initial": v0["EI1"]},
              "EI2": {"bounds": (0.15, 1.5), "initial": v0["EI2"]},
              # Not log: 0 (the clamp at the gauge) is a physical value.
              "clamp": {"bounds": (0.0, 0.03), "initial": 0.002, "scale": "linear"},
              "zeta_s": {"bounds": (1e-4, 0.1), "initial": 0.01}}
    if gain_free:
        params["gain1"] = {"bounds": (0.3, 3.0), "initial": 1.0}
    if not clamp_free:
        params.pop("clamp")
    s1m, psf_a, psf_b = meas["stage1_held"], meas["psf_A"], meas["psf_B"]
    modes = [
        {"name": "stage 1, locked, mode A", "scenario": rig.plant, "locked": (True, True), "index": 0,
         "hz": s1m["mean"], "sigma_hz": s1m["sem"], "zeta": s1m["zeta_mean"], "sigma_zeta": s1m["zeta_sem"]},
        {"name": "2011 PSF, mode A", "scenario": functools.partial(_loop, rig, "psf"), "loop": True, "max_zeta": 0.3,
         "index": 0, "hz": psf_a["mean"], "sigma_hz": psf_a["sem"]},
        {"name": "2011 PSF, mode B", "scenario": functools.partial(_loop, rig, "psf"), "loop": True, "max_zeta": 0.3,
         "index": 1, "hz": psf_b["mean"], "sigma_hz": psf_b["sem"]},
    ]
    data = []
    if with_ts:
        gains = servo_gains(rig.p["drive1"]["J11_hub_kgm2"]["value"])
        for c, name, seg in segs_fit:
            from scipy import signal

            t = seg["t"]
            dt = t[1] - t[0]
            b, a = signal.butter(4, s1.SMOOTH_HZ, fs=1.0 / dt)
            hub = signal.filtfilt(b, a, seg["theta11"])
            i0, _ = s1.step_window(seg)
            k = np.arange(len(t))
            keep = (k >= i0) & (t <= t[i0] + TS_SPAN) & ((k - i0) % TS_STEP == 0)
            e = {"name": f"stage 1 replay, {c} {name[:-4]}", "scenario": rig.replay,
                 "angles": np.stack([t, hub, np.zeros_like(t)], axis=1), "servo": gains,
                 "measured": {"t": t[keep], "link1_strain_gauge_angle": seg["theta12"][keep]},
                 "noise": {"link1_strain_gauge_angle": ts_noise},
                 "transform": {"link1_strain_gauge_angle": rig_filter}}
            if gain_free:
                e["gains"] = {"link1_strain_gauge_angle": "gain1"}
            data.append(e)
    return params, data, modes


def _loop(rig: Rig, law: str, v: dict):
    return rig.loop(v, law, float(v.get("gain1", 1.0)))


def identify(rig: Rig, meas: dict, segs_fit: list, with_ts: bool, gain_free: bool, log, clamp_free: bool = True) -> tuple:
    """The fit, with the time series' noise level estimated: its residual RMS at
    the previous fit's estimate (a variance component, iterated until it settles
    to 2 %); the modal targets keep their measured standard errors."""
    import flexarm

    sigma = 0.05 * np.pi / 180  # a first guess: 0.05 deg
    history = []
    start = None
    for it in range(4):
        params, data, modes = build_problem(rig, meas, segs_fit, with_ts, sigma, gain_free, clamp_free)
        if start is not None:
            for k in params:
                params[k]["initial"] = min(max(start[k], params[k]["bounds"][0]), params[k]["bounds"][1])
        t0 = time.time()
        res = flexarm.identify(rig.plant, params, data=data, modes=modes)
        start = res.estimate
        if not with_ts:
            history.append({"sigma_ts_deg": None, "wall_s": time.time() - t0, "nfev": res.nfev})
            break
        r = np.concatenate([ch["residual"] for e in res.residuals for ch in e["channels"].values()])
        new = float(np.sqrt(np.mean(r ** 2)))
        history.append({"sigma_ts_deg": float(np.degrees(sigma)), "rms_ts_deg": float(np.degrees(new)),
                        "wall_s": time.time() - t0, "nfev": res.nfev, "chi2": res.chi2})
        log(f"  fit {it + 1}: time-series noise {np.degrees(sigma):.4f} deg -> residual RMS {np.degrees(new):.4f} deg, "
            f"{time.time() - t0:.0f} s, {res.nfev} solver evaluations")
        if abs(new - sigma) <= 0.02 * sigma:
            break
        sigma = new
    return res, history


# -- validation ---------------------------------------------------------------------


def predictions(res, rig: Rig, gain_free: bool) -> dict:
    """The held-out modes at the estimate with their 95 % prediction intervals
    (delta method through res.predict), and at the nominal values."""
    def f(v: dict) -> np.ndarray:
        m = model_modes(rig, v, float(v.get("gain1", 1.0)))
        return np.array([m["fsf"]["A"][0], m["fsf"]["B"][0], m["psf"]["A"][1], m["psf"]["B"][1],
                         m["fsf"]["A"][1], m["fsf"]["B"][1], m["locked"]["B"][0]])

    pred = res.predict(f)
    nominal = f(rig.nominal)
    names = ["FSF mode A (Hz)", "FSF mode B (Hz)", "PSF mode A zeta", "PSF mode B zeta", "FSF mode A zeta",
             "FSF mode B zeta", "locked mode B (Hz)"]
    return {n: {"identified": float(pred["value"][i]), "stderr": float(pred["stderr"][i]),
                "ci95": [float(x) for x in pred["ci95"][i]], "nominal": float(nominal[i])} for i, n in enumerate(names)}


def time_histories(rig: Rig, v: dict, runs: dict, trs: dict, gain1: float = 1.0) -> dict:
    """twostage.py's linear closed loops (the run's law, from rest, the current
    limits) on flexarm's plant at v, linearised at rest at elbow 0 with the
    housing on link 1 (`arm.link1.tip_inertia`, section 8: flexarm's nonlinear
    closed loop equals it to 0.004 in NRMS); link 1's gauge read gain1 times."""
    import flexarm

    sc = rig.plant(v)
    m = flexarm.Model(sc)
    d = m.dof
    lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
    plant = (np.asarray(lin["A"]), np.asarray(lin["B"]))
    G = ts.gauge_rows(rig.scenario_dict(v))
    G[0] *= gain1
    out = {}
    for rk, run in runs.items():
        cl = ts.linear_closed_loop(plant, G, rig.p, ts.LAW[rk], run)
        dm = ts.deflection_metrics(run, cl, trs[rk], ts.SKIP[rk])
        hm = ts.hub_metrics(run, cl, trs[rk], ts.SKIP[rk])
        out[rk] = {g: {"nrms": dm[g]["nrms"], "corr": dm[g]["corr"]} for g in ("th12", "th22")}
        out[rk]["hub_rms_diff_deg"] = [hm["th11_rms_diff_deg"], hm["th21_rms_diff_deg"]]
    return out


def replay_metrics(rig: Rig, v: dict, segs: list, gain1: float = 1.0) -> list:
    """Section 5's replay metrics (NRMS, correlation, first-peak ratio, ringing)
    of stage-1 segments on the two-stage model at v."""
    import flexarm
    import tempfile

    out = []
    with tempfile.TemporaryDirectory() as td:
        for c, name, seg in segs:
            from scipy import signal

            t = seg["t"]
            dt = t[1] - t[0]
            b, a = signal.butter(4, s1.SMOOTH_HZ, fs=1.0 / dt)
            hub = signal.filtfilt(b, a, seg["theta11"])
            path = Path(td) / "angles.csv"
            ts.write_angles(path, t, hub, np.zeros_like(hub))
            g = servo_gains(rig.p["drive1"]["J11_hub_kgm2"]["value"])
            sc = rig.replay(v).replace({
                "controller.kind": "servo", "controller.rate_hz": SERVO_RATE_HZ,
                "controller.servo": {"reference": str(path), "stiffness": g["stiffness"], "damping": g["damping"]},
                # As flexarm.identify starts a replay: the reference's own slope at
                # its first row (the parabola through the first three).
                "initial.theta": [float(hub[0]), 0.0], "initial.theta_dot": [float(np.gradient(hub, dt, edge_order=2)[0]), 0.0],
                "sim.duration": float(t[-1])})
            log = flexarm.Simulator(sc).run()
            y = gain1 * np.interp(t, log["t"], log["link1_strain_gauge_angle"])
            sim = {"gauge_filtered": q.deflection_filter(y, dt), "hub": np.interp(t, log["t"], log["theta"][:, 0]),
                   "reference": hub}
            m = s1.replay_metrics(seg, sim)
            m.update({"controller": c, "file": name})
            out.append(m)
    return out


# -- the script ----------------------------------------------------------------------


def measured(runs: dict, trs: dict, segs: dict) -> dict:
    a_rows = {k: ts.ringing(runs[k], trs[k], ts.SKIP[k]) for k in runs}
    b_rows = {k: mode_b(runs[k], trs[k], ts.SKIP[k]) for k in runs}
    s1_rows = stage1_windows(segs)
    held = [r for r in s1_rows if r["held"] and r["controller"] in ("lqg", "hinf")]
    f = np.array([r["f_fit_hz"] for r in held])
    z = np.array([r["zeta_fit"] for r in held])
    lqr = [r for r in s1_rows if r["controller"] == "lqr_quanser"]
    out = {"mode_A": a_rows, "mode_B": b_rows, "stage1": s1_rows,
           "stage1_held": {"windows": len(held), "mean": float(f.mean()), "std": float(f.std(ddof=1)),
                           "sem": float(f.std(ddof=1) / np.sqrt(len(f))), "zeta_mean": float(z.mean()),
                           "zeta_std": float(z.std(ddof=1)), "zeta_sem": float(z.std(ddof=1) / np.sqrt(len(z)))},
           "stage1_lqr": {"windows": len(lqr), "mean": float(np.mean([r["f_fit_hz"] for r in lqr])),
                          "std": float(np.std([r["f_fit_hz"] for r in lqr], ddof=1))},
           "summary": {}}
    for k in runs:
        out["summary"][k] = {"A": summary(a_rows[k]), "B": summary(b_rows[k], band=BAND_B),
                             "A_after_1": summary(a_rows[k], 1), "A_after_2": summary(a_rows[k], 2),
                             "B_after_1": summary(b_rows[k], 1, BAND_B), "B_after_2": summary(b_rows[k], 2, BAND_B)}
    out["psf_A"], out["psf_B"] = out["summary"]["psf"]["A"], out["summary"]["psf"]["B"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot-dir", type=Path)
    ap.add_argument("--quick", action="store_true", help="the modal fit only, no held-out time histories: seconds")
    ap.add_argument("--no-variant", action="store_true", help="skip the fit with link 1's gauge calibration free")
    ap.add_argument("--plot-from", type=Path, metavar="JSON", help="only draw the figure (into --plot-dir) from a saved --json")
    ap.add_argument("--rates", choices=("true", "filtered"), default="true",
                    help="the hub rates the loops' law reads: the true ones (section 12) or the rig's 40 Hz filter "
                    "on the hub angles (section 13)")
    args = ap.parse_args()
    if args.plot_from:
        if not args.plot_dir:
            ap.error("--plot-from needs --plot-dir")
        plot(args.plot_dir, json.loads(args.plot_from.read_text()))
        return 0
    if not (q.data_dir() / ts.RUNS["fsf"]).is_file():
        print(f"measurements not found: {q.data_dir() / ts.RUNS['fsf']} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    wall0 = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - wall0:6.0f} s] {msg}", file=sys.stderr, flush=True)

    p = q.params()
    rig = Rig(p, rates=args.rates)
    runs = {k: q.read_twostage(q.data_dir() / f) for k, f in ts.RUNS.items()}
    trs = {k: ts.transitions(r) for k, r in runs.items()}
    segs = s1.segments(q.data_dir() / "ctu2026_stage2locked", quick=False)
    res: dict = {"measured": measured(runs, trs, segs), "rates": args.rates}
    meas = res["measured"]
    log("measured modes A and B")
    res["estimator_check"] = estimator_check(p, runs, trs)
    res["model_nominal"] = model_modes(rig, rig.nominal)
    log("the model's modes at the nominal values")
    # The stage-1 time series: every other segment of the LQG and H-infinity runs
    # (in file order) in the fit, the others and the LQR's held out.
    both = [(c, n, s) for c in ("lqg", "hinf") for n, s in segs[c]]
    segs_fit, segs_out = both[0::2], both[1::2]
    segs_lqr = [(c, n, s) for c in ("lqr_quanser",) for n, s in segs[c]]
    res["stage1_segments"] = {"fit": [f"{c}/{n}" for c, n, _ in segs_fit], "held_out": [f"{c}/{n}" for c, n, _ in segs_out + segs_lqr]}
    # Four fits: the modal targets alone, with the clamp at the gauge (the sources'
    # L) and with its offset free; with the stage-1 replays too (link 1's gauge
    # calibration as the sources give it); and with that calibration free.
    fits = {"modes, clamp at the gauge": (False, False, False), "modes": (False, False, True),
            "modes + stage-1 replays": (True, False, True), "modes + replays + gauge gain": (True, True, True)}
    if args.quick:
        fits = {k: fits[k] for k in ("modes, clamp at the gauge", "modes")}
    elif args.no_variant:
        fits.pop("modes + replays + gauge gain")
    res["fits"] = {}
    for label, (with_ts, gain_free, clamp_free) in fits.items():
        log(f"identification ({label})")
        t0 = time.time()
        fit, history = identify(rig, meas, segs_fit, with_ts, gain_free, log, clamp_free)
        est = dict(fit.estimate)
        gain1 = est.get("gain1", 1.0)
        entry = {"estimate": est, "stderr": fit.stderr, "ci95": fit.ci95, "correlation": fit.correlation.tolist(),
                 "keys": fit.keys, "condition_number": fit.condition_number,
                 "singular_values": fit.singular_values.tolist(), "directions": fit.directions,
                 "warnings": fit.warnings, "chi2": fit.chi2, "dof": fit.dof, "reduced_chi2": fit.reduced_chi2,
                 "p_value": fit.p_value, "scale": fit.scale, "modal": fit.modal, "history": history,
                 "evaluations": fit.evaluations, "ts_chi2": float(sum(e["chi2"] for e in fit.residuals)),
                 "ts_n": int(sum(len(ch["t"]) for e in fit.residuals for ch in e["channels"].values()))}
        entry["model_identified"] = model_modes(rig, est, gain1)
        entry["predictions"] = predictions(fit, rig, gain_free)
        log(f"  predictions ({label})")
        if not args.quick:
            entry["time_histories"] = {"nominal": time_histories(rig, rig.nominal, runs, trs),
                                       "identified": time_histories(rig, est, runs, trs, gain1)}
            entry["replay"] = {"nominal": replay_metrics(rig, rig.nominal, segs_fit + segs_out + segs_lqr),
                               "identified": replay_metrics(rig, est, segs_fit + segs_out + segs_lqr, gain1)}
            for kind in ("nominal", "identified"):
                for r in entry["replay"][kind]:
                    r["in_fit"] = any(r["controller"] == c and r["file"] == n for c, n, _ in segs_fit)
            log(f"  held-out time histories and replays ({label})")
        entry["wall_s"] = time.time() - t0
        entry["summary"] = fit.summary()
        res["fits"][label] = entry
        log(f"  ({label}) done:\n" + fit.summary())
        if args.json:
            args.json.write_text(json.dumps(res, indent=1, default=_jsonable) + "\n")
    res["wall_s"] = time.time() - wall0
    report(res)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=_jsonable) + "\n")
    if args.plot_dir:
        plot(args.plot_dir, res)
    log(f"done in {res['wall_s']:.0f} s")
    return 0


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return float(x)


def report(res: dict) -> None:
    m = res["measured"]
    print("Mode B per ringing window (band-passed 3.5-12 Hz): zero crossings (n), fit Hz, zeta, residual, RMS mdeg")
    for rk, rows in m["mode_B"].items():
        for r in rows:
            cells = [f"{r[g]['f_zero_hz']:6.3f} ({r[g]['crossings']:2d}) {r[g]['f_fit_hz']:6.3f} {r[g]['zeta_fit']:6.3f} "
                     f"{r[g]['fit_residual']:4.2f} {r[g]['rms_mdeg']:5.1f}" for g in ("th12", "th22")]
            print(f"  {rk:8} stage {r['stage']} at {r['t_start']:5.2f} s | th12 {cells[0]} | th22 {cells[1]}")
    print(f"\nSummary (accepted fits: residual < {FIT_OK}, zero crossings within {AGREE:.0%}; a window once):")
    for rk, s in m["summary"].items():
        for mode in ("A", "B"):
            x = s[mode]
            print(f"  {rk:8} mode {mode}: {x['mean']:.3f} Hz +- {x['std']:.3f} (sem {x['sem']:.3f}, {x['windows']} windows; "
                  f"th12 {x['th12']['n']}, th22 {x['th22']['n']}), zeta {x['zeta_mean']:.3f} +- {x['zeta_std']:.3f}; "
                  f"after stage 1: {s[mode + '_after_1']['mean']:.3f} ({s[mode + '_after_1']['windows']}), "
                  f"after stage 2: {s[mode + '_after_2']['mean']:.3f} ({s[mode + '_after_2']['windows']})")
    h = m["stage1_held"]
    print(f"\nStage 1, hub held (encoder p2p <= {HELD_P2P_DEG} deg), lqg + hinf: {h['windows']} windows, "
          f"{h['mean']:.4f} +- {h['std']:.4f} Hz (sem {h['sem']:.4f}), zeta {h['zeta_mean']:.4f} +- {h['zeta_std']:.4f}")
    for r in m["stage1"]:
        print(f"  {r['controller']:12} {r['file']:32} hub p2p {r['hub_p2p_deg']:.4f} deg {'held' if r['held'] else '    '} "
              f"f {r['f_fit_hz']:.3f} zeta {r['zeta_fit']:.3f}")
    print(f"  lqr_quanser (held out): {m['stage1_lqr']['mean']:.3f} +- {m['stage1_lqr']['std']:.3f} Hz, "
          f"{m['stage1_lqr']['windows']} windows")
    print("\nEstimators on the model's own closed-loop traces (housing on link 1, linear) against its eigenvalues:")
    for rk, e in res["estimator_check"].items():
        print(f"  {rk}: mode A measured {e['A']['mean']:.4f} Hz, eigenvalue {e['eig_A'][0]:.4f} (zeta {e['eig_A'][1]:.3f}); "
              f"mode B measured {e['B']['mean']:.4f} Hz ({e['B']['windows']} windows), eigenvalue {e['eig_B'][0]:.4f} "
              f"(zeta {e['eig_B'][1]:.3f})")
        mm = res["measured"]["summary"][rk]
        print(f"     window RMS (mdeg), model / measured: mode A th12 {e['A']['th12']['rms_mdeg']:.1f} / {mm['A']['th12']['rms_mdeg']:.1f}, "
              f"th22 {e['A']['th22']['rms_mdeg']:.1f} / {mm['A']['th22']['rms_mdeg']:.1f}; mode B (band-passed) th12 "
              f"{e['B']['th12']['rms_mdeg']:.2f} / {mm['B']['th12']['rms_mdeg']:.2f}, th22 {e['B']['th22']['rms_mdeg']:.2f} / "
              f"{mm['B']['th22']['rms_mdeg']:.2f}")
    mn = res["model_nominal"]
    print("\nModel at the nominal values (housing on link 1): " + "; ".join(
        f"{k} A {v['A'][0]:.4f} Hz ({v['A'][1]:.3f}), B {v['B'][0]:.4f} Hz ({v['B'][1]:.3f})" for k, v in mn.items()))
    for label, f in res["fits"].items():
        print(f"\nIdentification ({label}), {f['wall_s']:.0f} s, {f['evaluations']} model evaluations:")
        print(f["summary"])
        print("  correlation:\n" + "\n".join("   " + " ".join(f"{c:+.3f}" for c in row) for row in f["correlation"]))
        print("  singular values (column-scaled): " + ", ".join(f"{s:.3g}" for s in f["singular_values"]))
        for d in f["directions"]:
            print("  direction: " + ", ".join(f"{k} {c:+.3f}" for k, c in d.items()))
        for t in f["modal"]:
            print(f"  {t['name']}: measured {t['hz']:.4f} +- {t['sigma_hz']:.4f} Hz, model {t['model_hz']:.4f} Hz"
                  + (f"; zeta measured {t['zeta']:.4f} +- {t['sigma_zeta']:.4f}, model {t['model_zeta']:.4f}" if t["zeta"] is not None else ""))
        print(f"  time series: chi2 {f['ts_chi2']:.1f} on {f['ts_n']} samples; history {f['history']}")
        mi = f["model_identified"]
        print("  model at the estimate: " + "; ".join(
            f"{k} A {v['A'][0]:.4f} Hz ({v['A'][1]:.3f}), B {v['B'][0]:.4f} Hz ({v['B'][1]:.3f})" for k, v in mi.items()))
        for n, x in f["predictions"].items():
            print(f"  predicted {n}: {x['identified']:.4f} +- {x['stderr']:.4f} (95 % {x['ci95'][0]:.4f}..{x['ci95'][1]:.4f}); "
                  f"nominal {x['nominal']:.4f}")
        for kind in ("nominal", "identified"):
            th = f.get("time_histories", {}).get(kind)
            if th:
                print(f"  linear closed loops, {kind}: " + "; ".join(
                    f"{rk} th12 {x['th12']['nrms']:.3f} ({x['th12']['corr']:.3f}) th22 {x['th22']['nrms']:.3f} "
                    f"({x['th22']['corr']:.3f}) hubs {x['hub_rms_diff_deg'][0]:.3f} {x['hub_rms_diff_deg'][1]:.3f} deg"
                    for rk, x in th.items()))
            rp = f.get("replay", {}).get(kind)
            if rp:
                for c, in_fit in (("lqg", True), ("hinf", True), ("lqg", False), ("hinf", False), ("lqr_quanser", False)):
                    xs = [r for r in rp if r["controller"] == c and r["in_fit"] == in_fit]
                    c = f"{c} ({'fit' if in_fit else 'held out'})"
                    ok = [r["peak_ratio"] for r in xs if r["peak_ratio"] > 0]
                    print(f"  stage-1 replay {kind} {c}: NRMS {np.mean([r['nrms'] for r in xs]):.3f}, corr "
                          f"{np.mean([r['corr'] for r in xs]):.3f}, peak ratio {np.mean(ok):.3f} (positive ones), ringing "
                          f"{np.nanmean([r['f_ring_sim_hz'] for r in xs]):.3f} Hz (measured {np.nanmean([r['f_ring_meas_hz'] for r in xs]):.3f})")
    print(f"\nwall time {res['wall_s']:.0f} s")


def plot(d: Path, res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d.mkdir(parents=True, exist_ok=True)
    m = res["measured"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    marks = {"fsf": "o", "psf": "s", "ctu_fsf": "^"}
    label = "modes + stage-1 replays" if "modes + stage-1 replays" in res["fits"] else "modes, clamp at the gauge"
    fit = res["fits"][label]
    for ax, mode, rows_all in ((axes[0], "A", m["mode_A"]), (axes[1], "B", m["mode_B"])):
        for rk, rows in rows_all.items():
            for g, col in (("th12", "C0"), ("th22", "C1")):
                x = [r["t_start"] for r in rows]
                ax.plot(x, [r[g]["f_fit_hz"] if accepted(r[g], BAND_B if mode == "B" else None) else np.nan for r in rows], marks[rk],
                        color=col, ms=5, label=f"measured {rk} {g}" if mode == "A" else None)
                ax.plot(x, [r[g]["f_zero_hz"] for r in rows], marks[rk], mfc="none", color=col, ms=8)
        for law, col in (("psf", "C3"), ("fsf", "C2")):
            ax.axhline(res["model_nominal"][law][mode][0], color=col, ls="--", lw=1,
                       label=f"model {law.upper()} loop, nominal: {res['model_nominal'][law][mode][0]:.2f} Hz")
            ax.axhline(fit["model_identified"][law][mode][0], color=col, ls="-", lw=1,
                       label=f"model {law.upper()} loop, identified ({label}): {fit['model_identified'][law][mode][0]:.2f} Hz")
        ax.set_xlabel("transition start (s into the run)")
        ax.set_ylabel(f"mode {mode} frequency (Hz)")
        ax.set_title(f"mode {mode}: filled accepted fits, open zero crossings")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left" if mode == "A" else "lower left", ncol=2)
    axes[0].set_ylim(1.3, 2.5)
    axes[1].set_ylim(4.6, 6.2)
    fig.tight_layout()
    fig.savefig(d / "identify_modes.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
