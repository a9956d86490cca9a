#!/usr/bin/env python3
"""flexarm against the SciPy baseline at equal accuracy: the same tip error at the
end of the run against a tight reference, each code at its own tolerance.

    python benches/equal_accuracy.py [SCENARIO.toml] [--repeat N] [--cli BIN] [--json] [--out FILE]
    python benches/equal_accuracy.py --markdown FILE   # the docs' tables from --out FILE

Default scenario: benches/paper-free.toml (the paper's arm in free motion, 2 s,
zero torque). The study, in one process:
1. references: SciPy DOP853 at rtol 1e-13 (atol 1e-15) on the tuned NumPy model,
   and flexarm at rtol 1e-12 (atol 1e-14); their tip positions at the end must
   agree far below the errors measured, and DOP853's is the reference;
2. SciPy: solve_ivp(method="RK45") at the scenario's rtol and atol (1e-8, 1e-10),
   no max_step (free motion has nothing a step limit protects; `--scipy-max-step`
   puts one back), for each of the baseline's three writes of the right-hand side
   (benches/scipy_baseline.py: "first", "careful", "tuned"); the tip error
   |tip(T) - tip_ref(T)| of each and its RHS evaluations;
3. flexarm: the scenario's integrator at rtol from the scenario's down to 1/100 of
   it in steps of 10^(1/8), atol scaled with it (atol/rtol as in the scenario);
   the loosest rtol whose tip error, and that of every tighter rtol of the grid,
   is <= the smallest SciPy error of the three writes; the same search for SciPy's
   DOP853 (tuned write, rtol 1e-5 down to 1e-10);
4. times, interleaved in one process (the order turned each round so that load
   changes and cache effects hit every case alike), `--repeat` rounds, medians of
   thread CPU time (time.thread_time: flexarm runs on the calling thread with the
   GIL released) and of wall time: flexarm at the equal-accuracy rtol through
   `flexarm.Simulator(sc).run()` with one log row per run (log_rate_hz =
   1/duration: the cheapest call that integrates), the same with the scenario's
   500 Hz log, flexarm at the scenario's rtol, each SciPy write (solve_ivp RK45
   without t_eval or dense output), and SciPy's DOP853 on the tuned write at its
   equal-accuracy rtol (an 8th-order method needs fewer evaluations for the same
   error: what a researcher after speed would try next); with --cli BIN also
   `BIN run` on the equal-accuracy scenario (a child process: its CPU time, and
   the steps' own wall time from its --json summary);
5. the cost of one RHS evaluation of each write (at 256 states along the
   trajectory, interleaved, medians), and what solve_ivp adds per evaluation.

flexarm's own RHS is not reachable from Python: its per-evaluation cost is the
criterion bench `cargo bench --bench plant -- plant_rhs/2`; the run's time per
evaluation (integrator, control periods, log included) is printed here.
The numbers depend on the build: run it again after a change of the integrators.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scipy_baseline as sb  # noqa: E402  (benches/ is not a package)

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "benches" / "paper-free.toml"
REF_SCIPY = dict(method="DOP853", rtol=1e-13, atol=1e-15)
REF_FLEXARM = dict(rtol=1e-12, atol=1e-14)
# flexarm's rtol grid: the scenario's rtol times 10^(-k/8), k = 0..16.
GRID_STEPS = 16


def thread_clock(fn):
    """(result, thread CPU seconds, wall seconds) of fn()."""
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn()
    return out, time.thread_time() - c0, time.perf_counter() - w0


def scipy_final(arm: sb.Arm, sd: sb.SimData, method: str, rtol: float, atol: float,
                max_step: float = np.inf) -> tuple[np.ndarray, int, int]:
    """Final state [a; a_dot], RHS evaluations and steps of one solve_ivp run of the
    scenario's free motion (zero torque), no t_eval, no dense output."""
    y0 = np.concatenate([sd.a0, sd.v0])
    sol = solve_ivp(arm.rhs, (0.0, sd.duration), y0, method=method, rtol=rtol, atol=atol,
                    max_step=max_step, args=(np.zeros(2), None, None))
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol.y[:, -1], int(sol.nfev), int(sol.t.size - 1)


def flexarm_scenario(base, rtol: float, atol: float, log_rate_hz: float | None):
    """`base` (a flexarm.Scenario) with sim.rtol and sim.atol replaced, and
    sim.log_rate_hz unless None."""
    edits = {"sim.rtol": rtol, "sim.atol": atol}
    if log_rate_hz is not None:
        edits["sim.log_rate_hz"] = log_rate_hz
    return base.replace(edits)


def flexarm_final(flexarm, sc) -> tuple[np.ndarray, dict]:
    """Tip [X, Y] at the end (flexarm's model) and the work counters of one run."""
    sim = flexarm.Simulator(sc)
    sim.run()
    return np.asarray(flexarm.Model(sc).tip_position(sim.a)), sim.stats()


def rhs_costs(arms: dict[str, sb.Arm], states: np.ndarray, repeat: int) -> dict[str, float]:
    """Median seconds of one rhs call per write: `repeat` interleaved rounds, each
    timing every write over all `states` (thread CPU time)."""
    tau = np.zeros(2)
    per: dict[str, list[float]] = {k: [] for k in arms}
    for r in range(repeat):
        order = list(arms)[r % len(arms):] + list(arms)[:r % len(arms)]
        for k in order:
            f = arms[k].rhs
            c0 = time.thread_time()
            for y in states:
                f(0.0, y, tau)
            per[k].append((time.thread_time() - c0) / len(states))
    return {k: statistics.median(v) for k, v in per.items()}


def machine() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cli_case(binary: Path, sc, workdir: Path):
    """A case that runs `flexarm run` on `sc` (its TOML written to workdir) and
    returns the command's JSON summary; the timing records the child's CPU time
    (user + system, from os.wait4 through subprocess) as its "CPU" and the
    process's wall time."""
    toml = workdir / "equal-accuracy.toml"
    toml.write_text(sc.to_toml())
    log = workdir / "equal-accuracy.mcap"

    def run():
        p = subprocess.run([str(binary), "run", str(toml), "-o", str(log), "--json", "--force"],
                           capture_output=True, text=True, check=True)
        return json.loads(p.stdout)
    return run


def study(path: Path, repeat: int, scipy_max_step: float, quiet: bool = False,
          cli: Path | None = None) -> dict:
    import flexarm  # the module under test (pip install ./crates/flexarm-py)

    sd = sb.read_scenario(path)
    base = flexarm.Scenario.load(path)
    arms = {k: V(sd.arm) for k, V in sb.VARIANTS.items()}
    tuned = arms["tuned"]
    T = sd.duration
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    say(f"== {sd.name} ({path}): {sd.arm.modes} modes, {T} s, flexarm integrator "
        f"{sd.integrator!r}; scenario rtol {sd.rtol:g}, atol {sd.atol:g}")

    # 1. References.
    y_ref, nfev_ref, _ = scipy_final(tuned, sd, **REF_SCIPY)
    tip_ref = tuned.tip_position(y_ref[:tuned.d])
    tip_fref, st_fref = flexarm_final(flexarm, flexarm_scenario(base, log_rate_hz=1.0 / T, **REF_FLEXARM))
    ref_gap = float(np.linalg.norm(tip_fref - tip_ref))
    say(f"  reference: DOP853 rtol {REF_SCIPY['rtol']:g} ({nfev_ref} RHS) tip {tip_ref}; flexarm rtol "
        f"{REF_FLEXARM['rtol']:g} differs by {ref_gap:.2e} m")

    # 2. SciPy RK45 at the scenario's tolerances, each write.
    scipy_acc = {}
    for k, arm in arms.items():
        y, nfev, steps = scipy_final(arm, sd, "RK45", sd.rtol, sd.atol, scipy_max_step)
        err = float(np.linalg.norm(arm.tip_position(y[:arm.d]) - tip_ref))
        scipy_acc[k] = {"tip_error_m": err, "rhs_evals": nfev, "steps": steps}
        say(f"  SciPy RK45 {k:8s} rtol {sd.rtol:g}: tip error {err:.3e} m, {nfev} RHS, {steps} steps")
    target = min(v["tip_error_m"] for v in scipy_acc.values())

    # 3. flexarm's rtol sweep.
    ratio_atol = sd.atol / sd.rtol
    sweep = []
    for k in range(GRID_STEPS + 1):
        rtol = float(f"{sd.rtol * 10 ** (-k / 8):.3g}")
        tip, st = flexarm_final(flexarm, flexarm_scenario(base, rtol, rtol * ratio_atol, 1.0 / T))
        err = float(np.linalg.norm(tip - tip_ref))
        sweep.append({"rtol": rtol, "atol": rtol * ratio_atol, "tip_error_m": err,
                      "steps": st["steps"], "rhs_evals": st["rhs_evals"]})
        say(f"  flexarm rtol {rtol:<8g} atol {rtol * ratio_atol:<8.3g}: tip error {err:.3e} m, "
            f"{st['steps']} steps, {st['rhs_evals']} RHS")
    chosen = None
    for i, s in enumerate(sweep):  # loosest first; every tighter point must pass too
        if all(t["tip_error_m"] <= target for t in sweep[i:]):
            chosen = s
            break
    if chosen is None:
        raise SystemExit(f"no flexarm rtol down to {sweep[-1]['rtol']:g} reaches SciPy's tip error {target:.3e} m")
    say(f"  equal accuracy: flexarm rtol {chosen['rtol']:g} (tip error {chosen['tip_error_m']:.3e} m "
        f"<= SciPy's {target:.3e} m)")

    # 3b. What SciPy's higher-order method needs for the same error (tuned write):
    # DOP853's loosest rtol on a grid 1e-5 .. 1e-10 (steps of 10^(1/4), atol scaled)
    # whose error and every tighter one's is <= the target.
    dop = []
    for k in range(21):
        rtol = float(f"{1e-5 * 10 ** (-k / 4):.3g}")
        y, nfev, steps = scipy_final(tuned, sd, "DOP853", rtol, rtol * ratio_atol, scipy_max_step)
        err = float(np.linalg.norm(tuned.tip_position(y[:tuned.d]) - tip_ref))
        dop.append({"rtol": rtol, "atol": rtol * ratio_atol, "tip_error_m": err, "rhs_evals": nfev, "steps": steps})
    dop_eq = next((s for i, s in enumerate(dop) if all(t["tip_error_m"] <= target for t in dop[i:])), None)
    if dop_eq is not None:
        say(f"  SciPy DOP853 (tuned) at equal accuracy: rtol {dop_eq['rtol']:g}, tip error "
            f"{dop_eq['tip_error_m']:.3e} m, {dop_eq['rhs_evals']} RHS, {dop_eq['steps']} steps")

    # 4. Times, interleaved.
    sc_eq = flexarm_scenario(base, chosen["rtol"], chosen["atol"], 1.0 / T)
    sc_eq_log = flexarm_scenario(base, chosen["rtol"], chosen["atol"], None)
    sc_same = flexarm_scenario(base, sd.rtol, sd.atol, 1.0 / T)
    cases = {
        "flexarm equal accuracy": lambda: flexarm.Simulator(sc_eq).run(),
        "flexarm equal accuracy, 500 Hz log": lambda: flexarm.Simulator(sc_eq_log).run(),
        "flexarm at SciPy's rtol": lambda: flexarm.Simulator(sc_same).run(),
    }
    for k, arm in arms.items():
        cases[f"SciPy {k}"] = (lambda arm=arm: scipy_final(arm, sd, "RK45", sd.rtol, sd.atol, scipy_max_step))
    if dop_eq is not None:
        cases["SciPy tuned, DOP853 at equal accuracy"] = lambda: scipy_final(
            tuned, sd, "DOP853", dop_eq["rtol"], dop_eq["atol"], scipy_max_step)
    tmp = tempfile.TemporaryDirectory()
    if cli is not None:
        cases["flexarm CLI equal accuracy, 500 Hz MCAP log"] = cli_case(cli, sc_eq_log, Path(tmp.name))
    names = list(cases)
    cpu: dict[str, list[float]] = {k: [] for k in names}
    wall: dict[str, list[float]] = {k: [] for k in names}
    cli_sim: list[float] = []
    for r in range(repeat):
        for k in names[r % len(names):] + names[:r % len(names)]:
            if k.startswith("flexarm CLI"):
                c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                out, _, w = thread_clock(cases[k])
                c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                c = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
                cli_sim.append(out["simulation_time_s"])
            else:
                _, c, w = thread_clock(cases[k])
            cpu[k].append(c)
            wall[k].append(w)
    tmp.cleanup()
    med = {k: {"cpu_s": statistics.median(cpu[k]), "wall_s": statistics.median(wall[k]),
               "all_cpu_s": cpu[k], "all_wall_s": wall[k]} for k in names}
    if cli_sim:
        med["flexarm CLI equal accuracy, 500 Hz MCAP log"]["simulation_wall_s"] = statistics.median(cli_sim)

    # 5. RHS costs at states along the tuned trajectory.
    sol = solve_ivp(tuned.rhs, (0.0, T), np.concatenate([sd.a0, sd.v0]), method="RK45", rtol=sd.rtol,
                    atol=sd.atol, t_eval=np.linspace(0.0, T, 256), args=(np.zeros(2), None, None))
    rhs = rhs_costs(arms, sol.y.T.copy(), max(5, repeat))

    st_eq = flexarm_final(flexarm, sc_eq)[1]
    f_eq = med["flexarm equal accuracy"]
    result = {
        "scenario": str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path),
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": machine(),
        "load_avg_1min": float(Path("/proc/loadavg").read_text().split()[0]) if Path("/proc/loadavg").exists() else None,
        "flexarm_version": getattr(flexarm, "__version__", "?"),
        "numpy": np.__version__,
        "scipy": __import__("scipy").__version__,
        "python": platform.python_version(),
        "duration_s": T,
        "integrator": sd.integrator,
        "repeat": repeat,
        "scipy_max_step_s": scipy_max_step,
        "reference": {"scipy": REF_SCIPY, "scipy_rhs_evals": nfev_ref, "tip_m": tip_ref.tolist(),
                      "flexarm": REF_FLEXARM, "flexarm_minus_scipy_m": ref_gap,
                      "flexarm_rhs_evals": st_fref["rhs_evals"]},
        "scipy": {"rtol": sd.rtol, "atol": sd.atol, "writes": scipy_acc, "target_tip_error_m": target},
        "flexarm_sweep": sweep,
        "flexarm_equal": {**chosen, "stats": st_eq},
        "scipy_dop853_sweep": dop,
        "scipy_dop853_equal": dop_eq,
        "times": med,
        "rhs_cost_s": rhs,
        "ratios_cpu": {k: med[f"SciPy {k}"]["cpu_s"] / f_eq["cpu_s"] for k in arms},
        "ratios_wall": {k: med[f"SciPy {k}"]["wall_s"] / f_eq["wall_s"] for k in arms},
    }
    if dop_eq is not None:
        d8 = med["SciPy tuned, DOP853 at equal accuracy"]
        result["ratios_cpu"]["tuned_dop853"] = d8["cpu_s"] / f_eq["cpu_s"]
        result["ratios_wall"]["tuned_dop853"] = d8["wall_s"] / f_eq["wall_s"]
    if not quiet:
        print_summary(result)
    return result


def print_summary(r: dict) -> None:
    t, eq = r["times"], r["flexarm_equal"]
    print(f"  times: medians of {r['repeat']} interleaved rounds (thread CPU / wall), load {r['load_avg_1min']}")
    for k, v in t.items():
        extra = (f" (steps alone {v['simulation_wall_s'] * 1e3:.2f} ms wall)"
                 if "simulation_wall_s" in v else "")
        print(f"    {k:44s} {v['cpu_s'] * 1e3:10.2f} ms CPU {v['wall_s'] * 1e3:10.2f} ms wall{extra}")
    f = t["flexarm equal accuracy"]["cpu_s"]
    print(f"  flexarm at rtol {eq['rtol']:g}: {eq['stats']['rhs_evals']} RHS, "
          f"{f / eq['stats']['rhs_evals'] * 1e9:.0f} ns of run per RHS")
    for k, c in r["rhs_cost_s"].items():
        run = t[f"SciPy {k}"]["cpu_s"]
        n = r["scipy"]["writes"][k]["rhs_evals"]
        print(f"  SciPy {k:8s} rhs {c * 1e6:7.2f} us; run {run / n * 1e6:7.2f} us per RHS "
              f"(solve_ivp adds {(run / n - c) * 1e6:.2f} us); flexarm is {r['ratios_cpu'][k]:.0f}x faster "
              f"by CPU time, {r['ratios_wall'][k]:.0f}x by wall")
    if "tuned_dop853" in r["ratios_cpu"]:
        print(f"  SciPy tuned DOP853 at rtol {r['scipy_dop853_equal']['rtol']:g}: flexarm is "
              f"{r['ratios_cpu']['tuned_dop853']:.0f}x faster by CPU time, "
              f"{r['ratios_wall']['tuned_dop853']:.0f}x by wall")


def markdown(r: dict) -> str:
    """The result as the Markdown tables of docs/performance.md."""
    w, eq, t = r["scipy"]["writes"], r["flexarm_equal"], r["times"]
    ref = r["reference"]
    lines = [
        f"Reference: SciPy DOP853 at rtol {ref['scipy']['rtol']:g}, atol {ref['scipy']['atol']:g} "
        f"({ref['scipy_rhs_evals']:,} RHS); flexarm at rtol {ref['flexarm']['rtol']:g}, atol "
        f"{ref['flexarm']['atol']:g} ends {ref['flexarm_minus_scipy_m']:.1e} m from it.",
        "",
        "| run | rtol | atol | tip error at T | steps | RHS evaluations |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k, v in w.items():
        lines.append(f"| SciPy RK45, {k} write | {r['scipy']['rtol']:g} | {r['scipy']['atol']:g} | "
                     f"{v['tip_error_m']:.2e} m | {v['steps']:,} | {v['rhs_evals']:,} |")
    d8 = r.get("scipy_dop853_equal")
    if d8:
        lines.append(f"| SciPy DOP853, tuned write, loosest rtol at SciPy RK45's error | {d8['rtol']:g} | "
                     f"{d8['atol']:.3g} | {d8['tip_error_m']:.2e} m | {d8['steps']:,} | {d8['rhs_evals']:,} |")
    for s in r["flexarm_sweep"]:
        mark = " **(equal accuracy)**" if s["rtol"] == eq["rtol"] else ""
        lines.append(f"| flexarm {r['integrator']}{mark} | {s['rtol']:g} | {s['atol']:.3g} | "
                     f"{s['tip_error_m']:.2e} m | {s['steps']:,} | {s['rhs_evals']:,} |")
    f = t["flexarm equal accuracy"]
    lines += ["", f"Times, medians of {r['repeat']} interleaved rounds, load {r['load_avg_1min']}:", "",
              "| case | CPU time | wall time | flexarm faster by (CPU) | (wall) |",
              "| --- | --- | --- | --- | --- |"]
    for k, v in t.items():
        ratio = (f"{v['cpu_s'] / f['cpu_s']:.0f}x | {v['wall_s'] / f['wall_s']:.0f}x"
                 if k.startswith("SciPy") else " | ")
        lines.append(f"| {k} | {v['cpu_s'] * 1e3:.2f} ms | {v['wall_s'] * 1e3:.2f} ms | {ratio} |")
    lines += ["", "| write | one RHS (CPU) | run per RHS | solve_ivp per RHS |", "| --- | --- | --- | --- |"]
    for k, c in r["rhs_cost_s"].items():
        run = t[f"SciPy {k}"]["cpu_s"] / w[k]["rhs_evals"]
        lines.append(f"| {k} | {c * 1e6:.2f} µs | {run * 1e6:.2f} µs | {(run - c) * 1e6:.2f} µs |")
    lines.append(f"| flexarm (rtol {eq['rtol']:g}) | see plant_rhs/2 | "
                 f"{f['cpu_s'] / eq['stats']['rhs_evals'] * 1e9:.0f} ns | |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO)
    ap.add_argument("--repeat", type=int, default=5, help="interleaved timing rounds (median); default 5")
    ap.add_argument("--scipy-max-step", type=float, default=np.inf,
                    help="max_step for SciPy's RK45, s; default none (inf)")
    ap.add_argument("--cli", type=Path, default=None,
                    help="also time `BIN run` (the flexarm binary, e.g. target/release/flexarm) at the "
                         "equal-accuracy rtol, with its MCAP log; CPU time of the child process")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON result to this file")
    ap.add_argument("--markdown", type=Path, default=None, metavar="JSON",
                    help="print the tables of docs/performance.md from a result written by --out, and exit")
    args = ap.parse_args(argv)
    if args.markdown is not None:
        print(markdown(json.loads(args.markdown.read_text())), end="")
        return 0
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    if not args.scenario.is_file():
        ap.error(f"{args.scenario}: no such file")
    sd = sb.read_scenario(args.scenario)
    if sd.controller_kind != "none" or sd.surface_shape != "none":
        ap.error("the equal-accuracy study is for free motion (controller.kind = \"none\", no surface)")
    r = study(args.scenario.resolve(), args.repeat, args.scipy_max_step, quiet=args.json, cli=args.cli)
    if args.json:
        print(json.dumps(r))
    if args.out is not None:
        args.out.write_text(json.dumps(r, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
