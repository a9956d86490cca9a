#!/usr/bin/env python3
"""Monte-Carlo robustness study of the paper's controller (docs/sweeps.md, section 5).

1,000 runs of examples/choi1998.toml (the Hamiltonian law, 15 s, rk45) with four
parameters drawn at once from one seed:

- surface radius R, uniform on [0.40, 0.95] m (the circle about joint 1);
- tip mass m_t, uniform on [0.005, 0.10] kg (the paper: 0.02);
- Young's modulus E of link 2, uniform on [35, 105] GPa (the paper: 70; the
  beam's stiffness E I and its frequencies with it);
- set normal force F*, uniform on [0.5, 10] N (the paper's lambda1* = 1 is
  2.31 N on R = 0.5 m).

The Hamiltonian law's set point is a multiplier in the joint form,
lambda1* = |dg/dtheta2| F* / (2R) with g = X^2 + Y^2 - R^2 on the rigid arm with
the elbow on the circle, |dg/dtheta2| = 2 l1 l2 |sin theta2*| (docs/controller.md);
controller.force_desired = F* is set too, so that the force metrics measure
against it. A run "fails" when the simulation diverges, or when it ends outside
the 5 % band about F* (no settling time), or its tip is off the surface at the
end. Writes the table into docs/sweeps.md (between the study markers) and the
figure docs/figures/sweeps/failure_region.png.

    python3 scripts/robustness_study.py [--runs 1000] [--seed 2026]

Needs the Python module, matplotlib and pyarrow (for the Parquet file it keeps
in /tmp).
"""

import argparse
import math
import os
import sys
import time

import numpy as np

import flexarm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOC = os.path.join(ROOT, "docs", "sweeps.md")
FIG = os.path.join(ROOT, "docs", "figures", "sweeps", "failure_region.png")
BEGIN, END = "<!-- robustness-study:begin -->", "<!-- robustness-study:end -->"

RANGES = {
    "surface.radius": (0.40, 0.95),
    "arm.link2.tip_mass": (0.005, 0.10),
    "arm.link2.youngs_modulus": (35e9, 105e9),
    "force": (0.5, 10.0),
}


def lambda_joint(force, radius, l1=0.5, l2=0.5):
    """The joint-form multiplier that asks for the normal force `force` on the
    circle of `radius` (rigid arm, elbow on the circle)."""
    c2 = (radius**2 - l1**2 - l2**2) / (2 * l1 * l2)
    s2 = math.sqrt(max(0.0, 1.0 - c2 * c2))
    return 2 * l1 * l2 * s2 * force / (2 * radius)


def in_contact_end(log):
    return bool(log["in_contact"][-1])


def params(n, seed):
    draws = flexarm.sample(n, {k: flexarm.uniform(*r) for k, r in RANGES.items()}, seed=seed)
    rows = []
    for d in draws:
        f, r = d.pop("force"), d["surface.radius"]
        rows.append({**d, "controller.force_desired": f, "controller.lambda_desired": [lambda_joint(f, r), 0.0]})
    return flexarm.Params(rows, draws.spec, seed=seed)


def verdict(row):
    if not row["ok"]:
        return "diverged"
    if row.get("beyond_linear_range"):
        # Finished, but with the beam model outside its validity: not a success.
        return "beyond the linear range"
    if not row["in_contact_end"]:
        return "off the surface"
    if row["settling_time_s"] is None:
        return "not settled"
    return "ok"


def fmt(x, digits=3):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def table(res, wall, threads):
    rows = res.rows
    v = [verdict(r) for r in rows]
    n = len(rows)
    out = []
    out.append(f"{n} runs, seed {res.seed}, {wall:.1f} s wall on {threads} threads ({n / wall:.1f} runs/s), "
               f"flexarm {res.version}, {time.strftime('%Y-%m-%d')}.")
    out.append("")
    out.append("| outcome | runs | share |")
    out.append("|---|---|---|")
    for k in ["ok", "not settled", "off the surface", "diverged"]:
        c = v.count(k)
        out.append(f"| {k} | {c} | {100 * c / n:.1f} % |")
    out.append("")
    # Failure rate per quarter of each parameter's range.
    out.append("Failure rate (any outcome but ok) per quarter of each range:")
    out.append("")
    out.append("| parameter | range | 1st quarter | 2nd | 3rd | 4th |")
    out.append("|---|---|---|---|---|---|")
    cols = {
        "surface.radius": ("R (m)", [r["surface.radius"] for r in rows]),
        "arm.link2.tip_mass": ("tip mass (kg)", [r["arm.link2.tip_mass"] for r in rows]),
        "arm.link2.youngs_modulus": ("E (GPa)", [r["arm.link2.youngs_modulus"] / 1e9 for r in rows]),
        "force": ("F* (N)", [r["controller.force_desired"] for r in rows]),
    }
    bad = np.array([x != "ok" for x in v])
    for key, (label, values) in cols.items():
        lo, hi = RANGES[key]
        if key == "arm.link2.youngs_modulus":
            lo, hi = lo / 1e9, hi / 1e9
        x = np.array(values)
        cells = []
        for q in range(4):
            a, b = lo + q * (hi - lo) / 4, lo + (q + 1) * (hi - lo) / 4
            m = (x >= a) & (x < b) if q < 3 else (x >= a) & (x <= b)
            cells.append(f"{100 * bad[m].mean():.0f} % of {m.sum()}" if m.any() else "-")
        out.append(f"| {label} | {lo:g} to {hi:g} | " + " | ".join(cells) + " |")
    out.append("")
    ok = [r for r, k in zip(rows, v) if k == "ok"]
    if ok:
        def pct(name, q):
            vals = [r[name] for r in ok if r[name] is not None]
            return fmt(float(np.percentile(vals, q))) if vals else "-"

        out.append(f"Over the {len(ok)} runs that are ok (median, 95th percentile):")
        out.append("")
        out.append("| metric | median | 95th percentile |")
        out.append("|---|---|---|")
        for name, label in [
            ("first_touch_s", "first touch (s)"),
            ("settling_time_s", "settling time, 5 % band (s)"),
            ("steady_force_error_rms_n", "steady force error RMS, last 3 s (N)"),
            ("tracking_error_max_m", "largest tracking error after the touch (m)"),
            ("tip_deflection_peak_mm", "tip deflection peak (mm)"),
            ("tip_deflection_ripple_mm", "tip deflection ripple, last 3 s (mm)"),
            ("tau1_peak_nm", "peak tau1 (N m)"),
            ("tau2_peak_nm", "peak tau2 (N m)"),
            ("radius_error_max_m", "largest radius error in contact (m)"),
            ("rhs_evals", "RHS evaluations"),
        ]:
            out.append(f"| {label} | {pct(name, 50)} | {pct(name, 95)} |")
        out.append("")
    failed = [(r, k) for r, k in zip(rows, v) if k != "ok"]
    if failed:
        out.append("The failed runs with the largest set force (up to 8):")
        out.append("")
        out.append("| run | R (m) | tip mass (kg) | E (GPa) | F* (N) | outcome | error |")
        out.append("|---|---|---|---|---|---|---|")
        for r, k in sorted(failed, key=lambda rk: -rk[0]["controller.force_desired"])[:8]:
            err = (r["error"] or "").replace("|", "/")[:90]
            out.append(
                f"| {r['run']} | {r['surface.radius']:.3f} | {r['arm.link2.tip_mass']:.3f} | "
                f"{r['arm.link2.youngs_modulus'] / 1e9:.1f} | {r['controller.force_desired']:.2f} | {k} | {err} |"
            )
        out.append("")
    return "\n".join(out)


def figure(res):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res.rows
    v = [verdict(r) for r in rows]
    colours = {"ok": "#2a9d8f", "not settled": "#e9c46a", "off the surface": "#f4a261", "diverged": "#e63946"}
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    pairs = [
        ("controller.force_desired", "arm.link2.tip_mass", "F* (N)", "tip mass (kg)"),
        ("controller.force_desired", "arm.link2.youngs_modulus", "F* (N)", "E (GPa)"),
        ("controller.force_desired", "surface.radius", "F* (N)", "R (m)"),
    ]
    for ax, (kx, ky, lx, ly) in zip(axes, pairs):
        for k, c in colours.items():
            pts = [(r[kx], r[ky] / (1e9 if "youngs" in ky else 1.0)) for r, vv in zip(rows, v) if vv == k]
            if pts:
                x, y = zip(*pts)
                ax.scatter(x, y, s=9, c=c, label=f"{k} ({len(pts)})", alpha=0.85, linewidths=0)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.suptitle(f"Paper controller, {len(rows)} Monte-Carlo runs (15 s each): outcome against the drawn parameters")
    os.makedirs(os.path.dirname(FIG), exist_ok=True)
    fig.savefig(FIG, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", default="/tmp/flexarm-robustness.parquet")
    args = ap.parse_args()
    base = flexarm.Scenario.load(os.path.join(ROOT, "examples", "choi1998.toml"))
    p = params(args.runs, args.seed)
    if os.path.exists(args.out):
        os.remove(args.out)
    t0 = time.perf_counter()
    res = flexarm.sweep(base, p, metrics=list(flexarm.metric_names()) + [in_contact_end], out=args.out)
    wall = time.perf_counter() - t0
    text = table(res, wall, os.cpu_count())
    print(text)
    figure(res)
    doc = open(DOC).read()
    i, j = doc.index(BEGIN) + len(BEGIN), doc.index(END)
    open(DOC, "w").write(doc[:i] + "\n" + text + "\n" + doc[j:])


if __name__ == "__main__":
    sys.exit(main())
