"""Parameter identification: ``flexarm.identify`` fits chosen scenario
parameters to measured experiments and modal targets and says how well the data
determine them (docs/identify.md is the guide).

The problem is weighted nonlinear least squares, ``min sum_i r_i(x)^2`` with
``r_i = w_i (model_i(x) - measured_i)`` (``w_i = 1 / noise_i`` where a noise
level is given), solved by ``scipy.optimize.least_squares`` (trust-region
reflective, bounds) in the solver's coordinates ``u`` (``ln x`` for a parameter on
a log scale, ``x`` otherwise). The Jacobian is by finite differences whose points
(one simulation per parameter and experiment) run in parallel on the executors of
``flexarm.sweep``.

The statistics are the standard linearised ones (Seber and Wild, *Nonlinear
Regression*, 1989, ch. 2 and 5; Bates and Watts 1988, ch. 2): the covariance
``s^2 (J^T J)^-1`` in the solver's coordinates from the central-difference
Jacobian at the solution, ``s^2`` the reduced chi-square ``chi^2 / (m - p)``
(``absolute_sigma=True``: 1, the given noise levels alone), mapped to the user's
units by the delta method; 95 % intervals ``u +- q se_u`` mapped back (Student's t
with m - p degrees of freedom where ``s^2`` is estimated, the normal quantile
where it is not). Identifiability: the singular values of the Jacobian with its
columns scaled to unit length (the collinearity analysis of Brun, Reichert and
Kuensch, *Water Resour. Res.* 37(4), 2001).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ._flexarm import Scenario
from .sweeps import _kind

__all__ = ["IdentifyResult", "identify"]

from ._identify_inputs import (  # the inputs, read and checked there
    _need_scipy,
    _Param,
    _params,
    _Block,
    _apply,
    _Experiment,
    _Mode,
    _evaluate,
    _experiments,
    _modes,
    _base_of,
    _initial_values,
    _resolve_params,
)


# -- running the points -------------------------------------------------------------


class _Runner:
    """Evaluates many (values, block) pairs at once on the executor."""

    def __init__(self, executor: Any) -> None:
        self.kind = _kind(executor)
        self.executor = executor
        self.own: cf.ThreadPoolExecutor | None = None
        self.points = 0

    def __enter__(self) -> _Runner:
        if self.kind == "local":
            self.own = cf.ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="flexarm-identify")
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.own is not None:
            self.own.shutdown(wait=True)
            self.own = None

    def map(self, tasks: list[tuple[_Block, dict[str, float]]], params: list[_Param], strict: bool = False) -> list[tuple[str, Any, Any]]:
        self.points += len(tasks)
        if self.kind in ("local", "futures"):
            ex = self.own if self.kind == "local" else self.executor
            assert ex is not None
            futs = [ex.submit(_evaluate, b, v, params, strict) for b, v in tasks]
            return [f.result() for f in futs]
        if self.kind == "dask":
            futs = [self.executor.submit(_evaluate, b, v, params, strict, pure=False) for b, v in tasks]
            return list(self.executor.gather(futs))
        import ray

        if not ray.is_initialized():
            ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
        task = ray.remote(_evaluate)
        return list(ray.get([task.remote(b, v, params, strict) for b, v in tasks]))


class _Problem:
    """The residual vector of all blocks at a parameter vector, the Jacobian by
    finite differences, in the solver's coordinates u."""

    def __init__(self, params: list[_Param], blocks: list[_Block], runner: _Runner, diff_step: float,
                 fixed: Mapping[str, float] | None = None) -> None:
        self.params, self.blocks, self.runner, self.diff_step = params, blocks, runner, diff_step
        self.fixed = dict(fixed or {})
        self.free = [p for p in params if p.name not in self.fixed]
        self.sizes = [b.size() for b in blocks]
        self.m = int(sum(self.sizes))
        self.cache: dict[bytes, np.ndarray] = {}
        self.failures: list[str] = []
        self.penalty = 1e6

    def values(self, u: np.ndarray) -> dict[str, float]:
        v = dict(self.fixed)
        for p, ui in zip(self.free, u):
            v[p.name] = min(max(p.to_x(float(ui)), p.low), p.high)
        return v

    def residuals_many(self, us: list[np.ndarray], strict: bool = False) -> list[np.ndarray | None]:
        """r(u) for several u at once (every block of every point in one map);
        None for a point where some block failed."""
        tasks = [(b, self.values(u)) for u in us for b in self.blocks]
        res = self.runner.map(tasks, self.params, strict)
        out: list[np.ndarray | None] = []
        nb = len(self.blocks)
        for k, u in enumerate(us):
            parts = res[k * nb:(k + 1) * nb]
            bad = [p[1] for p in parts if p[0] != "ok"]
            if bad:
                self.failures.append(f"at {self.values(u)}: {bad[0]}")
                out.append(None)
            else:
                out.append(np.concatenate([p[1] for p in parts]))
        return out

    def fun(self, u: np.ndarray) -> np.ndarray:
        key = np.asarray(u, dtype=float).tobytes()
        if key in self.cache:
            return self.cache[key]
        r = self.residuals_many([np.asarray(u, dtype=float)])[0]
        if r is None:
            # A trial point where the model fails: a cost far above any reached, so
            # that the trust region rejects the step and shrinks.
            return np.full(self.m, self.penalty)
        if len(self.cache) >= 4:
            self.cache.pop(next(iter(self.cache)))
        self.cache[key] = r
        return r

    def jac(self, u: np.ndarray, central: bool = False) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        f0 = self.fun(u)
        h = _steps(self.free, u, self.diff_step)
        lo = np.array([p.bounds_u()[0] for p in self.free])
        hi = np.array([p.bounds_u()[1] for p in self.free])
        pts, plan = [], []
        for i in range(len(self.free)):
            up, dn = u[i] + h[i] <= hi[i], u[i] - h[i] >= lo[i]
            if central and up and dn:
                plan.append((i, "c"))
                pts += [_shift(u, i, h[i]), _shift(u, i, -h[i])]
            elif up:
                plan.append((i, "+"))
                pts.append(_shift(u, i, h[i]))
            else:
                plan.append((i, "-"))
                pts.append(_shift(u, i, -h[i]))
        rs = self.residuals_many(pts)
        J = np.empty((self.m, len(self.free)))
        k = 0
        for i, how in plan:
            name = self.free[i].name
            if how == "c":
                a, b = rs[k], rs[k + 1]
                k += 2
                if a is not None and b is not None:
                    J[:, i] = (a - b) / (2 * h[i])
                elif a is not None or b is not None:
                    J[:, i] = (a - f0) / h[i] if a is not None else (f0 - b) / h[i]  # type: ignore[operator]
                else:
                    raise RuntimeError(f"identify: the model fails on both sides of {name} = {self.values(u)[name]!r}: {self.failures[-1]}")
            else:
                a = rs[k]
                k += 1
                if a is None:
                    # The other side, once.
                    s = -h[i] if how == "+" else h[i]
                    b = self.residuals_many([_shift(u, i, s)])[0]
                    if b is None:
                        raise RuntimeError(f"identify: the model fails on both sides of {name} = {self.values(u)[name]!r}: {self.failures[-1]}")
                    J[:, i] = (b - f0) / s
                else:
                    J[:, i] = (a - f0) / (h[i] if how == "+" else -h[i])
        return J


def _steps(params: Sequence[_Param], u: np.ndarray, diff_step: float) -> np.ndarray:
    """The finite-difference steps in u: in ln x a relative step; in x one
    relative to |x|, or to a hundredth of the bounds' width near zero."""
    return np.array([diff_step if p.log else diff_step * max(abs(float(ui)), 0.01 * (p.high - p.low))
                     for p, ui in zip(params, u)])


def _shift(u: np.ndarray, i: int, h: float) -> np.ndarray:
    v = u.copy()
    v[i] += h
    return v


def _solve(prob: _Problem, u0: np.ndarray, jac: str, max_nfev: int | None, ftol: float, xtol: float, gtol: float,
           verbose: int) -> Any:
    scipy = _need_scipy()
    lo = [p.bounds_u()[0] for p in prob.free]
    hi = [p.bounds_u()[1] for p in prob.free]
    return scipy.optimize.least_squares(
        prob.fun, u0, jac=lambda u: prob.jac(u, central=(jac == "3-point")), bounds=(lo, hi), method="trf",
        x_scale="jac", ftol=ftol, xtol=xtol, gtol=gtol, max_nfev=max_nfev, verbose=verbose)


# -- the result -------------------------------------------------------------------


class IdentifyResult:
    """What ``identify`` found. Parameters are in the order of ``keys``; every
    value is in the user's units. See docs/identify.md for each attribute."""

    def __init__(self) -> None:
        self.keys: list[str] = []
        self.estimate: dict[str, float] = {}
        self.initial: dict[str, float] = {}
        self.stderr: dict[str, float] = {}
        self.ci95: dict[str, tuple[float, float]] = {}
        self.covariance = np.zeros((0, 0))
        self.correlation = np.zeros((0, 0))
        self.condition_number = math.nan
        self.singular_values = np.zeros(0)
        self.directions: list[dict[str, float]] = []
        self.warnings: list[str] = []
        self.residuals: list[dict[str, Any]] = []
        self.modal: list[dict[str, Any]] = []
        self.chi2 = math.nan
        self.dof = 0
        self.reduced_chi2 = math.nan
        self.scale = ""
        self.p_value: float | None = None
        self.success = False
        self.message = ""
        self.nfev = 0
        self.evaluations = 0
        self.jacobian = np.zeros((0, 0))
        self.log_scale: dict[str, bool] = {}
        self.scenario: Scenario | None = None
        self._ctx: dict[str, Any] = {}

    def to_toml(self) -> str:
        """The identified scenario (the base with the estimates) as TOML text."""
        assert self.scenario is not None
        return self.scenario.to_toml()

    def __repr__(self) -> str:
        est = ", ".join(f"{k}={self.estimate[k]:.6g}" for k in self.keys)
        return f"IdentifyResult({est}; condition {self.condition_number:.3g}, {len(self.warnings)} warning(s))"

    def summary(self) -> str:
        """A table of the estimates, intervals and fit statistics."""
        lines = [f"{'parameter':40} {'estimate':>13} {'stderr':>11} {'95 % interval':>29}  scale"]
        for k in self.keys:
            lo, hi = self.ci95[k]
            lines.append(f"{k:40} {self.estimate[k]:13.6g} {self.stderr[k]:11.3g} [{lo:13.6g}, {hi:13.6g}]  "
                         f"{'log' if self.log_scale[k] else 'linear'}")
        lines.append(f"chi-square {self.chi2:.6g} on {self.dof} degrees of freedom (reduced {self.reduced_chi2:.4g}"
                     + (f", p = {self.p_value:.3g}" if self.p_value is not None else "") + f"); scale: {self.scale}")
        lines.append(f"condition number of the column-scaled Jacobian {self.condition_number:.4g}")
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def predict(self, f: Callable[[dict[str, float]], Any], executor: Any = None) -> dict[str, np.ndarray]:
        """A quantity ``f(values) -> number or array`` at the estimate with its
        standard error and 95 % interval by the delta method: ``g C g^T`` with the
        central-difference gradient ``g`` of f in the solver's coordinates (one-
        sided at a bound) and their covariance (docs/identify.md, section 7).
        ``f`` runs on the executor (threads by default), 2 p + 1 times."""
        params: list[_Param] = self._ctx["params"]
        u = np.array([p.to_u(self.estimate[p.name]) for p in params])
        h = _steps(params, u, self._ctx["diff_step"])
        # Central differences, one-sided (2 h on one side) at a bound: f is never
        # asked for a value outside the bounds.
        sides = []
        for i, p in enumerate(params):
            lo, hi = p.bounds_u()
            if u[i] - h[i] < lo:
                sides.append((0.0, 2.0))
            elif u[i] + h[i] > hi:
                sides.append((-2.0, 0.0))
            else:
                sides.append((-1.0, 1.0))
        pts = [u] + [_shift(u, i, s * h[i]) for i in range(len(u)) for s in (sides[i][1], sides[i][0])]
        vals = [{p.name: min(max(p.to_x(float(x)), p.low), p.high) for p, x in zip(params, pt)} for pt in pts]
        kind = _kind(executor)
        if kind == "dask":
            out = [np.atleast_1d(np.asarray(v, dtype=float)) for v in executor.gather([executor.submit(f, v, pure=False) for v in vals])]
        else:
            with (cf.ThreadPoolExecutor(os.cpu_count() or 1) if kind == "local" else _Borrowed(executor)) as ex:
                out = [np.atleast_1d(np.asarray(fu.result(), dtype=float)) for fu in [ex.submit(f, v) for v in vals]]
        y0 = out[0]
        G = np.stack([(out[1 + 2 * i] - out[2 + 2 * i]) / ((sides[i][1] - sides[i][0]) * h[i]) for i in range(len(u))], axis=1)
        cov_y = G @ self._ctx["cov_u"] @ G.T
        se = np.sqrt(np.maximum(np.diag(cov_y), 0.0))
        q = self._ctx["quantile"]
        return {"value": y0, "stderr": se, "ci95": np.stack([y0 - q * se, y0 + q * se], axis=-1), "covariance": cov_y}

    def profile(self, key: str, values: Sequence[float] | None = None, n: int = 11, executor: Any = None) -> dict[str, Any]:
        """The profile of one parameter: at each value (default: n values over the
        estimate +- 3 standard errors in the solver's coordinates, within the
        bounds) the others refitted and the chi-square; the likelihood-ratio 95 %
        interval where it crosses its threshold (docs/identify.md, section 7)."""
        scipy = _need_scipy()
        params: list[_Param] = self._ctx["params"]
        names = [p.name for p in params]
        if key not in names:
            raise ValueError(f"profile: {key!r} is not one of the identified parameters {names}")
        p = params[names.index(key)]
        u_hat = p.to_u(self.estimate[key])
        if values is None:
            se = self._ctx["se_u"][names.index(key)]
            se = se if math.isfinite(se) and se > 0 else 0.1 * (p.bounds_u()[1] - p.bounds_u()[0])
            lo, hi = max(p.bounds_u()[0], u_hat - 3 * se), min(p.bounds_u()[1], u_hat + 3 * se)
            values = [p.to_x(x) for x in np.linspace(lo, hi, n)]
        values = [float(v) for v in values]
        for v in values:
            if not p.low <= v <= p.high:
                raise ValueError(f"profile: {key} = {v!r} lies outside its bounds ({p.low!r}, {p.high!r})")
        o = self._ctx["options"]
        chi2, others = [], []
        with _Runner(executor if executor is not None else self._ctx["executor"]) as runner:
            for v in values:
                prob = _Problem(params, self._ctx["blocks"], runner, self._ctx["diff_step"], fixed={key: v})
                if prob.free:
                    u0 = np.array([q.to_u(self.estimate[q.name]) for q in prob.free])
                    sol = _solve(prob, u0, o["jac"], o["max_nfev"], o["ftol"], o["xtol"], o["gtol"], 0)
                    r, u = sol.fun, sol.x
                else:
                    r, u = prob.fun(np.zeros(0)), np.zeros(0)
                chi2.append(float(r @ r))
                others.append(prob.values(u))
        chi2_a = np.asarray(chi2)
        s2 = self._ctx["s2"]
        # Delta chi^2 / s^2 against chi^2_1 (noise given, absolute) or F(1, m - p).
        if self._ctx["absolute"] or self.dof <= 0:
            thr = float(scipy.stats.chi2.ppf(0.95, 1))
        else:
            thr = float(scipy.stats.f.ppf(0.95, 1, self.dof))
        delta = (chi2_a - self.chi2) / s2
        us = np.array([p.to_u(v) for v in values])
        order = np.argsort(us)
        us, dl = us[order], delta[order]
        lo_i = hi_i = None
        below = np.nonzero(dl <= thr)[0]
        if len(below):
            a, b = below[0], below[-1]
            if a > 0:
                lo_i = p.to_x(float(np.interp(thr, [dl[a], dl[a - 1]], [us[a], us[a - 1]])))
            if b < len(us) - 1:
                hi_i = p.to_x(float(np.interp(thr, [dl[b], dl[b + 1]], [us[b], us[b + 1]])))
        return {"key": key, "values": [values[i] for i in order], "chi2": chi2_a[order], "delta": dl,
                "threshold": thr, "interval": (lo_i, hi_i), "others": [others[i] for i in order]}


class _Borrowed:
    """A caller's executor in a with-statement, not shut down at its end."""

    def __init__(self, ex: Any) -> None:
        self.ex = ex

    def __enter__(self) -> Any:
        return self.ex

    def __exit__(self, *exc: Any) -> None:
        return None


def _to_x_safe(p: _Param, u: float) -> float:
    """x of u, an interval's end: a huge ln x (a parameter the data do not fix)
    is an infinite x, not an overflow."""
    if p.log:
        return math.exp(u) if u < 709.0 else math.inf
    return u


def _statistics(res: IdentifyResult, prob: _Problem, u: np.ndarray, r: np.ndarray, J: np.ndarray,
                absolute: bool, noise_known: bool, condition_warn: float, active: np.ndarray) -> dict[str, Any]:
    scipy = _need_scipy()
    params = prob.free
    m, p = J.shape
    chi2 = float(r @ r)
    dof = m - p
    res.chi2, res.dof = chi2, dof
    res.reduced_chi2 = chi2 / dof if dof > 0 else math.nan
    # The scale of the covariance: the reduced chi-square (noise levels given: the
    # standard choice, which also covers noise levels that are off by a factor),
    # the residual variance (no noise levels: the same formula on the weighted
    # residuals), or with absolute_sigma the given noise alone (s^2 = 1).
    if absolute:
        s2, res.scale = 1.0, "given noise (absolute_sigma=True)"
        q = float(scipy.stats.norm.ppf(0.975))
    elif dof > 0:
        s2 = res.reduced_chi2
        res.scale = "reduced chi-square" if noise_known else "residual variance (no noise levels given)"
        q = float(scipy.stats.t.ppf(0.975, dof))
    elif noise_known:
        s2, res.scale = 1.0, "given noise (no degrees of freedom left for the residual variance)"
        q = float(scipy.stats.norm.ppf(0.975))
        res.warnings.append(f"{m} residuals for {p} parameters: no degrees of freedom left, so the given noise levels alone set the intervals' scale")
    else:
        s2, res.scale = math.nan, "undetermined (no degrees of freedom, no noise levels)"
        q = math.nan
        res.warnings.append(f"{m} residuals for {p} parameters and no noise levels: the covariance is undetermined")
    if noise_known and dof > 0:
        res.p_value = float(scipy.stats.chi2.sf(chi2, dof))
        if res.p_value < 1e-3:
            res.warnings.append(
                f"the residuals are larger than the given noise (reduced chi-square {res.reduced_chi2:.3g}, p = {res.p_value:.2g}): "
                "the model misses the data or the noise levels are too small"
                + ("; the intervals are scaled by it" if not absolute else "; absolute_sigma=True ignores this in the intervals"))
        elif res.p_value > 1 - 1e-3:
            res.warnings.append(f"the residuals are smaller than the given noise (reduced chi-square {res.reduced_chi2:.3g}, p(chi2 larger) = {res.p_value:.2g}): the noise levels look too large")
    # Covariance in u from the SVD of J (a rank-deficient J gives huge, not
    # infinite, variances along its null directions: its smallest singular value is
    # floored at the rounding level).
    # Fewer residuals than parameters: the missing singular values are zeros.
    _, S, Vt = np.linalg.svd(J, full_matrices=True)
    S = np.concatenate([S, np.zeros(p - len(S))])
    floor = (S[0] if S[0] > 0 else 1.0) * max(m, p) * np.finfo(float).eps
    Sf = np.maximum(S, floor)
    cov_u = s2 * (Vt.T / Sf ** 2) @ Vt
    se_u = np.sqrt(np.maximum(np.diag(cov_u), 0.0))
    x = np.array([q_.to_x(float(ui)) for q_, ui in zip(params, u)])
    D = np.array([q_.dx_du(xi) for q_, xi in zip(params, x)])
    cov_x = cov_u * np.outer(D, D)
    se_x = np.abs(D) * se_u
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_u / np.outer(se_u, se_u)
    res.covariance, res.correlation = cov_x, corr
    for i, par in enumerate(params):
        res.stderr[par.name] = float(se_x[i])
        res.ci95[par.name] = (_to_x_safe(par, float(u[i] - q * se_u[i])), _to_x_safe(par, float(u[i] + q * se_u[i])))
    # Identifiability: J with unit columns (every parameter on the same footing,
    # whatever its units or scale); its right singular vectors of small singular
    # value are the combinations the data do not fix.
    norms = np.linalg.norm(J, axis=0)
    for i, par in enumerate(params):
        if norms[i] == 0:
            res.warnings.append(f"the data do not depend on {par.name}: its column of the Jacobian is zero, so it is not identified at all")
    Js = J / np.where(norms > 0, norms, 1.0)
    _, Ss, Vs = np.linalg.svd(Js, full_matrices=True)
    Ss = np.concatenate([Ss, np.zeros(p - len(Ss))])
    res.singular_values = Ss
    res.condition_number = float(Ss[0] / Ss[-1]) if Ss[-1] > 0 else math.inf
    res.directions = []
    for k in range(p - 1, -1, -1):
        # The right singular vector: coefficients of the normalised parameters
        # (each parameter's change in the solver's coordinates times its column's
        # norm), the basis of the condition number, free of units and scales.
        v = Vs[k] if np.abs(Vs[k]).max() == 0 or Vs[k][np.argmax(np.abs(Vs[k]))] > 0 else -Vs[k]
        res.directions.append({par.name: float(c) for par, c in zip(params, v)})
        ratio = Ss[0] / Ss[k] if Ss[k] > 0 else math.inf
        if ratio > condition_warn:
            terms = sorted(((par.name, c) for par, c in zip(params, v) if abs(c) >= 0.1), key=lambda t: -abs(t[1]))
            combo = " ".join(f"{'+' if c >= 0 else '-'}{abs(c):.3f} {name}" for name, c in terms)
            res.warnings.append(
                f"the data cannot separate {', '.join(n for n, _ in terms)}: the combination {combo} of the normalised "
                f"parameters changes the fit {ratio:.3g} times less than the best-determined one "
                f"(condition number {res.condition_number:.3g} of the column-scaled Jacobian, warned above {condition_warn:g}); "
                "their intervals are correspondingly wide and their correlations near +-1")
    # Parameters at a bound: the linearised interval assumes an interior optimum.
    for i, par in enumerate(params):
        lo, hi = par.bounds_u()
        tol = 1e-6 * (hi - lo)
        if active[i] != 0 or u[i] - lo <= tol or hi - u[i] <= tol:
            side = "lower" if (active[i] < 0 or u[i] - lo <= tol) else "upper"
            res.warnings.append(f"{par.name} = {x[i]:.6g} is at its {side} bound {par.low if side == 'lower' else par.high!r}: "
                                "its interval assumes an interior optimum and is not valid; widen the bound if physics allows, or fix the parameter")
    return {"cov_u": cov_u, "se_u": se_u, "s2": s2, "quantile": q}


# -- the entry point ------------------------------------------------------------------


def identify(
    scenario: Any,
    params: Mapping[str, Any],
    *,
    data: Sequence[Mapping[str, Any]] = (),
    modes: Sequence[Mapping[str, Any]] = (),
    executor: Any = None,
    absolute_sigma: bool = False,
    jac: str = "2-point",
    diff_step: float = 1e-3,
    max_nfev: int | None = None,
    ftol: float = 1e-8,
    xtol: float = 1e-8,
    gtol: float = 1e-8,
    condition_warn: float = 100.0,
    verbose: int = 0,
) -> IdentifyResult:
    """Fits the parameters ``params`` (dotted scenario keys, or names a builder
    knows, to ``(low, high)`` bounds or ``{"bounds", "initial", "scale"}``) of
    ``scenario`` (a ``Scenario``, a path, or a callable ``values -> Scenario``) to
    the experiments ``data`` and the modal targets ``modes``; returns an
    ``IdentifyResult`` (estimate, stderr, ci95, correlation, condition_number,
    warnings, residuals, to_toml()). docs/identify.md describes every argument.

    ``executor``: None (threads on this machine's cores), a
    ``concurrent.futures.Executor``, a ``dask.distributed.Client`` or ``"ray"``:
    the model evaluations of each Jacobian (and the experiments of each point) run
    there in parallel. Raises ValueError naming the parameter, experiment or key
    at fault, ImportError without scipy."""
    _need_scipy()
    if jac not in ("2-point", "3-point"):
        raise ValueError(f"identify: jac must be '2-point' or '3-point', got {jac!r}")
    if not (diff_step > 0 and math.isfinite(diff_step)):
        raise ValueError(f"identify: diff_step must be finite and > 0, got {diff_step!r}")
    base = _base_of(scenario, "identify")
    plist = _params(params)
    gain_names = {g for e in data if isinstance(e, Mapping) for g in dict(e.get("gains", {})).values()}
    bases = [base] + [_base_of(e["scenario"], "identify") for e in list(data) + list(modes) if isinstance(e, Mapping) and "scenario" in e]
    _resolve_params(plist, bases, gain_names)
    exps = _experiments(data, base, plist)
    mods = _modes(modes, base)
    blocks: list[_Block] = [*exps, *mods]
    if not blocks:
        raise ValueError("identify: no data and no modes: nothing to fit")
    if absolute_sigma and not all(all(x.noise_known.values()) for x in exps):
        raise ValueError("identify: absolute_sigma=True needs a noise level for every measured channel ('noise')")
    noise_known = all(all(x.noise_known.values()) for x in exps)
    res = IdentifyResult()
    res.keys = [p.name for p in plist]
    res.initial = _initial_values(plist)
    res.log_scale = {p.name: p.log for p in plist}
    with _Runner(executor) as runner:
        prob = _Problem(plist, blocks, runner, diff_step)
        if prob.m < 1:
            raise ValueError("identify: no residuals (every window empty)")
        u0 = np.array([p.to_u(p.initial) for p in plist])
        # The initial point: errors here are the user's (a bad key, a model that
        # fails as given), raised with their message. Modal targets without an
        # index take the pair nearest their frequency here, for the whole fit.
        first = runner.map([(b, res.initial) for b in blocks], plist, strict=True)
        for b, out in zip(blocks, first):
            if isinstance(b, _Mode) and b.pick is None:
                b.pick = int(out[2]["index"])
        r0 = np.concatenate([out[1] for out in first])
        prob.cache = {u0.tobytes(): r0}
        prob.penalty = 1e3 * max(1.0, float(np.abs(r0).max()))
        sol = _solve(prob, u0, jac, max_nfev, ftol, xtol, gtol, verbose)
        u = np.asarray(sol.x, dtype=float)
        r = prob.fun(u)
        # The covariance from a central-difference Jacobian at the solution.
        J = prob.jac(u, central=True)
        res.success, res.message, res.nfev = bool(sol.success), str(sol.message), int(sol.nfev)
        res.evaluations = runner.points
        if prob.failures:
            res.warnings.append(f"the model failed at {len(prob.failures)} trial point(s), which the solver rejected; the first: {prob.failures[0]}")
        if not sol.success:
            res.warnings.append(f"the solver did not converge: {sol.message}")
        vals = prob.values(u)
        res.estimate = {p.name: vals[p.name] for p in plist}
        res.jacobian = J
        st = _statistics(res, prob, u, r, J, absolute_sigma, noise_known, condition_warn, np.asarray(sol.active_mask))
        # Residuals per experiment and per modal target, model - measured.
        final = runner.map([(b, vals) for b in blocks], plist, strict=True)
    k = 0
    for b, out in zip(blocks, final):
        rb = r[k:k + b.size()]
        k += b.size()
        if isinstance(b, _Experiment):
            entry: dict[str, Any] = {"name": b.name, "chi2": float(rb @ rb), "channels": {}}
            for c in b.channels:
                m = b.masks[c]
                model = out[2]["model"][c]
                entry["channels"][c] = {"t": b.t[m], "measured": b.measured[c][m], "model": model,
                                        "residual": model - b.measured[c][m],
                                        "rms": float(np.sqrt(np.mean((model - b.measured[c][m]) ** 2)))}
                _autocorrelation_warning(res, b, c, model - b.measured[c][m])
            res.residuals.append(entry)
        else:
            assert isinstance(b, _Mode)
            info = out[2]
            res.modal.append({"name": b.name, "hz": b.hz, "sigma_hz": b.sigma_hz, "model_hz": info["hz"],
                              "zeta": b.zeta, "sigma_zeta": b.sigma_zeta if b.zeta is not None else None,
                              "model_zeta": info["zeta"], "index": info["index"], "chi2": float(rb @ rb)})
    res.scenario = _apply(base, res.estimate, plist, {})
    res._ctx = {"params": plist, "blocks": blocks, "executor": executor, "diff_step": diff_step, "absolute": absolute_sigma,
                "options": {"jac": jac, "max_nfev": max_nfev, "ftol": ftol, "xtol": xtol, "gtol": gtol}, **st}
    return res


def _autocorrelation_warning(res: IdentifyResult, b: _Experiment, c: str, e: np.ndarray) -> None:
    """Residuals of a time series that are strongly correlated from sample to
    sample break the independence the intervals assume: say by how much (an AR(1)
    residual of lag-1 correlation rho has an effective sample size n (1 - rho) /
    (1 + rho))."""
    if len(e) < 10 or not np.any(e):
        return
    e = e - e.mean()
    rho = float(e[1:] @ e[:-1] / (e @ e))
    if rho > 0.5:
        res.warnings.append(
            f"{b.name}, {c}: the residuals are correlated from sample to sample (lag-1 autocorrelation {rho:.2f}): the intervals "
            f"assume independent errors and are too narrow by about a factor {math.sqrt((1 + rho) / (1 - rho)):.2g} "
            "(model error, or samples closer than the noise's correlation time)")
