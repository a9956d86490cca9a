"""CPU time of whole `flexarm run` processes, alternated between binaries.

On a shared machine wall time follows the neighbours; the child's CPU time
(`getrusage`) much less. Usage:

    python3 benches/cli_cpu_time.py --repeat 20 BIN1:SCENARIO1 BIN2:SCENARIO2 ...

prints, per pair, the steps (rejected), RHS evaluations and the best / median CPU
time of the runs (each run writes its log to a temporary file). Used for the
issue 14 tables in docs/performance.md.
"""
import argparse
import json
import resource
import statistics
import subprocess
import tempfile
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("pairs", nargs="+", help="BINARY:SCENARIO")
    args = ap.parse_args()
    pairs = [p.split(":", 1) for p in args.pairs]
    cpu = {i: [] for i in range(len(pairs))}
    info = {}
    with tempfile.TemporaryDirectory() as tmp:
        log = str(Path(tmp) / "run.mcap")
        for _ in range(args.repeat):
            for i, (binary, scenario) in enumerate(pairs):
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                out = subprocess.run([binary, "run", scenario, "-o", log, "--force", "--json"],
                                     capture_output=True, text=True, check=True).stdout
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[i].append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
                d = json.loads(out)
                info[i] = (d["steps"], d["rejected_steps"], d["rhs_evals"])
    print("| binary | scenario | steps (rejected) | RHS evaluations | CPU time, best / median |")
    print("| --- | --- | --- | --- | --- |")
    for i, (binary, scenario) in enumerate(pairs):
        s, r, e = info[i]
        c = cpu[i]
        print(f"| {binary} | {scenario} | {s:,} ({r}) | {e:,} | {min(c) * 1e3:.1f} / {statistics.median(c) * 1e3:.1f} ms |")


if __name__ == "__main__":
    main()
