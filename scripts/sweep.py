#!/usr/bin/env python3
"""Sweeps of the paper's closed loop (docs/controller.md, "Where it works").

Runs examples/choi1998.toml with one setting changed at a time (surface radius,
control rate, force set point, mode count, lambda form, controller) through
``flexarm.sweep`` (in process, on every core) and prints one markdown table row per
run: touch time, settling time of both joints to 0.01 rad, the final multiplier and
normal force, the steady tip deflection and its ripple, peak torques and the
largest radius error in contact. A run that fails is a row saying why.

    python3 scripts/sweep.py [--quick]

Needs the Python module (``pip install ./crates/flexarm-py``).
"""

import argparse
import math
import os
import sys

import numpy as np

import flexarm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def settle_s(log):
    """Time from which both joints stay within 0.01 rad of their references (NaN: never)."""
    t = log["t"]
    err = np.abs(log["theta"] - log["theta_desired"]).max(axis=1)
    bad = np.where(err > 0.01)[0]
    if len(bad) == 0:
        return 0.0
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else math.nan


def lambda1(log):
    return float(log["lambda"][-1, 0])


def deflection_mm(log):
    return float(log["tip_deflection"][-1] * 1e3)


def in_contact_end(log):
    return bool(log["in_contact"][-1])


def zeros(n):
    return [0.0] * n


def modes(n, **more):
    return {"arm.link2.modes": n, "initial.q": zeros(n), "initial.q_dot": zeros(n), **more}


def cases(quick):
    out = [("paper case", {})]
    out += [(f"R = {r}", {"surface.radius": r}) for r in ([0.4, 0.9] if quick else [0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95])]
    if quick:
        return out
    # sim.dt (the largest step) may not exceed the control period.
    out += [(f"rate {r} Hz", {"controller.rate_hz": r, **({"sim.dt": 1.0 / r} if r > 1000.0 else {})}) for r in [100.0, 200.0, 500.0, 2000.0, 0.0]]
    out += [(f"lambda1* = {v}", {"controller.lambda_desired": [v, 0.0]}) for v in [0.25, 0.5, 2.0, 4.0]]
    out += [(f"{n} modes", modes(n)) for n in [1, 3, 4]]
    out += [("3 modes, R = 0.7", modes(3, **{"surface.radius": 0.7}))]
    out += [("4 modes, 5 kHz", modes(4, **{"controller.rate_hz": 5000.0, "sim.dt": 2.0e-4}))]
    out += [("4 modes, continuous", modes(4, **{"controller.rate_hz": 0.0}))]
    out += [("no velocity filter", {"controller.velocity_filter_hz": 0.0})]
    out += [("no velocity filter, 3 modes", modes(3, **{"controller.velocity_filter_hz": 0.0}))]
    out += [("joint-2 damping 0", {"controller.joint2_damping": 0.0}), ("joint-2 damping 0.5", {"controller.joint2_damping": 0.5})]
    out += [("cartesian lambda", {"controller.lambda_form": "cartesian"}), ("compliant 1e5 N/m", {"contact.model": "compliant"})]
    out += [("theta1 rate 0.05 (printed)", {"controller.theta1_desired": {"offset": 0.0, "rate": 0.05}})]
    out += [("literal law", {"controller.kind": "hamiltonian-literal"})]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a few runs only")
    args = ap.parse_args()
    base = flexarm.Scenario.load(os.path.join(ROOT, "examples", "choi1998.toml"))
    named = cases(args.quick)
    # Built-in metrics (computed in Rust) by name, the others from each run's log.
    metrics = [
        "first_touch_s",
        settle_s,
        lambda1,
        "normal_force_final_n",
        deflection_mm,
        "tip_deflection_ripple_mm",
        "tau1_peak_nm",
        "tau2_peak_nm",
        "radius_error_max_m",
        in_contact_end,
    ]
    res = flexarm.sweep(base, [p for _, p in named], metrics=metrics)
    # The table's columns (those of docs/reproduction.md), from the metrics.
    names = {
        "touch_s": "first_touch_s",
        "settle_s": "settle_s",
        "lambda1": "lambda1",
        "force_N": "normal_force_final_n",
        "deflection_mm": "deflection_mm",
        "ripple_mm": "tip_deflection_ripple_mm",
        "tau1_peak": "tau1_peak_nm",
        "tau2_peak": "tau2_peak_nm",
        "radius_err_m": "radius_error_max_m",
        "in_contact_end": "in_contact_end",
        "status": "status",
    }
    cols = list(names)
    print("| case | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for (name, _), row in zip(named, res):
        row = dict(row)
        if not row["ok"]:
            row["status"] = "failed: " + str(row["error"])[:80]
        elif row.get("beyond_linear_range"):
            row["status"] = "beyond the linear range"
        else:
            row["status"] = "ok"
        cells = [f"{row[names[c]]:.4g}" if isinstance(row[names[c]], float) else str(row[names[c]]) for c in cols]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
