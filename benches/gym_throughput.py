"""Throughput of flexarm/PressTrack-v0: environment steps per second of the single
environment, of gymnasium's SyncVectorEnv over it and of the native vector
environment, at N = 1, 16, 64, against the raw physics cost of a control period
measured in the same run (docs/performance.md, "The Gymnasium environment").

    python benches/gym_throughput.py [--steps 330] [--repeat 3] [--markdown]

Every configuration resets (seed 0: sub-environment i gets seed i) and runs
`--steps` steps of each of its N sub-environments (300 by default: one whole
episode each, so the reset is in the cost) with
the same actions, residual mode on the hybrid law, 100 Hz steps of 10 periods of
1 ms. The actions are zero by default: a zero residual is the hybrid law to the
bit (tests/residual.rs), so the environments integrate the very trajectories
`Simulator.run()` does and the ratio to the raw cost is the environment's own
overhead; `--actions random` draws them uniformly in [-0.3, 0.3] (seed 0),
which changes the physics (more contact events) as well. Times are process CPU time
(`time.process_time`: the machine is shared, and every configuration runs on
one thread) and wall time. The cases are timed round-robin, `--repeat` rounds,
each case once per round; each ratio to the raw cost is taken within a round, and
the tables give the medians (and the ratios' range).

The raw physics cost of a period: `Simulator.run()` of the very episodes the
configuration runs (the scenarios of seeds 0..N-1) with the hybrid law alone (no
Python in the loop; the `run()` calls are timed, not the construction), per
control period; each configuration's ratio is against the raw cost of its own
episodes. As the Python floor, `Simulator(sc, residual=True).step(tau)` called
once per period.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import gymnasium as gym
from gymnasium.utils import seeding
import numpy as np

import flexarm
import flexarm.gym as fgym


def timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    work = fn()
    return time.process_time() - c0, time.perf_counter() - w0, work


def episode_scenarios(task: fgym.PressTrackTask, n: int):
    """The scenarios of the first episode of sub-environments 0..n-1 after
    reset(seed=0): sub-environment i draws its targets from seed i."""
    return [task.episode_scenario(task.draw(seeding.np_random(i)[0])) for i in range(n)]


def raw_physics(scenarios):
    """Simulator.run() of each scenario with the hybrid law alone: the run()
    calls are timed, not the construction."""

    def run():
        periods, cpu, wall = 0, 0.0, 0.0
        for sc in scenarios:
            sim = flexarm.Simulator(sc)
            c, w, _ = timed(sim.run)
            cpu, wall = cpu + c, wall + w
            periods += round(sim.t / sim.period)
        return periods, cpu, wall

    return run


def python_steps(scenarios):
    def run():
        periods = 0
        for sc in scenarios:
            sim = flexarm.Simulator(sc, residual=True)
            while not sim.finished:
                sim.step((0.0, 0.0))
                periods += 1
        return periods

    return run


def single(steps: int, actions):
    env = gym.make("flexarm/PressTrack-v0")

    def run():
        env.reset(seed=0)
        for i in range(steps):
            _, _, term, trunc, _ = env.step(actions[i, 0])
            if term or trunc:
                env.reset()
        return steps

    return run


def vector(mode: str, n: int, steps: int, actions):
    env = gym.make_vec("flexarm/PressTrack-v0", num_envs=n, vectorization_mode=mode)

    def run():
        env.reset(seed=0)
        for i in range(steps):
            env.step(actions[i, :n])
        return steps * n

    return run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--sizes", default="1,16,64")
    p.add_argument("--markdown", action="store_true")
    p.add_argument("--actions", choices=("zero", "random"), default="zero")
    args = p.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    task = fgym.PressTrackTask()
    k = task.periods_per_step
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (args.steps, max(sizes), 2)).astype(np.float32)
    if args.actions == "zero":
        actions[:] = 0.0
    raws = {n: raw_physics(episode_scenarios(task, n)) for n in sorted(set(sizes) | {1})}
    cases = [(f"raw: Simulator.run(), hybrid law, the episodes of N = {n}", "raw", n, raws[n]) for n in raws]
    cases.append(("Python floor: Simulator(residual=True).step(tau), N = 1", "period", 1, python_steps(episode_scenarios(task, 1))))
    cases.append(("single env (gym.make)", "step", 1, single(args.steps, actions)))
    for n in sizes:
        cases.append((f"SyncVectorEnv, N = {n}", "step", n, vector("sync", n, args.steps, actions)))
        cases.append((f"native vector env, N = {n}", "step", n, vector("vector_entry_point", n, args.steps, actions)))
    for _, _, _, fn in cases:
        fn()  # warm-up: first-touch allocations, imports
    # Round-robin: each repeat times every case once, so that a change of the
    # machine's load hits all of them alike; each ratio is taken within a repeat.
    times: dict[str, list[tuple[float, float]]] = {name: [] for name, *_ in cases}
    for _ in range(args.repeat):
        for name, unit, n, fn in cases:
            if unit == "raw":
                work, c, w = fn()
            else:
                c, w, work = timed(fn)
            times[name].append((c / work, w / work))
    raw_name = {n: name for name, unit, n, _ in cases if unit == "raw"}
    rows = []
    for name, unit, n, fn in cases:
        per = 1 if unit in ("raw", "period") else k
        cpu = [c for c, _ in times[name]]
        ratios = [c / per / rc for (c, _), (rc, _) in zip(times[name], times[raw_name[n]])]
        rows.append(
            {
                "case": name,
                "unit": unit,
                "n": n,
                "cpu_s": statistics.median(cpu),
                "wall_s": statistics.median(w for _, w in times[name]),
                "cpu_per_period_s": statistics.median(cpu) / per,
                "ratio_to_raw": statistics.median(ratios),
                "ratio_range": (min(ratios), max(ratios)),
                "steps_per_s_cpu": 1.0 / statistics.median(cpu) if unit == "step" else None,
                "steps_per_s_wall": 1.0 / statistics.median(w for _, w in times[name]) if unit == "step" else None,
            }
        )
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "gymnasium": gym.__version__,
        "periods_per_step": k,
        "steps": args.steps,
        "repeat": args.repeat,
        "actions": args.actions,
    }
    if args.markdown:
        print(
            f"{meta['date']}, Python {meta['python']}, gymnasium {meta['gymnasium']}, {k} periods per step, "
            f"{args.steps} steps per sub-environment, {args.actions} actions, median of {args.repeat}\n"
        )
        print(
            "| case | env steps/s (CPU) | env steps/s (wall) | CPU per control period "
            "| / raw period of the same episodes (median, range over the repeats) |"
        )
        print("| --- | --- | --- | --- | --- |")
        for r in rows:
            sps = f"{r['steps_per_s_cpu']:,.0f}" if r["steps_per_s_cpu"] else "-"
            spw = f"{r['steps_per_s_wall']:,.0f}" if r["steps_per_s_wall"] else "-"
            lo, hi = r["ratio_range"]
            print(
                f"| {r['case']} | {sps} | {spw} | {r['cpu_per_period_s'] * 1e6:.2f} us "
                f"| {r['ratio_to_raw']:.2f}x ({lo:.2f} to {hi:.2f}) |"
            )
    else:
        print(json.dumps({"meta": meta, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
