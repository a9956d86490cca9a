"""Gain tuning: ``flexarm.tune`` searches a law's gains (dotted scenario keys
within bounds) for the least objective over a set of scenarios, with a budget of
runs and a seed (docs/sweeps.md, "Tuning a law", is the guide).

The optimiser is scipy's differential evolution (Storn and Price, *J. Global
Optim.* 11, 1997; ``scipy.optimize.differential_evolution``), a population method
that needs no gradient and tolerates the objective's plateaus and jumps (a run
that fails or leaves the linear range is a penalty, not a number near its
neighbours'). It is driven with ``vectorized=True``: each generation's whole
population comes to this module at once and runs as one ``flexarm.sweep`` of
(candidate x scenario) runs, on whatever executor the sweep is given. Its random
draws come from the seed alone and every run is deterministic, so a seed gives
the same candidates, objectives and best on every executor.

The objective of a candidate is the mean, over the scenario set, of a per-run
objective: by default a weighted sum of normalised figures of the run (steady
force error, tracking, peak torque, settling) with penalties above any success
for a run that failed, left the linear beam model's range, or never touched
(``default_objective``).
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ._flexarm import Scenario
from ._identify_inputs import _log_scale, _lookup, _split_index
from .sweeps import Params, _metrics_of, metric_names, sweep

__all__ = [
    "DEFAULT_WEIGHTS",
    "FORCE_COLUMN",
    "PENALTY_BEYOND_RANGE",
    "PENALTY_FAILED",
    "PENALTY_NO_FIGURES",
    "SCALES",
    "SUCCESS_CAP",
    "TuneResult",
    "default_objective",
    "tune",
]

# -- the objective --------------------------------------------------------------

#: The default objective's weights, one per term (``default_objective``).
DEFAULT_WEIGHTS: Mapping[str, float] = {
    "force_rms": 1.0,
    "force_bias": 1.0,
    "tracking": 1.0,
    "torque": 0.1,
    "settling": 0.5,
}

#: The scale each term is divided by before it is weighted: the force terms by
#: the run's set force F* (so 1.0 is an error of 100 % of F*), tracking by 10 mm,
#: the peak torque by 10 N m, settling by 1 s.
SCALES: Mapping[str, float | str] = {
    "force_rms": "F*",
    "force_bias": "F*",
    "tracking": 0.01,
    "torque": 10.0,
    "settling": 1.0,
}

#: A successful run's weighted sum is capped here, so that every penalty is
#: larger than any success.
SUCCESS_CAP = 1000.0
#: A run in range that has no figure for a weighted term: it never touched, or
#: its law has no set force (no force figures).
PENALTY_NO_FIGURES = 2000.0
#: A run past ``sim.deflection_warn`` (``beyond_linear_range``): 5000 plus 1000
#: times its largest deflection ratio (capped at 1), so that the optimiser is led
#: back towards the range.
PENALTY_BEYOND_RANGE = 5000.0
#: A run that failed (``ok = False``: refused, diverged, internal error).
PENALTY_FAILED = 10000.0

#: The column ``tune`` adds to each run's row: the set force F* of the run's law,
#: the log's ``force_desired`` at its last row (NaN for a law with none).
FORCE_COLUMN = "force_desired_n"

#: Built-in metrics each default term is computed from.
_TERM_METRICS = {
    "force_rms": ("steady_force_error_rms_n",),
    "force_bias": ("steady_force_error_mean_n",),
    "tracking": ("tracking_error_rms_m",),
    "torque": ("tau1_peak_nm", "tau2_peak_nm"),
    "settling": ("settling_time_s", "first_touch_s", "t_end_s"),
}


def _number(v: Any) -> float | None:
    if v is None or isinstance(v, bool):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _term(name: str, row: Mapping[str, Any]) -> float | None:
    """The normalised value of one term of the default objective, or None where
    the run has no such figure."""
    if name in ("force_rms", "force_bias"):
        f = _number(row.get(FORCE_COLUMN))
        e = _number(row.get("steady_force_error_rms_n" if name == "force_rms" else "steady_force_error_mean_n"))
        if f is None or f <= 0.0 or e is None:
            return None
        return abs(e) / f
    if name == "tracking":
        e = _number(row.get("tracking_error_rms_m"))
        return None if e is None else e / 0.01
    if name == "torque":
        peaks = [_number(row.get(k)) for k in ("tau1_peak_nm", "tau2_peak_nm")]
        if any(p is None for p in peaks):
            return None
        return max(peaks) / 10.0  # type: ignore[type-var, operator]
    if name == "settling":
        s = _number(row.get("settling_time_s"))
        if s is None:
            # Never settled into the 5 % band to the end: the whole time in
            # contact, from the touch to the end, counts as unsettled.
            touch, end = _number(row.get("first_touch_s")), _number(row.get("t_end_s"))
            if touch is None or end is None:
                return None
            s = max(end - touch, 0.0)
        return s / 1.0
    # A built-in metric named directly: its raw value.
    return _number(row.get(name))


def _check_weights(weights: Mapping[str, Any]) -> dict[str, float]:
    names = metric_names()
    out: dict[str, float] = {}
    for k, w in weights.items():
        if k not in DEFAULT_WEIGHTS and k not in names:
            raise ValueError(
                f"tune: objective: no term {k!r}; the terms are {', '.join(DEFAULT_WEIGHTS)}, "
                f"or a built-in metric by name (flexarm.metric_names())"
            )
        x = _number(w)
        if x is None or x < 0.0:
            raise ValueError(f"tune: objective: the weight of {k!r} must be a finite number >= 0, got {w!r}")
        out[k] = x
    if not any(out.values()):
        raise ValueError("tune: objective: every weight is zero")
    _check_term_metrics(out)
    return out


def _check_term_metrics(weights: Mapping[str, float]) -> None:
    """Every weighted term's metrics exist in this build (a renamed metric would
    otherwise make every run 'without figures')."""
    names = set(metric_names())
    for term, w in weights.items():
        missing = [m for m in _TERM_METRICS.get(term, ()) if m not in names]
        if w and missing:
            raise RuntimeError(f"tune: the objective's term {term!r} reads the metric(s) {', '.join(missing)}, which this build of flexarm does not have")


def default_objective(row: Mapping[str, Any], weights: Mapping[str, float] | None = None) -> float:
    """The per-run objective of ``tune`` for one sweep row (plus the
    ``force_desired_n`` column ``tune`` adds), smaller is better:

    - a failed run (``ok`` false): ``PENALTY_FAILED`` (10000);
    - a run past the linear range (``beyond_linear_range``): ``PENALTY_BEYOND_RANGE``
      + 1000 min(``deflection_ratio_max``, 1) (5000 to 6000);
    - a run without a figure that a weighted term needs (no touch, no set force):
      ``PENALTY_NO_FIGURES`` (2000);
    - otherwise ``min(sum_k w_k m_k, SUCCESS_CAP)`` (at most 1000), with the terms
      ``force_rms`` = steady_force_error_rms_n / F*, ``force_bias`` =
      \\|steady_force_error_mean_n\\| / F*, ``tracking`` = tracking_error_rms_m /
      10 mm, ``torque`` = max(tau1_peak_nm, tau2_peak_nm) / 10 N m, ``settling`` =
      settling_time_s / 1 s (a run that never settles: the time from its touch
      to its end). ``weights`` (default ``DEFAULT_WEIGHTS``) names terms or
      built-in metrics (taken raw); terms it leaves out count zero.
    """
    w = dict(DEFAULT_WEIGHTS) if weights is None else _check_weights(weights)
    if not row.get("ok", False):
        return PENALTY_FAILED
    if row.get("beyond_linear_range"):
        ratio = _number(row.get("deflection_ratio_max"))
        return PENALTY_BEYOND_RANGE + 1000.0 * min(ratio if ratio is not None else 1.0, 1.0)
    total = 0.0
    for name, wk in w.items():
        if wk == 0.0:
            continue
        m = _term(name, row)
        if m is None:
            return PENALTY_NO_FIGURES
        total += wk * m
    return min(total, SUCCESS_CAP)


def _force_desired_n(log: Mapping[str, Any]) -> float:
    """The set force of the run's law at its last logged row (NaN if none)."""
    f = np.asarray(log.get("force_desired", []), dtype=float)
    return float(f[-1]) if f.size else math.nan


def _needed_metrics(weights: Mapping[str, float] | None) -> list[str]:
    """The built-in metrics the rows need for the default objective (and the
    figures the history keeps)."""
    names = set(metric_names())
    need = ["first_touch_s", "t_end_s", "beyond_linear_range", "deflection_ratio_max"]
    for term in (weights or DEFAULT_WEIGHTS):
        for m in _TERM_METRICS.get(term, (term,)):
            if m not in need:
                need.append(m)
    for terms in _TERM_METRICS.values():
        for m in terms:
            if m not in need:
                need.append(m)
    return [m for m in need if m in names]


# -- the parameters -------------------------------------------------------------


class _Param:
    """One tuned gain: its key (a dotted scenario key, or ``key[i]`` for an element
    of a list), bounds and scale (the optimiser works in ``ln x`` on a log scale)."""

    def __init__(self, name: str, low: float, high: float, log: bool) -> None:
        self.name, self.low, self.high, self.log = name, low, high, log
        self.key, self.index = _split_index(name)
        # The values encoded so far, by their code: exp(ln x) is not always x (5.0
        # comes back as 4.999999999999999), and a candidate that is the scenario's
        # own gain must run, and be reported, as that gain to the bit.
        self._encoded: dict[float, float] = {}

    def to_u(self, x: float) -> float:
        if not self.log:
            return x
        u = math.log(x)
        self._encoded[u] = x
        return u

    def to_x(self, u: float) -> float:
        x = self._encoded.get(u) if self.log else u
        if x is None:
            x = math.exp(u)
        return min(max(x, self.low), self.high)

    def __repr__(self) -> str:
        return f"{self.name}: {'log' if self.log else 'linear'} [{self.low!r}, {self.high!r}]"


#: Keys of ``[controller]`` that only the Hamiltonian laws read.
_HAMILTONIAN_ONLY = {"force_integral_gain", "joint2_damping", "velocity_filter_hz", "lambda_desired", "lambda_form"}
#: Sub-tables of ``[controller]`` a law reads besides the one named after it.
_EXTRA_TABLES = {"composite": {"hybrid"}}
#: The laws that read ``ki``/``kp``, and which elements (None: all).
_GAIN_VECTORS: dict[str, int | None] = {
    "hamiltonian": None,
    "hamiltonian-literal": None,
    "hybrid": 2,
    "impedance": 2,
    "force-pi": 2,
    "composite": 2,
}


def _law_reads(kind: str, controller: Mapping[str, Any], p: _Param) -> str | None:
    """None if the law ``kind`` reads the controller key of ``p``, else why not."""
    parts = p.key.split(".")
    if parts[0] != "controller" or len(parts) < 2:
        return None
    sub = parts[1]
    if isinstance(controller.get(sub), Mapping):
        own = {kind.replace("-", "_")} | _EXTRA_TABLES.get(kind, set())
        if sub not in own:
            return f"[controller.{sub}] is read by controller.kind = {sub.replace('_', '-')!r} only"
        return None
    if sub in _HAMILTONIAN_ONLY and not kind.startswith("hamiltonian"):
        return f"controller.{sub} is read by the Hamiltonian laws only"
    if sub in ("ki", "kp"):
        if kind not in _GAIN_VECTORS:
            return f"controller.{sub} is not read by this law"
        n = _GAIN_VECTORS[kind]
        if n is not None and p.index is not None and p.index >= n:
            return f"this law reads controller.{sub}[0] to [{n - 1}] only (the shared approach's gains)"
    return None


def _params(spec: Any) -> list[_Param]:
    if not isinstance(spec, Mapping) or not spec:
        raise ValueError("tune: params must be a non-empty mapping of dotted scenario keys to (low, high) bounds")
    out = []
    for name, v in spec.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"tune: params: keys must be non-empty dotted scenario keys (str), got {name!r}")
        where = f"tune: params[{name!r}]"
        scale = "auto"
        if isinstance(v, Mapping):
            unknown = set(v) - {"bounds", "scale"}
            if unknown:
                raise ValueError(f"{where}: unknown field(s) {sorted(unknown)}; a parameter is (low, high), (scale, low, high) or a dict with 'bounds' and 'scale'")
            if "bounds" not in v:
                raise ValueError(f"{where}: no 'bounds' (low, high)")
            bounds, scale = v["bounds"], v.get("scale", "auto")
        elif isinstance(v, Sequence) and not isinstance(v, str) and len(v) == 3 and isinstance(v[0], str):
            scale, bounds = v[0], v[1:]
        else:
            bounds = v
        if isinstance(bounds, str) or not isinstance(bounds, Sequence) or len(bounds) != 2:
            raise ValueError(f"{where}: bounds must be two numbers (low, high), got {bounds!r}")
        low, high = _number(bounds[0]), _number(bounds[1])
        if low is None or high is None:
            raise ValueError(f"{where}: bounds must be two finite numbers (low, high), got {tuple(bounds)!r}")
        if not low < high:
            raise ValueError(f"{where}: bounds need low < high, got ({low!r}, {high!r})")
        # In ln x the population covers each decade of a gain alike.
        out.append(_Param(name, low, high, _log_scale(where, low, high, scale)))
    return out


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


class _Member:
    """One scenario of the set: its base scenario (the sweep's), the overrides
    that make it from the base, and the resolved scenario."""

    def __init__(self, base: Scenario, overrides: Mapping[str, Any], label: str) -> None:
        self.base, self.overrides, self.label = base, dict(overrides), label
        try:
            self.scenario = base.replace(self.overrides) if self.overrides else base
        except ValueError as e:
            raise ValueError(f"tune: scenarios: {label}: {e}") from None
        self.values = self.scenario.to_dict()

    def edits(self, values: Mapping[str, float], params: Sequence[_Param]) -> dict[str, Any]:
        """The sweep row's parameters: the member's overrides and the candidate's
        values (an element of a list sets the whole list, the member's own)."""
        out = dict(self.overrides)
        lists: dict[str, list[Any]] = {}
        for p in params:
            if p.index is not None:
                lst = lists.setdefault(p.key, list(_lookup(self.values, p.key)))
                lst[p.index] = values[p.name]
            else:
                out[p.key] = values[p.name]
        out.update(lists)
        return out


def _members(sc: Scenario, scenarios: Any, params: Sequence[_Param]) -> list[_Member]:
    if scenarios is None:
        return [_Member(sc, {}, "the scenario")]
    if isinstance(scenarios, Scenario | str | os.PathLike) or isinstance(scenarios, Mapping):
        raise TypeError("tune: scenarios must be a list (of Scenarios or of override dicts) or a flexarm.grid/sample of overrides")
    items = list(scenarios)
    if not items:
        raise ValueError("tune: scenarios is empty")
    out = []
    for i, item in enumerate(items):
        label = f"scenarios[{i}]"
        if isinstance(item, Mapping):
            out.append(_Member(sc, item, label))
        elif isinstance(item, Scenario):
            out.append(_as_overrides(sc, item, label))
        else:
            raise TypeError(f"tune: {label} must be a flexarm.Scenario or a dict of dotted keys to values, got {type(item).__name__}")
    tuned = {p.key for p in params}
    for m in out:
        clash = [k for k in m.overrides if k in tuned or any(t.startswith(k + ".") for t in tuned)]
        if clash:
            raise ValueError(f"tune: {m.label} sets {', '.join(repr(k) for k in clash)}, which is tuned: "
                             "the set varies the conditions, the gains are the search's")
    return out


def _as_overrides(sc: Scenario, other: Scenario, label: str) -> _Member:
    """A scenario of the set as overrides of the base (the keys whose values
    differ), so that one sweep runs the whole set; a scenario that the base's
    keys cannot express (a key it lacks that the base has) is its own base."""
    a, b = _flatten(sc.to_dict()), _flatten(other.to_dict())
    if set(a) - set(b):
        return _Member(other, {}, label)
    edits = {k: v for k, v in b.items() if k not in a or a[k] != v or type(a[k]) is not type(v)}
    try:
        m = _Member(sc, edits, label)
    except ValueError:
        return _Member(other, {}, label)
    return m if m.scenario == other else _Member(other, {}, label)


def _check_params(params: Sequence[_Param], members: Sequence[_Member]) -> None:
    """Every key is a number of each scenario, read by its law, and both bounds
    are values the scenario takes."""
    for m in members:
        d = m.values
        kind = str(d.get("controller", {}).get("kind", "none"))
        for p in params:
            where = f"tune: params[{p.name!r}]"
            try:
                cur = _lookup(d, p.key)
            except KeyError:
                try:
                    m.scenario.replace({p.key: p.low})
                except ValueError as e:
                    raise ValueError(f"{where}: not a key of the scenario: {e}") from None
                cur = None
            if p.index is not None:
                if not isinstance(cur, list) or p.index >= len(cur):
                    raise ValueError(f"{where}: {p.key!r} is not a list with an element {p.index} in {m.label}")
                cur = cur[p.index]
            elif isinstance(cur, list):
                raise ValueError(f"{where}: {p.key!r} is a list of {len(cur)}; tune its elements as '{p.key}[0]', '{p.key}[1]', ...")
            if cur is not None and (isinstance(cur, bool) or not isinstance(cur, int | float)):
                raise ValueError(f"{where}: the scenario has no number at this key (found {cur!r})")
            why = _law_reads(kind, d.get("controller", {}), p)
            if why is not None:
                raise ValueError(f"{where}: the law of {m.label} (controller.kind = {kind!r}) does not read this key: {why}")
        # Every key found: now each bound, the others at the scenario's values.
        base = {k: (v if math.isfinite(v) else q.low) for (k, v), q in zip(_current(m, params).items(), params)}
        for p in params:
            for x in (p.low, p.high):
                try:
                    m.base.replace(m.edits({**base, p.name: x}, params))
                except ValueError as e:
                    raise ValueError(f"tune: params[{p.name!r}] = {x!r} is refused by {m.label}: {e}") from None


#: Keys whose table a scenario leaves out of ``to_dict``/``to_toml`` while it
#: holds its defaults, with those defaults (the Rust constants they mirror;
#: tests/python/test_tune.py checks each against the scenario's own writing):
#: without them a law's own gain would read NaN and the search would not start
#: from it.
_DEFAULTS_LEFT_OUT = {
    "controller.composite.fast_gain": 0.2,  # control::composite::DEFAULT_FAST_GAIN, N s/m
}


def _current(m: _Member, params: Sequence[_Param]) -> dict[str, float]:
    """The member's own values of the tuned keys (NaN where it has none)."""
    out = {}
    for p in params:
        try:
            v = _lookup(m.values, p.key)
            if p.index is not None:
                v = v[p.index]
            out[p.name] = float(v)
        except KeyError:
            out[p.name] = _DEFAULTS_LEFT_OUT.get(p.name, math.nan)
        except (TypeError, ValueError, IndexError):
            out[p.name] = math.nan
    return out


# -- the result -----------------------------------------------------------------


class TuneResult:
    """What ``tune`` found: ``best`` (dotted key -> value), ``best_objective``,
    ``baseline`` (the scenario's own values of the keys) and ``baseline_objective``
    (its own gains on the same set, with the same objective), ``history`` (one
    record per candidate, in the order evaluated: ``candidate``, ``generation``,
    ``params``, ``objective``, ``objectives`` per scenario of the set, ``rows`` the
    sweep rows without ``wall_time_s``), ``baseline_rows``, the ``scenario`` tuned
    (the base with ``best``), and the counts ``population``, ``generations``,
    ``candidates``, ``runs`` (scenario runs, the baseline's included)."""

    def __init__(self, **kw: Any) -> None:
        self.best: dict[str, float] = kw["best"]
        self.best_objective: float = kw["best_objective"]
        self.baseline: dict[str, float] = kw["baseline"]
        self.baseline_objective: float = kw["baseline_objective"]
        self.baseline_rows: list[dict[str, Any]] = kw["baseline_rows"]
        self.history: list[dict[str, Any]] = kw["history"]
        self.scenario: Scenario = kw["scenario"]
        self.population: int = kw["population"]
        self.generations: int = kw["generations"]
        self.candidates: int = len(self.history)
        self.runs: int = kw["runs"]
        self.budget: int = kw["budget"]
        self.seed: int = kw["seed"]
        self.scales: dict[str, str] = kw["scales"]
        self.set_size: int = kw["set_size"]

    @property
    def best_rows(self) -> list[dict[str, Any]]:
        """The rows of the best candidate, one per scenario of the set."""
        for h in self.history:
            if h["params"] == self.best:
                return h["rows"]
        return []

    def to_toml(self) -> str:
        """The tuned scenario as TOML text (the base scenario with ``best``),
        readable by ``flexarm.Scenario.from_toml`` and ``flexarm run``."""
        head = [
            f"# Tuned by flexarm.tune (seed {self.seed}, {self.candidates} candidates x {self.set_size} scenario(s)):",
            f"# objective {self.best_objective:.6g} (the scenario's own gains: {self.baseline_objective:.6g})",
        ]
        for k, v in self.best.items():
            head.append(f"#   {k} = {v!r} (was {self.baseline.get(k)!r}; {self.scales[k]})")
        return "\n".join(head) + "\n" + self.scenario.text

    def __repr__(self) -> str:
        lines = [
            f"TuneResult(objective {self.best_objective:.6g}, baseline {self.baseline_objective:.6g}; "
            f"{self.candidates} candidates in {self.generations + 1} generations of {self.population}, "
            f"{self.set_size} scenario(s), {self.runs} runs, seed {self.seed})"
        ]
        for k, v in self.best.items():
            lines.append(f"  {k} = {v:.6g} (was {self.baseline.get(k, math.nan):.6g}; {self.scales[k]})")
        return "\n".join(lines)


# -- the search -----------------------------------------------------------------


class _Evaluator:
    """Runs candidates on the set, one sweep per base scenario per batch."""

    def __init__(self, params: list[_Param], members: list[_Member], metrics: dict[str, Any],
                 row_objective: Callable[[Mapping[str, Any]], float], executor: Any) -> None:
        self.params, self.members, self.metrics = params, members, metrics
        self.row_objective, self.executor = row_objective, executor
        self.runs = 0
        self.groups: dict[int, tuple[Scenario, list[int]]] = {}
        for i, m in enumerate(members):
            key = next((g for g, (b, _) in self.groups.items() if b is m.base or b == m.base), None)
            if key is None:
                self.groups[len(self.groups)] = (m.base, [i])
            else:
                self.groups[key][1].append(i)

    def rows(self, candidates: list[dict[str, float] | None]) -> list[list[dict[str, Any]]]:
        """The sweep rows of each candidate on each member (None: the members'
        own values)."""
        out: list[list[dict[str, Any] | None]] = [[None] * len(self.members) for _ in candidates]
        for base, idx in self.groups.values():
            plist, where = [], []
            for c, values in enumerate(candidates):
                for i in idx:
                    m = self.members[i]
                    plist.append(m.edits(values, self.params) if values is not None else dict(m.overrides))
                    where.append((c, i))
            res = sweep(base, Params(plist), metrics=self.metrics, executor=self.executor)
            self.runs += len(plist)
            for (c, i), row in zip(where, res.rows):
                r = {k: v for k, v in row.items() if k != "wall_time_s"}
                r["scenario"] = i
                out[c][i] = r
        return out  # type: ignore[return-value]

    def objectives(self, rows: list[dict[str, Any]]) -> list[float]:
        out = []
        for r in rows:
            try:
                j = float(self.row_objective(r))
            except Exception as e:
                raise RuntimeError(f"tune: the objective raised {type(e).__name__} on a row of scenario {r['scenario']}: {e}") from e
            out.append(j if math.isfinite(j) else PENALTY_FAILED)
        return out


def _lhs(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """A Latin hypercube of n points in [0, 1)^d: each axis's n strata once."""
    out = np.empty((n, d))
    for j in range(d):
        out[:, j] = (rng.permutation(n) + rng.uniform(size=n)) / n
    return out


def tune(
    scenario: Scenario | str | os.PathLike[str],
    params: Mapping[str, Any],
    *,
    scenarios: Any = None,
    objective: Mapping[str, float] | Callable[[Mapping[str, Any]], float] | None = None,
    budget: int = 100,
    seed: int = 0,
    executor: Any = None,
    population: int | None = None,
    metrics: Any = None,
) -> TuneResult:
    """Tunes the values at ``params``' keys (a law's gains) of ``scenario`` (a
    ``Scenario`` or a path) for the least mean objective over a set of
    scenarios, by differential evolution (scipy) with a budget of candidates
    and a seed. Each generation runs as one ``flexarm.sweep`` on ``executor``
    (None: this process's threads; a ``concurrent.futures`` executor, a
    ``dask.distributed.Client``, ``"ray"``).

    ``params``: dotted key (``"controller.pd.damping[1]"`` for an element of a
    list) -> ``(low, high)``, ``("log" | "linear", low, high)`` or ``{"bounds":
    (low, high), "scale": "auto" | "log" | "linear"}``; ``auto`` searches in
    ``ln x`` where both bounds are > 0 and span a decade or more.

    ``scenarios``: None (the scenario itself), or a list of ``Scenario`` or of
    override dicts (dotted keys of ``scenario``), or a ``flexarm.grid``/``sample``
    of overrides. A candidate's objective is the mean of the per-run objective
    over them.

    ``objective``: None (``default_objective`` with ``DEFAULT_WEIGHTS``), a dict
    of weights of its terms (or of built-in metrics by name; the dict replaces
    the defaults, the penalties stay), or a callable ``row -> float`` of a sweep
    row (with ``force_desired_n`` and ``scenario``, the set's index), smaller is
    better; a non-finite value counts as ``PENALTY_FAILED``.

    ``budget``: the most candidates evaluated (each a run of every scenario of
    the set): ``population`` (default ``max(5, min(15 d, budget // 5))`` for d
    parameters) times ``budget // population`` generations, the first the initial
    Latin hypercube whose first member is the scenario's own gains when they lie
    within the bounds. The baseline is one more run of the set. ``seed`` fixes
    every draw: the same seed gives the same history and best on every executor.

    ``metrics``: None, or more figures for every run (``flexarm.sweep``'s
    ``metrics``: built-in names, ``(name, callable)`` pairs or a dict name ->
    built-in name or callable ``f(log)``), kept in the history's and the
    baseline's rows for the caller (a study's own figures, read from the log the
    run has anyway, without running the candidates again); they enter the
    objective only through a callable ``objective`` that reads them.
    """
    sc = scenario if isinstance(scenario, Scenario) else Scenario.load(scenario)
    ps = _params(params)
    if isinstance(budget, bool) or not isinstance(budget, int):
        raise TypeError(f"tune: budget must be an int, got {type(budget).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise TypeError(f"tune: seed must be an int, got {type(seed).__name__}")
    d = len(ps)
    if population is None:
        pop = max(5, min(15 * d, budget // 5))
    elif isinstance(population, bool) or not isinstance(population, int) or population < 5:
        raise ValueError(f"tune: population must be an int >= 5 (differential evolution's best1bin needs 5), got {population!r}")
    else:
        pop = population
    if budget < 2 * pop:
        raise ValueError(f"tune: budget must be at least two generations of the population ({2 * pop} candidates for {pop}), got {budget}")
    generations = budget // pop - 1

    row_objective: Callable[[Mapping[str, Any]], float]
    metrics_w: Mapping[str, float] | None
    if isinstance(objective, Mapping):
        weights = _check_weights(objective)

        def row_objective(row: Mapping[str, Any]) -> float:
            return default_objective(row, weights)

        metrics_w = weights
    elif objective is None:
        _check_term_metrics(DEFAULT_WEIGHTS)
        row_objective, metrics_w = default_objective, None
    elif callable(objective):
        row_objective, metrics_w = objective, None
    else:
        raise TypeError(f"tune: objective must be None, a dict of weights or a callable row -> float, got {type(objective).__name__}")

    members = _members(sc, scenarios, ps)
    _check_params(ps, members)
    builtin = list(metric_names()) if callable(objective) and not isinstance(objective, Mapping) else _needed_metrics(metrics_w)
    run_metrics: dict[str, Any] = {m: m for m in builtin}
    if FORCE_COLUMN not in run_metrics:
        run_metrics[FORCE_COLUMN] = _force_desired_n
    if metrics is not None:
        extra_builtin, extra_user = _metrics_of(metrics)
        for m in extra_builtin:
            run_metrics.setdefault(m, m)
        for name, f in extra_user:
            if name == FORCE_COLUMN:
                raise ValueError(f"tune: metrics: {FORCE_COLUMN!r} is the column tune adds itself")
            run_metrics[name] = f
    ev = _Evaluator(ps, members, run_metrics, row_objective, executor)

    try:
        from scipy.optimize import differential_evolution
    except ImportError as e:
        raise ImportError(
            "flexarm.tune needs scipy (scipy.optimize.differential_evolution): pip install 'flexarm[tune]' (or pip install scipy)"
        ) from e

    # The baseline: the set with its own gains.
    base_rows = ev.rows([None])[0]
    base_obj = float(np.mean(ev.objectives(base_rows)))
    own = _current(_Member(sc, {}, "the scenario"), ps)

    lo = np.array([p.to_u(p.low) for p in ps])
    hi = np.array([p.to_u(p.high) for p in ps])
    rng = np.random.default_rng(seed)
    init = lo + _lhs(rng, pop, d) * (hi - lo)
    if all(p.low <= own[p.name] <= p.high for p in ps):
        init[0] = [p.to_u(own[p.name]) for p in ps]

    history: list[dict[str, Any]] = []

    def values_of(u: np.ndarray) -> dict[str, float]:
        return {p.name: p.to_x(float(ui)) for p, ui in zip(ps, u)}

    def batch(x: np.ndarray) -> np.ndarray:
        us = np.atleast_2d(np.asarray(x, dtype=float).T)  # (S, d)
        cands = [values_of(u) for u in us]
        rows = ev.rows(list(cands))
        g = len(history) // pop
        out = np.empty(len(cands))
        for k, (c, rs) in enumerate(zip(cands, rows)):
            js = ev.objectives(rs)
            out[k] = float(np.mean(js))
            history.append({"candidate": len(history), "generation": g, "params": c, "objective": float(out[k]),
                            "objectives": js, "rows": rs})
        return out

    de_kw: dict[str, Any] = dict(
        strategy="best1bin", maxiter=generations, mutation=(0.5, 1.0), recombination=0.7, init=init,
        polish=False, tol=0.0, atol=0.0, updating="deferred", vectorized=True,
    )
    de_rng = np.random.default_rng(rng.integers(2**63))
    if "rng" in inspect.signature(differential_evolution).parameters:
        de_kw["rng"] = de_rng
    else:  # scipy < 1.15
        de_kw["seed"] = de_rng
    differential_evolution(batch, list(zip(lo, hi)), **de_kw)

    best_rec = min(history, key=lambda h: (h["objective"], h["candidate"]))
    best = dict(best_rec["params"])
    tuned = sc.replace(_Member(sc, {}, "the scenario").edits(best, ps))
    scales = {p.name: ("log" if p.log else "linear") + f" [{p.low:g}, {p.high:g}]" for p in ps}
    return TuneResult(
        best=best, best_objective=float(best_rec["objective"]), baseline=own, baseline_objective=base_obj,
        baseline_rows=base_rows, history=history, scenario=tuned, population=pop, generations=generations,
        runs=ev.runs, budget=budget, seed=seed, scales=scales, set_size=len(members),
    )
