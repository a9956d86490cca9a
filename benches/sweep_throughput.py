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

Wall times (the machine is shared: the best of `--repeat` repeats is kept for each
figure). `python3 benches/sweep_throughput.py [--runs 32] [--repeat 3]`
"""

import argparse
import concurrent.futures as cf
import os
import statistics
import time

import flexarm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = flexarm.Scenario.load(os.path.join(ROOT, "examples", "choi1998.toml"))
    n = args.runs
    # Distinct runs of nearly equal cost: the tip mass varied by 1 % around the paper's.
    params = flexarm.grid({"arm.link2.tip_mass": [0.02 * (1 + 0.01 * (i / n - 0.5)) for i in range(n)]})
    metrics = ["settling_time_s", "steps"]

    single, single_med = best(lambda: flexarm.Simulator(sc).run(), max(5, args.repeat))
    print(f"single Simulator.run(): {single * 1e3:.1f} ms (median {single_med * 1e3:.1f} ms)")

    rows = []
    cpu = {}

    def local(threads):
        c0 = time.process_time()
        flexarm.sweep(sc, params, metrics=metrics, threads=threads)
        cpu.setdefault(threads, []).append(time.process_time() - c0)

    t1, _ = best(lambda: local(1), args.repeat)
    t2, _ = best(lambda: local(2), args.repeat)
    c1, c2 = min(cpu[1]) / n, min(cpu[2]) / n
    print(f"in process, 1 thread: {n / t1:.2f} runs/s; 2 threads: {n / t2:.2f} runs/s; speed-up {t1 / t2:.2f}x")
    print(f"  CPU time per run (the process's, all threads): 1 thread {c1 * 1e3:.1f} ms, 2 threads {c2 * 1e3:.1f} ms; "
          f"wall x 2 / CPU on 2 threads = {2 * t2 / (n * c2):.2f} (1.0: both cores all the time)")
    print(f"  load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rows.append(("in process, 1 thread", t1))

    with cf.ProcessPoolExecutor(1) as pool:
        pool.submit(int, 0).result()  # the worker started before the clock
        tp, _ = best(lambda: flexarm.sweep(sc, params, metrics=metrics, executor=pool, chunksize=8), args.repeat)
    rows.append(("ProcessPoolExecutor(1), chunks of 8", tp))

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        Client = None
    if Client is not None:
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
        client.wait_for_workers(2)
        start2 = time.perf_counter() - t0
        client.close()
        cluster.close()
        print(f"local Dask cluster, 2 worker processes: {start2:.2f} s to start")
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
        td, _ = best(lambda: flexarm.sweep(sc, params, metrics=metrics, executor=client, chunksize=8), args.repeat)
        rows.append(("Dask, 1 worker process, chunks of 8", td))
        client.close()
        cluster.close()
    try:
        import ray
    except ImportError:
        print("Ray: not installed, not measured")
    else:
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, num_cpus=1, log_to_driver=False)
        tr, _ = best(lambda: flexarm.sweep(sc, params, metrics=metrics, executor="ray", chunksize=8), args.repeat)
        rows.append(("Ray, 1 CPU, chunks of 8", tr))
        ray.shutdown()

    print()
    print("| backend (one worker) | wall per run (ms) | overhead per run against one run() (ms) |")
    print("|---|---|---|")
    print(f"| Simulator(sc).run() | {single * 1e3:.1f} | 0 |")
    for name, t in rows:
        print(f"| {name} | {t / n * 1e3:.1f} | {(t / n - single) * 1e3:+.1f} |")


if __name__ == "__main__":
    main()
