"""The cost of driving the simulator from Python, per control period, against the
same periods run inside Rust, measured in one process, interleaved.

    python benches/python_overhead.py [--repeat N]

Cases, each on the same physics and the same periods (15 000 periods of 1 ms):
- the paper arm at rest in free motion with zero torque (one integrator step per
  period, so that the physics costs little beside the overhead): `kind = "none"`
  run() in Rust, against `kind = "external"` driven by `step((0.0, 0.0))` from a
  Python loop, and against `Simulator(sc, controller=lambda s: ZERO)` run();
- the paper case: its realisable law run() in Rust, against its recorded torques
  replayed by `step(tau)` (the replay's log is identical to the bit).
The overhead per period is (Python-driven time - Rust time) / periods. Times are
the minimum over the repeats (thread CPU time; wall time printed too).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import flexarm

ROOT = Path(__file__).resolve().parent.parent
ZERO = (0.0, 0.0)


def timed(fn) -> tuple[float, float]:
    w0, c0 = time.perf_counter(), time.thread_time()
    fn()
    return time.thread_time() - c0, time.perf_counter() - w0


def best(fn, repeat: int) -> tuple[float, float]:
    runs = [timed(fn) for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def main(argv: list[str]) -> None:
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 7
    paper = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")
    free = paper.replace({"surface.shape": "none", "controller.kind": "none"})
    free_ext = free.replace({"controller.kind": "external"})
    paper_ext = paper.replace({"controller.kind": "external"})

    # The paper case's torques, one pair per period.
    sim = flexarm.Simulator(paper)
    torques = []
    while not sim.finished:
        sim.step()
        torques.append(tuple(sim.tau))
    periods = len(torques)

    def rust_free():
        flexarm.Simulator(free).run()

    def steps_free():
        s = flexarm.Simulator(free_ext)
        step = s.step
        for _ in range(periods):
            step(ZERO)

    def callback_free():
        flexarm.Simulator(free, controller=lambda s: ZERO).run()

    def rust_paper():
        flexarm.Simulator(paper).run()

    def steps_paper():
        s = flexarm.Simulator(paper_ext)
        step = s.step
        for tau in torques:
            step(tau)

    cases = [("rest, Rust run()", rust_free), ("rest, step(tau) loop", steps_free),
             ("rest, controller=f run()", callback_free), ("paper, Rust run()", rust_paper),
             ("paper, step(tau) replay", steps_paper)]
    results = {name: [] for name, _ in cases}
    for _ in range(repeat):  # interleaved, so that load changes hit every case alike
        for name, fn in cases:
            results[name].append(timed(fn))
    cpu = {k: min(r[0] for r in v) for k, v in results.items()}
    wall = {k: min(r[1] for r in v) for k, v in results.items()}
    print(f"{periods} periods, best of {repeat}, thread CPU time (wall in brackets)")
    for name, _ in cases:
        print(f"  {name:28s} {1e3 * cpu[name]:8.2f} ms  ({1e3 * wall[name]:8.2f} ms)  "
              f"{1e6 * cpu[name] / periods:6.3f} us/period")
    for py, rs in (("rest, step(tau) loop", "rest, Rust run()"), ("rest, controller=f run()", "rest, Rust run()"),
                   ("paper, step(tau) replay", "paper, Rust run()")):
        over = (cpu[py] - cpu[rs]) / periods
        print(f"  overhead {py:28s} {1e6 * over:6.3f} us/period ({cpu[py] / cpu[rs]:.2f}x the Rust run)")


if __name__ == "__main__":
    main(sys.argv)
