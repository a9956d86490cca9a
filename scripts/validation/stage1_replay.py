"""Comparison 2 for stage 1 alone (docs/validation.md, section 5): the Quanser
2DSFL's stage 1, stage 2 locked, against flexarm's model of it in time.

(a) Replay: the measured hub angle theta11 of each step segment imposed on the
model's hub (joint 2; joint 1 held) by a stiff servo (controller.kind = "servo"),
the model's strain-gauge angle through the rig's 2 Hz filter (applied here, in the
comparison, as in section 2) against the measured theta12: normalised RMS error,
correlation, first peak after the step.

(b) Closed loop: the rig's controllers (orr_controllers.mat: lqg_ss, hinf_ss;
the Quanser LQR gains K1 from params_2dsfl.json) as controller.kind =
"state-space" on the model, at 100 Hz, with the current through [actuator]
(Ktg1 = 8.925 N m/A, 0.9 A; the LQR at the rig's 500 Hz), against the measured hub response: rise time,
overshoot, settling time, RMS error.

Both with the nominal tip inertia (J12: 0.1060 kg m^2) and, labelled FITTED, the
fitted J_tip = 0.083 kg m^2 of section 3.

Usage: python scripts/validation/stage1_replay.py [--json out.json] [--plot-dir docs/figures/validation]
       [--quick] (one step per controller) [--sensitivity] (section 6's table)
Reads the data from the directory $FLEXARM_VALIDATION_DIR names (docs/validation.md);
writes the angle files and scenarios to a temporary directory only.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quanser_2dsfl as q  # noqa: E402

CONTROLLERS = ("lqr_quanser", "lqg", "hinf")
J_FITTED = 0.083
#: The servo of the replay: hub (joint 2) at 30 Hz, critically damped, on the
#: hub's own inertia J11; sampled at 2 kHz (omega T = 0.094).
SERVO_HZ = 30.0
SERVO_RATE_HZ = 2000.0
#: Joint 1 is held by a stand-in link-1 inertia this large (kg m^2).
HELD_INERTIA = 1e6
#: The measured hub angle is smoothed (zero-phase Butterworth, 4th order) before
#: it becomes the servo's reference: the encoder's 1.5e-5 rad steps would give the
#: reference's rate steps of 0.008 rad/s at 500 Hz.
SMOOTH_HZ = 20.0
CURRENT_LIMIT = 0.9


def load_segment(path: Path) -> dict:
    from scipy.io import loadmat

    d = loadmat(path)
    x = np.asarray(d["X1_meas"], dtype=float)
    return {"t": np.ravel(d["time"]).astype(float), "theta11": x[:, 0], "theta12": x[:, 1],
            "rate11": x[:, 2], "rate12": x[:, 3], "ref": np.asarray(d["X1_ref"], dtype=float)[:, 0]}


def base_toml(p: dict, tip_inertia: float, overrides: dict | None = None) -> str:
    """The stage-1 model of section 3 with joint 1 held by a large link-1 inertia."""
    o = dict(overrides or {})
    length = o.get("length")
    gauge = o.get("gauge_position", 0.0)
    pp = json.loads(json.dumps(p))
    if "density" in o:
        pp["material"]["density_kg_m3"]["value"] = o["density"]
    if "E_scale" in o:
        pp["material"]["E_Pa"]["value"] *= o["E_scale"]
    toml = q.stage1_scenario_toml(pp, tip_inertia=tip_inertia, length=length, gauge_position=gauge)
    toml = toml.replace("inertia = 0.0\n", f"inertia = {HELD_INERTIA!r}\n", 1)
    # Drop [controller] and [sim]: set by the callers.
    return toml[: toml.index("[controller]")]


def servo_run(toml0: str, seg: dict, tmp: Path, tag: str) -> dict:
    import flexarm
    from scipy import signal

    t = seg["t"]
    dt = t[1] - t[0]
    b, a = signal.butter(4, SMOOTH_HZ, fs=1.0 / dt)
    ref = signal.filtfilt(b, a, seg["theta11"])
    path = tmp / f"{tag}.csv"
    with open(path, "w") as f:
        f.write("t,theta1,theta2\n")
        for tk, r in zip(t, ref):
            f.write(f"{float(tk)!r},0,{float(r)!r}\n")
    j11 = q.params()["drive1"]["J11_hub_kgm2"]["value"]
    w = 2 * np.pi * SERVO_HZ
    kp, kd = j11 * w * w, 2.0 * j11 * w
    rate0 = float((ref[1] - ref[0]) / dt)
    toml = toml0 + f"""
[controller]
kind = "servo"
rate_hz = {SERVO_RATE_HZ}
[controller.servo]
reference = "{path}"
stiffness = [0.0, {float(kp)!r}]
damping = [0.0, {float(kd)!r}]
[initial]
theta = [0.0, {float(ref[0])!r}]
theta_dot = [0.0, {rate0!r}]
[sim]
duration = {float(t[-1])!r}
log_rate_hz = {float(1.0 / dt)!r}
"""
    log = flexarm.Simulator(flexarm.Scenario.from_toml(toml)).run()
    ts = np.asarray(log["t"])
    th2 = np.interp(t, ts, np.asarray(log["theta"])[:, 1])
    sg = np.interp(t, ts, np.asarray(log["strain_gauge_angle"]))
    return {"hub": th2, "gauge": sg, "gauge_filtered": q.deflection_filter(sg, dt), "reference": ref,
            "kp": kp, "kd": kd}


def step_window(seg: dict) -> tuple[int, int]:
    """First and last index of the reference's ramp."""
    moving = np.nonzero(np.abs(np.diff(seg["ref"])) > 1e-12)[0]
    return int(moving[0]), int(moving[-1] + 1)


def first_peak(t: np.ndarray, y: np.ndarray, i0: int, span: float = 2.0) -> tuple[float, float]:
    """The first peak of y after index i0 (the ramp's start), about its value at
    i0: the first local extremum whose magnitude is at least half the largest
    within `span` s. Returns (value, time after i0)."""
    dt = t[1] - t[0]
    w = y[i0:min(len(y), i0 + int(span / dt))] - y[i0]
    big = 0.5 * np.abs(w).max()
    dw = np.diff(w)
    for k in range(1, len(w) - 1):
        if abs(w[k]) >= big and dw[k - 1] * dw[k] <= 0 and abs(w[k]) >= abs(w[k - 1]):
            return float(w[k]), float(k * dt)
    k = int(np.argmax(np.abs(w)))
    return float(w[k]), float(k * dt)


def replay_metrics(seg: dict, sim: dict) -> dict:
    t, m, s = seg["t"], seg["theta12"], sim["gauge_filtered"]
    i0, _ = step_window(seg)
    e = s - m
    pm, tm = first_peak(t, m, i0)
    ps, ts = first_peak(t, s, i0)
    step = abs(seg["ref"][-1] - seg["ref"][0])
    # The ringing's frequency 1 s after the ramp's end, by zero crossings as in section 3.
    _, i1 = step_window(seg)
    k = slice(i1 + int(round(1.0 / (t[1] - t[0]))), None)
    f_ring = {}
    for name, y in (("meas", m), ("sim", s)):
        yy = y[k] - y[k].mean()
        f_ring[name] = q.zero_crossing_frequency(t[k], yy, threshold=0.3 * float(np.std(yy)))[0]
    return {"f_ring_meas_hz": f_ring["meas"], "f_ring_sim_hz": f_ring["sim"],
            "nrms": float(np.sqrt(np.mean(e ** 2)) / np.sqrt(np.mean((m - m.mean()) ** 2))),
            "corr": float(np.corrcoef(m, s)[0, 1]),
            "peak_meas_deg": np.degrees(pm), "peak_sim_deg": np.degrees(ps), "peak_ratio": ps / pm if pm else float("nan"),
            "peak_t_meas": tm, "peak_t_sim": ts,
            "servo_max_err_deg": float(np.degrees(np.max(np.abs(sim["hub"] - sim["reference"])))),
            "servo_err_over_step": float(np.max(np.abs(sim["hub"] - sim["reference"])) / step) if step else float("nan")}


def controllers(p: dict) -> dict:
    """The rig's controllers as [controller.state_space] tables (TOML text)."""
    from scipy.io import loadmat

    o = loadmat(q.data_dir() / "ctu2026_stage2locked" / "orr_controllers.mat")
    ins = '["theta2", "gauge_filtered", "theta2_dot", "gauge_rate_filtered", "ref_theta2", "zero", "zero", "zero"]'
    out = {}
    for name, key in (("lqg", "lqg_ss"), ("hinf", "hinf_ss")):
        c = o[key][0, 0]
        out[name] = {m: np.asarray(c[m], dtype=float) for m in "ABCD"}
        out[name]["inputs"] = ins
        out[name]["rate_hz"] = 1.0 / float(np.ravel(o["Ts_ctrl"])[0])  # 100 Hz
    k1 = np.asarray(p["controller_quanser_lqr"]["K1"], dtype=float)
    # Im = -K1 (X - X_ref), X_ref = [ref, 0, 0, 0]: a static gain on
    # [X; ref] (no controller state).
    out["lqr_quanser"] = {"A": np.zeros((0, 0)), "B": np.zeros((0, 5)), "C": np.zeros((1, 0)),
                          "D": np.concatenate([-k1, [k1[0]]])[None, :],
                          "inputs": '["theta2", "gauge_filtered", "theta2_dot", "gauge_rate_filtered", "ref_theta2"]',
                          # Quanser's continuous LQR design runs at the rig's 500 Hz; at 100 Hz
                          # its hub-rate gain (K1[2] Ktg1 = 19.5 N m s/rad on the 0.064 kg m^2
                          # hub) would be unstable (kd T / J = 3.1 > 2).
                          "rate_hz": 500.0}
    return out


def mat(x: np.ndarray) -> str:
    if x.shape[0] == 0:
        return "[]"
    return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in x) + "]"


def closed_loop_run(toml0: str, ctrl: dict, seg: dict, tmp: Path, tag: str, ktg: float,
                    chains: dict | None = None) -> dict:
    """The rig's controller `ctrl` on the model from the segment's start. Without
    `chains` the law reads the true hub angle and rate and only the current is
    clipped (section 5); with `chains` (`quanser_2dsfl.rig_chains`: encoder
    counts, the 40 Hz differenced hub rate, the current limit, the computation
    delay) it reads and drives through flexarm's sensor and actuator chains
    (section 13)."""
    import flexarm

    t = seg["t"]
    dt = t[1] - t[0]
    path = tmp / f"{tag}_ref.csv"
    with open(path, "w") as f:
        f.write("t,theta1,theta2\n")
        for tk, r in zip(t, seg["ref"]):
            f.write(f"{float(tk)!r},0,{float(r)!r}\n")
    # The controller's state at rest at the segment's start: x = A x + B u0 and
    # C x + D u0 = 0 (no current) for the constant input of the plant at rest at
    # the previous level, by least squares (the H-infinity law has an integrator,
    # so I - A is singular; the output condition fixes its state).
    a, b = ctrl["A"], ctrl["B"]
    th0 = float(seg["ref"][0])
    n = a.shape[0]
    m = b.shape[1]
    u0 = np.zeros(m)
    u0[0] = th0
    u0[4] = th0
    if n:
        lhs = np.vstack([np.eye(n) - a, ctrl["C"]])
        rhs = np.concatenate([b @ u0, -ctrl["D"] @ u0])
        x0 = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    else:
        x0 = np.zeros(0)
    x0_line = f"initial_state = [{', '.join(repr(float(v)) for v in x0)}]\n" if n else ""
    if chains is None:
        loop = f"""
[actuator]
torque_constant = [1.0, {ktg!r}]
current_limit = [1.0, {CURRENT_LIMIT!r}]
"""
    else:
        loop = "\n" + q.to_toml({k: chains[k] for k in ("sensors", "actuator")})
    toml = toml0 + loop + f"""
[controller]
kind = "state-space"
rate_hz = {ctrl["rate_hz"]!r}
[controller.state_space]
a = {mat(a)}
b = {mat(b)}
c = {mat(ctrl["C"]) if n else "[[]]"}
d = {mat(ctrl["D"])}
inputs = {ctrl["inputs"]}
joints = [2]
reference = "{path}"
{x0_line}
[initial]
theta = [0.0, {float(seg["theta11"][0])!r}]
[sim]
duration = {float(t[-1])!r}
log_rate_hz = {float(1.0 / dt)!r}
"""
    log = flexarm.Simulator(flexarm.Scenario.from_toml(toml)).run()
    ts = np.asarray(log["t"])
    th2 = np.interp(t, ts, np.asarray(log["theta"])[:, 1])
    sg = np.interp(t, ts, np.asarray(log["strain_gauge_angle"]))
    tau = np.interp(t, ts, np.asarray(log["tau"])[:, 1])
    out = {"hub": th2, "gauge_filtered": q.deflection_filter(sg, dt), "current": tau / ktg}
    if chains is not None:
        # What the law read (the encoder's counts, the differenced, filtered rate)
        # and whether the clip acted, from the log's measured columns.
        out["hub_measured"] = np.interp(t, ts, np.asarray(log["theta_measured"])[:, 1])
        out["rate_measured"] = np.interp(t, ts, np.asarray(log["theta_dot_measured"])[:, 1])
        lim = chains["actuator"]["current_limit"][1] * ktg
        out["saturated"] = bool(np.any(np.abs(np.asarray(log["tau"])[:, 1]) >= lim * (1 - 1e-12)))
    return out


def step_metrics(t: np.ndarray, y: np.ndarray, ref: np.ndarray) -> dict:
    """Rise time (10..90 % of the step, from the ramp's start), overshoot (% of
    the step), 2 % settling time (from the ramp's start; NaN if it never
    settles), RMS error against the reference after the ramp's start."""
    r0, r1 = ref[0], ref[-1]
    step = r1 - r0
    moving = np.nonzero(np.abs(np.diff(ref)) > 1e-12)[0]
    i0 = int(moving[0])
    z = (y - r0) / step
    after = np.arange(len(y)) >= i0
    try:
        t10 = t[np.nonzero(after & (z >= 0.1))[0][0]]
        t90 = t[np.nonzero(after & (z >= 0.9))[0][0]]
        rise = float(t90 - t10)
    except IndexError:
        rise = float("nan")
    over = float(100.0 * max(0.0, z[after].max() - 1.0))
    out = np.nonzero(after & (np.abs(z - 1.0) > 0.02))[0]
    settle = float(t[out[-1] + 1] - t[i0]) if len(out) and out[-1] + 1 < len(t) else (0.0 if not len(out) else float("nan"))
    rms = float(np.degrees(np.sqrt(np.mean((y[after] - ref[after]) ** 2))))
    return {"rise_s": rise, "overshoot_pct": over, "settling_s": settle, "rms_err_deg": rms,
            "final_err_deg": float(np.degrees(y[-1] - r1))}


def segments(base: Path, quick: bool) -> dict:
    out = {}
    for c in CONTROLLERS:
        files = [f for f in sorted((base / c).glob("*_step_*.mat"))]
        segs = []
        for f in files:
            s = load_segment(f)
            if np.all(np.abs(np.diff(s["ref"])) <= 1e-12):
                continue
            segs.append((f.name, s))
        if quick:
            segs = [x for x in segs if "_10deg" in x[0] and "neg" not in x[0]][:1]
        out[c] = segs
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot-dir", type=Path)
    ap.add_argument("--quick", action="store_true", help="one step (+10 deg) per controller")
    ap.add_argument("--sensitivity", action="store_true", help="section 6's one-at-a-time table")
    args = ap.parse_args()
    base = q.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir():
        print(f"measurements not found: {base} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    p = q.params()
    j_nom = p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0]
    ktg = p["drive1"]["Ktg_Nm_A"]["value"]
    segs = segments(base, args.quick)
    ctrls = controllers(p)
    results: dict = {"replay": {}, "closed_loop": {}, "measured": {}}
    traces: dict = {}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        for label, jt in (("nominal", j_nom), ("FITTED", J_FITTED)):
            toml0 = base_toml(p, jt)
            rr, cr = [], []
            for c, ss in segs.items():
                for name, seg in ss:
                    tag = f"{label}_{c}_{name[:-4]}"
                    sim = servo_run(toml0, seg, tmp, tag)
                    r = replay_metrics(seg, sim)
                    r.update({"controller": c, "file": name, "step_deg": float(np.degrees(seg["ref"][-1] - seg["ref"][0]))})
                    rr.append(r)
                    cl = closed_loop_run(toml0, ctrls[c], seg, tmp, tag, ktg)
                    m = step_metrics(seg["t"], cl["hub"], seg["ref"])
                    m.update({"controller": c, "file": name, "max_current_A": float(np.max(np.abs(cl["current"]))),
                              "saturated": bool(np.max(np.abs(cl["current"])) >= CURRENT_LIMIT - 1e-9)})
                    cr.append(m)
                    if label == "nominal":
                        results["measured"].setdefault(c, []).append(
                            dict(step_metrics(seg["t"], seg["theta11"], seg["ref"]), file=name))
                    traces[(label, c, name)] = (seg, sim, cl)
            results["replay"][label] = rr
            results["closed_loop"][label] = cr
        if args.sensitivity:
            results["sensitivity"] = sensitivity(p, segs, ctrls, tmp, ktg, j_nom)
    report(results)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    if args.plot_dir:
        plot(args.plot_dir, traces)
    return 0


def sensitivity(p: dict, segs: dict, ctrls: dict, tmp: Path, ktg: float, j_nom: float) -> list:
    """One-at-a-time perturbations: first (hub-held) frequency, mean replay NRMS
    over one step per controller (+10 deg), LQG closed-loop overshoot on that step."""
    l = p["link1"]["length_m"]["value"]
    rho = p["material"]["density_kg_m3"]["value"]
    cases = [("nominal", {}, j_nom),
             ("density -20 %", {"density": 0.8 * rho}, j_nom), ("density +20 %", {"density": 1.2 * rho}, j_nom),
             ("gauge 1 cm from the clamp", {"gauge_position": 0.01}, j_nom),
             ("clamp 1 cm behind the gauge", {"length": l + 0.01, "gauge_position": 0.01}, j_nom),
             ("J_tip -10 %", {}, 0.9 * j_nom), ("J_tip +10 %", {}, 1.1 * j_nom),
             ("J_tip from J12_cad", {}, p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][1]),
             ("EI -10 %", {"E_scale": 0.9}, j_nom),
             # The sources' experimental strip stiffness: Ks1_exp = 27.0 against 3 EI / L = 39.957 N m/rad.
             ("EI x 27.0 / 39.957 (Ks1_exp)", {"E_scale": 27.0 / 39.957}, j_nom)]
    picks = {c: [x for x in ss if "_10deg" in x[0] and "neg" not in x[0]][:1] for c, ss in segs.items()}
    rows = []
    for name, o, jt in cases:
        toml0 = base_toml(p, jt, o)
        pp = json.loads(json.dumps(p))
        if "density" in o:
            pp["material"]["density_kg_m3"]["value"] = o["density"]
        if "E_scale" in o:
            pp["material"]["E_Pa"]["value"] *= o["E_scale"]
        full = q.stage1_scenario_toml(pp, tip_inertia=jt, length=o.get("length"), gauge_position=o.get("gauge_position", 0.0))
        f = q.stage1_frequencies(full)["hub_held"]["f_hz"]
        nr, pr, ov = [], [], None
        for c, pk in picks.items():
            for fname, seg in pk:
                sim = servo_run(toml0, seg, tmp, f"sens_{c}")
                rm = replay_metrics(seg, sim)
                nr.append(rm["nrms"])
                pr.append(rm["peak_ratio"])
                if c == "lqg":
                    cl = closed_loop_run(toml0, ctrls["lqg"], seg, tmp, "sens_cl", ktg)
                    ov = step_metrics(seg["t"], cl["hub"], seg["ref"])["overshoot_pct"]
        rows.append({"case": name, "f_held_hz": f, "replay_nrms_mean": float(np.mean(nr)),
                     "replay_peak_ratio_mean": float(np.mean(pr)), "lqg_overshoot_pct": ov})
    return rows


def report(res: dict) -> None:
    for label, rr in res["replay"].items():
        print(f"\nReplay ({label}): filtered gauge angle vs measured theta12")
        print(f"{'controller':12} {'file':30} {'step':>6} {'nrms':>6} {'corr':>6} {'pk meas':>8} {'pk sim':>8} "
              f"{'ratio':>6} {'t meas':>6} {'t sim':>6} {'servo err/step':>14}")
        for r in rr:
            print(f"{r['controller']:12} {r['file']:30} {r['step_deg']:6.1f} {r['nrms']:6.3f} {r['corr']:6.3f} "
                  f"{r['peak_meas_deg']:8.3f} {r['peak_sim_deg']:8.3f} {r['peak_ratio']:6.2f} {r['peak_t_meas']:6.3f} "
                  f"{r['peak_t_sim']:6.3f} {r['servo_err_over_step']:14.2e}")
        for c in CONTROLLERS:
            x = [r for r in rr if r["controller"] == c]
            if x:
                print(f"  {c}: nrms {np.mean([r['nrms'] for r in x]):.3f}, corr {np.mean([r['corr'] for r in x]):.3f}, "
                      f"peak ratio {np.mean([r['peak_ratio'] for r in x]):.2f}, ringing after the step: model "
                      f"{np.nanmean([r['f_ring_sim_hz'] for r in x]):.3f} Hz, measured {np.nanmean([r['f_ring_meas_hz'] for r in x]):.3f} Hz")
    print("\nMeasured hub response:")
    for c, ms in res["measured"].items():
        for m in ms:
            print(f"  {c:12} {m['file']:30} rise {m['rise_s']:.3f} s, overshoot {m['overshoot_pct']:5.1f} %, "
                  f"settling {m['settling_s']:.3f} s, rms err {m['rms_err_deg']:.3f} deg, final {m['final_err_deg']:+.3f} deg")
    for label, cr in res["closed_loop"].items():
        print(f"\nClosed loop ({label}) hub response on the model:")
        for m in cr:
            print(f"  {m['controller']:12} {m['file']:30} rise {m['rise_s']:.3f} s, overshoot {m['overshoot_pct']:5.1f} %, "
                  f"settling {m['settling_s']:.3f} s, rms err {m['rms_err_deg']:.3f} deg, final {m['final_err_deg']:+.3f} deg, "
                  f"max |i| {m['max_current_A']:.3f} A{' (saturated)' if m['saturated'] else ''}")
    if "sensitivity" in res:
        print("\nSensitivity (one at a time):")
        for r in res["sensitivity"]:
            print(f"  {r['case']:32} f_held {r['f_held_hz']:.3f} Hz, replay nrms {r['replay_nrms_mean']:.3f}, "
                  f"peak ratio {r['replay_peak_ratio_mean']:.2f}, "
                  f"lqg overshoot {r['lqg_overshoot_pct']:.1f} %")


def plot(d: Path, traces: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d.mkdir(parents=True, exist_ok=True)
    pick = [k for k in traces if "_10deg" in k[2] and "neg" not in k[2]]
    cs = [c for c in CONTROLLERS if any(k[1] == c for k in pick)]
    fig, axes = plt.subplots(2, len(cs), figsize=(5 * len(cs), 7), squeeze=False)
    for j, c in enumerate(cs):
        for label, ls in (("nominal", "-"), ("FITTED", "--")):
            k = next(k for k in pick if k[0] == label and k[1] == c)
            seg, sim, cl = traces[k]
            t = seg["t"]
            if label == "nominal":
                axes[0, j].plot(t, np.degrees(seg["theta12"]), "k", lw=1.5, label="measured theta12 (filtered)")
                axes[1, j].plot(t, np.degrees(seg["theta11"]), "k", lw=1.5, label="measured theta11")
                axes[1, j].plot(t, np.degrees(seg["ref"]), color="0.6", lw=1, label="reference")
            axes[0, j].plot(t, np.degrees(sim["gauge_filtered"]), color="C0", ls=ls, lw=1,
                            label=f"replay, model gauge filtered ({label})")
            axes[0, j].plot(t, np.degrees(cl["gauge_filtered"]), color="C3", ls=ls, lw=1,
                            label=f"closed loop, model gauge filtered ({label})")
            axes[1, j].plot(t, np.degrees(cl["hub"]), color="C3", ls=ls, lw=1, label=f"closed loop, model hub ({label})")
        axes[0, j].set_title(f"{c}: {k[2]}")
        axes[0, j].set_ylabel("deflection angle (deg)")
        axes[1, j].set_ylabel("hub angle (deg)")
        axes[1, j].set_xlabel("t (s)")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(d / "stage1_replay.png", dpi=100)


if __name__ == "__main__":
    sys.exit(main())
