#!/usr/bin/env python3
"""flexarm against Exudyn (a general flexible-multibody code, PyPI `exudyn`) on the
same arm, at equal accuracy: the tip error of each against the converged
geometrically exact reference (benches/exudyn_reference.py converge), against the
CPU time of each, and the speed ratio at equal error.

    python benches/exudyn_reference.py converge --case free      # the reference, first
    python benches/exudyn_peer.py [--case free] [--repeat 3] [--extra KEY=VALUE ...] [--modes 2,4,6,8]
                                  [--json FILE] [--markdown FILE] [--figure FILE.png]

- flexarm: the case as a scenario (benches/paper-free.toml's arm, the case's
  initial state and torques: benches/axial_gap.py's `flexarm_scenario`) through
  `flexarm.Simulator(sc).run()` with the 500 Hz log the error is measured on;
  modes 2, 4, 6, 8 (`--modes`) and `rk853` at rtol 1e-6, 1e-8, 1e-10 (atol = rtol / 100).
  `--extra arm.link2.axial_shortening=true` adds a scenario key to every flexarm
  run (issue 30's key, once it exists).
- Exudyn: ANCF cable elements and fixed steps (benches/exudyn_reference.py's model,
  its fastest settings: modified Newton stopped on a 1e-12 m increment, sparse
  solver, one thread), 4 to 32
  elements and 1e-4 to 1.25e-5 s, its sensor at the same 500 Hz.
- error: max over the run of |tip - tip_ref| (m), tip_ref the converged Exudyn run.
- time: CPU seconds of the process (time.process_time) around the call that
  integrates: `Simulator.run()` (flexarm's integration runs on the calling thread,
  GIL released) and `exudyn.SolveDynamic` (model built before the clock starts); `--repeat` rounds, interleaved (every configuration of
  both codes once per round, the order turned each round so that load changes hit
  all alike), medians.
- equal accuracy: for each error level in LEVELS, each code's cheapest
  configuration whose error is at or below it, and the ratio of their CPU times.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import axial_gap as ag  # noqa: E402
import exudyn_reference as er  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
LEVELS = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7)
FLEXARM_MODES = (2, 4, 6, 8)
FLEXARM_RTOL = (1e-6, 1e-8, 1e-10)
EXUDYN = ((4, 1e-4), (8, 1e-4), (8, 5e-5), (16, 5e-5), (16, 2.5e-5), (32, 2.5e-5), (32, 1.25e-5))


def parse_value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


class FlexarmCase:
    def __init__(self, case: er.Case, modes: int, rtol: float, extra: dict):
        import flexarm  # noqa: PLC0415

        self.label = f"flexarm {modes} modes rtol {rtol:g}"
        self.sc = ag.flexarm_scenario(case, modes, rtol, rtol / 100, extra)
        tau = case.tau
        self.law = (lambda s: tau) if tau != (0.0, 0.0) else None
        self.flexarm = flexarm
        self.config = {"code": "flexarm", "modes": modes, "rtol": rtol}

    def run(self):
        sim = (self.flexarm.Simulator(self.sc, controller=self.law) if self.law
               else self.flexarm.Simulator(self.sc))
        c0 = time.process_time()
        log = sim.run()
        cpu = time.process_time() - c0
        return np.column_stack([log["t"], log["tip"]]), cpu


class ExudynCase:
    def __init__(self, case: er.Case, elements: int, step: float):
        self.label = f"Exudyn {elements} elements step {step:g}"
        self.case, self.elements, self.step = case, elements, step
        self.p = er.arm_params()
        self.config = {"code": "exudyn", "elements": elements, "step": step}

    def run(self):
        import exudyn as exu  # noqa: PLC0415

        _, mbs, tip = er.build(self.p, self.case, self.elements)
        ss = er._settings(self.case, self.case.duration, self.step, 1.0, "increment", er.NEWTON_TOL)
        c0 = time.process_time()
        ok = exu.SolveDynamic(mbs, ss, solverType=er._solver_type("index2"))
        cpu = time.process_time() - c0
        if not ok:
            raise RuntimeError(self.label)
        data = mbs.GetSensorStoredData(tip)
        t = data[:, 0]
        k = np.round(t / er.SAMPLE)
        keep = np.abs(t - k * er.SAMPLE) < 1e-9
        _, first = np.unique(k[keep], return_index=True)
        return np.column_stack([k[keep][first] * er.SAMPLE, data[keep][first, 1:3]]), cpu


def cheapest(rows: list[dict], code: str, level: float) -> dict | None:
    ok = [r for r in rows if r["code"] == code and r["error_m"] <= level]
    return min(ok, key=lambda r: r["cpu_s"]) if ok else None


def machine() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def markdown(result: dict) -> str:
    rows = result["rows"]
    out = [f"Case `{result['case']}`, reference {result['reference']}, {result['repeat']} interleaved rounds, "
           f"median CPU seconds, {result['machine']}, {result['date']}.", "",
           "| configuration | max tip error (m) | CPU (s) |", "| --- | --- | --- |"]
    for r in sorted(rows, key=lambda r: (r["code"], r["cpu_s"])):
        out.append(f"| {r['label']} | {r['error_m']:.2e} | {r['cpu_s']:.4f} |")
    out += ["", "| error at most (m) | flexarm: cheapest | CPU (s) | Exudyn: cheapest | CPU (s) | Exudyn / flexarm |",
            "| --- | --- | --- | --- | --- | --- |"]
    for lv in result["levels"]:
        f, e = lv["flexarm"], lv["exudyn"]
        fs = f"{f['label']} | {f['cpu_s']:.4f}" if f else "none reaches it | -"
        es = f"{e['label']} | {e['cpu_s']:.3f}" if e else "none reaches it | -"
        ratio = f"{e['cpu_s'] / f['cpu_s']:.0f}" if f and e else "-"
        out.append(f"| {lv['level']:g} | {fs} | {es} | {ratio} |")
    return "\n".join(out) + "\n"


def figure(result: dict, path: str) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7, 4.5))
    rows = result["rows"]
    for code, marker in (("flexarm", "o"), ("exudyn", "s")):
        rs = [r for r in rows if r["code"] == code]
        if code == "flexarm":
            for m in sorted({r["modes"] for r in rs}):
                sub = sorted((r for r in rs if r["modes"] == m), key=lambda r: r["cpu_s"])
                ax.loglog([r["cpu_s"] for r in sub], [r["error_m"] for r in sub], marker=marker, ls="-",
                          label=f"flexarm, {m} modes (rtol 1e-6 to 1e-10)")
        else:
            for el in sorted({r["elements"] for r in rs}):
                sub = sorted((r for r in rs if r["elements"] == el), key=lambda r: r["cpu_s"])
                ax.loglog([r["cpu_s"] for r in sub], [r["error_m"] for r in sub], marker=marker, ls="--",
                          label=f"Exudyn, {el} ANCF elements")
    for lv in LEVELS:
        ax.axhline(lv, color="0.85", lw=0.6, zorder=0)
    ax.set_xlabel("CPU time for the run (s)")
    ax.set_ylabel("max |tip - exact tip| over the run (m)")
    ax.set_title(f"{result['case']}: accuracy against cost{result['extra_title']}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="free", choices=sorted(er.CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference", default=None, help="converged tip CSV (default out/axial/exudyn-CASE.csv)")
    ap.add_argument("--extra", action="append", default=[], help="KEY=VALUE scenario edit for every flexarm run")
    ap.add_argument("--modes", default=",".join(map(str, FLEXARM_MODES)),
                    help="flexarm's mode counts, comma-separated (default 2,4,6,8)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--markdown", default=None)
    ap.add_argument("--figure", default=None)
    args = ap.parse_args(argv)
    case = er.CASES[args.case]
    ref_path = Path(args.reference or ROOT / "out" / "axial" / f"exudyn-{args.case}.csv")
    ref = np.loadtxt(ref_path, delimiter=",", skiprows=1)
    extra = dict(kv.split("=", 1) for kv in args.extra)
    extra = {k: parse_value(v) for k, v in extra.items()}
    modes = [int(m) for m in args.modes.split(",")]
    cases = [FlexarmCase(case, m, r, extra) for m in modes for r in FLEXARM_RTOL]
    cases += [ExudynCase(case, el, st) for el, st in EXUDYN]
    cpu = {c.label: [] for c in cases}
    err: dict[str, float] = {}
    for rnd in range(args.repeat):
        k = rnd % len(cases)
        for c in cases[k:] + cases[:k]:
            tr, t = c.run()
            cpu[c.label].append(t)
            err[c.label] = float(ag.error(tr, ref).max())
        print(f"round {rnd + 1}/{args.repeat} done", file=sys.stderr, flush=True)
    rows = [{**c.config, "label": c.label, "error_m": err[c.label], "cpu_s": statistics.median(cpu[c.label]),
             "cpu_all_s": cpu[c.label]} for c in cases]
    levels = []
    for lv in LEVELS:
        f, e = cheapest(rows, "flexarm", lv), cheapest(rows, "exudyn", lv)
        levels.append({"level": lv, "flexarm": f, "exudyn": e,
                       "ratio": (e["cpu_s"] / f["cpu_s"]) if f and e else None})
    conv = ref_path.with_name(ref_path.stem + "-convergence.json")
    reference = "the converged Exudyn run"
    if conv.exists():
        r = json.loads(conv.read_text())["reference"]
        reference = f"Exudyn {r['elements']} elements, step {r['step']:g} s"
    result = {"case": args.case, "extra": extra, "extra_title": "".join(f", {k} = {v}" for k, v in extra.items()),
              "repeat": args.repeat, "reference": reference, "machine": machine(),
              "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "rows": rows, "levels": levels}
    text = markdown(result)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    if args.figure:
        figure(result, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
