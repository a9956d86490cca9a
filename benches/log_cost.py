"""What writing the log costs `flexarm run`, in CPU time, and what it weighs.

Runs the paper case (or SCENARIO) with every chunk compression, interleaved, REPS
times each, and a run with one log row every 10 s (what the simulation costs
without the log, the same steps), and prints medians; with `--baseline OLD`, the
same runs of another flexarm binary interleaved with them (run by run), and the
ratios new / old of the writer's CPU time and of the file:

- `cpu`: the process's CPU time (user + system, every thread: os.wait4's rusage),
  which the machine's other load does not inflate the way it does wall time;
- `writer_cpu`: the writer thread's CPU time (the summary's `log_writer_cpu_s`),
  and `loop_cpu` = cpu - writer_cpu, the simulation thread's;
- `loop_log_cpu` = loop_cpu - the no-log run's cpu: what the log costs the
  simulation thread (recording the rows, the summary's figures, handing them over);
- `sim`, `loop_log`, `writer`: the summary's wall times, for reference;
- `writer / sim` = writer_cpu / the no-log run's cpu: the writer thread's CPU
  time against the simulation's own (the aim of issue 29: at most 0.3);
- the file's size; and the fraction of it that is the content of the logs written
  before `/arm/energy` and `/arm/surface` existed (both files rewritten by the
  mcap package's writer, with and without those topics).

    python benches/log_cost.py [--bin target/release/flexarm] [--baseline OLD] [--reps 10] [SCENARIO]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(binary: str, scenario: Path, out: Path, extra: list[str]) -> tuple[float, dict]:
    args = [binary, "run", str(scenario), "-o", str(out), "--force", "--json", *extra]
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    assert p.stdout is not None
    text = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    if status != 0:
        sys.exit(f"{' '.join(args)}: exit status {status}")
    return usage.ru_utime + usage.ru_stime, json.loads(text)


def without(path: Path, drop: set[str], compression: str) -> int:
    """Size of the log at `path` rewritten without the topics `drop`, chunks
    compressed with `compression` (the mcap package's writer, same chunk size)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    with tempfile.TemporaryFile() as tmp, path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(tmp, compression=kind)
        w.start(profile="", library="log_cost.py")
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic in drop:
                continue
            if channel.id not in channels:
                if schema.id not in schemas:
                    schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                          schemas[schema.id])
            w.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                          message.sequence)
        w.finish()
        return tmp.tell()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "examples" / "choi1998.toml"))
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "flexarm"))
    ap.add_argument("--baseline", help="another flexarm binary, run interleaved with --bin")
    ap.add_argument("--reps", type=int, default=10)
    args = ap.parse_args()
    scenario = Path(args.scenario)
    work = Path(tempfile.mkdtemp(prefix="log_cost."))
    text = scenario.read_text()
    lines = [("log_rate_hz = 0.1" if line.strip().startswith("log_rate_hz") else line) for line in text.splitlines()]
    if not any(line.startswith("log_rate_hz") for line in lines):
        sys.exit(f"{scenario}: give sim.log_rate_hz explicitly")
    nolog = work / "nolog.toml"
    nolog.write_text("\n".join(lines) + "\n")
    configs = [("no log rows", nolog, ["--compression", "zstd"])] + [
        (c, scenario, ["--compression", c]) for c in ("zstd", "lz4", "none")
    ] + [("json, zstd", scenario, ["--encoding", "json"])]
    binaries = [("new", args.bin)] + ([("old", args.baseline)] if args.baseline else [])
    results: dict[tuple[str, str], list[tuple[float, dict]]] = {(b, name): [] for b, _ in binaries for name, _, _ in configs}
    for _ in range(args.reps):
        for name, path, extra in configs:
            for b, binary in binaries:
                out = work / f"{b}-{name.replace(', ', '-')}.mcap"
                results[(b, name)].append(run(binary, path, out, extra))
    med = statistics.median
    print(f"{scenario.name}: medians of {args.reps} interleaved runs; CPU times in s")
    print("| binary | run | cpu | loop_cpu | loop_log_cpu | writer_cpu | writer / sim | sim (wall) | loop_log (wall) | writer (wall) | file, B |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    writer: dict[tuple[str, str], float] = {}
    size: dict[tuple[str, str], int] = {}
    for b, binary in binaries:
        base = med(cpu for cpu, _ in results[(b, "no log rows")])
        for name, _, _ in configs:
            rs = results[(b, name)]
            cpu = med(c for c, _ in rs)
            writer[(b, name)] = writer_cpu = med(d.get("log_writer_cpu_s") or 0.0 for _, d in rs)
            loop_cpu = med(c - (d.get("log_writer_cpu_s") or 0.0) for c, d in rs)
            size[(b, name)] = rs[0][1]["log_bytes"]
            print(f"| {b} | {name} | {cpu:.4f} | {loop_cpu:.4f} | {loop_cpu - base:+.4f} | {writer_cpu:.4f} | "
                  f"{writer_cpu / base:.2f} | {med(d['simulation_time_s'] for _, d in rs):.4f} | "
                  f"{med(d['logging_time_s'] for _, d in rs):.4f} | "
                  f"{med(d.get('log_writer_time_s') or 0.0 for _, d in rs):.4f} | {size[(b, name)]:,} |")
    if args.baseline:
        print()
        print("| run | writer_cpu new / old | file new / old |")
        print("| --- | --- | --- |")
        for name, _, _ in configs[1:]:
            print(f"| {name} | {writer[('new', name)] / writer[('old', name)]:.2f} | {size[('new', name)] / size[('old', name)]:.3f} |")
    try:
        old = {"/arm/energy", "/arm/surface"}
        print()
        for c in ("zstd", "lz4"):
            path = work / f"new-{c}.mcap"
            full, less = without(path, set(), c), without(path, old, c)
            print(f"{c}: rewritten by the mcap package (its chunk size and level): {full:,} B whole, "
                  f"{less:,} B without {sorted(old)} ({less / full:.3f} of it)")
    except ImportError:
        print("(pip install mcap for the sizes without /arm/energy and /arm/surface)")


if __name__ == "__main__":
    main()
