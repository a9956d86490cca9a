#!/usr/bin/env python3
"""Sweeps of the paper's closed loop (docs/controller.md, "Where it works").

Runs `flexarm run` on variants of examples/choi1998.toml (surface radius, control
rate, force set point, mode count, lambda form, controller) and prints one
markdown table row per run: touch time, settling time of both joints to 0.01 rad,
the final multiplier and normal force, the steady tip deflection and its ripple,
peak torques and the largest radius error in contact.

    python3 scripts/sweep.py [--bin target/release/flexarm] [--quick]
"""
import argparse, json, os, re, subprocess, sys, tempfile
import numpy as np
from mcap.reader import make_reader

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def variant(text, **keys):
    for k, v in keys.items():
        text, n = re.subn(rf"(?m)^{k} = .*$", f"{k} = {v}", text, count=1)
        if n == 0:
            text = text.replace("[controller]\n", f"[controller]\n{k} = {v}\n", 1)
    return text


def load(path):
    rows = {}
    with open(path, "rb") as f:
        for _, ch, msg in make_reader(f).iter_messages(topics=["/arm/state", "/arm/control", "/arm/contact"]):
            rows.setdefault(ch.topic, []).append(json.loads(msg.data))
    out = {}
    for topic, rs in rows.items():
        for k in rs[0]:
            out[topic.split("/")[-1] + "." + k] = np.array([r[k] for r in rs])
    return out


def metrics(log, summary):
    t = log["state.t"]
    th, thd = log["state.theta"], log["control.theta_desired"]
    err = np.abs(th - thd).max(axis=1)
    bad = np.where(err > 0.01)[0]
    settle = 0.0 if len(bad) == 0 else (t[bad[-1] + 1] if bad[-1] + 1 < len(t) else float("nan"))
    ic = log["contact.in_contact"]
    touch = t[np.argmax(ic)] if ic.any() else float("nan")
    late = t >= t[-1] - 3.0
    de = log["state.tip_deflection"]
    tau = log["control.tau"]
    re = log["contact.radius_error"]
    return {
        "touch_s": touch,
        "settle_s": settle,
        "lambda1": log["control.lambda"][-1, 0],
        "force_N": log["contact.normal_force"][-1],
        "deflection_mm": de[-1] * 1e3,
        "ripple_mm": (de[late].max() - de[late].min()) * 1e3,
        "tau1_peak": np.abs(tau[:, 0]).max(),
        "tau2_peak": np.abs(tau[:, 1]).max(),
        "radius_err_m": np.abs(re[ic]).max() if ic.any() else float("nan"),
        "in_contact_end": bool(ic[-1]),
        "status": summary.get("status", "?"),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "flexarm"))
    ap.add_argument("--quick", action="store_true", help="a few runs only")
    args = ap.parse_args()
    base = open(os.path.join(ROOT, "examples", "choi1998.toml")).read()
    cases = [("paper case", {})]
    cases += [(f"R = {r}", {"radius": r}) for r in ([0.4, 0.9] if args.quick else [0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95])]
    if not args.quick:
        # sim.dt (the largest step) may not exceed the control period.
        cases += [(f"rate {r} Hz", {"rate_hz": r, **({"dt": 1.0 / r} if r > 1000.0 else {})}) for r in [100.0, 200.0, 500.0, 2000.0, 0.0]]
        cases += [(f"lambda1* = {l}", {"lambda_desired": f"[{l}, 0.0]"}) for l in [0.25, 0.5, 2.0, 4.0]]
        cases += [(f"{n} modes", {"modes": n, "q": "[" + ", ".join(["0.0"] * n) + "]", "q_dot": "[" + ", ".join(["0.0"] * n) + "]"}) for n in [1, 3, 4]]
        z = lambda n: "[" + ", ".join(["0.0"] * n) + "]"
        cases += [("3 modes, R = 0.7", {"modes": 3, "q": z(3), "q_dot": z(3), "radius": 0.7})]
        cases += [("4 modes, 5 kHz", {"modes": 4, "q": z(4), "q_dot": z(4), "rate_hz": 5000.0, "dt": 2.0e-4})]
        cases += [("4 modes, continuous", {"modes": 4, "q": z(4), "q_dot": z(4), "rate_hz": 0.0})]
        cases += [("no velocity filter", {"velocity_filter_hz": 0.0}), ("no velocity filter, 3 modes", {"velocity_filter_hz": 0.0, "modes": 3, "q": z(3), "q_dot": z(3)})]
        cases += [("joint-2 damping 0", {"joint2_damping": 0.0}), ("joint-2 damping 0.5", {"joint2_damping": 0.5})]
        cases += [("cartesian lambda", {"lambda_form": '"cartesian"'}), ("compliant 1e5 N/m", {"model": '"compliant"'})]
        cases += [("theta1 rate 0.05 (printed)", {"theta1_desired": "{ offset = 0.0, rate = 0.05 }"})]
        cases += [("literal law", {"kind": '"hamiltonian-literal"'})]
    cols = ["touch_s", "settle_s", "lambda1", "force_N", "deflection_mm", "ripple_mm", "tau1_peak", "tau2_peak", "radius_err_m", "in_contact_end", "status"]
    print("| case | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, keys in cases:
            sc = os.path.join(tmp, "s.toml")
            open(sc, "w").write(variant(base, **{k: (str(v)) for k, v in keys.items()}))
            out = os.path.join(tmp, "s.mcap")
            p = subprocess.run([args.bin, "run", sc, "-o", out, "--force", "--json", "--encoding", "json"], capture_output=True, text=True)
            try:
                summary = json.loads(p.stdout)
            except json.JSONDecodeError:
                print(f"| {name} | " + p.stderr.strip().replace("\n", " ") + " |")
                continue
            if not os.path.exists(out):
                print(f"| {name} | no log: {p.stderr.strip()} |")
                continue
            m = metrics(load(out), summary)
            if summary.get("status") != "ok":
                m["status"] = "failed: " + str(summary.get("error"))[:80]
            cells = [f"{m[c]:.4g}" if isinstance(m[c], float) else str(m[c]) for c in cols]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
