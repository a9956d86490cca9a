"""``python -m flexarm tune TUNE.toml``: ``flexarm.tune`` from a file
(docs/sweeps.md, "Tuning a law"). The Rust command line has no optimiser; this
entry point is the Python package's, with the same bad-input rule: one line
naming the file and the key on stderr, exit status 2, before any run."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
from pathlib import Path
from typing import Any

from ._flexarm import Scenario
from .sweeps import Params, grid, normal, sample, uniform

_TOP = {"scenario", "replace", "params", "scenarios", "objective", "budget", "seed", "population"}
_SET = {"grid", "sample", "samples", "seed", "list"}


class _Bad(Exception):
    """Bad input: the message names the file and the key."""


def _dotted(d: dict[str, Any], leaf: Any = None, prefix: str = "") -> dict[str, Any]:
    """A table's keys as dotted keys: TOML reads ``controller.kind = "pd"`` as a
    nested table and ``"controller.kind" = "pd"`` as one key; both mean the key.
    ``leaf(v)``: a table that is a value (bounds, a distribution), not nesting."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (leaf is not None and leaf(v)) and v:
            out.update(_dotted(v, leaf, key + "."))
        else:
            out[key] = v
    return out


def _is_bounds(v: dict[str, Any]) -> bool:
    return "bounds" in v or "scale" in v


def _is_distribution(v: dict[str, Any]) -> bool:
    return bool(set(v) & {"uniform", "normal"})


def _scenario(path: Path, doc: dict[str, Any]) -> Scenario:
    name = doc.get("scenario")
    if not isinstance(name, str):
        raise _Bad(f"{path}: key `scenario`: the base scenario's path (a string, relative to this file) is required")
    sc_path = (path.parent / name) if not os.path.isabs(name) else Path(name)
    try:
        sc = Scenario.load(sc_path)
    except OSError as e:
        raise _Bad(f"{path}: key `scenario`: cannot read {sc_path}: {e.strerror or e}") from None
    except ValueError as e:
        raise _Bad(f"{path}: key `scenario`: {e}") from None
    edits = doc.get("replace", {})
    if not isinstance(edits, dict):
        raise _Bad(f"{path}: key `replace`: a table of dotted scenario keys to values")
    edits = _dotted(edits)
    if edits:
        try:
            sc = sc.replace(edits)
        except ValueError as e:
            raise _Bad(f"{path}: key `replace`: {e}") from None
    return sc


def _distribution(path: Path, key: str, v: Any) -> Any:
    where = f"{path}: key `scenarios.sample.{key}`"
    if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in ("uniform", "normal"):
        raise _Bad(f"{where}: a distribution is {{ uniform = [low, high] }} or {{ normal = [mean, std] }}")
    kind, args = next(iter(v.items()))
    if not isinstance(args, list) or len(args) != 2:
        raise _Bad(f"{where}.{kind}: needs two numbers")
    try:
        return uniform(*args) if kind == "uniform" else normal(*args)
    except (TypeError, ValueError) as e:
        raise _Bad(f"{where}.{kind}: {e}") from None


def _set(path: Path, doc: dict[str, Any]) -> Params | list[dict[str, Any]] | None:
    s = doc.get("scenarios")
    if s is None:
        return None
    if not isinstance(s, dict):
        raise _Bad(f"{path}: key `scenarios`: a table with [scenarios.grid], [scenarios.sample] (samples, seed) or list")
    unknown = sorted(set(s) - _SET)
    if unknown:
        raise _Bad(f"{path}: key `scenarios.{unknown[0]}`: unknown key; the valid keys are {', '.join(sorted(_SET))}")
    if "list" in s:
        if set(s) - {"list"}:
            raise _Bad(f"{path}: key `scenarios.list`: give either a list of override tables or a grid/sample, not both")
        items = s["list"]
        if not isinstance(items, list) or not items or not all(isinstance(x, dict) for x in items):
            raise _Bad(f"{path}: key `scenarios.list`: a non-empty array of override tables ({{ \"surface.radius\" = 0.45 }})")
        return [_dotted(x) for x in items]
    rows: list[dict[str, Any]] = [{}]
    if "grid" in s:
        g = s["grid"]
        if not isinstance(g, dict) or not g:
            raise _Bad(f"{path}: key `scenarios.grid`: a table of dotted keys to arrays of values")
        try:
            rows = list(grid(_dotted(g)))
        except (TypeError, ValueError) as e:
            raise _Bad(f"{path}: key `scenarios.grid`: {e}") from None
    has_sample = "sample" in s
    if has_sample != ("samples" in s) or has_sample != ("seed" in s):
        raise _Bad(f"{path}: key `scenarios.sample`: [scenarios.sample] goes with `scenarios.samples` and `scenarios.seed`, each required with it")
    if has_sample:
        n, seed, dists = s["samples"], s["seed"], s["sample"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise _Bad(f"{path}: key `scenarios.samples`: an integer >= 1, got {n!r}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise _Bad(f"{path}: key `scenarios.seed`: an integer, got {seed!r}")
        if not isinstance(dists, dict) or not dists:
            raise _Bad(f"{path}: key `scenarios.sample`: a table of dotted keys to distributions")
        draws = sample(n, {k: _distribution(path, k, v) for k, v in _dotted(dists, _is_distribution).items()}, seed=seed)
        # Every grid point with every draw, as `flexarm sweep` does.
        rows = [{**r, **d} for r in rows for d in draws]
    return rows


def load(path: str | os.PathLike[str]) -> tuple[Scenario, dict[str, Any]]:
    """The base scenario and ``tune``'s arguments from a TUNE.toml file; raises
    ``_Bad`` naming the file and the key."""
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except OSError as e:
        raise _Bad(f"{p}: cannot read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise _Bad(f"{p}: {e}") from None
    unknown = sorted(set(doc) - _TOP)
    if unknown:
        raise _Bad(f"{p}: key `{unknown[0]}`: unknown key; the valid keys are {', '.join(sorted(_TOP))}")
    sc = _scenario(p, doc)
    params = doc.get("params")
    if not isinstance(params, dict) or not params:
        raise _Bad(f"{p}: key `params`: a table of dotted keys to [low, high], [\"log\", low, high] or {{ bounds = [low, high], scale = \"log\" }} is required")
    params = _dotted(params, _is_bounds)
    kw: dict[str, Any] = {"scenarios": _set(p, doc)}
    if "objective" in doc:
        if not isinstance(doc["objective"], dict):
            raise _Bad(f"{p}: key `objective`: a table of weights (term or metric name = weight)")
        kw["objective"] = _dotted(doc["objective"])
    for key in ("budget", "seed", "population"):
        if key in doc:
            v = doc[key]
            if isinstance(v, bool) or not isinstance(v, int):
                raise _Bad(f"{p}: key `{key}`: an integer, got {v!r}")
            kw[key] = v
    return sc, {"params": params, **kw}


def _history_json(res: Any) -> str:
    def plain(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [plain(v) for v in x]
        return x

    return json.dumps(plain({
        "best": res.best, "best_objective": res.best_objective, "baseline": res.baseline,
        "baseline_objective": res.baseline_objective, "budget": res.budget, "seed": res.seed,
        "population": res.population, "generations": res.generations, "runs": res.runs,
        "history": res.history,
    }), indent=1)


def main(argv: list[str] | None = None) -> int:
    from .tuning import tune

    ap = argparse.ArgumentParser(prog="python -m flexarm tune", description="Tune a law's gains (flexarm.tune) from a TUNE.toml file.")
    ap.add_argument("file", help="the tuning file (docs/sweeps.md, \"Tuning a law\")")
    ap.add_argument("-o", "--output", help="the tuned scenario's TOML (default: <file stem>-tuned.toml beside the file)")
    ap.add_argument("--history", help="also write the result and every candidate's record as JSON")
    ap.add_argument("--force", action="store_true", help="overwrite existing outputs")
    args = ap.parse_args(argv)
    path = Path(args.file)
    out = Path(args.output) if args.output else path.with_name(f"{path.stem}-tuned.toml")
    try:
        for o in [out] + ([Path(args.history)] if args.history else []):
            if o.exists() and not args.force:
                raise _Bad(f"{o}: exists already; pass --force to overwrite it")
        sc, kw = load(path)
        try:
            res = tune(sc, **kw)
        except (ValueError, TypeError) as e:
            raise _Bad(f"{path}: {e}") from None
    except _Bad as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out.write_text(res.to_toml())
    if args.history:
        Path(args.history).write_text(_history_json(res))
    print(res)
    print(f"tuned scenario: {out}" + (f"; history: {args.history}" if args.history else ""))
    return 0
