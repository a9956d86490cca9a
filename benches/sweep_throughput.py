#!/usr/bin/env python3
"""Throughput of flexarm.sweep (docs/performance.md, "Sweeps"): a benchmark, not a test.

Measures, in one process run so that the ratios share the machine's load:
- one paper-case run (examples/choi1998.toml, 15 s) by `Simulator(sc).run()`,
  the baseline;
- runs per second of the in-process engine on 1 and on 2 threads (the speed-up);
- the overhead per run of each backend on one worker against the single `run()`:
  in-process (1 thread), a ProcessPoolExecutor(1), a local Dask cluster of one
  worker process, and Ray where it is installed;
- the start-up time of a local Dask cluster of 2 worker processes on 127.0.0.1.

Wall times. The host's speed drifts from second to second, so figures that are
compared are measured back to back, in rotating order, in each of several rounds,
and ratios and differences are taken within a round: `--rounds` rounds for the
speed-up, `--repeat` for the backends' overheads; medians and quartiles are printed.
`python3 benches/sweep_throughput.py [--runs 64] [--repeat 3] [--rounds 15]`
"""

import argparse
import concurrent.futures as cf
import os
import statistics
import time

import flexarm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _half(sc, params, metrics):
    flexarm.sweep(sc, params, metrics=metrics, threads=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    sc = flexarm.Scenario.load(os.path.join(ROOT, "examples", "choi1998.toml"))
    n = args.runs
    # Distinct runs of nearly equal cost: the tip mass varied by 1 % around the paper's.
    params = flexarm.grid({"arm.link2.tip_mass": [0.02 * (1 + 0.01 * (i / n - 0.5)) for i in range(n)]})
    metrics = ["settling_time_s", "steps"]

    cpu = {}

    def local(threads):
        c0 = time.process_time()
        flexarm.sweep(sc, params, metrics=metrics, threads=threads)
        cpu.setdefault(threads, []).append(time.process_time() - c0)

    # The machine's own two-core ceiling for this work: the same runs split between two
    # independent OS processes, each one thread, started before the clock. Nothing is
    # shared between them (no GIL, no allocator, no cache lines of the sweep), so what
    # they get over one process is what the cores give (on a VM, two vCPUs that the host
    # runs as siblings of one physical core, or a busy host, give less than 2).
    #
    # The host's speed drifts from second to second (the same one-thread figure was seen
    # at 29 and at 49 ms a run minutes apart), so the three figures are measured back to
    # back in each of `--rounds` rounds, in rotating order, and the ratios are taken
    # within a round; the table gives their median and quartiles.
    pool = cf.ProcessPoolExecutor(2)
    for f in [pool.submit(int, 0) for _ in range(2)]:
        f.result()
    halves = [params[: n // 2], params[n // 2 :]]

    def two_processes():
        for f in [pool.submit(_half, sc, h, metrics) for h in halves]:
            f.result()

    def timed(f):
        t0 = time.perf_counter()
        f()
        return time.perf_counter() - t0

    figures = {"1 thread": lambda: local(1), "2 threads": lambda: local(2), "2 processes": two_processes}
    names = list(figures)
    per_round = []
    for r in range(args.rounds):
        order = names[r % 3 :] + names[: r % 3]
        per_round.append({k: timed(figures[k]) for k in order})
    pool.shutdown()

    def q(xs):
        xs = sorted(xs)
        return statistics.median(xs), xs[len(xs) // 4], xs[(3 * len(xs)) // 4]

    speed = q([d["1 thread"] / d["2 threads"] for d in per_round])
    ceiling = q([d["1 thread"] / d["2 processes"] for d in per_round])
    share = q([d["2 processes"] / d["2 threads"] for d in per_round])
    t1 = statistics.median(d["1 thread"] for d in per_round)
    t2 = statistics.median(d["2 threads"] for d in per_round)
    c1, c2 = statistics.median(cpu[1]) / n, statistics.median(cpu[2]) / n
    print(f"{args.rounds} rounds of {n} runs; ratios within a round: median [quartiles]")
    print(f"in process, 1 thread: {n / t1:.2f} runs/s; 2 threads: {n / t2:.2f} runs/s (medians)")
    print(f"  speed-up 2 threads / 1 thread: {speed[0]:.2f}x [{speed[1]:.2f}, {speed[2]:.2f}]")
    print(f"  ceiling, 2 independent processes / 1 thread: {ceiling[0]:.2f}x [{ceiling[1]:.2f}, {ceiling[2]:.2f}]")
    print(f"  2 threads against the ceiling: {share[0]:.2f} [{share[1]:.2f}, {share[2]:.2f}]")
    print(f"  CPU time per run (the process's, all threads; medians): 1 thread {c1 * 1e3:.1f} ms, 2 threads {c2 * 1e3:.1f} ms")
    print(f"  load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")

    # The overhead per run of each backend on one worker against single run() calls,
    # measured back to back in each of `--repeat` rounds (medians). run() builds the
    # whole log and returns it to Python; the sweep's engines compute the metrics in
    # Rust and return rows only, so "in process" can cost less than run().
    backends = {"Simulator(sc).run(), one after another": lambda: [flexarm.Simulator(sc).run() for _ in range(n)],
                "in process, 1 thread": lambda: local(1)}
    pool1 = cf.ProcessPoolExecutor(1)
    pool1.submit(int, 0).result()  # the worker started before the clock
    backends["ProcessPoolExecutor(1), chunks of 8"] = lambda: flexarm.sweep(sc, params, metrics=metrics, executor=pool1, chunksize=8)
    closers = [pool1.shutdown]
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        Client = None
        print("Dask: not installed, not measured")
    if Client is not None:
        starts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, silence_logs=40)
            client = Client(cluster)
            client.wait_for_workers(2)
            starts.append(time.perf_counter() - t0)
            client.close()
            cluster.close()
        print(f"local Dask cluster, 2 worker processes on 127.0.0.1: {statistics.median(starts):.2f} s to start "
              f"(median of {len(starts)}: {', '.join(f'{x:.2f}' for x in starts)})")
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
        client.wait_for_workers(1)
        backends["Dask, 1 worker process, chunks of 8"] = lambda: flexarm.sweep(sc, params, metrics=metrics, executor=client, chunksize=8)
        closers += [client.close, cluster.close]
    try:
        import ray
    except ImportError:
        print("Ray: not installed, not measured")
    else:
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, num_cpus=1, log_to_driver=False)
        backends["Ray, 1 CPU, chunks of 8"] = lambda: flexarm.sweep(sc, params, metrics=metrics, executor="ray", chunksize=8)
        closers.append(ray.shutdown)

    names = list(backends)
    times = {k: [] for k in names}
    for r in range(args.repeat):
        for k in names[r % len(names) :] + names[: r % len(names)]:
            times[k].append(timed(backends[k]))
    for close in closers:
        close()
    base = [t / n for t in times[names[0]]]
    print()
    print(f"| backend (one worker) | wall per run (ms, median of {args.repeat}) | overhead per run against run() in the same round (ms, median) |")
    print("|---|---|---|")
    for k in names:
        per = [t / n for t in times[k]]
        over = statistics.median(p - b for p, b in zip(per, base))
        print(f"| {k} | {statistics.median(per) * 1e3:.1f} | {over * 1e3:+.1f} |")


if __name__ == "__main__":
    main()
