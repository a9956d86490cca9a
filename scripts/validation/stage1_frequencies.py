"""Comparison 1 (docs/validation.md): the ringing frequency of the Quanser 2DSFL's
stage 1, stage 2 locked, against flexarm's model of it.

Measured: the recorded (2 Hz-filtered) deflection angle theta12 after each step
of the ctu2026_stage2locked runs (3 controllers x 9 steps), its frequency by
zero crossings (with hysteresis) and by a damped-sinusoid fit, from the end of
the reference's ramp to the end of the 4 s segment.

Model: stage 1 as a single flexible link on a driven hub (flexarm's link 2 on
joint 2, joint 1 locked), its tip body the stage-2 assembly; the first flexible
mode with the hub held (both joints locked) and free (hub inertia J11, viscous
friction B11), from Model.linearize(locked=...). Closed-loop ringing of a
collocated hub controller lies between the two (the clamped frequency is the
infinitely stiff controller's, the free one the zero-gain controller's).

Also the same model's simulated ringing through the rig's filter, to show the
filter does not move it: a free vibration with the hub held, its strain-gauge
angle filtered at the log rate, measured with the same estimators.

Usage: python scripts/validation/stage1_frequencies.py [--json out.json] [--plot out.png]
Reads the data from the directory $FLEXARM_VALIDATION_DIR names (docs/validation.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quanser_2dsfl as q  # noqa: E402

CONTROLLERS = ("lqr_quanser", "lqg", "hinf")


def measured_ringing(path: Path) -> dict | None:
    """Ringing of theta12 after the step of one segment file; None without a step.

    The step's forced part (the deflection pulses of the hub's acceleration and
    deceleration, a heavily damped closed-loop response) is left out: the window
    starts 1 s after the reference's ramp ends and runs to the segment's end (at
    least 1.9 s), the deflection taken about its mean. Zero crossings count with
    a hysteresis of 0.3 standard deviations of the window; the damped-sine fit
    covers the whole window."""
    from scipy.io import loadmat

    d = loadmat(path)
    t = np.ravel(d["time"])
    ref = np.asarray(d["X1_ref"])[:, 0]
    th12 = np.asarray(d["X1_meas"])[:, 1]
    moving = np.nonzero(np.abs(np.diff(ref)) > 1e-12)[0]
    if len(moving) == 0:
        return None
    i0 = moving[-1] + 1  # end of the reference's ramp
    i1 = i0 + int(round(1.0 / (t[1] - t[0])))
    tt, y = t[i1:], th12[i1:]
    y = y - y.mean()
    peak = float(np.abs(y).max())
    f_zc, n_zc = q.zero_crossing_frequency(tt, y, threshold=0.3 * float(np.std(y)))
    fit = q.damped_sine_fit(tt, y, f_zc if np.isfinite(f_zc) else 1.8)
    return {"file": path.name, "step_deg": float(np.degrees(ref[-1] - ref[0])), "t_ramp_end": float(t[i0]),
            "t_window": float(t[i1]), "peak_deg": float(np.degrees(peak)), "f_zero_crossings_hz": f_zc,
            "crossings": n_zc, "f_fit_hz": fit["f"], "zeta_fit": fit["zeta"], "params": fit.get("params"),
            "fit_rms_residual_over_rms": fit["rms_residual"] / fit["rms"] if fit["rms"] > 0 else float("nan")}


def simulated_filtered_ringing(toml: str, dt: float = 0.002) -> dict:
    """The hub-held model's free vibration (first mode excited), its strain-gauge
    angle through the rig's filter: the frequency the estimators see."""
    import flexarm

    model = flexarm.Model(flexarm.Scenario.from_toml(toml))
    lin = model.linearize(np.zeros(model.dof), np.zeros(model.dof), [0.0, 0.0], locked=(True, True))
    a_mat = np.asarray(lin["A"])
    c_mat = np.asarray(lin["C"])
    # The gauge angle is not among the linearisation's outputs: it is linear in q,
    # read it with the model's own strain_gauge_angle on unit modal amplitudes.
    states = lin["states"]
    x0 = np.zeros(a_mat.shape[0])
    x0[states.index("q1")] = 1e-3
    from scipy.linalg import expm

    phi = expm(a_mat * dt)
    n = 2000
    xs = np.empty((n, len(x0)))
    x = x0
    for k in range(n):
        xs[k] = x
        x = phi @ x
    del c_mat
    nmodes = model.dof - 2
    qi = [states.index(f"q{j + 1}") for j in range(nmodes)]
    gauge = np.array([_gauge_per_mode(toml, j, nmodes) for j in range(nmodes)])
    sg = xs[:, qi] @ gauge
    t = dt * np.arange(n)
    yf = q.deflection_filter(sg, dt)
    # Judged like the measurement: after the filter's own transient (0.5 s).
    k0 = int(0.5 / dt)
    f_raw, _ = q.zero_crossing_frequency(t, sg)
    f_filt, _ = q.zero_crossing_frequency(t[k0:], yf[k0:])
    return {"f_raw_zero_crossings_hz": f_raw, "f_filtered_zero_crossings_hz": f_filt,
            "filter_gain_at_ringing": float(np.abs(yf[k0:]).max() / np.abs(sg[k0:]).max()),
            "t": t.tolist(), "raw": sg.tolist(), "filtered": yf.tolist()}


def _gauge_per_mode(toml: str, j: int, n: int) -> float:
    """(l/3) phi_j''(x_g) from a one-step Simulator with q = e_j (Sensors)."""
    import flexarm

    q0 = ", ".join("1e-3" if k == j else "0.0" for k in range(n))
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(toml + f"[initial]\nq = [{q0}]\n"))
    return float(sim.sensors().strain_gauge_angle) / 1e-3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the numbers here")
    ap.add_argument("--plot", type=Path, help="write the figure here (needs matplotlib)")
    args = ap.parse_args()
    base = q.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir():
        print(f"measurements not found: {base} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    p = q.params()

    rows = {}
    for c in CONTROLLERS:
        rows[c] = [r for f in sorted((base / c).glob("*_step_*.mat")) if (r := measured_ringing(f)) is not None]

    j_tip = p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"]
    length = p["link1"]["length_m"]["value"]
    cases = {}
    for label, jt in (("J12", j_tip[0]), ("J12_cad", j_tip[1])):
        cases[f"nominal ({label}: J_tip = {jt} kg m^2, l = {length} m, gauge at the clamp)"] = \
            q.stage1_frequencies(q.stage1_scenario_toml(p, tip_inertia=jt))
    # The hub free of friction too (B11 = 0): the upper end of the bracket.
    cases["hub free without friction (J12, B11 = 0)"] = \
        q.stage1_frequencies(q.stage1_scenario_toml(p, tip_inertia=j_tip[0], hub_friction=0.0))
    # Sensitivity to the clamp length the sources leave open: the strip reaching
    # c m behind the gauge (gauge at x_g = c). Not fitted: three values shown.
    for c in (0.01, 0.02):
        cases[f"clamp {c * 100:.0f} cm behind the gauge (J12, l = {length + c:.3f} m)"] = \
            q.stage1_frequencies(q.stage1_scenario_toml(p, tip_inertia=j_tip[0], length=length + c, gauge_position=c))
    # ...and to the assumed steel density (beam mass 15 g against a 1.58 kg tip body).
    p_light = json.loads(json.dumps(p))
    p_light["material"]["density_kg_m3"]["value"] = 0.5 * p["material"]["density_kg_m3"]["value"]
    cases["half the assumed density (J12)"] = q.stage1_frequencies(q.stage1_scenario_toml(p_light, tip_inertia=j_tip[0]))

    # FITTED, labelled as such: the tip body's rotary inertia that puts the hub-held
    # frequency on the measured mean (all controllers, damped-sine fits).
    from scipy.optimize import brentq

    f_meas = float(np.mean([r["f_fit_hz"] for rs in rows.values() for r in rs]))
    def held(jt: float) -> float:
        return q.stage1_frequencies(q.stage1_scenario_toml(p, tip_inertia=jt))["hub_held"]["f_hz"]
    jt_fit = brentq(lambda jt: held(jt) - f_meas, 0.03, 0.2, xtol=1e-5)
    cases[f"FITTED J_tip = {jt_fit:.4f} kg m^2 (hub held on the measured {f_meas:.3f} Hz)"] = \
        q.stage1_frequencies(q.stage1_scenario_toml(p, tip_inertia=jt_fit))
    for v in cases.values():
        for k in ("hub_held", "hub_free"):
            v[k]["f_damped_hz"] = v[k]["f_hz"] * np.sqrt(max(0.0, 1.0 - v[k]["zeta"] ** 2))
    sim = simulated_filtered_ringing(q.stage1_scenario_toml(p, tip_inertia=j_tip[0]))

    print("Measured ringing of theta12 after each step (filtered as recorded):")
    print(f"{'controller':12} {'file':32} {'step':>6} {'peak':>6} {'f_zc':>6} {'n':>3} {'f_fit':>6} {'zeta':>6} {'res':>5}")
    summary = {}
    for c, rs in rows.items():
        for r in rs:
            print(f"{c:12} {r['file']:32} {r['step_deg']:6.1f} {r['peak_deg']:6.3f} {r['f_zero_crossings_hz']:6.3f} "
                  f"{r['crossings']:3d} {r['f_fit_hz']:6.3f} {r['zeta_fit']:6.3f} {r['fit_rms_residual_over_rms']:5.2f}")
        fz = np.array([r["f_zero_crossings_hz"] for r in rs])
        ff = np.array([r["f_fit_hz"] for r in rs])
        fz, ff = fz[np.isfinite(fz)], ff[np.isfinite(ff)]
        summary[c] = {"steps": len(rs), "f_zc_mean": float(fz.mean()), "f_zc_std": float(fz.std(ddof=1)),
                      "f_zc_min": float(fz.min()), "f_zc_max": float(fz.max()),
                      "f_fit_mean": float(ff.mean()), "f_fit_std": float(ff.std(ddof=1))}
        s = summary[c]
        print(f"  {c}: zero crossings {s['f_zc_mean']:.3f} +- {s['f_zc_std']:.3f} Hz "
              f"(range {s['f_zc_min']:.3f}..{s['f_zc_max']:.3f}), fit {s['f_fit_mean']:.3f} +- {s['f_fit_std']:.3f} Hz")
    print("\nModel (first flexible mode; natural frequency, damping ratio, damped frequency):")
    for name, v in cases.items():
        h, f = v["hub_held"], v["hub_free"]
        print(f"  {name}:\n    hub held {h['f_hz']:.3f} Hz (2nd mode {h['f2_hz']:.1f} Hz); "
              f"hub free {f['f_hz']:.3f} Hz, zeta {f['zeta']:.3f}, damped {f['f_damped_hz']:.3f} Hz")
    print(f"\nModel's hub-held ringing through the rig's filter: raw {sim['f_raw_zero_crossings_hz']:.4f} Hz, "
          f"filtered {sim['f_filtered_zero_crossings_hz']:.4f} Hz, amplitude x{sim['filter_gain_at_ringing']:.3f}")

    if args.json:
        out = {"measured": rows, "summary": summary, "model": cases,
               "simulated_filtered": {k: v for k, v in sim.items() if k not in ("t", "raw", "filtered")}}
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    if args.plot:
        plot(args.plot, rows, cases, sim, base)
    return 0


def plot(path: Path, rows: dict, cases: dict, sim: dict, base: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.io import loadmat

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [1.2, 1]})
    marks = {"lqr_quanser": "o", "lqg": "s", "hinf": "^"}
    for i, (c, rs) in enumerate(rows.items()):
        x = i + np.linspace(-0.25, 0.25, len(rs))
        ax.plot(x, [r["f_zero_crossings_hz"] for r in rs], marks[c], mfc="none", color="C0",
                label="measured, zero crossings" if i == 0 else None)
        ax.plot(x, [r["f_fit_hz"] for r in rs], marks[c], color="C1", ms=4,
                label="measured, damped-sine fit" if i == 0 else None)
    def case(prefix: str) -> dict:
        return next(v for k, v in cases.items() if k.startswith(prefix))

    lines = [
        (case("nominal (J12:")["hub_held"]["f_hz"], "C2", "-", "model, hub held, J_tip from J12"),
        (case("nominal (J12_cad")["hub_held"]["f_hz"], "C2", "--", "model, hub held, J_tip from J12_cad"),
        (case("nominal (J12:")["hub_free"]["f_damped_hz"], "C3", "-", "model, hub free with B11 (damped), J12"),
        (case("hub free without")["hub_free"]["f_hz"], "C3", ":", "model, hub free, B11 = 0, J12"),
        (case("FITTED")["hub_held"]["f_hz"], "k", "-.", "model, hub held, FITTED J_tip"),
    ]
    for f, col, ls, lab in lines:
        ax.axhline(f, color=col, ls=ls, lw=1.2, label=f"{lab}: {f:.3f} Hz")
    ax.set_xticks(range(len(rows)), list(rows))
    ax.set_ylabel("first-mode ringing frequency (Hz)")
    ax.set_title("Stage 1, stage 2 locked: measured vs model")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)

    f = sorted((base / "lqg").glob("*_step_5deg_*.mat"))[0]
    r = measured_ringing(f)
    d = loadmat(f)
    t = np.ravel(d["time"])
    y = np.degrees(np.asarray(d["X1_meas"])[:, 1])
    k = t >= r["t_window"]
    tw, yw = t[k], y[k] - y[k].mean()
    bx.plot(tw, yw, color="C0", lw=1.5, label=f"measured theta12 (filtered), lqg/{f.name}")
    c, a, sigma, fr, phi = r["params"]
    tt = tw - tw[0]
    bx.plot(tw, np.degrees(c + a * np.exp(-sigma * tt) * np.sin(2 * np.pi * fr * tt + phi)), color="C1", lw=1,
            label=f"damped-sine fit: {fr:.3f} Hz")
    fm = case("nominal (J12:")["hub_held"]["f_hz"]
    bx.plot(tw, np.degrees(c + a * np.exp(-sigma * tt) * np.sin(2 * np.pi * fm * tt + phi)), color="C2", lw=1, ls="--",
            label=f"same start and envelope at the model's hub-held {fm:.3f} Hz")
    bx.set_xlabel("t (s)")
    bx.set_ylabel("deflection angle about its mean (deg)")
    bx.set_title("The ringing after one step (window of section 3)")
    bx.legend(fontsize=7, loc="lower right")
    bx.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
