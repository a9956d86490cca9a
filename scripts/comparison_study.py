#!/usr/bin/env python3
"""The comparison study of the force controllers on the paper's circle
(docs/comparison.md, "The study").

Builds variants of examples/choi1998.toml (by editing its text: one key per line,
in its table), runs `flexarm compare VARIANT.toml --controllers ... -o DIR --force`
for each, one case after another, reads DIR/comparison.csv and prints markdown
tables on stdout (also written to OUTDIR/study.md).

    FLEXARM_BIN=target/release/flexarm python3 scripts/comparison_study.py OUTDIR
        [--cases circle,force1,modes,tipmass,rate250,sweep] [--figures DIR]

FLEXARM_BIN is the flexarm binary (default `flexarm`, from PATH). --figures copies
the four overlay figures of the main case (OUTDIR/circle/*.png) to DIR, and
the wall's (OUTDIR/wall/*.png) to DIR/wall.

Cases:
  circle   the paper's circle, F* = 2.31 N and lambda1* = 1 N m (joint form), 15 s
  force1   the same at F* = 1 N, lambda1* = sqrt(3)/4 N m (1 N in the joint form)
  modes    arm.link2.modes = 1, 4, 8, damping_ratio 0 and 0.01, F* = 2.31 N, 15 s
  tipmass  arm.link2.tip_mass = 0.04 kg (doubled), F* = 2.31 N, 15 s
  rate250  controller.rate_hz = 250 (sim.dt 1 ms <= the 4 ms period), 15 s
  sweep    force-pi's force_integral_gain 0.5 .. 50 1/s, force-pi alone, 10 s
  diagnose the failing cases with one term changed (continuous law, no rate
           filter, a smaller joint-2 rate gain in the approach)
  wall     the paper's arm against the wall X = 0.7 m (free side inside), the
           tip sliding along +Y at 0.1 m/s from Y = -0.25 m, F* = 1 N, 8 s
  error5   the circle at F* = 1 N with controller.surface_error = 0.005 (every
           law believes R = 0.505 m on the plant's 0.5 m circle), 15 s
  wall5    the wall with controller.surface_error = 0.005 (the laws believe
           X = 0.705 m), 8 s
"""
import argparse, csv, json, math, os, re, shutil, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "examples", "choi1998.toml")
LAWS = ["hamiltonian", "hybrid", "impedance", "force-pi", "pd"]
F_STAR = 2.31
# lambda1 in the joint form that means 1 N at the undeformed arm on the circle
# (docs/comparison.md, "The set force": 1 N m asks for 4/sqrt(3) N)
LAMBDA_1N = math.sqrt(3.0) / 4.0
FORCE_PI_GAINS = [0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 50.0]


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def edit(text, keys):
    """Set each dotted key ("table.sub.key": value) in the TOML text: replace its
    line in its table, or add it at the end of the table, or add the table."""
    for dotted, value in keys.items():
        table, key = dotted.rsplit(".", 1)
        lines = text.split("\n")
        current, start, end, done = None, None, None, False
        for i, line in enumerate(lines):
            m = re.match(r"^\s*\[([^\[\]]+)\]\s*(#.*)?$", line)
            if m:
                if current == table:
                    end = i
                current = m.group(1).strip()
                if current == table:
                    start = i
                continue
            if current == table and re.match(rf"^\s*{re.escape(key)}\s*=", line):
                lines[i] = f"{key} = {toml_value(value)}"
                done = True
                break
        if not done:
            if start is None:
                lines += ["", f"[{table}]", f"{key} = {toml_value(value)}"]
            else:
                end = len(lines) if end is None else end
                j = end
                while j > start + 1 and lines[j - 1].strip() == "":
                    j -= 1
                lines.insert(j, f"{key} = {toml_value(value)}")
        text = "\n".join(lines)
    return text


def common(duration=15.0):
    return {
        "controller.force_desired": F_STAR,
        "controller.lambda_desired": [1.0, 0.0],
        "sim.duration": duration,
    }


def wall_keys():
    """The wall of tests/baselines.rs: 1 N (on a line the Hamiltonian law's
    multiplier is the force in newtons), 8 s."""
    return {
        "surface.shape": "line", "surface.point": [0.7, 0.0], "surface.normal": [1.0, 0.0],
        "surface.side": "inside", "initial.theta": [-1.26, 1.73],
        "controller.arc_length_desired.offset": -0.25, "controller.arc_length_desired.rate": 0.1,
        "controller.force_desired": 1.0, "controller.lambda_desired": [1.0, 0.0],
        "controller.lambda_form": "cartesian", "sim.duration": 8.0,
    }


def modes_keys(n, zeta):
    k = {"arm.link2.modes": n, "arm.link2.damping_ratio": zeta,
         "initial.q": [0.0] * n, "initial.q_dot": [0.0] * n}
    return k


def run_compare(binary, outdir, name, keys, laws, log):
    """Write the variant, run `flexarm compare` on it; return (rows, json, wall)."""
    d = os.path.join(outdir, name)
    os.makedirs(d, exist_ok=True)
    with open(BASE) as f:
        text = f.read()
    text = edit(text, keys)
    text = re.sub(r'(?m)^name = .*$', f'name = "choi1998-{name}"', text, count=1)
    path = os.path.join(d, f"{name}.toml")
    with open(path, "w") as f:
        f.write(text)
    cmd = [binary, "compare", path, "--controllers", ",".join(laws), "-o", d, "--force"]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    with open(os.path.join(d, "compare.out"), "w") as f:
        f.write(p.stdout)
        f.write(p.stderr)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit status {p.returncode}\n{p.stderr}")
    with open(os.path.join(d, "comparison.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(d, "comparison.json")) as f:
        js = json.load(f)
    print(f"{name}: {len(rows)} runs, {wall:.1f} s wall", file=sys.stderr)
    log.append((name, wall))
    return rows, js, wall


def run_linearize(binary, outdir, name, keys, law, at):
    """Write the variant with controller.kind = law, run `flexarm linearize
    VARIANT --at AT --json`; return (json or None, error message or None)."""
    d = os.path.join(outdir, "eigen")
    os.makedirs(d, exist_ok=True)
    with open(BASE) as f:
        text = f.read()
    text = edit(text, {**keys, "controller.kind": law})
    path = os.path.join(d, f"{name}-{law}.toml")
    with open(path, "w") as f:
        f.write(text)
    cmd = [binary, "linearize", path, "--at", repr(at), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode == 0:
        return json.loads(p.stdout), None
    if p.returncode == 1:
        msg = p.stderr.strip().split(": ", 2)[-1]
        return None, msg
    sys.exit(f"{' '.join(cmd)}: exit status {p.returncode}\n{p.stderr}")


def eigen_row(label, law, js, err):
    """case, law, t, contact, spectral radius, the largest multiplier (real or the
    pair's f and zeta), the least damped oscillatory pair (f, zeta), verdict."""
    if js is None:
        short = err
        m = re.search(r"stopped at t = ([0-9.]+) s", err or "")
        if m:
            short = f"run failed at {float(m.group(1)):.4g} s"
        elif "crossed a contact event" in (err or ""):
            short = "perturbation crosses a contact event"
        return [label, law, "-", "-", "-", "-", "-", short]
    ms = [m for m in js["multipliers"] if m["modulus"] > 0]
    top = ms[0]
    rho = js["spectral_radius"]
    largest = (f"{top['frequency_hz']:.3g} Hz, zeta {top['damping_ratio']:.3g}" if top["im"] != 0
               else f"real, {top['rate_re']:.3g} 1/s")
    pairs = [m for m in ms if m["im"] > 0]
    least = min(pairs, key=lambda m: m["damping_ratio"]) if pairs else None
    least_s = f"{least['frequency_hz']:.4g} Hz, zeta {least['damping_ratio']:.3g}" if least else "-"
    return [label, law, f"{js['t']:.4g}", js["contact"], f"{rho:.6f}", largest, least_s,
            "stable" if rho < 1.0 else "**unstable**"]


def num(row, key):
    v = row.get(key, "")
    return float(v) if v not in ("", None) else None


def fmt(v, digits=4):
    if v is None:
        return "-"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def short_status(row):
    s = row["status"]
    if s == "ok":
        return "ok"
    m = re.search(r"stopped at t = ([0-9.eE+-]+) s: (.*)", s)
    if m:
        why = m.group(2)
        why = re.sub(r"^diverged: ", "", why)
        return f"**failed at {float(m.group(1)):.3f} s** ({why})"
    return f"**{s}**"


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


MAIN_COLS = [
    ("first_touch_s", "first touch (s)"),
    ("impact_peak_n", "impact peak (N)"),
    ("lift_offs", "lift-offs"),
    ("lift_off_time_s", "time off (s)"),
    ("force_overshoot_pct", "overshoot (%)"),
    ("settling_time_s", "settling 5 % (s)"),
    ("steady_force_error_mean_n", "F err mean, last 3 s (N)"),
    ("steady_force_error_rms_n", "F err RMS, last 3 s (N)"),
    ("tracking_error_rms_m", "tracking RMS (m)"),
    ("tracking_error_max_m", "tracking max (m)"),
    ("constraint_drift_max_m", "drift max (m)"),
    ("tip_deflection_peak_mm", "deflection peak (mm)"),
    ("tip_deflection_ripple_mm", "ripple, last 3 s (mm)"),
    ("tau1_peak_nm", "peak tau1 (N m)"),
    ("tau2_peak_nm", "peak tau2 (N m)"),
    ("tau1_rms_nm", "RMS tau1 (N m)"),
    ("tau2_rms_nm", "RMS tau2 (N m)"),
]

ROBUST_COLS = [
    ("steady_force_error_mean_n", "F err mean, last 3 s (N)"),
    ("settling_time_s", "settling 5 % (s)"),
    ("tracking_error_rms_m", "tracking RMS (m)"),
    ("tip_deflection_ripple_mm", "ripple, last 3 s (mm)"),
    ("tip_deflection_peak_mm", "deflection peak (mm)"),
    ("lift_offs", "lift-offs"),
]


def main_table(rows):
    # transposed, as the text table of `flexarm compare`: one column per law
    header = ["figure"] + [r["controller"] for r in rows]
    body = [[label] + [fmt(num(r, k)) for r in rows] for k, label in MAIN_COLS]
    body.append(["status"] + [short_status(r) for r in rows])
    return table(header, body)


def robust_table(rows, cols=ROBUST_COLS, lead=None):
    lead = lead or []
    header = [h for h, _ in lead] + ["law", "status"] + [label for _, label in cols]
    body = []
    for r in rows:
        body.append([v for _, v in lead] + [r["controller"], short_status(r)]
                    + [fmt(num(r, k)) for k, _ in cols])
    return table(header, body)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("outdir")
    ap.add_argument("--cases", default="circle,force1,wall,error5,wall5,modes,tipmass,rate250,sweep,diagnose,eigen")
    ap.add_argument("--figures", help="copy the main case's four overlay PNGs here")
    a = ap.parse_args()
    binary = os.environ.get("FLEXARM_BIN", "flexarm")
    cases = a.cases.split(",")
    os.makedirs(a.outdir, exist_ok=True)
    log, md = [], []
    t_start = time.monotonic()

    def out(s=""):
        print(s)
        md.append(s)

    if "circle" in cases:
        rows, js, _ = run_compare(binary, a.outdir, "circle", common(), LAWS, log)
        sf = js["set_force"]
        out(f"## 1. The paper's circle, F* = {F_STAR} N, lambda1* = 1 N m (joint form: "
            f"{sf['hamiltonian_force_n']:.4g} N), 15 s")
        out()
        out(main_table(rows))
        out()
        if a.figures:
            os.makedirs(a.figures, exist_ok=True)
            for png in ["normal_force.png", "tracking_error.png", "tip_deflection.png", "torques.png"]:
                shutil.copy(os.path.join(a.outdir, "circle", png), os.path.join(a.figures, png))

    if "force1" in cases:
        keys = {**common(), "controller.force_desired": 1.0,
                "controller.lambda_desired": [round(LAMBDA_1N, 6), 0.0]}
        rows, js, _ = run_compare(binary, a.outdir, "force1", keys, LAWS, log)
        out(f"## 1b. The same at F* = 1 N, lambda1* = {round(LAMBDA_1N, 6)} N m "
            f"({js['set_force']['hamiltonian_force_n']:.4g} N), 15 s")
        out()
        cols = [("steady_force_error_mean_n", "F err mean, last 3 s (N)"),
                ("steady_force_error_rms_n", "F err RMS, last 3 s (N)"),
                ("settling_time_s", "settling 5 % (s)"),
                ("lift_offs", "lift-offs")]
        out(robust_table(rows, cols))
        out()

    if "wall" in cases:
        rows, _, _ = run_compare(binary, a.outdir, "wall", wall_keys(), LAWS, log)
        out("## 1c. The wall X = 0.7 m, sliding along +Y at 0.1 m/s, F* = 1 N, 8 s")
        out()
        out(main_table(rows))
        out()
        if a.figures:
            os.makedirs(os.path.join(a.figures, "wall"), exist_ok=True)
            for png in ["normal_force.png", "tracking_error.png", "tip_deflection.png", "torques.png"]:
                shutil.copy(os.path.join(a.outdir, "wall", png), os.path.join(a.figures, "wall", png))

    robust_cols = [("steady_force_error_mean_n", "F err mean, last 3 s (N)"),
                   ("settling_time_s", "settling 5 % (s)"),
                   ("tracking_error_rms_m", "tracking RMS (m)"),
                   ("lift_offs", "lift-offs"),
                   ("tau1_peak_nm", "peak tau1 (N m)"),
                   ("tau2_peak_nm", "peak tau2 (N m)")]
    if "error5" in cases:
        keys = {**common(), "controller.force_desired": 1.0,
                "controller.lambda_desired": [round(LAMBDA_1N, 6), 0.0],
                "controller.surface_error": 0.005}
        rows, _, _ = run_compare(binary, a.outdir, "error5", keys, LAWS, log)
        out("## 2a. A 5 mm surface error on the circle (believed R = 0.505 m), F* = 1 N, 15 s")
        out()
        out(robust_table(rows, robust_cols))
        out()

    if "wall5" in cases:
        keys = {**wall_keys(), "controller.surface_error": 0.005}
        rows, _, _ = run_compare(binary, a.outdir, "wall5", keys, LAWS, log)
        out("## 2a. A 5 mm surface error on the wall (believed X = 0.705 m), F* = 1 N, 8 s")
        out()
        out(robust_table(rows, robust_cols))
        out()

    if "modes" in cases:
        body = []
        for n in [1, 4, 8]:
            for zeta in [0.0, 0.01]:
                keys = {**common(), **modes_keys(n, zeta)}
                rows, _, _ = run_compare(binary, a.outdir, f"modes{n}-zeta{zeta:g}", keys, LAWS, log)
                body.append(robust_table(rows, lead=[("modes", str(n)), ("zeta", f"{zeta:g}")]))
        out("## 2b. Mode count and modal damping, F* = 2.31 N, 15 s")
        out()
        out(body[0])
        for b in body[1:]:
            out("\n".join(b.split("\n")[2:]))
        out()

    if "tipmass" in cases:
        keys = {**common(), "arm.link2.tip_mass": 0.04}
        rows, _, _ = run_compare(binary, a.outdir, "tipmass", keys, LAWS, log)
        out("## 2c. Tip mass doubled (0.04 kg), F* = 2.31 N, 15 s")
        out()
        out(robust_table(rows))
        out()

    if "rate250" in cases:
        keys = {**common(), "controller.rate_hz": 250.0}
        rows, _, _ = run_compare(binary, a.outdir, "rate250", keys, LAWS, log)
        out("## 2d. Controller at 250 Hz (sim.dt 1 ms), F* = 2.31 N, 15 s")
        out()
        out(robust_table(rows))
        out()

    if "sweep" in cases:
        body = []
        for g in FORCE_PI_GAINS:
            keys = {**common(10.0), "controller.force_pi.force_integral_gain": g}
            rows, js, _ = run_compare(binary, a.outdir, f"force-pi-ki{g:g}", keys, ["force-pi"], log)
            r = rows[0]
            ev = js["rows"][0].get("contact_events")
            body.append([f"{g:g}", f"{g / 34.29:.3g}", short_status(r),
                         fmt(num(r, "steady_force_error_mean_n")),
                         fmt(num(r, "steady_force_error_rms_n")),
                         fmt(num(r, "settling_time_s")),
                         fmt(num(r, "lift_offs")), str(ev) if ev is not None else "-",
                         fmt(num(r, "tip_deflection_ripple_mm")),
                         fmt(num(r, "tau2_peak_nm"))])
        out("## 3. force-pi's integral gain, F* = 2.31 N, 10 s")
        out()
        out(table(["ki (1/s)", "ki / omega1", "status", "F err mean, last 3 s (N)",
                   "F err RMS, last 3 s (N)", "settling 5 % (s)", "lift-offs",
                   "contact events", "ripple, last 3 s (mm)", "peak tau2 (N m)"], body))
        out()

    if "diagnose" in cases:
        # Which term makes the multi-mode and 250 Hz cases fail (docs/comparison.md)
        variants = [
            ("4 modes, zeta 0, rate_hz = 0 (continuous law)", "diag-m4-continuous",
             {**common(), **modes_keys(4, 0.0), "controller.rate_hz": 0.0}, ["hamiltonian"]),
            ("4 modes, zeta 0.01, velocity_filter_hz = 0 (no rate filter)", "diag-m4z1-nofilter",
             {**common(), **modes_keys(4, 0.01), "controller.velocity_filter_hz": 0.0}, ["hamiltonian"]),
            ("4 modes, zeta 0, kp = [5, 1, 5, 5] (approach joint-2 rate gain / 5)", "diag-m4-kp2",
             {**common(), **modes_keys(4, 0.0), "controller.kp": [5.0, 1.0, 5.0, 5.0]},
             ["hamiltonian", "hybrid", "force-pi"]),
            ("250 Hz, kp = [5, 1.25, 5, 5] (approach joint-2 rate gain / 4)", "diag-r250-kp2",
             {**common(), "controller.rate_hz": 250.0, "controller.kp": [5.0, 1.25, 5.0, 5.0]},
             ["hamiltonian", "hybrid", "force-pi"]),
            ("4 modes, zeta 0, hybrid.velocity_gain = 1", "diag-m4-hybrid-kv1",
             {**common(), **modes_keys(4, 0.0), "controller.hybrid.velocity_gain": 1.0}, ["hybrid"]),
            ("4 modes, zeta 0, hybrid.normal_damping = 0.1", "diag-m4-hybrid-nd",
             {**common(), **modes_keys(4, 0.0), "controller.hybrid.normal_damping": 0.1}, ["hybrid"]),
            ("4 modes, zeta 0, hybrid.force_ramp_time = 2", "diag-m4-hybrid-ramp2",
             {**common(), **modes_keys(4, 0.0), "controller.hybrid.force_ramp_time": 2.0}, ["hybrid"]),
        ]
        body = []
        cols = [("first_touch_s", "first touch (s)"),
                ("steady_force_error_mean_n", "F err mean, last 3 s (N)"),
                ("lift_offs", "lift-offs"),
                ("tip_deflection_peak_mm", "deflection peak (mm)")]
        for label, name, keys, laws in variants:
            rows, _, _ = run_compare(binary, a.outdir, name, keys, laws, log)
            t = robust_table(rows, cols, lead=[("variant", label)])
            body.append(t if not body else "\n".join(t.split("\n")[2:]))
        out("## Diagnosis: variants of the failing cases, F* = 2.31 N, 15 s")
        out()
        out("\n".join(body))
        out()

    if "eigen" in cases:
        # The linearised sampled loops (`flexarm linearize`): approach and contact.
        t0 = time.monotonic()
        variants = [("circle, 2 modes", "circle", common(), [1.0, 10.0]),
                    ("wall, 2 modes", "wall", wall_keys(), [1.0, 6.0])]
        for n in [4, 8]:
            for zeta in [0.0, 0.01]:
                variants.append((f"circle, {n} modes, zeta {zeta:g}", f"m{n}z{zeta:g}",
                                 {**common(), **modes_keys(n, zeta)}, [0.05, 10.0]))
        variants.append(("circle, 250 Hz", "r250", {**common(), "controller.rate_hz": 250.0}, [0.05, 10.0]))
        body = []
        for label, name, keys, times in variants:
            for law in LAWS:
                for at in times:
                    js, err = run_linearize(binary, a.outdir, name, keys, law, at)
                    body.append(eigen_row(label, law, js, err))
        out("## 4. The linearised sampled loops: one control period at a time of the run")
        out()
        out(table(["case", "law", "t (s)", "contact", "spectral radius", "largest multiplier",
                   "least damped pair", "verdict"], body))
        out()
        body = []
        for g in FORCE_PI_GAINS:
            keys = {**common(10.0), "controller.force_pi.force_integral_gain": g}
            row = None
            for at in [9.0, 4.0, 3.9, 3.8, 3.7]:
                js, err = run_linearize(binary, a.outdir, f"ki{g:g}", keys, "force-pi", at)
                if js is not None and js["contact"] == "rigid":
                    row = eigen_row(f"{g:g}", "force-pi", js, err)
                    break
            if row is None:
                row = [f"{g:g}", "force-pi", "-", "-", "-", "-", "-", "off the surface at 3.7, 3.8, 3.9, 4.0 s, failed before 9 s"]
            body.append(row)
        out("## 4b. force-pi's integral gain, linearised in contact")
        out()
        out(table(["ki (1/s)", "law", "t (s)", "contact", "spectral radius", "largest multiplier",
                   "least damped pair", "verdict"], body))
        out()
        log.append(("eigen", time.monotonic() - t0))

    total = time.monotonic() - t_start
    out(f"Wall time: {total:.1f} s in all ("
        + ", ".join(f"{n} {w:.1f} s" for n, w in log) + ").")
    with open(os.path.join(a.outdir, "study.md"), "w") as f:
        f.write("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
