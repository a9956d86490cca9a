"""The rig study's closed loops through flexarm's sensor and actuator chains
(docs/validation.md, section 13; issue 28, its last point).

Every closed loop of the study (stage 1's LQR, LQG and H-infinity runs of section
5, the two-stage PSF and FSF loops of sections 9, 10 and 12) read the true hub
angles and rates and only clipped the current. The rig reads its hubs through
4096-count motor encoders behind the 100:1 and 50:1 harmonic drives, takes their
rates through a 40 Hz second-order filter on the encoder angle (damping 0.9), and
drives current-limited amplifiers (Ktg1 = 8.925, Ktg2 = 0.87 N m/A, 0.94 A in its
models). Here the same loops run again with `[sensors]` and `[actuator]`
(`quanser_2dsfl.rig_chains`), beside the runs without them, and the figures the
study reports are printed for both:

1. the rig's hub-rate filter checked on the rig's own records (stage 1's logged
   rate against the 40 Hz filter of its logged encoder angle), and what running
   that filter at the law's 100 Hz instead of the rig's 500 Hz costs in phase;
2. the two-stage loops' modes A and B (frequency, damping) linearised, the law
   reading the true rates, the 40 Hz-filtered rates, and those with a
   computation delay of one period, against the measured;
3. the two-stage closed loops in time, flexarm nonlinear with the housing on link 1
   (2011 FSF and PSF, CTU's FSF window): without the chains, with them (the
   README's 0.94 A on both motors; 1.5 A on motor 2 as sections 8-10; one period
   of delay);
4. stage 1's closed loops (27 segments, three laws, the nominal J_tip) without
   the chains, with them and with one period of delay.

Usage: python scripts/validation/rig_chains.py [--json out.json] [--plot-dir docs/figures/validation]
       [--quick] [--runs fsf,psf,ctu_fsf]
(--quick: parts 1, 2 and one stage-1 segment per law, about 20 s; the whole took
1 min 27 s on a shared 2-core machine under nice -n 10.) Reads the data from the
directory $FLEXARM_VALIDATION_DIR names (docs/validation.md); writes angle files and
scenarios to a temporary directory only.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quanser_2dsfl as q  # noqa: E402
import stage1_replay as s1  # noqa: E402
import twostage as ts  # noqa: E402

#: The two-stage time runs: label -> keyword arguments of twostage.rig_loop (None:
#: no chains, the runs of sections 10 and 12).
TWOSTAGE_LOOPS = {
    "no chains": None,
    "chains": {"delay_periods": 0, "current_limit": ts.README_CURRENT_LIMIT},
    "chains, motor 2 at 1.5 A": {"delay_periods": 0, "current_limit": ts.CURRENT_LIMIT},
    "chains, 1 period delay": {"delay_periods": 1, "current_limit": ts.README_CURRENT_LIMIT},
}
#: The stage-1 loops: label -> delay (periods) or None (no chains).
STAGE1_LOOPS = {"no chains": None, "chains": 0, "chains, 1 period delay": 1}


# --- 1. The rig's hub-rate filter ---

#: How each side discretises the 40 Hz rate filter: the rig's Simulink model
#: integrates the continuous filter with its fixed-step solver, which the records
#: show is forward Euler at the 2 ms step (part 1); flexarm's chain discretises it
#: exactly for an input held over the control period (zero-order hold). Both read
#: the state before the sample's input (a lag of one period).
METHODS = {"rig (forward Euler)": "euler", "flexarm's chain (ZOH)": "zoh"}


def rate_filter_tf(T: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    """The 40 Hz rate filter s wr^2 / (s^2 + 2 zeta wr s + wr^2) at period T by
    scipy's `method` ("euler": the rig's; "zoh": flexarm's), as (b, a)."""
    from scipy import signal

    w = 2.0 * np.pi * q.RATE_FILTER_HZ
    bd, ad, _ = signal.cont2discrete(([w * w, 0.0], [1.0, 2.0 * q.RATE_FILTER_ZETA * w, w * w]), T, method=method)
    return np.ravel(bd), np.asarray(ad)


def rate_filter_run(theta: np.ndarray, T: float, method: str = "zoh") -> np.ndarray:
    """The filter's rate on samples `theta` every T s, from rest at theta[0]."""
    from scipy import signal

    b, a = rate_filter_tf(T, method)
    return signal.lfilter(b, a, np.asarray(theta, dtype=float) - theta[0])


def rate_filter_response(f_hz: float, T: float, method: str = "zoh") -> tuple[float, float]:
    """Gain and phase lag (deg) of the rate read at sample rate 1/T against the
    true rate, for a sine of f_hz."""
    b, a = rate_filter_tf(T, method)
    z = np.exp(2j * np.pi * f_hz * T)
    h = np.polyval(b, z) / np.polyval(a, z)
    r = h / (2j * np.pi * f_hz)
    return float(abs(r)), float(-np.degrees(np.angle(r)))


def rate_filter_check(segs: dict) -> dict:
    """The stage-1 records' rate11 against the 40 Hz filter of their theta11 at the
    records' 500 Hz, discretised as the rig and as flexarm's chain do: RMS
    difference over RMS of the rate, per controller; and both filters' gain and
    lag against the true rate at the loop's frequencies, at 500 Hz (the rig's
    rate, and the two-stage LQR's) and 100 Hz (the LQG's and H-infinity's)."""
    out: dict = {"per_controller": {}}
    for c, ss in segs.items():
        row = {"segments": len(ss)}
        for label, method in METHODS.items():
            nr = []
            for _, seg in ss:
                T = float(seg["t"][1] - seg["t"][0])
                r, m = rate_filter_run(seg["theta11"], T, method), seg["rate11"]
                nr.append(float(np.sqrt(np.mean((r - m) ** 2) / np.mean(m ** 2))))
            row[label] = {"nrms_mean": float(np.mean(nr)), "nrms_max": float(np.max(nr))}
        out["per_controller"][c] = row
    out["response"] = {f"{f} Hz": {f"{label}, {int(round(1 / T))} Hz": dict(zip(("gain", "lag_deg"),
                                                                             rate_filter_response(f, T, method)))
                                   for label, method in METHODS.items() for T in (1 / 500.0, 1 / 100.0)}
                       for f in (1.8, 5.5, 33.0)}
    return out


# --- 2. The two-stage loops' modes ---

#: The band of the hub's rate loop: the 40 Hz filter in the hub-rate feedback
#: makes a lightly damped loop mode here (part 2), which the measured currents show.
HUB_LOOP_BAND = (20.0, 45.0)


def ringing_pairs(cl: dict) -> list[tuple[float, float]]:
    """Modes A and B of a loop: its two lowest oscillatory modes with zeta < 0.3."""
    pairs = [(f, z) for f, z in cl.get("all", list(zip(cl["f_hz"], cl["zeta"]))) if z < 0.3]
    return pairs[:2]


def hub_loop_modes(cl: dict) -> list[tuple[float, float]]:
    """The loop's modes in HUB_LOOP_BAND with zeta < 0.3 (the strips' own modes
    there, 45.6 Hz and above, lie outside it)."""
    return [(f, z) for f, z in cl["all"] if HUB_LOOP_BAND[0] <= f < HUB_LOOP_BAND[1] and z < 0.3]


def band_content(y: np.ndarray, dt: float) -> dict:
    """RMS of `y` in HUB_LOOP_BAND and the frequency of its largest spectral peak
    there (Welch, 1024 samples: 0.49 Hz bins at 500 Hz)."""
    from scipy import signal

    f, pxx = signal.welch(y - np.mean(y), fs=1.0 / dt, nperseg=1024)
    k = (f >= HUB_LOOP_BAND[0]) & (f < HUB_LOOP_BAND[1])
    return {"rms": float(np.sqrt(np.trapezoid(pxx[k], f[k]))), "peak_hz": float(f[k][np.argmax(pxx[k])])}


def loop_modes(p: dict) -> dict:
    """The PSF and FSF loops' modes A and B on the plant with the housing on link
    1: the script's linear loop (true rates; 40 Hz-filtered; filtered and 1 or 2
    periods of delay) and flexarm's own Simulator.linearize() (true and
    filtered rates: the law's `theta_j_dot_filtered`)."""
    A, B, sc, _ = ts.housing_on_link1(p, {})
    sc1 = ts.scenario(p, {"housing": "link1"})
    out = {}
    for law in ("psf", "fsf"):
        rows = {}
        for label, kw in (("true rates", {}), ("40 Hz rates", {"rate_filter": True}),
                          ("40 Hz rates, 1 period delay", {"rate_filter": True, "delay_periods": 1}),
                          ("40 Hz rates, 2 periods delay", {"rate_filter": True, "delay_periods": 2}),
                          ("true rates, 1 period delay", {"delay_periods": 1})):
            cl = ts.closed_loop_linear(sc, p, law, plant=(A, B), **kw)
            rows[label] = {"modes": ringing_pairs(cl), "hub_loop": hub_loop_modes(cl),
                           "spectral_radius": cl.get("spectral_radius")}
        for label, rate in (("flexarm, true rates", "true"), ("flexarm, 40 Hz rates", "filtered")):
            cl = ts.closed_loop_sampled_map(sc1, p, law, rate=rate)
            rows[label] = {"modes": ringing_pairs(cl), "hub_loop": hub_loop_modes(cl),
                           "spectral_radius": cl["spectral_radius"]}
        out[law] = rows
    return out


def delay_scan(p: dict) -> dict:
    """The hub loop's mode (PSF and FSF, 40 Hz rates, housing on link 1) against a
    computation delay of 0 to 1 period in twentieths (the script's exact
    fractional delay, which flexarm's whole-period delay cannot set), and the delay
    at which it loses its damping (bisection on its zeta)."""
    A, B, sc, _ = ts.housing_on_link1(p, {})
    T = 1.0 / ts.RATE_HZ

    def hub(law: str, frac: float) -> tuple[float, float]:
        cl = ts.closed_loop_linear(sc, p, law, plant=(A, B), rate_filter=True, delay_fraction=frac)
        h = hub_loop_modes(cl)
        return h[0] if h else (float("nan"), float("nan"))

    out = {}
    for law in ("psf", "fsf"):
        rows = [(k / 20.0, *hub(law, k / 20.0)) for k in range(20)]
        lo, hi = 0.0, 0.999999
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if hub(law, mid)[1] > 0 else (lo, mid)
        out[law] = {"rows": [{"delay_ms": 1e3 * fr * T, "f_hz": fz[0], "zeta": fz[1]} for fr, *fz in rows],
                    "stability_limit_ms": 1e3 * 0.5 * (lo + hi) * T}
    return out


def measured_modes(runs: dict, trs: dict) -> dict:
    """Modes A and B measured (identify_rig's windows and estimators, section 12.1)."""
    import identify_rig as ir

    out = {}
    for k in runs:
        a = ir.summary(ts.ringing(runs[k], trs[k], ts.SKIP[k]))
        b = ir.summary(ir.mode_b(runs[k], trs[k], ts.SKIP[k]), band=ir.BAND_B)
        out[k] = {"A": a, "B": b}
    return out


# --- 3. The two-stage closed loops in time ---

def twostage_runs(p: dict, runs: dict, trs: dict, tmp: Path, which: list[str], log,
                  traces: dict | None = None) -> dict:
    """Each run's loops of TWOSTAGE_LOOPS; `traces` (a dict) gets each loop's motor-1
    current for the figure."""
    out = {}
    sc = ts.scenario(p, {"housing": "link1"})
    for rk in which:
        run, tr, law = runs[rk], trs[rk], ts.LAW[rk]
        dt = float(run["t"][1] - run["t"][0])
        out[rk] = {}
        for label, chains in TWOSTAGE_LOOPS.items():
            t0 = time.time()
            cl = ts.closed_loop_run(sc, p, run, law, tmp, f"{rk}_{label.replace(' ', '_').replace(',', '')}", chains)
            lim = ts.CURRENT_LIMIT if chains is None else chains["current_limit"]
            if traces is not None:
                traces[(rk, label)] = cl["current1"]
            out[rk][label] = {"hub": ts.hub_metrics(run, cl, tr, ts.SKIP[rk]),
                              "deflection": ts.deflection_metrics(run, cl, tr, ts.SKIP[rk]),
                              "max_current_A": [float(np.abs(cl["current1"]).max()), float(np.abs(cl["current2"]).max())],
                              "at_limit_fraction": [float(np.mean(np.abs(cl[f"current{j + 1}"]) >= lim[j] * (1 - 1e-9)))
                                                    for j in range(2)],
                              "hub_loop_band": {"Im1 measured": band_content(run["Im1_A"], dt),
                                                "Im1 model": band_content(cl["current1"], dt),
                                                "th11 measured": band_content(run["th11"], dt),
                                                "th11 model": band_content(cl["hub1"], dt)},
                              "wall_s": time.time() - t0}
            log(f"two-stage {rk}, {label}: {time.time() - t0:.0f} s")
    return out


def hub_summary(h: dict) -> dict:
    """Means over a run's transitions of each stage (section 10's columns)."""
    out = {}
    for st in (1, 2):
        rows = [r for r in h["transitions"] if r["stage"] == st] if "transitions" in h else []
        if not rows:
            continue
        out[st] = {w: {k: float(np.nanmean([r[w][k] if k != "final_err_deg" else abs(r[w][k]) for r in rows]))
                       for k in ("rise_s", "overshoot_pct", "final_err_deg")} for w in ("meas", "model")}
    return out


# --- 4. Stage 1's closed loops ---

def stage1_runs(p: dict, segs: dict, tmp: Path, log) -> dict:
    j_nom = p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0]
    ktg = p["drive1"]["Ktg_Nm_A"]["value"]
    toml0 = s1.base_toml(p, j_nom)
    ctrls = s1.controllers(p)
    res = q.hub_resolution(p, "drive1")
    out = {label: [] for label in STAGE1_LOOPS}
    measured = []
    for c, ss in segs.items():
        for name, seg in ss:
            measured.append(dict(s1.step_metrics(seg["t"], seg["theta11"], seg["ref"]), controller=c, file=name))
            for label, delay in STAGE1_LOOPS.items():
                chains = None
                if delay is not None:
                    # The stage-1 model's hub is flexarm's joint 2 (joint 1 held): the
                    # encoder of drive 1 (100:1), the current of motor 1 at the runs'
                    # 0.9 A (below the amplifier's 0.94 A, so the one that binds).
                    chains = q.rig_chains(p, resolution=res, torque_constant=[1.0, ktg],
                                          current_limit=[1.0, s1.CURRENT_LIMIT], delay_periods=delay)
                cl = s1.closed_loop_run(toml0, ctrls[c], seg, tmp, f"{label[:6]}_{c}_{name[:-4]}", ktg, chains)
                m = s1.step_metrics(seg["t"], cl["hub"], seg["ref"])
                m.update({"controller": c, "file": name, "max_current_A": float(np.max(np.abs(cl["current"]))),
                          "saturated": bool(np.max(np.abs(cl["current"])) >= s1.CURRENT_LIMIT - 1e-9)})
                if delay is not None:
                    m["counts_ok"] = bool(np.allclose(np.round(cl["hub_measured"] / res) * res, cl["hub_measured"],
                                                      rtol=0, atol=1e-12))
                out[label].append(m)
        log(f"stage 1 {c}: {len(ss)} segments")
    return {"loops": out, "measured": measured}


def stage1_summary(st: dict) -> dict:
    out = {}
    for c in s1.CONTROLLERS:
        rows = {"measured": [m for m in st["measured"] if m["controller"] == c]}
        rows.update({label: [m for m in ms if m["controller"] == c] for label, ms in st["loops"].items()})
        out[c] = {label: {"rise_s": float(np.nanmean([m["rise_s"] for m in ms])),
                          "overshoot_pct": float(np.mean([m["overshoot_pct"] for m in ms])),
                          "rms_err_deg": float(np.mean([m["rms_err_deg"] for m in ms])),
                          "final_err_deg": float(np.mean([abs(m["final_err_deg"]) for m in ms])),
                          "max_current_A": float(np.max([m.get("max_current_A", np.nan) for m in ms]))}
                  for label, ms in rows.items() if ms}
    return out


def report(res: dict) -> None:
    rf = res["rate_filter"]
    print("1. The rig's hub-rate filter on its own records (stage 1, 500 Hz): rate11 against the 40 Hz filter of theta11")
    for c, r in rf["per_controller"].items():
        print(f"  {c:12} {r['segments']} segments: " + "; ".join(
            f"{label} NRMS mean {v['nrms_mean']:.1e} (max {v['nrms_max']:.1e})" for label, v in r.items() if label != "segments"))
    for f, d in rf["response"].items():
        print(f"  the read rate against the true one at {f}: " +
              "; ".join(f"{k}: gain {v['gain']:.4f}, lag {v['lag_deg']:.1f} deg" for k, v in d.items()))
    print("\n2. Two-stage loops, housing on link 1, modes A and B (Hz, zeta):")
    for k, m in res["measured_modes"].items():
        print(f"  measured {k:8}: A {m['A']['mean']:.3f} ({m['A'].get('zeta_mean', float('nan')):.3f}), "
              f"B {m['B']['mean']:.3f} ({m['B'].get('zeta_mean', float('nan')):.3f})")
    for law, rows in res["loop_modes"].items():
        for label, r in rows.items():
            s = ", ".join(f"{f:.4f} ({z:.4f})" for f, z in r["modes"])
            h = ", ".join(f"{f:.2f} ({z:.4f})" for f, z in r["hub_loop"]) or "none"
            print(f"  {law} {label:32} {s}; in {HUB_LOOP_BAND[0]:.0f}..{HUB_LOOP_BAND[1]:.0f} Hz: {h}   "
                  f"|mu|max {r['spectral_radius']:.7f}")
    for law, d in res["delay_scan"].items():
        print(f"  {law} hub loop against the delay (ms: Hz, zeta): " +
              ", ".join(f"{r['delay_ms']:.1f}: {r['f_hz']:.2f}, {r['zeta']:+.4f}" for r in d["rows"][::2]) +
              f"; loses its damping at {d['stability_limit_ms']:.3f} ms")
    if res.get("twostage"):
        print("\n3. Two-stage closed loops in time (flexarm, housing on link 1):")
        for rk, rows in res["twostage"].items():
            for label, r in rows.items():
                d, h = r["deflection"], r["hub"]
                hs = hub_summary(h)
                st = "; ".join(f"stage {s}: rise {v['meas']['rise_s']:.3f}/{v['model']['rise_s']:.3f} s, "
                               f"overshoot {v['meas']['overshoot_pct']:.1f}/{v['model']['overshoot_pct']:.1f} %, "
                               f"final {v['meas']['final_err_deg']:.2f}/{v['model']['final_err_deg']:.2f} deg"
                               for s, v in hs.items())
                c1, c2 = h["currents"]["Im1"], h["currents"]["Im2"]
                print(f"  {rk:8} {label:26} th12 {d['th12']['nrms']:.3f} ({d['th12']['corr']:.3f}), "
                      f"th22 {d['th22']['nrms']:.3f} ({d['th22']['corr']:.3f}); hub RMS diff "
                      f"{h['th11_rms_diff_deg']:.3f}, {h['th21_rms_diff_deg']:.3f} deg; currents RMS meas/model "
                      f"{c1['rms_meas_A']:.3f}/{c1['rms_model_A']:.3f} ({c1['corr']:.2f}), "
                      f"{c2['rms_meas_A']:.3f}/{c2['rms_model_A']:.3f} ({c2['corr']:.2f}); max "
                      f"{r['max_current_A'][0]:.3f}, {r['max_current_A'][1]:.3f} A, at the limit "
                      f"{100 * r['at_limit_fraction'][1]:.1f} % of motor 2's samples; {st}")
                b = r["hub_loop_band"]
                print(f"  {'':8} {'':26} {HUB_LOOP_BAND[0]:.0f}..{HUB_LOOP_BAND[1]:.0f} Hz: " + "; ".join(
                    f"{k} RMS {v['rms']:.2e}, peak {v['peak_hz']:.1f} Hz" for k, v in b.items()))
    if res.get("stage1"):
        print("\n4. Stage 1's closed loops (nominal J_tip), means over the steps:")
        for c, rows in res["stage1_summary"].items():
            for label, m in rows.items():
                print(f"  {c:12} {label:24} rise {m['rise_s']:.3f} s, overshoot {m['overshoot_pct']:.1f} %, "
                      f"RMS err {m['rms_err_deg']:.2f} deg, |final| {m['final_err_deg']:.3f} deg, "
                      f"max current {m['max_current_A']:.3f} A")
        for label, ms in res["stage1"]["loops"].items():
            for m in ms:
                print(f"    {label:24} {m['controller']:12} {m['file']:30} rise {m['rise_s']:.3f} overshoot "
                      f"{m['overshoot_pct']:5.1f} settle {m['settling_s']:.2f} rms {m['rms_err_deg']:.2f} "
                      f"final {m['final_err_deg']:+.3f} max|i| {m['max_current_A']:.3f}")


def plot(d: Path, runs: dict, traces: dict) -> None:
    """Motor 1's current spectrum per run: measured, the model without and with the
    chains (the hub loop's peak, 13.2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import signal

    names = {"fsf": "2011 FSF", "psf": "2011 PSF", "ctu_fsf": "2026 CTU FSF"}
    keys = [k for k in names if (k, "chains") in traces]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.4), squeeze=False, sharey=True)
    for ax, rk in zip(axes[0], keys):
        dt = float(runs[rk]["t"][1] - runs[rk]["t"][0])
        for y, label, style in ((runs[rk]["Im1_A"], "measured", "k-"), (traces[(rk, "no chains")], "no chains", "C0-"),
                                (traces[(rk, "chains")], "chains", "C3-")):
            fr, pxx = signal.welch(y - np.mean(y), fs=1.0 / dt, nperseg=1024)
            ax.semilogy(fr, np.sqrt(pxx), style, lw=1.0, label=label)
        ax.axvspan(*HUB_LOOP_BAND, color="0.9", zorder=0)
        ax.set_xlim(0, 100)
        ax.set_title(names[rk], fontsize=10)
        ax.set_xlabel("frequency (Hz)")
    axes[0][0].set_ylabel("motor 1 current, amplitude density (A/sqrt(Hz))")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    d.mkdir(parents=True, exist_ok=True)
    fig.savefig(d / "rig_chains_current.png", dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--quick", action="store_true",
                    help="parts 1 and 2, and one stage-1 segment per law (no two-stage time runs)")
    ap.add_argument("--runs", default="fsf,psf,ctu_fsf", help="the two-stage time runs (default: all three)")
    ap.add_argument("--plot-dir", type=Path, help="draw rig_chains_current.png there (needs matplotlib)")
    args = ap.parse_args()
    base = q.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir() or not (q.data_dir() / ts.RUNS["fsf"]).is_file():
        print(f"measurements not found under {q.data_dir()} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    t_start = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - t_start:6.0f} s] {msg}", file=sys.stderr)

    p = q.params()
    segs = s1.segments(base, args.quick)
    runs = {k: q.read_twostage(q.data_dir() / f) for k, f in ts.RUNS.items()}
    trs = {k: ts.transitions(r) for k, r in runs.items()}
    res: dict = {"rate_filter": rate_filter_check(s1.segments(base, False))}
    log("rate filter checked")
    res["measured_modes"] = measured_modes(runs, trs)
    res["loop_modes"] = loop_modes(p)
    res["delay_scan"] = delay_scan(p)
    log("loop modes")
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        res["stage1"] = stage1_runs(p, segs, tmp, log)
        res["stage1_summary"] = stage1_summary(res["stage1"])
        if not args.quick:
            traces: dict = {}
            res["twostage"] = twostage_runs(p, runs, trs, tmp, [r for r in args.runs.split(",") if r], log, traces)
            if args.plot_dir:
                plot(args.plot_dir, runs, traces)
    res["wall_s"] = time.time() - t_start
    report(res)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=float) + "\n")
    log("done")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
