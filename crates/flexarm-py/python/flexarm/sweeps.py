"""Many runs of one scenario: parameter sets (``grid``, ``sample``) and ``sweep``,
on this machine's cores or through an executor (``concurrent.futures``, a
``dask.distributed.Client``, Ray). docs/sweeps.md is the guide.

A run is the base scenario with some dotted keys replaced (``Scenario.replace``),
simulated to its end and measured in Rust (``metric_names()``: the figures of
``flexarm compare`` and the simulator's counters); user metrics are callables of
the run's log, evaluated where the run ran. A run that fails (a refused value, a
diverged simulation, an internal error) is a row with ``ok = False`` and its
``error``, never an exception that loses the others.

Monte-Carlo draws are made here, on the caller's side, from one seed, before
anything is sent anywhere: the rows do not depend on the backend, the number of
workers or the chunking. The engine's numbers are the same to the bit on every
backend (each run is independent and runs the same code).
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from ._flexarm import Scenario, __version__, _metric_names, _run_batch

__all__ = [
    "Normal",
    "Params",
    "SweepResult",
    "Uniform",
    "grid",
    "metric_names",
    "normal",
    "read_sweep",
    "sample",
    "sweep",
    "uniform",
]

#: Metrics whose values are counts (int64 columns); every other built-in is a float.
_INT_METRICS = frozenset({"lift_offs", "steps", "rejected_steps", "rhs_evals", "contact_events"})

#: Columns every row has besides the parameters and the metrics.
_FIXED = ("run", "ok", "error", "wall_time_s")


def metric_names() -> tuple[str, ...]:
    """The built-in metrics, computed in Rust inside each run (docs/sweeps.md
    defines each): the figures of ``flexarm compare`` (first touch, impact peak,
    lift-offs, overshoot, settling time, steady force error, tracking error,
    constraint drift, tip deflection peak and ripple, torque peaks and RMS), the
    normal force's mean and last value in contact, the largest radius error in
    rigid contact, the simulated time reached, the integrator's steps, rejected
    steps and RHS evaluations, and the contact events."""
    return tuple(_metric_names())


# -- parameter sets -----------------------------------------------------------


class Uniform:
    """Uniform distribution on [low, high) (``numpy.random.Generator.uniform``)."""

    def __init__(self, low: float, high: float) -> None:
        low, high = float(low), float(high)
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"uniform(low, high) needs finite low <= high, got ({low}, {high})")
        self.low, self.high = low, high

    def draw(self, rng: np.random.Generator, n: int) -> list[float]:
        """``n`` draws from ``rng``."""
        return [float(x) for x in rng.uniform(self.low, self.high, n)]

    def spec(self) -> dict[str, Any]:
        """The JSON description written into a sweep's metadata."""
        return {"uniform": [self.low, self.high]}

    def __repr__(self) -> str:
        return f"uniform({self.low!r}, {self.high!r})"


class Normal:
    """Normal distribution of mean ``mean`` and standard deviation ``std``
    (``numpy.random.Generator.normal``)."""

    def __init__(self, mean: float, std: float) -> None:
        mean, std = float(mean), float(std)
        if not (math.isfinite(mean) and math.isfinite(std) and std >= 0.0):
            raise ValueError(f"normal(mean, std) needs a finite mean and std >= 0, got ({mean}, {std})")
        self.mean, self.std = mean, std

    def draw(self, rng: np.random.Generator, n: int) -> list[float]:
        """``n`` draws from ``rng``."""
        return [float(x) for x in rng.normal(self.mean, self.std, n)]

    def spec(self) -> dict[str, Any]:
        """The JSON description written into a sweep's metadata."""
        return {"normal": [self.mean, self.std]}

    def __repr__(self) -> str:
        return f"normal({self.mean!r}, {self.std!r})"


def uniform(low: float, high: float) -> Uniform:
    """A uniform distribution on [low, high) for ``sample``."""
    return Uniform(low, high)


def normal(mean: float, std: float) -> Normal:
    """A normal distribution for ``sample``."""
    return Normal(mean, std)


def _plain(v: Any) -> Any:
    """numpy scalars and arrays as Python values (exact: float64 to float)."""
    if isinstance(v, np.generic | np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def _axes(axes: Mapping[str, Any] | None, kwargs: Mapping[str, Any], what: str) -> dict[str, Any]:
    """Dotted keys from a mapping and from keyword arguments (``__`` for ``.``)."""
    out: dict[str, Any] = {}
    for key, value in list((axes or {}).items()) + [(k.replace("__", "."), v) for k, v in kwargs.items()]:
        if not isinstance(key, str):
            raise TypeError(f"{what}: keys must be dotted scenario keys (str), got {type(key).__name__}")
        if key in out:
            raise ValueError(f"{what}: the key {key!r} is given twice")
        out[key] = value
    return out


class Params(Sequence[dict[str, Any]]):
    """A list of parameter sets (dicts of dotted keys to values) with the
    description of how they were made (``spec``, JSON-able, written into a sweep's
    metadata) and the seed of their draws (None for a grid)."""

    def __init__(self, rows: Iterable[Mapping[str, Any]], spec: Mapping[str, Any] | None = None, seed: int | None = None) -> None:
        self.rows: list[dict[str, Any]] = [{k: _plain(v) for k, v in r.items()} for r in rows]
        self.spec: dict[str, Any] = dict(spec) if spec is not None else {"kind": "list", "n": len(self.rows)}
        self.seed = seed

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: Any) -> Any:
        return self.rows[i]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.rows)

    def __repr__(self) -> str:
        return f"Params({len(self.rows)} runs, spec={self.spec!r})"


def grid(axes: Mapping[str, Sequence[Any]] | None = None, /, **kwargs: Sequence[Any]) -> Params:
    """Every combination of the values of each axis (the first axis varying
    slowest): ``grid({"surface.radius": [0.45, 0.5], "arm.link2.tip_mass": [0.01,
    0.02]})`` is 4 parameter sets. Keys are dotted scenario keys, given in the
    mapping or as keywords with ``__`` for the dots (``surface__radius=[...]``).
    Raises ValueError for an empty axis or a key given twice."""
    ax = _axes(axes, kwargs, "grid")
    lists: dict[str, list[Any]] = {}
    for k, v in ax.items():
        if isinstance(v, str | bytes) or not isinstance(v, Iterable):
            raise TypeError(f"grid: the axis {k!r} must be a sequence of values, got {type(v).__name__}")
        values = [_plain(x) for x in v]
        if not values:
            raise ValueError(f"grid: the axis {k!r} has no values")
        lists[k] = values
    rows: list[dict[str, Any]] = [{}]
    for k, values in lists.items():
        rows = [{**r, k: x} for r in rows for x in values]
    if not lists:
        rows = []
    return Params(rows, {"kind": "grid", "axes": lists})


def sample(n: int, distributions: Mapping[str, Any] | None = None, /, *, seed: int, **kwargs: Any) -> Params:
    """``n`` Monte-Carlo parameter sets: each key's value drawn from its
    distribution, ``uniform(low, high)``, ``normal(mean, std)``, or a callable
    ``f(rng) -> value`` called once per set with a ``numpy.random.Generator``.
    All draws come from ``numpy.random.default_rng(seed)``, key after key in the
    order given (all ``n`` draws of a key, then the next), so the same seed gives
    the same sets wherever they then run. Keys as for ``grid``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"sample: n must be an int >= 0, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise TypeError(f"sample: seed must be an int, got {type(seed).__name__}")
    dists = _axes(distributions, kwargs, "sample")
    rng = np.random.default_rng(seed)
    columns: dict[str, list[Any]] = {}
    spec: dict[str, Any] = {}
    for k, d in dists.items():
        if isinstance(d, Uniform | Normal):
            columns[k] = d.draw(rng, n)
            spec[k] = d.spec()
        elif callable(d):
            columns[k] = [_plain(d(rng)) for _ in range(n)]
            spec[k] = {"callable": getattr(d, "__qualname__", repr(d))}
        else:
            raise TypeError(
                f"sample: the distribution of {k!r} must be uniform(low, high), normal(mean, std) "
                f"or a callable f(rng), got {type(d).__name__}"
            )
    rows = [{k: columns[k][i] for k in columns} for i in range(n)]
    return Params(rows, {"kind": "sample", "n": n, "seed": seed, "distributions": spec}, seed=seed)


# -- the task a worker runs ---------------------------------------------------


def _run_chunk(
    scenario: Scenario,
    runs: list[int],
    params: list[dict[str, Any]],
    builtin: list[str],
    user: list[tuple[str, Callable[[dict[str, Any]], Any]]],
    threads: int,
    keep_logs: bool,
) -> list[dict[str, Any]]:
    """One chunk of a sweep: one Rust batch call over ``params`` (GIL released),
    then the user metrics of each run's log, where the chunk ran. Returns the
    rows (``run`` index, parameters, ``ok``, ``error``, ``wall_time_s``, the
    metrics) and, with ``keep_logs``, each run's ``log``."""
    raw = _run_batch(scenario, params, threads, keep_logs or bool(user))
    rows = []
    for run, p, r in zip(runs, params, raw):
        row: dict[str, Any] = {"run": run, **p, "ok": r["ok"], "error": r["error"], "wall_time_s": r["wall_time_s"]}
        for name in builtin:
            row[name] = r[name]
        log = r.get("log")
        for name, f in user:
            value = None
            if log is not None:
                try:
                    value = _plain(f(log))
                except Exception as e:  # a user metric's failure is the row's
                    row["ok"] = False
                    why = f"metric {name!r} raised {type(e).__name__}: {e}"
                    row["error"] = why if row["error"] is None else f"{row['error']}; {why}"
            row[name] = value
        if keep_logs:
            row["log"] = log
        rows.append(row)
    return rows


# -- results ------------------------------------------------------------------


class SweepResult:
    """The rows of a sweep, one per run in input order: ``run`` (the index), the
    parameters (one column per dotted key), ``ok``, ``error`` (None, or why the
    run failed), ``wall_time_s`` and the metrics (None where undefined), plus
    ``log`` with ``keep_logs=True``. ``scenario`` (the base scenario's TOML),
    ``spec`` (how the parameters were made), ``seed`` and ``version`` go into the
    Parquet file's metadata."""

    def __init__(
        self,
        rows: list[dict[str, Any]],
        param_keys: Sequence[str],
        metrics: Sequence[str],
        scenario: str,
        spec: Mapping[str, Any],
        seed: int | None,
        version: str = __version__,
    ) -> None:
        self.rows = rows
        self.param_keys = list(param_keys)
        self.metrics = list(metrics)
        self.scenario = scenario
        self.spec = dict(spec)
        self.seed = seed
        self.version = version

    @property
    def columns(self) -> list[str]:
        """The column names, in order (``log`` left out)."""
        return ["run", *self.param_keys, "ok", "error", "wall_time_s", *self.metrics]

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.rows[i]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.rows)

    def __repr__(self) -> str:
        failed = sum(1 for r in self.rows if not r["ok"])
        beyond = len(self.beyond_linear_range)
        return (
            f"SweepResult({len(self.rows)} runs, {len(self.succeeded)} ok, {beyond} beyond the linear range, "
            f"{failed} failed, metrics={len(self.metrics)})"
        )

    def column(self, name: str) -> list[Any]:
        """The values of one column, in run order."""
        return [r.get(name) for r in self.rows]

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows with ``ok = False``."""
        return [r for r in self.rows if not r["ok"]]

    @property
    def beyond_linear_range(self) -> list[dict[str, Any]]:
        """The rows that finished (``ok = True``) past ``sim.deflection_warn``
        (``beyond_linear_range = True``): their figures are those of the beam model
        outside its validity, never a success."""
        return [r for r in self.rows if r["ok"] and r.get("beyond_linear_range") is True]

    @property
    def succeeded(self) -> list[dict[str, Any]]:
        """The rows that count as a success: finished and within the linear range
        (``ok = True`` and ``beyond_linear_range`` not True)."""
        return [r for r in self.rows if r["ok"] and r.get("beyond_linear_range") is not True]

    def metadata(self) -> dict[str, str]:
        """The file metadata (str to str): ``flexarm.scenario`` (TOML text),
        ``flexarm.params`` (JSON spec), ``flexarm.param_keys``, ``flexarm.metrics``
        (JSON lists), ``flexarm.seed`` (JSON: int or null) and ``flexarm.version``."""
        return {
            "flexarm.scenario": self.scenario,
            "flexarm.params": json.dumps(self.spec),
            "flexarm.param_keys": json.dumps(self.param_keys),
            "flexarm.metrics": json.dumps(self.metrics),
            "flexarm.seed": json.dumps(self.seed),
            "flexarm.version": self.version,
        }

    def to_arrow(self) -> Any:
        """A ``pyarrow.Table`` (needs pyarrow: the ``parquet`` extra), the metadata
        in its schema."""
        return _arrow_table(self.rows, self.columns, self.metadata())

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` (the ``pandas`` extra); the metadata in ``.attrs``."""
        import pandas as pd

        df = pd.DataFrame({c: self.column(c) for c in self.columns}, columns=self.columns)
        df.attrs.update(self.metadata())
        return df

    def to_polars(self) -> Any:
        """A ``polars.DataFrame`` (the ``polars`` extra)."""
        import polars as pl

        return pl.DataFrame({c: self.column(c) for c in self.columns}, strict=False)

    def write_parquet(self, path: str | os.PathLike[str]) -> None:
        """Writes the rows to a Parquet file with the metadata (pyarrow)."""
        import pyarrow.parquet as pq

        tmp = f"{os.fspath(path)}.partial"
        pq.write_table(self.to_arrow(), tmp)
        os.replace(tmp, path)


def _arrow_table(rows: list[dict[str, Any]], columns: Sequence[str], metadata: Mapping[str, str] | None) -> Any:
    import pyarrow as pa

    arrays = []
    for c in columns:
        values = [r.get(c) for r in rows]
        if c in ("run",) or c in _INT_METRICS:
            arrays.append(pa.array(values, type=pa.int64()))
        elif c == "ok":
            arrays.append(pa.array(values, type=pa.bool_()))
        elif c == "error":
            arrays.append(pa.array(values, type=pa.string()))
        elif c in _BUILTIN_FLOATS or c == "wall_time_s":
            arrays.append(pa.array(values, type=pa.float64()))
        else:
            arrays.append(pa.array(values))
    table = pa.Table.from_arrays(arrays, names=list(columns))
    if metadata:
        table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in metadata.items()})
    return table


_BUILTIN_FLOATS = frozenset(metric_names()) - _INT_METRICS


def read_sweep(path: str | os.PathLike[str]) -> SweepResult:
    """A sweep's Parquet file (``out=`` or ``write_parquet``) read back, with its
    metadata (pyarrow)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    try:
        keys = json.loads(meta["flexarm.param_keys"])
        metrics = json.loads(meta["flexarm.metrics"])
    except KeyError:
        raise ValueError(f"{os.fspath(path)}: not a flexarm sweep (no flexarm.* metadata)") from None
    rows = table.to_pylist()
    return SweepResult(
        rows,
        keys,
        metrics,
        meta.get("flexarm.scenario", ""),
        json.loads(meta.get("flexarm.params", "{}")),
        json.loads(meta.get("flexarm.seed", "null")),
        meta.get("flexarm.version", ""),
    )


# -- the sweep ----------------------------------------------------------------


def _metrics_of(metrics: Any) -> tuple[list[str], list[tuple[str, Callable[[dict[str, Any]], Any]]]]:
    """Built-in names and (name, callable) user metrics of ``sweep(metrics=...)``."""
    names = metric_names()
    if metrics is None:
        return list(names), []
    items: list[tuple[str, Any]]
    if isinstance(metrics, Mapping):
        items = [(str(k), v) for k, v in metrics.items()]
    elif isinstance(metrics, str) or callable(metrics):
        items = [(metrics if isinstance(metrics, str) else getattr(metrics, "__name__", "metric"), metrics)]
    else:
        items = [(m if isinstance(m, str) else getattr(m, "__name__", f"metric_{i}"), m) for i, m in enumerate(metrics)]
    builtin, user, seen = [], [], set()
    for name, m in items:
        if name in seen:
            raise ValueError(f"sweep: the metric {name!r} is named twice")
        seen.add(name)
        if isinstance(m, str):
            if m not in names:
                raise ValueError(f"sweep: no built-in metric {m!r}; the built-in metrics are {', '.join(names)}")
            builtin.append(m)
        elif callable(m):
            if name in names or name in _FIXED:
                raise ValueError(f"sweep: the user metric {name!r} has the name of a built-in column")
            user.append((name, m))
        else:
            raise TypeError(f"sweep: a metric is a built-in name or a callable of the log, got {type(m).__name__}")
    return builtin, user


def _kind(executor: Any) -> str:
    if executor is None:
        return "local"
    if isinstance(executor, str):
        if executor == "ray":
            return "ray"
        raise ValueError(f"sweep: executor must be None, a concurrent.futures.Executor, a dask.distributed.Client or \"ray\", got {executor!r}")
    mod = type(executor).__module__ or ""
    if mod.startswith("distributed") and hasattr(executor, "gather"):
        return "dask"
    if mod.startswith("ray"):
        return "ray"
    if hasattr(executor, "submit"):
        return "futures"
    raise TypeError(f"sweep: executor has no submit(): {type(executor).__name__}")


class _Parts:
    """``out=``: each finished chunk as ``<out>.parts/runs-<first>-<last>.parquet``
    (written then renamed, so a part on disk is whole); the final file joins them."""

    def __init__(self, out: str, columns: list[str], metadata: dict[str, str]) -> None:
        self.out, self.columns, self.metadata = out, columns, metadata
        self.dir = f"{out}.parts"

    def done(self) -> list[dict[str, Any]]:
        """Rows already on disk: the final file's, or the parts'."""
        import pyarrow.parquet as pq

        rows: list[dict[str, Any]] = []
        if os.path.exists(self.out):
            self._check(pq.read_schema(self.out).metadata, self.out)
            rows.extend(pq.read_table(self.out).to_pylist())
        if os.path.isdir(self.dir):
            for name in sorted(os.listdir(self.dir)):
                if name.endswith(".parquet"):
                    path = os.path.join(self.dir, name)
                    self._check(pq.read_schema(path).metadata, path)
                    rows.extend(pq.read_table(path).to_pylist())
        return rows

    def _check(self, meta: Any, path: str) -> None:
        meta = {k.decode(): v.decode() for k, v in (meta or {}).items()}
        for key in ("flexarm.scenario", "flexarm.param_keys", "flexarm.metrics"):
            if meta.get(key) != self.metadata[key]:
                raise ValueError(
                    f"{path}: resume=True, but this file is of another sweep ({key} differs); "
                    "give another out= or remove it"
                )

    def write(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow.parquet as pq

        os.makedirs(self.dir, exist_ok=True)
        runs = [r["run"] for r in rows]
        path = os.path.join(self.dir, f"runs-{min(runs):09d}-{max(runs):09d}.parquet")
        pq.write_table(_arrow_table(rows, self.columns, self.metadata), f"{path}.partial")
        os.replace(f"{path}.partial", path)

    def finish(self, result: SweepResult) -> None:
        result.write_parquet(self.out)
        shutil.rmtree(self.dir, ignore_errors=True)


def sweep(
    scenario: Scenario | str | os.PathLike[str],
    params: Iterable[Mapping[str, Any]],
    metrics: Any = None,
    executor: Any = None,
    chunksize: int | None = None,
    seed: int | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    *,
    threads: int | None = None,
    keep_logs: bool = False,
) -> SweepResult:
    """Runs ``scenario`` (a ``Scenario`` or a path) once per parameter set of
    ``params`` (``grid``, ``sample``, or any iterable of mappings of dotted keys
    to values) and returns a ``SweepResult``, one row per run in input order.

    ``metrics``: None (every built-in, ``metric_names()``), or a list (or a dict
    name -> metric) of built-in names and callables ``f(log) -> value`` of the
    run's log (the dict ``Simulator.run()`` returns), evaluated where the run ran;
    logs travel back only with ``keep_logs=True``.

    ``executor``: None runs in this process, each chunk one Rust call on
    ``threads`` threads (None: every core) with the GIL released; a
    ``concurrent.futures.Executor`` or a ``dask.distributed.Client`` runs each
    chunk as a task (``threads`` per task, default 1); ``"ray"`` runs them as Ray
    tasks (``ray.init()`` first for a cluster; otherwise a local Ray is started,
    whose servers listen on every interface: docs/sweeps.md). ``chunksize``: runs per task (default: 8 per thread in
    process, about 4 tasks per worker otherwise).

    ``seed``: recorded in the metadata (default: the seed of a ``sample``).
    ``out``: a Parquet file; finished chunks are written under ``<out>.parts/`` as
    they arrive and joined into ``out`` at the end, so an interrupted sweep keeps
    them, and ``resume=True`` runs only the runs not on disk. Without ``resume``
    an existing ``out`` (or its parts) is an error (FileExistsError).
    """
    sc = scenario if isinstance(scenario, Scenario) else Scenario.load(scenario)
    p = params if isinstance(params, Params) else Params(params)
    if seed is None:
        seed = p.seed
    builtin, user = _metrics_of(metrics)
    kind = _kind(executor)
    keys: list[str] = []
    for r in p.rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    result = SweepResult([], keys, builtin + [n for n, _ in user], sc.text, p.spec, seed)
    n = len(p.rows)
    if chunksize is not None and (isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1):
        raise ValueError(f"sweep: chunksize must be an int >= 1, got {chunksize!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 0):
        raise ValueError(f"sweep: threads must be an int >= 0 (0: every core), got {threads!r}")

    # What is on disk already.
    slots: list[dict[str, Any] | None] = [None] * n
    parts = None
    if out is not None:
        parts = _Parts(os.fspath(out), result.columns, result.metadata())
        if not resume and (os.path.exists(parts.out) or os.path.isdir(parts.dir)):
            raise FileExistsError(f"{parts.out}: exists already; pass resume=True to finish that sweep, or remove it")
        for row in parts.done() if resume else []:
            i = row["run"]
            if not (0 <= i < n) or any(row.get(k) != p.rows[i].get(k) for k in keys):
                raise ValueError(f"{parts.out}: resume=True, but run {i} on disk has other parameters than this sweep's")
            slots[i] = row
    todo = [i for i in range(n) if slots[i] is None]

    # Chunks.
    cores = os.cpu_count() or 1
    if kind == "local":
        per_task_threads = 0 if threads is None else threads
        size = chunksize or 8 * (per_task_threads or cores)
    else:
        per_task_threads = 1 if threads is None else threads
        size = chunksize or max(1, math.ceil(len(todo) / (4 * cores)))
    chunks = [todo[k : k + size] for k in range(0, len(todo), size)]

    def args(chunk: list[int]) -> tuple[Any, ...]:
        return (sc, chunk, [p.rows[i] for i in chunk], builtin, user, per_task_threads, keep_logs)

    def take(rows: list[dict[str, Any]]) -> None:
        for row in rows:
            slots[row["run"]] = row
        if parts is not None:
            parts.write([{k: v for k, v in r.items() if k != "log"} for r in rows])

    if kind == "local":
        for chunk in chunks:
            take(_run_chunk(*args(chunk)))
    elif kind == "futures":
        import concurrent.futures as cf

        futures = [executor.submit(_run_chunk, *args(c)) for c in chunks]
        for fut in cf.as_completed(futures):
            take(fut.result())
    elif kind == "dask":
        from distributed import as_completed

        futures = [executor.submit(_run_chunk, *args(c), pure=False) for c in chunks]
        for fut in as_completed(futures):
            take(fut.result())
    else:  # ray
        import ray

        if not ray.is_initialized():
            ray.init(
                _node_ip_address="127.0.0.1",
                include_dashboard=False,
                num_cpus=cores,
                log_to_driver=False,
            )
        task = ray.remote(max_retries=3)(_run_chunk)
        pending = [task.remote(*args(c)) for c in chunks]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            take(ray.get(ready[0]))

    result.rows = [r if r is not None else {"run": i, **p.rows[i], "ok": False, "error": "internal error: no result"} for i, r in enumerate(slots)]
    if parts is not None:
        parts.finish(result)
    return result

