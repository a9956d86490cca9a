#!/usr/bin/env python3
"""Prints the medians of the last criterion run as a Markdown table.

    python3 benches/criterion_medians.py [TARGET_DIR]   # default: target

criterion prints [low, estimate, high] of the mean per iteration; the median per
iteration (robust to a busy machine's outliers) is in
TARGET_DIR/criterion/<group>/<bench>/new/estimates.json, with its 95 % interval.
"""

import json
import sys
from pathlib import Path


def fmt(ns: float) -> str:
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("µs", 1e3)):
        if ns >= scale:
            return f"{ns / scale:.3g} {unit}"
    return f"{ns:.3g} ns"


def main() -> int:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "target") / "criterion"
    rows = []
    for est in sorted(root.glob("**/new/estimates.json")):
        bench = json.loads((est.parent / "benchmark.json").read_text())
        med = json.loads(est.read_text())["median"]
        ci = med["confidence_interval"]
        rows.append((bench["full_id"], med["point_estimate"], ci["lower_bound"], ci["upper_bound"]))
    if not rows:
        print(f"no criterion results under {root}", file=sys.stderr)
        return 1
    print("| bench | median | 95 % interval |")
    print("| --- | --- | --- |")
    for name, m, lo, hi in rows:
        print(f"| `{name}` | {fmt(m)} | {fmt(lo)} – {fmt(hi)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
