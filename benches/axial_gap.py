#!/usr/bin/env python3
"""The gap between the assumed-modes models and the geometrically exact beam: the
tip of flexarm (today's model, key off, and with `arm.link2.geometric_stiffening`)
and of the independent reference (benches/axial_reference.py: without shortening,
with the Southwell term only, with the second-order shortening, with every velocity
term of the shortening) against the converged Exudyn reference
(benches/exudyn_reference.py converge), over the whole run.

    python benches/exudyn_reference.py converge --case free     # first (minutes)
    python benches/axial_gap.py [--case free,driven] [--modes 8] [--dir out/axial] [--figure FILE.png]

For each case it prints max over the run and the value at the end of |tip - tip_exudyn|
(m), and writes the errors over time (`gap-CASE.csv` in --dir). flexarm runs at
8 modes (rk853, rtol 1e-12, atol 1e-14: far below the errors measured; the table
shows the integration error, flexarm at rtol 1e-10 against 1e-12). The reference
runs at rtol 1e-10, atol 1e-12 (DOP853) and also at 12 modes (the modal truncation).
Reference trajectories are cached in --dir (`ref-CASE-KIN-N.npy`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import axial_reference as ar  # noqa: E402
import exudyn_reference as er  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "benches" / "paper-free.toml"


def flexarm_scenario(case: er.Case, modes: int, rtol: float, atol: float, extra: dict | None = None,
                     integrator: str = "rk853"):
    """benches/paper-free.toml with the case's initial state, `modes` modes and the
    tolerances; with torques a law held over one period of the whole run (so that
    no control period bounds the steps)."""
    import flexarm  # noqa: PLC0415

    q = [0.0] * modes
    q[: len(case.q)] = case.q
    edits = {"arm.link2.modes": modes, "initial.theta": list(case.theta), "initial.theta_dot": list(case.theta_dot),
             "initial.q": q, "initial.q_dot": [0.0] * modes, "sim.duration": case.duration,
             "sim.integrator": integrator, "sim.rtol": rtol, "sim.atol": atol, "sim.log_rate_hz": 1.0 / er.SAMPLE}
    if case.tau != (0.0, 0.0):
        edits.update({"controller.kind": "external", "controller.rate_hz": 1.0 / case.duration})
    edits.update(extra or {})
    return flexarm.Scenario.load(str(SCENARIO)).replace(edits)


def flexarm_tip(case: er.Case, modes: int = 8, rtol: float = 1e-12, atol: float = 1e-14,
                extra: dict | None = None) -> np.ndarray:
    import flexarm  # noqa: PLC0415

    sc = flexarm_scenario(case, modes, rtol, atol, extra)
    tau = case.tau
    law = (lambda s: tau) if tau != (0.0, 0.0) else None
    sim = flexarm.Simulator(sc, controller=law) if law else flexarm.Simulator(sc)
    log = sim.run()
    return np.column_stack([log["t"], log["tip"]])


def reference_tip(case: er.Case, kin: str, modes: int, cache: Path | None = None, rtol: float = 1e-10,
                  atol: float = 1e-12, curvature: bool = False) -> tuple[np.ndarray, float]:
    """Tip trajectory of the reference model (t, x, y) at the SAMPLE grid and its
    CPU seconds (0 when cached)."""
    tag = kin + ("-curvature" if curvature else "")
    path = cache / f"ref-{case.name}-{tag}-{modes}.npy" if cache else None
    if path and path.exists():
        return np.load(path), 0.0
    arm, a0, v0 = ar.ReferenceArm.from_scenario(SCENARIO, kin, modes, curvature=curvature)
    a0[:2], v0[:2] = case.theta, case.theta_dot
    a0[2:] = 0.0
    a0[2: 2 + len(case.q)] = case.q
    v0[2:] = 0.0
    t = np.linspace(0.0, case.duration, int(round(case.duration / er.SAMPLE)) + 1)
    c0 = time.process_time()
    sol = arm.simulate(a0, v0, case.duration, case.tau, t, rtol, atol)
    cpu = time.process_time() - c0
    out = np.column_stack([t, arm.tips(sol.y)])
    if path:
        np.save(path, out)
    return out, cpu


def error(tr: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """|tip - tip_ref| at the common sample times, m."""
    n = min(len(tr), len(ref))
    assert np.allclose(tr[:n, 0], ref[:n, 0], atol=1e-9), "sample times differ"
    return np.hypot(*(tr[:n, 1:] - ref[:n, 1:]).T)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="free,driven")
    ap.add_argument("--modes", type=int, default=8)
    ap.add_argument("--dir", default=str(ROOT / "out" / "axial"))
    ap.add_argument("--exudyn", default=None, help="the converged Exudyn tip CSV (default DIR/exudyn-CASE.csv)")
    ap.add_argument("--no-full", action="store_true", help="skip the reference's slow 'full' kinematics")
    ap.add_argument("--figure", default=None, help="PNG of the errors over time")
    args = ap.parse_args(argv)
    d = Path(args.dir)
    d.mkdir(parents=True, exist_ok=True)
    results = {}
    curves = {}
    for name in args.case.split(","):
        case = er.CASES[name]
        ex_path = Path(args.exudyn) if args.exudyn else d / f"exudyn-{name}.csv"
        ex = np.loadtxt(ex_path, delimiter=",", skiprows=1)
        rows = {}
        series = {"t": ex[:, 0]}

        def add(label, tr, cpu=None):
            e = error(tr, ex)
            rows[label] = {"max_m": float(e.max()), "end_m": float(e[-1]), "cpu_s": cpu}
            series[label] = e
            print(f"{name:7s} {label:42s} max {e.max():.3e} m  at the end {e[-1]:.3e} m", flush=True)

        add(f"flexarm, {args.modes} modes (today)", flexarm_tip(case, args.modes))
        add(f"flexarm, {args.modes} modes, rtol 1e-10", flexarm_tip(case, args.modes, 1e-10, 1e-12))
        add(f"flexarm, {args.modes} modes, geometric_stiffening",
            flexarm_tip(case, args.modes, extra={"arm.link2.geometric_stiffening": True}))
        kins = ["none", "stiffening", "second"] + ([] if args.no_full else ["full"])
        for kin in kins:
            tr, cpu = reference_tip(case, kin, args.modes, d)
            add(f"reference {kin}, {args.modes} modes", tr, cpu)
        tr, cpu = reference_tip(case, "second", 12, d)
        add("reference second, 12 modes", tr, cpu)
        if not args.no_full:
            tr, cpu = reference_tip(case, "full", args.modes, d, curvature=True)
            add(f"reference full + exact curvature, {args.modes} modes", tr, cpu)
        results[name] = rows
        curves[name] = series
        cols = list(series)
        np.savetxt(d / f"gap-{name}.csv", np.column_stack([series[c] for c in cols]), delimiter=",",
                   header=",".join(c.replace(",", ";") for c in cols), comments="", fmt="%.6e")
    (d / "gap.json").write_text(json.dumps(results, indent=1))
    if args.figure:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415

        fig, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4), squeeze=False)
        for ax, (name, series) in zip(axes[0], curves.items()):
            for label, e in series.items():
                if label == "t" or "rtol 1e-10" in label:
                    continue
                ax.semilogy(series["t"], np.maximum(e, 1e-10), label=label, lw=1)
            ax.axhline(3e-7, color="k", ls="--", lw=0.8)
            ax.set_title(f"{name}: |tip - tip of the exact beam (Exudyn)|")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("m")
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
