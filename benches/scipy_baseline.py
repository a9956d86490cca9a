#!/usr/bin/env python3
"""SciPy baseline of the flexarm plant: the same arm, written the way a researcher
would first write it (NumPy equations of motion, scipy.integrate.solve_ivp), run
side by side with the flexarm Python module on the same scenario.

    python benches/scipy_baseline.py [SCENARIO.toml ...] [--repeat N] [--duration T]

For each scenario (default: examples/free-vibration.toml) it
1. builds an independent model from the scenario's numbers: beam eigenvalues
   beta*l from the frequency equation (scipy.optimize.brentq), mode shapes and modal
   integrals by NumPy Gauss-Legendre quadrature. Nothing is taken from flexarm;
2. integrates the Lagrangian equations of motion
       M(a) a_ddot = tau - Mdot(a, a_dot) a_dot + 1/2 [a_dot^T dM/da_k a_dot]_k
                     - dV/da - D q_dot + Q_contact
   in the state y = [a; a_dot] with solve_ivp(method="RK45") at the scenario's
   rtol, atol and max_step = sim.dt (flexarm integrates the Hamiltonian form
   y = [a; p] with its own Dormand-Prince 5(4));
3. times both over --repeat runs, interleaved so that machine load hits both
   alike: wall time (time.perf_counter) and the thread's CPU time
   (time.thread_time; flexarm runs on the calling thread with the GIL released),
   medians; the CPU times are the ones to trust on a machine shared with other jobs;
4. checks that the two trajectories agree at the log sample times (theta,
   theta_dot, q, q_dot): per signal group, max |flexarm - scipy| <=
   AGREE_FACTOR * (rtol * peak + atol) * N, N = max(1, f_max * duration) the number
   of periods of the fastest beam mode (the global error of an oscillation
   integrated at a tolerance grows with the periods it runs), and prints the
   speed ratio.

Exit status 0 when every scenario agrees; 1 when one disagrees or cannot be run
(a controller or a surface: not in the baseline yet); 2 for bad usage.

Hooks for the controller and the contact model (not implemented yet): fill in
`make_controller` and `make_contact` below (protocols `Controller` and
`ContactModel`); `simulate_scipy(..., controller, contact)` already runs them. A controller sampled at `controller.rate_hz` is integrated period
by period with the torque held (zero-order hold), as flexarm does; without one
the torque is zero and a single solve_ivp call covers the run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "examples" / "free-vibration.toml"

# Agreement bound: |flexarm - scipy| <= AGREE_FACTOR * (rtol * peak + atol) * N per
# signal group, N = max(1, f_max * duration) the periods of the fastest mode. Both
# integrators keep the local error near the tolerance; the global error grows with
# the oscillations integrated (against a run at rtol 1e-13, 5 s of
# examples/free-vibration.toml: flexarm's error in theta_dot is 1.1e-6 rad/s,
# SciPy's 3.8e-7, their difference 7.0e-7, N = 178, bound 5.2e-5). The two codes
# integrate different variables ([a; p] against [a; a_dot]), so their errors differ.
AGREE_FACTOR = 100.0


# --------------------------------------------------------------------------------
# Scenario: the subset of the TOML file the plant needs, defaults as flexarm's.
# --------------------------------------------------------------------------------
@dataclass
class ArmData:
    m1: float
    l1: float
    i1: float
    r1: float
    l2: float
    rho: float
    area: float
    area_moment: float
    youngs: float
    tip_mass: float
    modes: int
    boundary: str
    damping_ratio: float
    hub_inertia: float
    hub_mass: float
    gravity: float


@dataclass
class SimData:
    name: str
    arm: ArmData
    a0: np.ndarray
    v0: np.ndarray
    duration: float
    integrator: str
    rtol: float
    atol: float
    dt: float
    log_rate_hz: float
    controller_kind: str
    rate_hz: float
    surface_shape: str
    raw: dict = field(repr=False, default_factory=dict)


def read_scenario(path: Path, duration: float | None = None) -> SimData:
    raw = tomllib.loads(path.read_text())
    l1 = raw["arm"]["link1"]
    l2 = raw["arm"]["link2"]
    n = int(l2.get("modes", 2))
    arm = ArmData(
        m1=l1["mass"], l1=l1["length"], i1=l1["inertia"], r1=l1.get("com", l1["length"] / 2),
        l2=l2["length"], rho=l2["density"], area=l2["area"], area_moment=l2["area_moment"],
        youngs=l2["youngs_modulus"], tip_mass=l2.get("tip_mass", 0.0), modes=n,
        boundary=l2.get("boundary", "clamped-mass"), damping_ratio=l2.get("damping_ratio", 0.0),
        hub_inertia=l2.get("hub_inertia", 0.0), hub_mass=l2.get("hub_mass", 0.0),
        gravity=raw["arm"].get("gravity", 0.0),
    )
    init = raw.get("initial", {})
    a0 = np.zeros(2 + n)
    v0 = np.zeros(2 + n)
    a0[:2] = init.get("theta", [0.0, 0.0])
    v0[:2] = init.get("theta_dot", [0.0, 0.0])
    a0[2:] = init.get("q", [0.0] * n)
    v0[2:] = init.get("q_dot", [0.0] * n)
    sim = raw.get("sim", {})
    ctrl = raw.get("controller", {})
    return SimData(
        name=raw.get("name", path.stem), arm=arm, a0=a0, v0=v0,
        duration=duration if duration is not None else sim.get("duration", 15.0),
        integrator=sim.get("integrator", "rk45"), rtol=sim.get("rtol", 1e-8),
        atol=sim.get("atol", 1e-10), dt=sim.get("dt", 1e-4),
        log_rate_hz=sim.get("log_rate_hz", 500.0),
        controller_kind=ctrl.get("kind", "none"), rate_hz=ctrl.get("rate_hz", 1000.0),
        surface_shape=raw.get("surface", {}).get("shape", "none"), raw=raw,
    )


def with_duration(text: str, duration: float) -> str:
    """Scenario text with [sim] duration replaced (for flexarm.Scenario.from_toml)."""
    out, in_sim, done = [], False, False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("["):
            if in_sim and not done:
                out.append(f"duration = {duration!r}")
                done = True
            in_sim = s == "[sim]"
        elif in_sim and s.split("=")[0].strip() == "duration":
            out.append(f"duration = {duration!r}")
            done = True
            continue
        out.append(line)
    if not done:
        if not in_sim:
            out.append("[sim]")
        out.append(f"duration = {duration!r}")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------
# Beam modes: clamped at joint 2, point tip mass. Independent of flexarm.
# --------------------------------------------------------------------------------
def frequency_function(L: np.ndarray, mu: float) -> np.ndarray:
    """(1 + cos L cosh L + mu L (cos L sinh L - sin L cosh L)) / cosh L."""
    return 1.0 / np.cosh(L) + np.cos(L) + mu * L * (np.cos(L) * np.tanh(L) - np.sin(L))


def beam_eigenvalues(n: int, mu: float) -> np.ndarray:
    """First n roots beta*l of the clamped/tip-mass frequency equation."""
    grid = np.linspace(1e-6, (n + 2) * np.pi, 200 * (n + 2))
    f = frequency_function(grid, mu)
    idx = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0][:n]
    roots = [brentq(frequency_function, grid[i], grid[i + 1], args=(mu,), xtol=1e-15, rtol=1e-15)
             for i in idx]
    if len(roots) < n:
        raise RuntimeError("frequency equation: not enough roots found")
    return np.array(roots)


class Beam:
    """Modes phi_j(x) = s_j [cosh - cos - sigma (sinh - sin)](beta_j x), normalised
    so that int rho A phi_i phi_j dx + [clamped-mass] m_t phi_i(l) phi_j(l)
    = rho A l delta_ij, phi_j(l) > 0; integrals over dm = rho A dx + m_t delta(x - l)."""

    def __init__(self, arm: ArmData, panels: int = 40, points: int = 20):
        n, l = arm.modes, arm.l2
        self.rho_a = arm.rho * arm.area
        ei = arm.youngs * arm.area_moment
        mu = arm.tip_mass / (self.rho_a * l) if arm.boundary == "clamped-mass" else 0.0
        self.beta_l = beam_eigenvalues(n, mu)
        self.beta = self.beta_l / l
        self.omega = self.beta_l**2 / l**2 * np.sqrt(ei / self.rho_a)
        L = self.beta_l
        self.sigma = (np.cosh(L) + np.cos(L)) / (np.sinh(L) + np.sin(L))
        # cosh u - sigma sinh u = g e^(u-L) + h e^-u without cancellation:
        # g = (1 - sigma) e^L / 2 = (sin L - cos L - e^-L) / (1 - e^-2L + 2 sin L e^-L).
        e = np.exp(-L)
        self.g = (np.sin(L) - np.cos(L) - e) / (1 - e * e + 2 * np.sin(L) * e)
        self.h = 0.5 * (1 + self.sigma)
        self.scale = np.ones(n)
        # Composite Gauss-Legendre on [0, l].
        gx, gw = np.polynomial.legendre.leggauss(points)
        hp = l / panels
        left = np.arange(panels)[:, None] * hp
        self.x = (left + 0.5 * hp * (gx + 1)).ravel()
        self.w = np.tile(0.5 * hp * gw, panels)
        phi = self.shapes(self.x)
        tip = self.shapes(np.array([l]))[:, 0]
        norm2 = (self.rho_a * (phi**2) @ self.w + mu * self.rho_a * l * tip**2) / (self.rho_a * l)
        self.scale = np.sign(tip) / np.sqrt(norm2)
        phi = self.shapes(self.x)
        curv = self.curvatures(self.x)
        self.tip = self.shapes(np.array([l]))[:, 0]
        mt = arm.tip_mass
        wphi = phi * self.w  # (n, nq)
        self.A = self.rho_a * wphi.sum(axis=1) + mt * self.tip
        self.B = self.rho_a * wphi @ self.x + mt * l * self.tip
        self.C = self.rho_a * wphi @ phi.T + mt * np.outer(self.tip, self.tip)
        self.K = ei * (curv * self.w) @ curv.T
        self.m2 = self.rho_a * l + mt
        self.sx = self.rho_a * l**2 / 2 + mt * l
        self.J2 = self.rho_a * l**3 / 3 + mt * l**2

    def _parts(self, x: np.ndarray):
        u = np.outer(self.beta, x)  # (n, nq)
        L = self.beta_l[:, None]
        ch_m_sh = self.g[:, None] * np.exp(u - L) + self.h[:, None] * np.exp(-u)
        return u, ch_m_sh

    def shapes(self, x: np.ndarray) -> np.ndarray:
        u, chs = self._parts(x)
        s = self.sigma[:, None]
        return self.scale[:, None] * (chs - np.cos(u) + s * np.sin(u))

    def curvatures(self, x: np.ndarray) -> np.ndarray:
        u, chs = self._parts(x)
        s = self.sigma[:, None]
        return (self.scale * self.beta**2)[:, None] * (chs + np.cos(u) - s * np.sin(u))


# --------------------------------------------------------------------------------
# The arm: M(a), dM/da, V, and the Lagrangian equations of motion.
# --------------------------------------------------------------------------------
class Controller(Protocol):
    """Hook for the paper's controller (docs/controller.md, to come).

    `rate_hz`: sample rate of the zero-order hold (0: evaluated in every RHS call).
    `__call__(t, a, a_dot) -> tau` returns the joint torques [tau1, tau2] (N m).
    """

    rate_hz: float

    def __call__(self, t: float, a: np.ndarray, a_dot: np.ndarray) -> np.ndarray: ...


class ContactModel(Protocol):
    """Hook for a contact model: the generalised force it puts on the arm, length d
    (e.g. J_tip(a)^T f_contact for a compliant surface). A rigid surface (a
    constraint with a multiplier) needs the constrained equations instead of this
    force hook: M a_ddot + G^T lambda = ..., G a_ddot = -Gdot a_dot."""

    def __call__(self, t: float, a: np.ndarray, a_dot: np.ndarray) -> np.ndarray: ...


def make_controller(sd: SimData, arm: "Arm") -> Controller | None:
    """HOOK: the controller of the scenario's [controller] table (sd.raw["controller"]).

    "none" gives None (zero torque). For the paper's controller (docs/controller.md)
    return an object with `rate_hz = sd.rate_hz` and `__call__(t, a, a_dot) -> tau`;
    momenta, where it needs them, are `arm.mass_matrix(a) @ a_dot`. Its state (an
    integral of the force error, a phase) can live on the object: it is called once
    per control period, in time order."""
    if sd.controller_kind == "none":
        return None
    raise NotImplementedError(f"controller.kind = {sd.controller_kind!r} in the baseline")


def make_contact(sd: SimData, arm: "Arm") -> ContactModel | None:
    """HOOK: the contact model of the scenario's [surface] and [contact] tables
    (sd.raw["surface"], sd.raw["contact"]). "none" gives None. A compliant surface
    fits the ContactModel force hook; a rigid one needs the constrained equations."""
    if sd.surface_shape == "none":
        return None
    raise NotImplementedError(f"surface.shape = {sd.surface_shape!r} in the baseline")


class Arm:
    def __init__(self, arm: ArmData):
        self.p = arm
        self.beam = b = Beam(arm)
        self.n = n = arm.modes
        self.d = 2 + n
        self.J1 = arm.i1 + arm.m1 * arm.r1**2 + (arm.hub_mass + b.m2) * arm.l1**2
        self.g1 = arm.m1 * arm.r1 + (arm.hub_mass + b.m2) * arm.l1
        self.D = np.diag(2 * arm.damping_ratio * b.omega * b.rho_a * arm.l2)

    def mass_matrix(self, a: np.ndarray) -> np.ndarray:
        b, l1 = self.beam, self.p.l1
        q = a[2:]
        c2, s2 = np.cos(a[1]), np.sin(a[1])
        jq = b.J2 + self.p.hub_inertia + q @ b.C @ q
        h = l1 * (b.sx * c2 - (b.A @ q) * s2)
        M = np.empty((self.d, self.d))
        M[0, 0] = self.J1 + jq + 2 * h
        M[0, 1] = M[1, 0] = jq + h
        M[1, 1] = jq
        M[0, 2:] = M[2:, 0] = b.B + l1 * c2 * b.A
        M[1, 2:] = M[2:, 1] = b.B
        M[2:, 2:] = b.C
        return M

    def mass_matrix_partials(self, a: np.ndarray) -> np.ndarray:
        """dM[i, j, k] = dM_ij / da_k, shape (d, d, d)."""
        b, l1 = self.beam, self.p.l1
        q = a[2:]
        c2, s2 = np.cos(a[1]), np.sin(a[1])
        dM = np.zeros((self.d, self.d, self.d))
        # k = 1 (theta2)
        dh = -l1 * (b.sx * s2 + (b.A @ q) * c2)
        dM[0, 0, 1] = 2 * dh
        dM[0, 1, 1] = dM[1, 0, 1] = dh
        dM[0, 2:, 1] = dM[2:, 0, 1] = -l1 * s2 * b.A
        # k = 2.. (q_j)
        djq = 2 * b.C @ q
        dhq = -l1 * s2 * b.A
        dM[0, 0, 2:] = djq + 2 * dhq
        dM[0, 1, 2:] = dM[1, 0, 2:] = djq + dhq
        dM[1, 1, 2:] = djq
        return dM

    def potential_gradient(self, a: np.ndarray) -> np.ndarray:
        b, g = self.beam, self.p.gravity
        q = a[2:]
        dv = np.zeros(self.d)
        dv[2:] = b.K @ q
        if g != 0.0:
            t12 = a[0] + a[1]
            aq = b.A @ q
            d12 = g * (b.sx * np.cos(t12) - aq * np.sin(t12))
            dv[0] = g * self.g1 * np.cos(a[0]) + d12
            dv[1] = d12
            dv[2:] += g * b.A * np.cos(t12)
        return dv

    def energy(self, a: np.ndarray, v: np.ndarray) -> float:
        q = a[2:]
        vg = 0.0
        if self.p.gravity != 0.0:
            t12 = a[0] + a[1]
            vg = self.p.gravity * (self.g1 * np.sin(a[0]) + self.beam.sx * np.sin(t12)
                                   + (self.beam.A @ q) * np.cos(t12))
        return 0.5 * v @ self.mass_matrix(a) @ v + 0.5 * q @ self.beam.K @ q + vg

    def rhs(self, t: float, y: np.ndarray, tau: np.ndarray,
            controller: Controller | None = None, contact: ContactModel | None = None) -> np.ndarray:
        d = self.d
        a, v = y[:d], y[d:]
        M = self.mass_matrix(a)
        dM = self.mass_matrix_partials(a)
        Mdot_v = np.einsum("ijk,k,j->i", dM, v, v)
        quad = np.einsum("ijk,i,j->k", dM, v, v)
        f = 0.5 * quad - Mdot_v - self.potential_gradient(a)
        if controller is not None and controller.rate_hz == 0:
            tau = controller(t, a, v)  # continuous controller
        f[:2] += tau
        f[2:] -= self.D @ v[2:]
        if contact is not None:
            f += contact(t, a, v)
        return np.concatenate([v, np.linalg.solve(M, f)])


def simulate_scipy(arm: Arm, sd: SimData, t_eval: np.ndarray,
                   controller: Controller | None = None,
                   contact: ContactModel | None = None):
    """Integrates from the scenario's initial state to sd.duration with
    solve_ivp(RK45); returns (Y at t_eval (len(t_eval), 2d), RHS evaluations).

    Without a controller (or with a continuous one, rate_hz = 0) one solve_ivp call
    covers the run. A sampled controller is integrated period by period with its
    torque held, one solve_ivp call per period (the torque jumps between periods,
    so the integrator must restart there, as flexarm's does)."""
    y0 = np.concatenate([sd.a0, sd.v0])
    opts = dict(method="RK45", rtol=sd.rtol, atol=sd.atol, max_step=sd.dt)
    if controller is None or controller.rate_hz == 0:
        sol = solve_ivp(arm.rhs, (0.0, sd.duration), y0, t_eval=t_eval,
                        args=(np.zeros(2), controller, contact), **opts)
        if not sol.success:
            raise RuntimeError(sol.message)
        return sol.y.T, sol.nfev
    period = 1.0 / controller.rate_hz
    y, t0, k, nfev, out = y0, 0.0, 0, 0, []
    while t0 < sd.duration:
        k += 1
        t1 = min(k * period, sd.duration)
        last = t1 >= sd.duration
        te = t_eval[(t_eval >= t0) & ((t_eval <= t1) if last else (t_eval < t1))]
        tau = np.asarray(controller(t0, y[:arm.d], y[arm.d:]), dtype=float)
        sol = solve_ivp(arm.rhs, (t0, t1), y, dense_output=te.size > 0,
                        args=(tau, None, contact), **opts)
        if not sol.success:
            raise RuntimeError(sol.message)
        if te.size:
            out.append(sol.sol(te).T)
        nfev += sol.nfev
        y, t0 = sol.y[:, -1], t1
    return np.vstack(out), nfev


# --------------------------------------------------------------------------------
# Side by side with flexarm.
# --------------------------------------------------------------------------------
def run_flexarm(flexarm, scenario):
    sim = flexarm.Simulator(scenario)
    log = sim.run()
    return log, sim.stats()


def agreement_periods(arm: Arm, sd: SimData) -> float:
    """N = max(1, f_max * duration): periods of the fastest beam mode in the run."""
    return max(1.0, float(arm.beam.omega.max()) / (2 * np.pi) * sd.duration)


def compare(log: dict, Y: np.ndarray, sd: SimData, periods: float) -> dict:
    """Largest differences per signal group, and whether each is within
    AGREE_FACTOR * (rtol * peak + atol) * periods."""
    n = sd.arm.modes
    d = 2 + n
    groups = {
        "theta": (log["theta"], Y[:, 0:2], "rad"),
        "theta_dot": (log["theta_dot"], Y[:, d:d + 2], "rad/s"),
        "q": (log["q"], Y[:, 2:d], "m"),
        "q_dot": (log["q_dot"], Y[:, d + 2:], "m/s"),
    }
    res = {}
    for name, (fx, sp, unit) in groups.items():
        err = float(np.max(np.abs(fx - sp)))
        peak = float(np.max(np.abs(fx)))
        tol = AGREE_FACTOR * (sd.rtol * peak + sd.atol) * periods
        res[name] = {"max_diff": err, "peak": peak, "tol": tol, "unit": unit, "ok": err <= tol}
    return res


def bench_scenario(path: Path, repeat: int, duration: float | None, quiet: bool = False) -> dict:
    import flexarm  # the module under test (pip install ./crates/flexarm-py)

    sd = read_scenario(path, duration)
    if sd.integrator != "rk45":
        print(f"note: {path} asks for integrator {sd.integrator!r}; flexarm runs it, "
              f"SciPy runs RK45", file=sys.stderr)
    text = path.read_text()
    if duration is not None:
        text = with_duration(text, duration)
    scenario = flexarm.Scenario.from_toml(text)

    # Model cross-check (not timed): the two independent models at the initial state.
    t0 = time.perf_counter()
    arm = Arm(sd.arm)
    build_s = time.perf_counter() - t0
    try:
        make_controller(sd, arm)
        make_contact(sd, arm)
    except NotImplementedError as e:
        raise SystemExit(f"{path}: {e}; the baseline simulates free motion only for now "
                         f"(controller.kind = \"none\", surface.shape = \"none\")")
    fm = flexarm.Model(scenario)
    model_check = {
        "omega_rel": float(np.max(np.abs(arm.beam.omega / fm.natural_frequencies() - 1))),
        "mass_matrix_rel": float(np.max(np.abs(arm.mass_matrix(sd.a0) - fm.mass_matrix(sd.a0)))
                                 / np.max(np.abs(fm.mass_matrix(sd.a0)))),
        "stiffness_rel": float(np.max(np.abs(arm.beam.K - fm.stiffness_matrix()[2:, 2:]))
                               / np.max(np.abs(arm.beam.K))),
    }

    t_flex, t_scipy, c_flex, c_scipy = [], [], [], []
    log = stats = Y = None
    nfev = 0
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        log, stats = run_flexarm(flexarm, scenario)
        c_flex.append(time.thread_time() - c0)
        t_flex.append(time.perf_counter() - t0)
        t0, c0 = time.perf_counter(), time.thread_time()
        # A controller carries state: make a fresh one for every run.
        Y, nfev = simulate_scipy(arm, sd, log["t"], make_controller(sd, arm), make_contact(sd, arm))
        c_scipy.append(time.thread_time() - c0)
        t_scipy.append(time.perf_counter() - t0)
    assert log is not None and stats is not None and Y is not None  # repeat >= 1
    periods = agreement_periods(arm, sd)
    agree = compare(log, Y, sd, periods)
    e0 = arm.energy(sd.a0, sd.v0)
    e_end = arm.energy(Y[-1, :arm.d], Y[-1, arm.d:])
    mf, ms = statistics.median(t_flex), statistics.median(t_scipy)
    cf, cs = statistics.median(c_flex), statistics.median(c_scipy)
    result = {
        "scenario": str(path),
        "name": sd.name,
        "modes": sd.arm.modes,
        "duration_s": sd.duration,
        "rtol": sd.rtol,
        "atol": sd.atol,
        "max_step_s": sd.dt,
        "repeat": repeat,
        "flexarm_s": mf,
        "scipy_s": ms,
        "speedup": ms / mf,
        "flexarm_cpu_s": cf,
        "scipy_cpu_s": cs,
        "speedup_cpu": cs / cf,
        "flexarm_real_time_factor": sd.duration / mf,
        "flexarm_real_time_factor_cpu": sd.duration / cf,
        "flexarm_steps": stats["steps"],
        "flexarm_rhs_evals": stats["rhs_evals"],
        "scipy_rhs_evals": int(nfev),
        "scipy_model_build_s": build_s,
        "scipy_energy_rel_drift": abs(e_end - e0) / abs(e0) if e0 else float("nan"),
        "model_check": model_check,
        "agreement_periods": periods,
        "agreement": agree,
        "agree": all(g["ok"] for g in agree.values()),
        "samples": int(len(log["t"])),
        "all_flexarm_s": t_flex,
        "all_scipy_s": t_scipy,
        "all_flexarm_cpu_s": c_flex,
        "all_scipy_cpu_s": c_scipy,
    }
    if not quiet:
        print_result(result)
    return result


def print_result(r: dict) -> None:
    print(f"== {r['name']} ({r['scenario']}): {r['modes']} modes, {r['duration_s']} s, "
          f"rtol {r['rtol']:g}, atol {r['atol']:g}, max step {r['max_step_s']:g} s")
    mc = r["model_check"]
    print(f"  models: omega rel diff {mc['omega_rel']:.1e}, M(a0) {mc['mass_matrix_rel']:.1e}, "
          f"K {mc['stiffness_rel']:.1e}")
    print(f"  flexarm  median wall {r['flexarm_s'] * 1e3:10.2f} ms, CPU {r['flexarm_cpu_s'] * 1e3:10.2f} ms"
          f"  ({r['flexarm_steps']} steps, {r['flexarm_rhs_evals']} RHS; "
          f"{r['flexarm_real_time_factor_cpu']:.0f}x real time by CPU time)")
    print(f"  scipy    median wall {r['scipy_s'] * 1e3:10.2f} ms, CPU {r['scipy_cpu_s'] * 1e3:10.2f} ms"
          f"  ({r['scipy_rhs_evals']} RHS; energy drift {r['scipy_energy_rel_drift']:.1e})")
    print(f"  ratio: flexarm is {r['speedup_cpu']:.0f}x faster than SciPy by CPU time, "
          f"{r['speedup']:.0f}x by wall time (medians of {r['repeat']})")
    print(f"  agreement at {r['samples']} samples (bound {AGREE_FACTOR:g} (rtol peak + atol) N, "
          f"N = {r['agreement_periods']:.0f} periods of the fastest mode):")
    for name, g in r["agreement"].items():
        print(f"    {name:9s} max diff {g['max_diff']:.2e} {g['unit']:5s} (peak {g['peak']:.2e}, "
              f"bound {g['tol']:.1e}) {'ok' if g['ok'] else 'DISAGREE'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", type=Path, default=[DEFAULT_SCENARIO],
                    help="scenario files (free motion); default examples/free-vibration.toml")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each (median); default 3")
    ap.add_argument("--duration", type=float, default=None,
                    help="override sim.duration, s (both codes)")
    ap.add_argument("--json", action="store_true", help="print one JSON object per scenario")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    ok = True
    for path in args.scenarios:
        if not path.is_file():
            ap.error(f"{path}: no such file")
        r = bench_scenario(path, args.repeat, args.duration, quiet=args.json)
        if args.json:
            print(json.dumps(r))
        ok &= r["agree"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
