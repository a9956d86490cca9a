"""Throughput of flexarm/PressTrack-v0: environment steps per second of the single
environment, of gymnasium's SyncVectorEnv over it and of the native vector
environment, at N = 1, 16, 64, against the raw physics cost of a control period
measured in the same run (docs/performance.md, "The Gymnasium environment").

    python benches/gym_throughput.py [--steps 330] [--repeat 3] [--markdown]

Every configuration runs `--steps` steps of each of its N sub-environments (330
by default: more than one 300-step episode, so the resets are in the cost) with
the same actions, residual mode on the hybrid law, 100 Hz steps of 10 periods of
1 ms. The actions are zero by default: a zero residual is the hybrid law to the
bit (tests/residual.rs), so the environments integrate the very trajectories
`Simulator.run()` does and the ratio to the raw cost is the environment's own
overhead; `--actions random` draws them uniformly in [-0.3, 0.3] (seed 0),
which changes the physics (more contact events) as well. Times are process CPU time
(`time.process_time`: the machine is shared, and every configuration runs on
one thread) and wall time; the figure of each is the median of `--repeat` runs.

The raw physics cost of a period: `Simulator.run()` of the same episode
scenarios with the hybrid law alone (no Python in the loop), per control
period; and, as the Python floor, `Simulator(sc, residual=True).step(tau)`
called once per period.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import gymnasium as gym
import numpy as np

import flexarm
import flexarm.gym as fgym


def timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    work = fn()
    return time.process_time() - c0, time.perf_counter() - w0, work


def raw_physics(task: fgym.PressTrackTask, episodes: int):
    """Seconds per control period of Simulator.run() over `episodes` episodes."""
    rng = np.random.default_rng(0)
    scenarios = [task.episode_scenario(task.draw(rng)) for _ in range(episodes)]

    def run():
        periods = 0
        for sc in scenarios:
            sim = flexarm.Simulator(sc)
            sim.run()
            periods += round(sim.t / sim.period)
        return periods

    return run


def python_steps(task: fgym.PressTrackTask, episodes: int):
    rng = np.random.default_rng(0)
    scenarios = [task.episode_scenario(task.draw(rng)) for _ in range(episodes)]

    def run():
        periods = 0
        for sc in scenarios:
            sim = flexarm.Simulator(sc, residual=True)
            tau = (0.0, 0.0)
            while not sim.finished:
                sim.step(tau)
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
    p.add_argument("--steps", type=int, default=330)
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
    cases = [
        ("raw: Simulator.run(), hybrid law", "period", raw_physics(task, 8)),
        ("Python floor: Simulator(residual=True).step(tau)", "period", python_steps(task, 2)),
        ("single env (gym.make)", "step", single(args.steps, actions)),
    ]
    for n in sizes:
        cases.append((f"SyncVectorEnv, N = {n}", "step", vector("sync", n, args.steps, actions)))
        cases.append((f"native vector env, N = {n}", "step", vector("vector_entry_point", n, args.steps, actions)))
    rows = []
    for name, unit, fn in cases:
        fn()  # warm-up: first-touch allocations, imports
        cpu, wall = [], []
        for _ in range(args.repeat):
            c, w, work = timed(fn)
            cpu.append(c / work)
            wall.append(w / work)
        rows.append({"case": name, "unit": unit, "cpu_s": statistics.median(cpu), "wall_s": statistics.median(wall)})
    raw = rows[0]["cpu_s"]
    for r in rows:
        per_period = r["cpu_s"] / (k if r["unit"] == "step" else 1)
        r["cpu_per_period_s"] = per_period
        r["ratio_to_raw"] = per_period / raw
        r["steps_per_s_cpu"] = 1.0 / r["cpu_s"] if r["unit"] == "step" else None
        r["steps_per_s_wall"] = 1.0 / r["wall_s"] if r["unit"] == "step" else None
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
        print("| case | env steps/s (CPU) | env steps/s (wall) | CPU per control period | / raw period |")
        print("| --- | --- | --- | --- | --- |")
        for r in rows:
            sps = f"{r['steps_per_s_cpu']:,.0f}" if r["steps_per_s_cpu"] else "-"
            spw = f"{r['steps_per_s_wall']:,.0f}" if r["steps_per_s_wall"] else "-"
            print(f"| {r['case']} | {sps} | {spw} | {r['cpu_per_period_s'] * 1e6:.2f} us | {r['ratio_to_raw']:.2f}x |")
    else:
        print(json.dumps({"meta": meta, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
