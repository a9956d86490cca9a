"""The inputs of ``flexarm.identify`` (flexarm.identification): the parameters
with their bounds and scales, the experiments (replayed torques or imposed angles,
measured channels, windows, noise levels) and the modal targets, read and checked
into the blocks whose residuals the solver stacks. Private: the public names are
``flexarm.identify`` and ``flexarm.IdentifyResult``.
"""

from __future__ import annotations

import math
import numbers
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._flexarm import Model, Scenario, SimulationError, Simulator
#: Columns of ``flexarm export``'s CSV that are one per sample whatever the arm
#: (q_j and q_dot_j are added per mode). ``measured`` names its channels so.
_SCALAR_COLUMNS = (
    "tip_deflection",
    "energy",
    "strain_gauge_angle",
    "link1_strain_gauge_angle",
    "normal_force",
    "radius_error",
    "gap",
    "tangential_force",
    "slip_speed",
    "work_torque",
    "dissipation_modal",
    "dissipation_friction",
    "dissipation_impact",
    "contact_potential",
    "dissipation_contact",
    "residual",
)
#: Two-column log fields and their CSV names (``theta_1`` is ``log["theta"][:, 0]``).
_PAIR_COLUMNS = {
    "theta": ("theta_1", "theta_2"),
    "theta_dot": ("theta_dot_1", "theta_dot_2"),
    "tau": ("tau_1", "tau_2"),
    "theta_desired": ("theta_desired_1", "theta_desired_2"),
    "lambda": ("lambda_1", "lambda_2"),
    "lambda_desired": ("lambda_desired_1", "lambda_desired_2"),
    "tip": ("tip_x", "tip_y"),
}
_EXPERIMENT_KEYS = frozenset(
    {"name", "torques", "angles", "servo", "measured", "noise", "weights", "windows", "transform", "gains", "replace", "scenario"}
)
_MODE_KEYS = frozenset(
    {"name", "hz", "sigma_hz", "zeta", "sigma_zeta", "locked", "index", "loop", "at", "max_zeta", "a", "a_dot", "tau", "replace", "scenario"}
)


def _need_scipy() -> Any:
    """scipy, imported when identification needs it (it is an optional dependency)."""
    try:
        import scipy.optimize
        import scipy.stats
    except ImportError as e:
        raise ImportError(
            "flexarm.identify needs scipy (scipy.optimize.least_squares): pip install 'flexarm[identify]' "
            "(or pip install scipy)"
        ) from e
    return scipy


# -- parameters -----------------------------------------------------------------


class _Param:
    """One identified parameter: bounds, scale, initial value, and where it goes
    (a dotted scenario key, an element ``key[i]`` of a list, a builder's name, or a
    gain of measured channels)."""

    def __init__(self, name: str, low: float, high: float, log: bool, initial: float) -> None:
        self.name, self.low, self.high, self.log, self.initial = name, low, high, log, initial
        self.list_key: str | None = None
        self.list_index = 0
        self.gain = False

    def to_u(self, x: float) -> float:
        return math.log(x) if self.log else x

    def to_x(self, u: float) -> float:
        return math.exp(u) if self.log else u

    def bounds_u(self) -> tuple[float, float]:
        return (self.to_u(self.low), self.to_u(self.high))

    def dx_du(self, x: float) -> float:
        return x if self.log else 1.0


def _params(spec: Mapping[str, Any]) -> list[_Param]:
    if not isinstance(spec, Mapping) or not spec:
        raise ValueError("identify: params must be a non-empty mapping of parameter names (dotted scenario keys) to (low, high) bounds")
    out = []
    for name, v in spec.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"identify: parameter names must be non-empty strings, got {name!r}")
        where = f"identify: params[{name!r}]"
        scale, initial = "auto", None
        if isinstance(v, Mapping):
            unknown = set(v) - {"bounds", "initial", "scale"}
            if unknown:
                raise ValueError(f"{where}: unknown field(s) {sorted(unknown)}; a parameter is (low, high) or a dict with 'bounds', 'initial', 'scale'")
            if "bounds" not in v:
                raise ValueError(f"{where}: no 'bounds' (low, high)")
            bounds, initial, scale = v["bounds"], v.get("initial"), v.get("scale", "auto")
        else:
            bounds = v
        try:
            low, high = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: bounds must be two numbers (low, high), got {bounds!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"{where}: bounds must be finite with low < high, got ({low!r}, {high!r})")
        log = _log_scale(where, low, high, scale)
        if initial is not None:
            try:
                initial = float(initial)
            except (TypeError, ValueError):
                raise ValueError(f"{where}: initial must be a number, got {initial!r}") from None
        p = _Param(name, low, high, log, initial if initial is not None else math.nan)
        out.append(p)
    return out


def _log_scale(where: str, low: float, high: float, scale: Any) -> bool:
    """Whether a parameter with these bounds is searched in ln x (also
    flexarm.tune's rule). A parameter spanning a decade or more is (E, EI,
    damping ratios, inertias, gains): its steps are relative, its interval stays
    positive."""
    if scale not in ("auto", "log", "linear"):
        raise ValueError(f"{where}: scale must be 'auto', 'log' or 'linear', got {scale!r}")
    log = scale == "log" or (scale == "auto" and low > 0 and high / low >= 10.0)
    if log and low <= 0:
        raise ValueError(f"{where}: a log scale needs low > 0, got low = {low!r}")
    return log


def _lookup(d: Mapping[str, Any], key: str) -> Any:
    """The value at a dotted key of a scenario's to_dict(), or KeyError."""
    cur: Any = d
    for part in key.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            raise KeyError(key)
        cur = cur[part]
    return cur


def _split_index(name: str) -> tuple[str, int | None]:
    """``"arm.joint_damping[1]"`` -> (``"arm.joint_damping"``, 1)."""
    if name.endswith("]") and "[" in name:
        key, _, idx = name[:-1].rpartition("[")
        if idx.isdigit():
            return key, int(idx)
    return name, None


# -- experiments and modal targets ------------------------------------------------


def _read_table(value: Any, columns: tuple[str, str, str], where: str) -> np.ndarray:
    """An (N, 3) array of ``t, a, b`` from an array or a CSV file with that header."""
    if isinstance(value, str | os.PathLike):
        path = Path(value)
        try:
            raw = np.genfromtxt(path, delimiter=",", names=True, comments="#")
        except OSError as e:
            raise ValueError(f"{where}: cannot read {path}: {e}") from None
        names = raw.dtype.names or ()
        missing = [c for c in columns if c not in names]
        if missing:
            raise ValueError(f"{where}: {path}: the header must name the columns {', '.join(columns)}; missing {', '.join(missing)}")
        arr = np.stack([np.atleast_1d(np.asarray(raw[c], dtype=float)) for c in columns], axis=1)
    else:
        arr = np.asarray(value, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ValueError(f"{where}: must be an (N, 3) array of {', '.join(columns)} or a CSV path, got shape {arr.shape}")
    if len(arr) < 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: needs at least one row and finite numbers only")
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise ValueError(f"{where}: times must increase strictly")
    return arr


def _channel_names(n_modes: int) -> list[str]:
    names = ["theta_1", "theta_2", "theta_dot_1", "theta_dot_2"]
    names += [f"q_{j}" for j in range(1, n_modes + 1)] + [f"q_dot_{j}" for j in range(1, n_modes + 1)]
    names += ["tip_x", "tip_y", "tau_1", "tau_2", "theta_desired_1", "theta_desired_2", "lambda_1", "lambda_2"]
    names += ["lambda_desired_1", "lambda_desired_2", *_SCALAR_COLUMNS]
    return names


def _column(log: Mapping[str, Any], name: str) -> np.ndarray:
    """The CSV export's column ``name`` from a run's log dict."""
    if name in log and np.ndim(log[name]) == 1:
        return np.asarray(log[name], dtype=float)
    for field, cols in _PAIR_COLUMNS.items():
        if name in cols:
            return np.asarray(log[field], dtype=float)[:, cols.index(name)]
    for field in ("q_dot", "q"):
        prefix = field + "_"
        if name.startswith(prefix) and name[len(prefix):].isdigit():
            return np.asarray(log[field], dtype=float)[:, int(name[len(prefix):]) - 1]
    raise KeyError(name)


class _Block:
    """One unit of work for a worker: an experiment (a simulation compared with
    measured channels) or a modal target (a linearisation). Picklable when its
    scenario, builder and transforms are."""

    kind = ""

    def __init__(self, index: int, name: str, base: Any) -> None:
        self.index, self.name, self.base = index, name, base
        self.replace: dict[str, Any] = {}

    def scenario(self, values: Mapping[str, float], params: Sequence[_Param]) -> Scenario:
        return _apply(self.base, values, params, self.replace)

    def size(self) -> int:
        """The number of residuals this block contributes."""
        raise NotImplementedError

    def evaluate(self, values: Mapping[str, float], params: Sequence[_Param]) -> tuple[np.ndarray, dict[str, Any]]:
        """The weighted residuals at the values, and what they came from."""
        raise NotImplementedError


def _apply(base: Any, values: Mapping[str, float], params: Sequence[_Param], replace: Mapping[str, Any]) -> Scenario:
    """The scenario at parameter values: a builder's, or the base with the
    parameters' keys replaced (gains are the data's, not the scenario's)."""
    if isinstance(base, Scenario):
        edits: dict[str, Any] = {}
        lists: dict[str, list[Any]] = {}
        for p in params:
            if p.gain:
                continue
            if p.list_key is not None:
                lst = lists.setdefault(p.list_key, list(_lookup(base.to_dict(), p.list_key)))
                lst[p.list_index] = values[p.name]
            else:
                edits[p.name] = values[p.name]
        edits.update(lists)
        sc = base.replace(edits) if edits else base
    else:
        sc = base(dict(values))
        if not isinstance(sc, Scenario):
            raise TypeError(f"identify: the scenario builder returned {type(sc).__name__}, not a flexarm.Scenario")
    return sc.replace(dict(replace)) if replace else sc


class _Experiment(_Block):
    kind = "experiment"

    def __init__(self, index: int, name: str, base: Any) -> None:
        super().__init__(index, name, base)
        self.torques: np.ndarray | None = None
        self.angles: np.ndarray | None = None
        self.servo: dict[str, Any] | None = None
        self.t = np.zeros(0)
        self.channels: list[str] = []
        self.measured: dict[str, np.ndarray] = {}
        self.masks: dict[str, np.ndarray] = {}
        self.weights: dict[str, np.ndarray] = {}
        self.noise_known: dict[str, bool] = {}
        self.transform: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {}
        self.gains: dict[str, str] = {}
        self.duration = 0.0

    def size(self) -> int:
        return int(sum(int(self.masks[c].sum()) for c in self.channels))

    def run(self, sc: Scenario) -> dict[str, Any]:
        """The model's log for this experiment's inputs."""
        edits: dict[str, Any] = {}
        if "sim.duration" not in self.replace:
            edits["sim.duration"] = self.duration
        if self.torques is not None:
            edits["controller.kind"] = "external"
            sim = Simulator(sc.replace(edits))
            tt, tau = self.torques[:, 0], self.torques[:, 1:]
            # Each row's torques hold from its t to the next row's (docs/scenario.md,
            # "Torque files"), sampled at each control period's start.
            while not sim.finished:
                k = int(np.searchsorted(tt, sim.t + 1e-12 * max(1.0, abs(sim.t)), side="right")) - 1
                sim.step(tau[max(k, 0)])
            return sim.log()
        if self.angles is not None:
            with tempfile.TemporaryDirectory(prefix="flexarm-identify-") as tmp:
                path = Path(tmp) / "angles.csv"
                with open(path, "w") as f:
                    f.write("t,theta1,theta2\n")
                    for row in self.angles:
                        f.write(f"{float(row[0])!r},{float(row[1])!r},{float(row[2])!r}\n")
                if self.servo is not None:
                    edits["controller.kind"] = "servo"
                    edits["controller.servo"] = {"reference": str(path), "stiffness": list(self.servo["stiffness"]),
                                                 "damping": list(self.servo["damping"])}
                    if "rate_hz" in self.servo:
                        edits["controller.rate_hz"] = float(self.servo["rate_hz"])
                else:
                    edits["controller.servo.reference"] = str(path)
                # The replay starts where the angles do, at the servo reference's own
                # rate there, so that the servo does not begin with an error.
                a = self.angles
                if "initial.theta" not in self.replace:
                    edits["initial.theta"] = [float(a[0, 1]), float(a[0, 2])]
                if "initial.theta_dot" not in self.replace:
                    edits["initial.theta_dot"] = [_start_slope(a[:, 0], a[:, 1]), _start_slope(a[:, 0], a[:, 2])]
                return Simulator(sc.replace(edits)).run()
        return Simulator(sc.replace(edits)).run()

    def evaluate(self, values: Mapping[str, float], params: Sequence[_Param]) -> tuple[np.ndarray, dict[str, Any]]:
        log = self.run(self.scenario(values, params))
        tl = np.asarray(log["t"], dtype=float)
        r, model = [], {}
        for c in self.channels:
            y = _column(log, c)
            if c in self.transform:
                y = np.asarray(self.transform[c](tl, y), dtype=float)
                if y.shape != tl.shape:
                    raise ValueError(f"identify: data[{self.index}]: transform of {c!r} returned shape {y.shape}, expected {tl.shape}")
            m = self.masks[c]
            ym = np.interp(self.t[m], tl, y)
            if c in self.gains:
                ym = ym * values[self.gains[c]]
            model[c] = ym
            r.append(self.weights[c][m] * (ym - self.measured[c][m]))
        return np.concatenate(r), {"model": model}


def _start_slope(t: np.ndarray, y: np.ndarray) -> float:
    """The servo reference's slope at its first row: the derivative there of the
    parabola through the first three rows (docs/scenario.md, the servo's cubic
    Hermite reference, one-sided at the ends); a line through two rows."""
    if len(t) < 2:
        return 0.0
    if len(t) == 2:
        return float((y[1] - y[0]) / (t[1] - t[0]))
    x0, x1, x2 = t[:3]
    return float(y[0] * (2 * x0 - x1 - x2) / ((x0 - x1) * (x0 - x2)) + y[1] * (x0 - x2) / ((x1 - x0) * (x1 - x2))
                 + y[2] * (x0 - x1) / ((x2 - x0) * (x2 - x1)))


class _Mode(_Block):
    kind = "mode"

    def __init__(self, index: int, name: str, base: Any) -> None:
        super().__init__(index, name, base)
        self.hz = self.sigma_hz = 0.0
        self.zeta: float | None = None
        self.sigma_zeta = 0.0
        self.locked: tuple[bool, bool] = (False, False)
        self.pick: int | None = None
        self.loop = False
        self.at = 0.0
        self.max_zeta = 1.0
        self.point: dict[str, Any] = {}

    def size(self) -> int:
        return 1 if self.zeta is None else 2

    def pairs(self, sc: Scenario) -> list[tuple[float, float]]:
        """The oscillatory pairs (Hz, damping ratio) below max_zeta, lowest first."""
        if self.loop:
            sim = Simulator(sc)
            while self.at > 0 and not sim.finished and sim.t < self.at - 1e-12:
                sim.step()
            lin: Any = sim.linearize()
        else:
            d = sc.to_dict()
            modes = sc.modes
            a = self.point.get("a", list(d["initial"]["theta"]) + list(d["initial"]["q"] or [0.0] * modes))
            a_dot = self.point.get("a_dot", list(d["initial"]["theta_dot"]) + list(d["initial"]["q_dot"] or [0.0] * modes))
            tau = self.point.get("tau", [0.0, 0.0])
            lin = Model(sc).linearize(a, a_dot, tau, locked=self.locked)
        pairs = sorted((float(f), float(z)) for f, z in zip(lin["frequencies_hz"], lin["damping_ratios"]))
        return [(f, z) for f, z in pairs if z < self.max_zeta]

    def choose(self, pairs: list[tuple[float, float]]) -> int:
        if not pairs:
            raise ValueError(f"identify: modes[{self.index}]: the model has no oscillatory pair with damping ratio below {self.max_zeta}")
        return int(np.argmin([abs(f - self.hz) for f, _ in pairs]))

    def evaluate(self, values: Mapping[str, float], params: Sequence[_Param]) -> tuple[np.ndarray, dict[str, Any]]:
        pairs = self.pairs(self.scenario(values, params))
        k = self.pick if self.pick is not None else self.choose(pairs)
        if k >= len(pairs):
            raise SimulationError(f"identify: modes[{self.index}]: the model has {len(pairs)} oscillatory pairs below max_zeta {self.max_zeta}, not a pair of index {k}")
        f, z = pairs[k]
        r = [(f - self.hz) / self.sigma_hz]
        if self.zeta is not None:
            r.append((z - self.zeta) / self.sigma_zeta)
        return np.asarray(r), {"hz": f, "zeta": z, "index": k}


def _evaluate(block: _Block, values: dict[str, float], params: list[_Param], strict: bool) -> tuple[str, Any, Any]:
    """A worker's task: the block's weighted residuals at the values. A model
    that fails there (a refused value, a diverged simulation) is reported, not
    raised, unless ``strict`` (the initial point, where it is the user's error)."""
    try:
        r, info = block.evaluate(values, params)
    except (SimulationError, ValueError) as e:
        if strict:
            raise
        return ("error", f"{type(e).__name__}: {e}", None)
    if not np.all(np.isfinite(r)):
        if strict:
            raise ValueError(f"identify: {block.kind} {block.name!r}: the model gives non-finite values at {values}")
        return ("error", "non-finite model output", None)
    return ("ok", r, info)


def _experiments(data: Sequence[Mapping[str, Any]], base: Any, params: list[_Param]) -> list[_Experiment]:
    if isinstance(data, Mapping):
        raise TypeError("identify: data must be a list of experiments (dicts), not a dict")
    out = []
    for i, e in enumerate(data):
        where = f"identify: data[{i}]"
        if not isinstance(e, Mapping):
            raise TypeError(f"{where}: an experiment is a dict, got {type(e).__name__}")
        unknown = set(e) - _EXPERIMENT_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; valid: {', '.join(sorted(_EXPERIMENT_KEYS))}")
        x = _Experiment(i, str(e.get("name", f"data[{i}]")), _base_of(e.get("scenario", base), where))
        x.replace = dict(e.get("replace", {}))
        if "torques" in e and "angles" in e:
            raise ValueError(f"{where}: give 'torques' (replayed by the external law) or 'angles' (imposed by the servo law), not both")
        if "torques" in e:
            x.torques = _read_table(e["torques"], ("t", "tau_1", "tau_2"), f"{where}['torques']")
        if "angles" in e:
            x.angles = _read_table(e["angles"], ("t", "theta1", "theta2"), f"{where}['angles']")
        if "servo" in e:
            if x.angles is None:
                raise ValueError(f"{where}: 'servo' (the gains of the replay) needs 'angles'")
            s = e["servo"]
            if not isinstance(s, Mapping) or "stiffness" not in s or "damping" not in s:
                raise ValueError(f"{where}['servo']: a dict with 'stiffness' and 'damping' ([kp1, kp2], [kd1, kd2]) and optionally 'rate_hz'")
            x.servo = dict(s)
        meas = e.get("measured")
        if not isinstance(meas, Mapping) or "t" not in meas:
            raise ValueError(f"{where}: 'measured' must be a dict of column names to arrays, with 't'")
        x.t = np.asarray(meas["t"], dtype=float)
        if x.t.ndim != 1 or len(x.t) < 1 or not np.all(np.isfinite(x.t)) or np.any(np.diff(x.t) <= 0) or x.t[0] < 0:
            raise ValueError(f"{where}['measured']['t']: must be a 1-D array of finite times >= 0, increasing strictly")
        x.duration = float(x.t[-1]) if x.t[-1] > 0 else 1e-9
        for table, what in ((x.torques, "torques"), (x.angles, "angles")):
            if table is not None and (table[0, 0] > 0 or (what == "angles" and table[-1, 0] < x.duration)):
                raise ValueError(f"{where}['{what}']: its rows must start at t = 0" + (" and reach the last measured time" if what == "angles" else "")
                                 + f" (rows span {table[0, 0]}..{table[-1, 0]} s, measured up to {x.duration} s)")
        x.channels = [c for c in meas if c != "t"]
        if not x.channels:
            raise ValueError(f"{where}['measured']: no channel besides 't'")
        probe = x.scenario(_initial_values(params), params)
        valid = _channel_names(probe.modes)
        kind = probe.to_dict()["controller"]["kind"]
        if x.angles is not None and x.servo is None and kind != "servo":
            raise ValueError(f"{where}: 'angles' are imposed by the servo law: give 'servo' (its gains) or a scenario with "
                             f"controller.kind = \"servo\" (this one has {kind!r})")
        if x.torques is not None and probe.to_dict()["controller"]["rate_hz"] <= 0:
            raise ValueError(f"{where}: 'torques' are held one control period each: controller.rate_hz must be > 0")
        noise, weights = dict(e.get("noise", {})), dict(e.get("weights", {}))
        transform, gains = dict(e.get("transform", {})), dict(e.get("gains", {}))
        for what, d in (("noise", noise), ("weights", weights), ("transform", transform), ("gains", gains)):
            extra = set(d) - set(x.channels)
            if extra:
                raise ValueError(f"{where}['{what}']: {sorted(extra)} not among the measured channels {x.channels}")
        windows = e.get("windows")
        for c in x.channels:
            if c not in valid and not c.endswith("_measured"):
                raise ValueError(f"{where}['measured']: unknown column {c!r}; the columns are those of `flexarm export`: {', '.join(valid)}")
            y = np.asarray(meas[c], dtype=float)
            if y.shape != x.t.shape or not np.all(np.isfinite(y)):
                raise ValueError(f"{where}['measured'][{c!r}]: must be finite and as long as 't' ({len(x.t)}), got shape {y.shape}")
            x.measured[c] = y
            x.masks[c] = _window_mask(x.t, windows.get(c) if isinstance(windows, Mapping) else windows, f"{where}['windows']")
            if not x.masks[c].any():
                raise ValueError(f"{where}['windows']: no sample of {c!r} lies in its windows")
            if c in noise:
                s = np.broadcast_to(np.asarray(noise[c], dtype=float), x.t.shape)
                if not np.all(np.isfinite(s)) or np.any(s <= 0):
                    raise ValueError(f"{where}['noise'][{c!r}]: standard deviations must be finite and > 0")
                x.weights[c] = 1.0 / s
                x.noise_known[c] = True
            else:
                w = np.broadcast_to(np.asarray(weights.get(c, 1.0), dtype=float), x.t.shape)
                if not np.all(np.isfinite(w)) or np.any(w <= 0):
                    raise ValueError(f"{where}['weights'][{c!r}]: weights must be finite and > 0")
                x.weights[c] = w
                x.noise_known[c] = False
            if c in transform and not callable(transform[c]):
                raise TypeError(f"{where}['transform'][{c!r}]: must be a callable f(t, y) -> y")
        x.transform = transform
        names = {p.name for p in params}
        for c, g in gains.items():
            if g not in names:
                raise ValueError(f"{where}['gains'][{c!r}]: {g!r} is not one of the parameters {sorted(names)}")
        x.gains = gains
        out.append(x)
    return out


def _window_mask(t: np.ndarray, windows: Any, where: str) -> np.ndarray:
    if windows is None:
        return np.ones(t.shape, dtype=bool)
    ws = [windows] if (len(windows) == 2 and all(isinstance(v, numbers.Real) for v in windows)) else windows
    m = np.zeros(t.shape, dtype=bool)
    for w in ws:
        try:
            a, b = (float(v) for v in w)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: a window is (t_start, t_end), got {w!r}") from None
        if not a < b:
            raise ValueError(f"{where}: a window needs t_start < t_end, got ({a}, {b})")
        m |= (t >= a) & (t <= b)
    return m


def _modes(modes: Sequence[Mapping[str, Any]], base: Any) -> list[_Mode]:
    if isinstance(modes, Mapping):
        raise TypeError("identify: modes must be a list of modal targets (dicts), not a dict")
    out = []
    for i, e in enumerate(modes):
        where = f"identify: modes[{i}]"
        if not isinstance(e, Mapping):
            raise TypeError(f"{where}: a modal target is a dict, got {type(e).__name__}")
        unknown = set(e) - _MODE_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; valid: {', '.join(sorted(_MODE_KEYS))}")
        x = _Mode(i, str(e.get("name", f"modes[{i}]")), _base_of(e.get("scenario", base), where))
        x.replace = dict(e.get("replace", {}))
        for k in ("hz", "sigma_hz"):
            if k not in e:
                raise ValueError(f"{where}: needs {k!r} (a measured frequency and its standard deviation, Hz)")
        x.hz, x.sigma_hz = float(e["hz"]), float(e["sigma_hz"])
        if not (x.hz > 0 and math.isfinite(x.hz) and x.sigma_hz > 0 and math.isfinite(x.sigma_hz)):
            raise ValueError(f"{where}: hz and sigma_hz must be finite and > 0, got {x.hz}, {x.sigma_hz}")
        if "zeta" in e:
            if "sigma_zeta" not in e:
                raise ValueError(f"{where}: a damping ratio 'zeta' needs its standard deviation 'sigma_zeta'")
            x.zeta, x.sigma_zeta = float(e["zeta"]), float(e["sigma_zeta"])
            if not (math.isfinite(x.zeta) and x.sigma_zeta > 0 and math.isfinite(x.sigma_zeta)):
                raise ValueError(f"{where}: zeta must be finite and sigma_zeta finite and > 0")
        x.loop = bool(e.get("loop", False))
        if "locked" in e:
            if x.loop:
                raise ValueError(f"{where}: 'locked' is for the open-loop plant (Model.linearize); the closed loop ('loop') has its law's joints")
            lk = tuple(bool(v) for v in e["locked"])
            if len(lk) != 2:
                raise ValueError(f"{where}: locked must be two booleans (joint 1, joint 2)")
            x.locked = (lk[0], lk[1])
        if "index" in e:
            k = e["index"]
            if isinstance(k, bool) or not isinstance(k, int) or k < 0:
                raise ValueError(f"{where}: index must be an int >= 0 (the oscillatory pairs from the lowest frequency, counted from 0)")
            x.pick = k
        x.at = float(e.get("at", 0.0))
        x.max_zeta = float(e.get("max_zeta", 1.0))
        x.point = {k: [float(v) for v in e[k]] for k in ("a", "a_dot", "tau") if k in e}
        out.append(x)
    return out


def _base_of(base: Any, where: str) -> Any:
    if isinstance(base, Scenario) or callable(base):
        return base
    if isinstance(base, str | os.PathLike):
        return Scenario.load(base)
    raise TypeError(f"{where}: scenario must be a flexarm.Scenario, a path, or a callable values -> Scenario")


def _initial_values(params: Sequence[_Param]) -> dict[str, float]:
    return {p.name: p.initial for p in params}


def _resolve_params(params: list[_Param], bases: list[Any], gain_names: set[str]) -> None:
    """Where each parameter goes, its initial value (by default the first
    scenario's value at its key), and checks that name it. Parameters apply to
    every scenario of the problem: by ``replace`` to a Scenario, through the
    builder to a callable."""
    scenarios = [b for b in bases if isinstance(b, Scenario)]
    base = scenarios[0] if scenarios else None
    for p in params:
        where = f"identify: params[{p.name!r}]"
        if p.name in gain_names:
            p.gain = True
            if math.isnan(p.initial):
                p.initial = 1.0 if p.low <= 1.0 <= p.high else _middle(p)
        elif isinstance(base, Scenario):
            key, idx = _split_index(p.name)
            try:
                cur = _lookup(base.to_dict(), key)
            except KeyError:
                # Not in the scenario: the scenario's own message says why (an
                # unknown key names the valid ones).
                try:
                    base.replace({key: p.low})
                except ValueError as e:
                    raise ValueError(f"{where}: not a key of the scenario: {e}") from None
                cur = None
            if idx is not None:
                if not isinstance(cur, list) or idx >= len(cur):
                    raise ValueError(f"{where}: {key!r} is not a list with an element {idx} in the scenario")
                p.list_key, p.list_index = key, idx
                cur = cur[idx]
            if math.isnan(p.initial):
                if not isinstance(cur, int | float) or isinstance(cur, bool):
                    raise ValueError(f"{where}: the scenario has no number at this key (found {cur!r}); give 'initial'")
                p.initial = float(cur)
        elif math.isnan(p.initial):
            p.initial = _middle(p)
        if not (p.low <= p.initial <= p.high):
            raise ValueError(f"{where}: the initial value {p.initial!r} lies outside the bounds ({p.low!r}, {p.high!r})")
    # Every key must be one each scenario takes, with a value in its range.
    for sc in scenarios:
        for p in params:
            if p.gain:
                continue
            for x in (p.initial, p.low, p.high):
                try:
                    _apply(sc, {**_initial_values(params), p.name: x}, params, {})
                except (ValueError, KeyError) as e:
                    raise ValueError(f"identify: params[{p.name!r}] = {x!r} is refused by the scenario: {e}") from None


def _middle(p: _Param) -> float:
    return math.sqrt(p.low * p.high) if p.log else 0.5 * (p.low + p.high)
