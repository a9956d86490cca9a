"""Stage 1 in closed loop with Coulomb friction at the hub (docs/validation.md
section 5, "the stalls"): the rig's three controllers (LQR at 500 Hz, LQG and
H-infinity at 100 Hz, as stage1_replay.py runs them) on the stage-1 model with
`arm.joint_coulomb` at the hub swept over a range of levels, against the measured
final errors of the 27 step segments. The measured H-infinity runs stall short of
the reference for seconds; viscous friction cannot do that, dry friction can.

The level is not in any source: the one whose H-infinity final error matches the
measured mean is reported as FITTED, beside the others, with what it does to the
LQR and LQG runs (which the level must not spoil: it is one hub, one drive).

Usage: python scripts/validation/stage1_coulomb.py [--levels 0,0.3,...] [--json out.json]
       [--plot docs/figures/validation/stage1_coulomb.png] [--plot-levels 0,0.6,1.5]
(about 4 minutes: 27 segments x 7 levels; needs scipy, and matplotlib for the plot)
Reads the data from the directory $FLEXARM_VALIDATION_DIR names (docs/validation.md).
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
import stage1_replay as s1  # noqa: E402

#: The regularisation speed of the Coulomb law (rad/s): under a torque of half
#: the friction level the hub creeps at 5.5e-5 rad/s, 0.013 deg over a 4 s segment.
COULOMB_SPEED = 1e-4


def with_coulomb(toml0: str, c: float) -> str:
    line = next(ln for ln in toml0.splitlines() if ln.startswith("joint_damping"))
    return toml0.replace(line, f"{line}\njoint_coulomb = [0.0, {c!r}]\njoint_coulomb_speed = {COULOMB_SPEED!r}", 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", default="0,0.3,0.6,1.0,1.5,2.0,3.0", help="hub Coulomb levels, N m (link side)")
    ap.add_argument("--plot-levels", default="0,0.6,1.5", help="the levels drawn (among --levels)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot", type=Path)
    args = ap.parse_args()
    base = q.data_dir() / "ctu2026_stage2locked"
    if not base.is_dir():
        print(f"measurements not found: {base} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    levels = [float(v) for v in args.levels.split(",")]
    p = q.params()
    ktg = p["drive1"]["Ktg_Nm_A"]["value"]
    segs = s1.segments(base, quick=False)
    ctrls = s1.controllers(p)
    measured = {c: [abs(s1.step_metrics(seg["t"], seg["theta11"], seg["ref"])["final_err_deg"]) for _, seg in ss]
                for c, ss in segs.items()}
    rows = []
    traces = {}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        toml0 = s1.base_toml(p, p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"][0])  # nominal J_tip
        for c_level in levels:
            toml_c = with_coulomb(toml0, c_level)
            row = {"coulomb_Nm": c_level, "J_tip": "nominal"}
            for c, ss in segs.items():
                fin, rise = [], []
                for name, seg in ss:
                    cl = s1.closed_loop_run(toml_c, ctrls[c], seg, tmp, f"c{c_level}_{c}_{name[:-4]}", ktg)
                    m = s1.step_metrics(seg["t"], cl["hub"], seg["ref"])
                    fin.append(abs(m["final_err_deg"]))
                    rise.append(m["rise_s"])
                    if "_10deg" in name and "neg" not in name:
                        traces[(c_level, c)] = (seg, cl)
                finite = [r for r in rise if np.isfinite(r)]
                row[c] = {"final_abs_err_deg_mean": float(np.mean(fin)),
                          "rise_s_median": float(np.median(finite)) if finite else float("nan")}
            rows.append(row)
            print(f"Coulomb {c_level:.2f} N m: " + ", ".join(
                f"{c} |final err| {row[c]['final_abs_err_deg_mean']:.3f} deg (measured {np.mean(measured[c]):.3f})"
                for c in segs), flush=True)
    hinf_meas = float(np.mean(measured["hinf"]))
    # The level whose H-infinity mean |final error| is nearest the measured one,
    # interpolated linearly between the two levels that bracket it.
    e = np.array([r["hinf"]["final_abs_err_deg_mean"] for r in rows])
    lv = np.array(levels)
    fitted = float("nan")
    for i in range(len(lv) - 1):
        if (e[i] - hinf_meas) * (e[i + 1] - hinf_meas) <= 0 and e[i + 1] != e[i]:
            fitted = float(lv[i] + (hinf_meas - e[i]) * (lv[i + 1] - lv[i]) / (e[i + 1] - e[i]))
            break
    out = {"levels": rows, "measured_final_abs_err_deg_mean": {c: float(np.mean(v)) for c, v in measured.items()},
           "FITTED_coulomb_Nm": fitted, "coulomb_speed": COULOMB_SPEED}
    print(f"FITTED: the H-infinity runs' measured mean |final error| {hinf_meas:.3f} deg is met at "
          f"{fitted:.3f} N m (interpolated)")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    if args.plot:
        plot(args.plot, traces, [float(v) for v in args.plot_levels.split(",")])
    return 0


def plot(path: Path, traces: dict, levels: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ctrls = sorted({c for _, c in traces})
    fig, axes = plt.subplots(1, len(ctrls), figsize=(5 * len(ctrls), 3.6), sharey=True)
    for ax, c in zip(np.atleast_1d(axes), ctrls):
        seg = next(v[0] for (lv, cc), v in traces.items() if cc == c)
        t = seg["t"]
        ax.plot(t, np.degrees(seg["theta11"]), "k", lw=1.6, label="measured")
        ax.plot(t, np.degrees(seg["ref"]), "k:", lw=0.8, label="reference")
        for lv in levels:
            if (lv, c) in traces:
                ax.plot(t, np.degrees(traces[(lv, c)][1]["hub"]), lw=0.9, label=f"model, {lv:g} N m")
        ax.set_title(f"{c}: hub angle, +10 deg step")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("deg")
    np.atleast_1d(axes)[-1].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
