#!/usr/bin/env python3
"""SciPy baseline of the flexarm plant: the same arm, written the way a researcher
would first write it (NumPy equations of motion, scipy.integrate.solve_ivp), run
side by side with the flexarm Python module on the same scenario.

    python benches/scipy_baseline.py [SCENARIO.toml ...] [--repeat N] [--duration T]
                                     [--variant first|careful|tuned]

The right-hand side comes in three writes of the same equations (`VARIANTS`,
--variant), each checked against the first by tests/python/test_scipy_baseline.py:
- "first" (`Arm`, the default): dM/da as a (d, d, d) array contracted with
  `np.einsum`, M(a) assembled and `np.linalg.solve`d: a fair first write;
- "careful" (`CarefulArm`): the velocity terms Mdot a_dot and
  1/2 a_dot^T dM/da a_dot in closed form, one `np.linalg.solve`;
- "tuned" (`TunedArm`): the constant modal block of M eliminated with C^-1 and its
  products precomputed, a closed-form 2 x 2 Schur complement, one matrix product
  for every constant-matrix-times-state term, scalars in Python floats.
benches/equal_accuracy.py compares all three with flexarm at equal tip error.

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

With a surface (rigid circle) and the paper's controller (controller.kind =
"hamiltonian", the realisable law of docs/controller.md section 3) the baseline
runs the closed loop too (`make_controller`, `make_contact`): one solve_ivp call per
control period with the torque held, a terminal event for the touch (gap) and the
release (mu < 0), plastic impact, the multiplier from the acceleration-level
constraint with Baumgarte stabilisation, projection onto g = g_dot = 0 at every
period in contact. It then also checks the first touch time, the number of contact
events, the final normal force and tip deflection (`compare_contact`). The paper
case, examples/choi1998.toml, takes about 22 s of CPU time in SciPy for its 15 s.

Exit status 0 when every scenario agrees; 1 when one disagrees or cannot be run
(a compliant surface, the literal controller, a continuous controller: not in the
baseline); 2 for bad usage.
"""

from __future__ import annotations

import argparse
import json
import math
import operator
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
    dt: float  # the largest step (flexarm's Scenario::max_step)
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
    # The baseline writes the paper's model only: refuse the terms it leaves out.
    for table, key in (("link2", "tip_inertia"), ("arm", "joint_damping")):
        value = (l2 if table == "link2" else raw["arm"]).get(key, 0.0)
        if np.any(np.asarray(value) != 0.0):
            raise ValueError(f"{path}: the SciPy baseline does not model {key} (arm{'.link2' if table == 'link2' else ''}.{key})")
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
    kind = ctrl.get("kind", "none")
    rate = ctrl.get("rate_hz", 1000.0)
    # flexarm's largest adaptive step (Scenario::max_step): sim.max_step, else an
    # explicit sim.dt (old files), else the control period of a sampled law, else
    # unbounded.
    if "max_step" in sim:
        max_step = sim["max_step"]
    elif "dt" in sim:
        max_step = sim["dt"]
    elif kind != "none" and rate > 0:
        max_step = 1.0 / rate
    else:
        max_step = np.inf
    return SimData(
        name=raw.get("name", path.stem), arm=arm, a0=a0, v0=v0,
        duration=duration if duration is not None else sim.get("duration", 15.0),
        integrator=sim.get("integrator", "rk45"), rtol=sim.get("rtol", 1e-8),
        atol=sim.get("atol", 1e-10), dt=max_step,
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
    """A sampled controller (zero-order hold at `rate_hz`, > 0).

    `__call__(t, a, a_dot, normal_force, in_contact) -> tau` is the sample at time t:
    the sensors are the state and the contact force measured there with the torque
    of the period that ends (0 and False off the surface); it returns the joint
    torques [tau1, tau2] (N m) held over the next period. Called once per control
    period, in time order (the state lives on the object).
    """

    rate_hz: float

    def __call__(self, t: float, a: np.ndarray, a_dot: np.ndarray,
                 normal_force: float = 0.0, in_contact: bool = False) -> np.ndarray: ...


class ContactModel(Protocol):
    """A rigid one-sided surface: a constraint g(a) >= 0 with a multiplier, switched
    on and off by events (free <-> contact), with an impact at the touch and a
    projection back onto g = g_dot = 0 at every control period in contact.
    `active`: in contact; `acceleration(a, v, M, acc_free)` the constrained
    accelerations and mu; `touch_event`/`release_event` terminal solve_ivp events."""

    active: bool

    def acceleration(self, a: np.ndarray, v: np.ndarray, M: np.ndarray,
                     f: np.ndarray) -> tuple[np.ndarray, float]: ...


# Rigid contact (docs/controller.md section 1): Baumgarte rate of the
# acceleration-level constraint, penetration that counts as a touch, and the drift a
# projection may leave before the run is declared diverged (flexarm's constants).
BAUMGARTE = 100.0
TOUCH_PENETRATION = 1e-10
DRIFT_LIMIT = 1e-6


class RigidCircle:
    """Circle of radius R about joint 1, free side s = +1 (outside) or -1 (inside).
    Gap g = s (|tip|^2 - R^2) >= 0, G = dg/da = 2 s tip^T J. In contact the arm obeys
    M a_ddot = f + G^T mu with mu from G a_ddot + Gdot a_dot = -2 alpha g_dot - alpha^2 g."""

    def __init__(self, sd: SimData, arm: "Arm"):
        surf, ct = sd.raw["surface"], sd.raw.get("contact", {})
        if surf.get("shape") != "circle":
            raise NotImplementedError(f"surface.shape = {surf.get('shape')!r} in the baseline")
        if ct.get("model", "rigid") != "rigid":
            raise NotImplementedError(f"contact.model = {ct.get('model')!r} in the baseline")
        self.arm = arm
        self.R = float(surf["radius"])
        self.s = -1.0 if surf.get("side", "outside") == "inside" else 1.0
        self.e = float(ct.get("restitution", 0.0))
        self.active = False
        self.events = 0
        self.first_touch: float | None = None
        self.touch_speed = 0.0  # |radial tip speed| just before the first touch, m/s
        self.max_radius_error = 0.0
        l1 = arm.p.l1
        self.l1, self.l2, self.phi_l = l1, arm.p.l2, arm.beam.tip
        # solve_ivp events: y -> scaled gap + touch threshold (touch when it falls
        # below 0, i.e. 1e-10 m inside), and y -> mu (release when it turns negative).
        self.touch_event = lambda t, y, *args: self.gap(y[:arm.d]) / self.R**2 + 2 * TOUCH_PENETRATION / self.R
        self.touch_event.terminal, self.touch_event.direction = True, -1
        self.release_event = lambda t, y, tau, *args: self.multiplier(y, tau)
        self.release_event.terminal, self.release_event.direction = True, -1

    # Kinematics of the tip (eq. 12), deflection included.
    def tip(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip [X, Y] and its Jacobian J (2, d)."""
        l1, l2 = self.l1, self.l2
        de = self.phi_l @ a[2:]
        c1, s1 = np.cos(a[0]), np.sin(a[0])
        c12, s12 = np.cos(a[0] + a[1]), np.sin(a[0] + a[1])
        x = np.array([l1 * c1 + l2 * c12 - de * s12, l1 * s1 + l2 * s12 + de * c12])
        J = np.empty((2, self.arm.d))
        J[:, 0] = -x[1], x[0]
        J[:, 1] = -l2 * s12 - de * c12, l2 * c12 - de * s12
        J[0, 2:] = -s12 * self.phi_l
        J[1, 2:] = c12 * self.phi_l
        return x, J

    def tip_bias(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Jdot a_dot: the tip acceleration at zero a_ddot."""
        l1, l2 = self.l1, self.l2
        de, de_dot = self.phi_l @ a[2:], self.phi_l @ v[2:]
        c1, s1 = np.cos(a[0]), np.sin(a[0])
        c12, s12 = np.cos(a[0] + a[1]), np.sin(a[0] + a[1])
        w1, w12 = v[0], v[0] + v[1]
        return np.array([
            -l1 * c1 * w1**2 - (l2 * c12 - de * s12) * w12**2 - 2 * de_dot * c12 * w12,
            -l1 * s1 * w1**2 - (l2 * s12 + de * c12) * w12**2 - 2 * de_dot * s12 * w12,
        ])

    def gap(self, a: np.ndarray) -> float:
        x, _ = self.tip(a)
        return self.s * (x @ x - self.R**2)

    def radius_error(self, a: np.ndarray) -> float:
        x, _ = self.tip(a)
        return float(np.hypot(*x) - self.R)

    def gradient(self, a: np.ndarray) -> np.ndarray:
        x, J = self.tip(a)
        return 2 * self.s * (x @ J)

    def acceleration(self, a, v, M, f):
        """(a_ddot, mu) of the constrained arm, M a_ddot = f + G^T mu."""
        x, J = self.tip(a)
        G = 2 * self.s * (x @ J)
        sol = np.linalg.solve(M, np.column_stack([f, G]))
        acc_free, w = sol[:, 0], sol[:, 1]
        x_dot = J @ v
        kappa = 2 * self.s * (x_dot @ x_dot + x @ self.tip_bias(a, v))
        g = self.s * (x @ x - self.R**2)
        g_dot = G @ v
        mu = -(G @ acc_free + kappa + 2 * BAUMGARTE * g_dot + BAUMGARTE**2 * g) / (G @ w)
        return acc_free + mu * w, float(mu)

    def multiplier(self, y: np.ndarray, tau: np.ndarray) -> float:
        d = self.arm.d
        a, v = y[:d], y[d:]
        return self.acceleration(a, v, self.arm.mass_matrix(a), self.arm.free_force(a, v, tau))[1]

    def normal_force(self, y: np.ndarray, tau: np.ndarray) -> float:
        """2 R mu in contact (N, >= 0 pushes the tip out), 0 off the surface."""
        return 2 * self.R * self.multiplier(y, tau) if self.active else 0.0

    def impulse(self, a: np.ndarray, v: np.ndarray, e: float) -> np.ndarray:
        """v+ = v- + M^-1 G^T P with g_dot+ = -e g_dot- (least kinetic energy change)."""
        G = self.gradient(a)
        w = np.linalg.solve(self.arm.mass_matrix(a), G)
        return v - (1 + e) * (G @ v) / (G @ w) * w

    def project(self, y: np.ndarray, t: float) -> np.ndarray:
        """Onto g = 0 (Newton along M^-1 G^T at fixed a_dot), then g_dot = 0."""
        d = self.arm.d
        a, v = y[:d].copy(), y[d:]
        tol = 1e-14 * self.R**2
        g = self.gap(a)
        for _ in range(8):
            if abs(g) <= tol:
                break
            G = self.gradient(a)
            w = np.linalg.solve(self.arm.mass_matrix(a), G)
            a += -g / (G @ w) * w
            g = self.gap(a)
        if abs(g) / (2 * self.R) > DRIFT_LIMIT:
            raise RuntimeError(f"t = {t}: constraint drift {abs(g) / (2 * self.R):.3e} m after projection")
        return np.concatenate([a, self.impulse(a, v, 0.0)])

    def transition(self, t: float, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """At an event: touch (impact, then contact unless mu < 0) or release."""
        self.events += 1
        if self.active:
            self.active = False
            return y
        if self.first_touch is None:
            self.first_touch = t
            x, J = self.tip(y[:self.arm.d])
            self.touch_speed = abs(x @ J @ y[self.arm.d:]) / np.hypot(*x)
        d = self.arm.d
        y = np.concatenate([y[:d], self.impulse(y[:d], y[d:], self.e)])
        if self.e == 0.0:
            self.active = True
            y = self.project(y, t)
            if self.multiplier(y, tau) < 0:
                self.active = False
        return y


class HamiltonianController:
    """The realisable Hamiltonian controller (docs/controller.md section 3):
    computed torque on the joint block in approach, aiming the elbow at the circle
    `approach_margin` past the surface; latched at the first sample in contact to
    tau1 = M11 u1 + n1, tau2 = n2 + press(lambda1*) + kf z - d2 w2, with z the
    integral of the pressing-torque error; w the joint rates through a first-order
    low-pass filter (exact discretisation)."""

    def __init__(self, sd: SimData, arm: "Arm"):
        c = sd.raw.get("controller", {})
        if sd.rate_hz <= 0:
            raise NotImplementedError("controller.rate_hz = 0 (continuous) in the baseline")
        surf = sd.raw["surface"]
        self.arm, self.rate_hz, self.T = arm, sd.rate_hz, 1.0 / sd.rate_hz
        self.ki = np.asarray(c.get("ki", [5.0] * 4), dtype=float)
        self.kp = np.asarray(c.get("kp", [5.0] * 4), dtype=float)
        self.lambda1 = float(c.get("lambda_desired", [1.0, 0.0])[0])
        self.cartesian = c.get("lambda_form", "joint") == "cartesian"
        th1 = c.get("theta1_desired", {})
        self.th1_offset, self.th1_rate = float(th1.get("offset", 0.0)), float(th1.get("rate", 0.0))
        self.margin = float(c.get("approach_margin", 0.01))
        self.kf = float(c.get("force_integral_gain", 1.0))
        self.d2 = float(c.get("joint2_damping", 0.1))
        fc = float(c.get("velocity_filter_hz", 50.0))
        self.alpha = 1.0 - np.exp(-2 * np.pi * fc * self.T) if fc > 0 else 1.0
        self.R = float(surf["radius"])
        self.s = -1.0 if surf.get("side", "outside") == "inside" else 1.0
        elbow = c.get("elbow", "auto")
        self.branch = {"negative": -1.0, "positive": 1.0}.get(elbow, -1.0 if sd.a0[1] < 0 else 1.0)
        self.contact = False
        self.z = 0.0
        self.w: np.ndarray | None = None

    def elbow(self, a: np.ndarray, radius: float) -> float:
        """theta2 that puts the tip at `radius` for the deflection dE (constraint.rs)."""
        l1, l2 = self.arm.p.l1, self.arm.p.l2
        de = self.arm.beam.tip @ a[2:]
        rho2 = l2 * l2 + de * de
        z = (radius * radius - l1 * l1 - rho2) / (2 * l1 * np.sqrt(rho2))
        return self.branch * np.arccos(np.clip(z, -1.0, 1.0)) - np.arctan2(de, l2)

    def gap_elbow_derivative(self, a: np.ndarray) -> float:
        l1, l2 = self.arm.p.l1, self.arm.p.l2
        de = self.arm.beam.tip @ a[2:]
        return -2 * self.s * l1 * (l2 * np.sin(a[1]) + de * np.cos(a[1]))

    def mu_desired(self, a: np.ndarray) -> float:
        if self.cartesian:
            return self.lambda1
        k = abs(self.gap_elbow_derivative(a))
        return self.lambda1 / k if k > 0 else 0.0

    def __call__(self, t, a, v, normal_force=0.0, in_contact=False):
        if self.w is None:
            self.w = v[:2].copy()
        else:
            self.w = self.w + self.alpha * (v[:2] - self.w)
        self.contact |= in_contact
        if self.contact:
            err = self.mu_desired(a) - normal_force / (2 * self.R)
            self.z += self.T * (-self.gap_elbow_derivative(a) * err)
        return self.torque(t, a, v)

    def torque(self, t, a, v):
        arm, w = self.arm, self.w
        M = arm.mass_matrix(a)
        dM = arm.mass_matrix_partials(a)
        # n = Mdot a_dot + dH/da, dH/da_k = -1/2 a_dot^T dM/da_k a_dot + dV/da_k.
        n = (np.einsum("ijk,k,j->i", dM[:2], v, v) - 0.5 * np.einsum("ijk,i,j->k", dM, v, v)[:2]
             + arm.potential_gradient(a)[:2])
        u1 = -self.kp[0] * (w[0] - self.th1_rate) - self.ki[0] * (a[0] - self.th1_offset - self.th1_rate * t)
        if not self.contact:
            th2 = self.elbow(a, self.R - self.s * self.margin)
            u2 = -self.kp[1] * w[1] - self.ki[1] * (a[1] - th2)
            return M[:2, :2] @ np.array([u1, u2]) + n
        press = -self.gap_elbow_derivative(a) * self.mu_desired(a)
        return np.array([M[0, 0] * u1 + n[0], n[1] + press + self.kf * self.z - self.d2 * w[1]])


def make_controller(sd: SimData, arm: "Arm") -> Controller | None:
    """The controller of the scenario's [controller] table: None for "none" (zero
    torque), HamiltonianController for "hamiltonian" (flexarm's default kind)."""
    if sd.controller_kind == "none":
        return None
    if sd.controller_kind == "hamiltonian":
        if sd.surface_shape == "none":
            raise NotImplementedError("controller.kind = \"hamiltonian\" needs a surface")
        return HamiltonianController(sd, arm)
    raise NotImplementedError(f"controller.kind = {sd.controller_kind!r} in the baseline")


def make_contact(sd: SimData, arm: "Arm") -> ContactModel | None:
    """The contact model of the scenario's [surface] and [contact] tables: None for
    no surface, RigidCircle for a rigid circle."""
    if sd.surface_shape == "none":
        return None
    return RigidCircle(sd, arm)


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

    def tip_position(self, a: np.ndarray) -> np.ndarray:
        """Tip [X, Y] in the base frame, m, deflection included (paper eq. 12)."""
        l1, l2 = self.p.l1, self.p.l2
        de = self.beam.tip @ a[2:]
        t12 = a[0] + a[1]
        c12, s12 = np.cos(t12), np.sin(t12)
        return np.array([l1 * np.cos(a[0]) + l2 * c12 - de * s12,
                         l1 * np.sin(a[0]) + l2 * s12 + de * c12])

    def free_force(self, a: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """f = tau - Mdot a_dot + 1/2 [a_dot^T dM/da_k a_dot]_k - dV/da - D q_dot:
        M a_ddot = f off the surface."""
        dM = self.mass_matrix_partials(a)
        Mdot_v = np.einsum("ijk,k,j->i", dM, v, v)
        quad = np.einsum("ijk,i,j->k", dM, v, v)
        f = 0.5 * quad - Mdot_v - self.potential_gradient(a)
        f[:2] += tau
        f[2:] -= self.D @ v[2:]
        return f

    def rhs(self, t: float, y: np.ndarray, tau: np.ndarray,
            controller: Controller | None = None, contact: ContactModel | None = None) -> np.ndarray:
        d = self.d
        a, v = y[:d], y[d:]
        M = self.mass_matrix(a)
        if controller is not None and controller.rate_hz == 0:
            tau = controller(t, a, v)  # continuous controller
        f = self.free_force(a, v, tau)
        if contact is not None and contact.active:
            acc, _ = contact.acceleration(a, v, M, f)
        else:
            acc = np.linalg.solve(M, f)
        return np.concatenate([v, acc])


class CarefulArm(Arm):
    """The careful write: the same equations, with the velocity terms in closed form
    instead of the (d, d, d) tensor dM/da contracted by `einsum`, and one
    `np.linalg.solve` per RHS.

    With v = [w1, w2, u] (u = q_dot), w12 = w1 + w2, Jq = J2 + J_h + q^T C q and
    h = l1 (sx cos theta2 - (A.q) sin theta2) (docs/model.md):
        Jq_dot = 2 q^T C u,  h_dot = dh2 w2 - l1 sin theta2 (A.u),
        dh2 = dh/dtheta2 = -l1 (sx sin theta2 + (A.q) cos theta2),
        Mdot v = [(Jq_dot + 2 h_dot) w1 + (Jq_dot + h_dot) w2 - l1 sin theta2 w2 (A.u),
                  (Jq_dot + h_dot) w1 + Jq_dot w2,
                  -l1 sin theta2 w1 w2 A],
        1/2 [v^T dM/da_k v]_k = [0, dh2 w1 w12 - l1 sin theta2 w1 (A.u),
                                 C q w12^2 - l1 sin theta2 w1 w12 A]
    (M does not depend on theta1). Scalars are Python floats (`math`), NumPy only
    for the length-n vectors."""

    def __init__(self, arm: ArmData):
        super().__init__(arm)
        # The entries of M that do not depend on a (M_2q = B, M_qq = C).
        self.M_const = np.zeros((self.d, self.d))
        self.M_const[1, 2:] = self.M_const[2:, 1] = self.beam.B
        self.M_const[2:, 2:] = self.beam.C

    def mass_matrix(self, a: np.ndarray) -> np.ndarray:
        b, l1 = self.beam, self.p.l1
        q = a[2:]
        th2 = float(a[1])
        c2, s2 = math.cos(th2), math.sin(th2)
        jq = b.J2 + self.p.hub_inertia + float(q @ b.C @ q)
        h = l1 * (b.sx * c2 - float(b.A @ q) * s2)
        M = self.M_const.copy()
        M[0, 0] = self.J1 + jq + 2 * h
        M[0, 1] = M[1, 0] = jq + h
        M[1, 1] = jq
        M[0, 2:] = M[2:, 0] = b.B + (l1 * c2) * b.A
        return M

    def free_force(self, a: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        b, l1, g = self.beam, self.p.l1, self.p.gravity
        q, u = a[2:], v[2:]
        th1, th2, w1, w2 = float(a[0]), float(a[1]), float(v[0]), float(v[1])
        w12 = w1 + w2
        c2, s2 = math.cos(th2), math.sin(th2)
        cq = b.C @ q
        aq, au, qcu = float(b.A @ q), float(b.A @ u), float(cq @ u)
        jq_dot = 2.0 * qcu
        dh2 = -l1 * (b.sx * s2 + aq * c2)
        h_dot = dh2 * w2 - l1 * s2 * au
        f0 = float(tau[0]) - ((jq_dot + 2.0 * h_dot) * w1 + (jq_dot + h_dot) * w2 - l1 * s2 * w2 * au)
        f1 = float(tau[1]) - ((jq_dot + h_dot) * w1 + jq_dot * w2) + dh2 * w1 * w12 - l1 * s2 * w1 * au
        # -Mdot_q v + 1/2 v^T dM/dq v - dV/dq = C q w12^2 - l1 sin theta2 w1^2 A - K q.
        ga = l1 * s2 * w1 * w1
        if g != 0.0:  # dV/da of gravity (Arm.potential_gradient)
            c12, s12 = math.cos(th1 + th2), math.sin(th1 + th2)
            d12 = g * (b.sx * c12 - aq * s12)
            f0 -= g * self.g1 * math.cos(th1) + d12
            f1 -= d12
            ga += g * c12
        f = np.empty(self.d)
        f[0], f[1] = f0, f1
        f[2:] = cq * (w12 * w12) - ga * b.A - b.K @ q - self.D @ u
        return f

    def rhs(self, t: float, y: np.ndarray, tau: np.ndarray,
            controller: Controller | None = None, contact: ContactModel | None = None) -> np.ndarray:
        d = self.d
        a, v = y[:d], y[d:]
        if controller is not None and controller.rate_hz == 0:
            tau = controller(t, a, v)
        M = self.mass_matrix(a)
        f = self.free_force(a, v, tau)
        out = np.empty(2 * d)
        out[:d] = v
        if contact is not None and contact.active:
            out[d:], _ = contact.acceleration(a, v, M, f)
        else:
            out[d:] = np.linalg.solve(M, f)
        return out


class TunedArm(CarefulArm):
    """The tuned write: the modal block of M is C, constant, so M a_ddot = f is solved
    by block elimination with C^-1 and its products precomputed, leaving a 2 x 2
    Schur complement S = M_jj - M_jq C^-1 M_qj solved in closed form:
        x_j = S^-1 (f_j - M_jq C^-1 f_q),   x_q = C^-1 (f_q - M_qj x_j),
    M_jq = [B + l1 cos theta2 A; B]. Every product of a constant matrix with the
    state is one matrix product P @ y (A.q, A.u, B.q, C q, C^-1 (K q + D u) and its
    A, B projections); scalars in Python floats (math), arrays only where the
    length is n. Same equations as Arm and CarefulArm, still
    NumPy and plain Python. In rigid contact it falls back to CarefulArm.rhs."""

    def __init__(self, arm: ArmData):
        super().__init__(arm)
        b, n, d = self.beam, self.n, self.d
        Ci = np.linalg.inv(b.C)
        Ci = 0.5 * (Ci + Ci.T)
        self.CiA, self.CiB = Ci @ b.A, Ci @ b.B
        self.aca = float(b.A @ self.CiA)
        self.acb = float(b.A @ self.CiB)
        self.bcb = float(b.B @ self.CiB)
        # Rows of P (acting on y = [a; v]): A.q, A.u, B.q, CiA.(Kq + Du),
        # CiB.(Kq + Du), then C q (n) and C^-1 (K q + D u) (n).
        P = np.zeros((5 + 2 * n, 2 * d))
        qs, us = slice(2, d), slice(d + 2, 2 * d)
        P[0, qs], P[1, us], P[2, qs] = b.A, b.A, b.B
        P[3, qs], P[3, us] = self.CiA @ b.K, self.CiA @ self.D
        P[4, qs], P[4, us] = self.CiB @ b.K, self.CiB @ self.D
        P[5:5 + n, qs] = b.C
        P[5 + n:, qs], P[5 + n:, us] = Ci @ b.K, Ci @ self.D
        self.P = P
        # The (3, n) stack [q; CiA; CiB] whose first row each call overwrites, and
        # its coefficients (a workspace: one rhs call at a time).
        self._stack = np.vstack([np.zeros(n), self.CiA, self.CiB])
        self._coef = np.zeros(3)
        self.l1 = float(self.p.l1)
        self.sx = float(b.sx)
        self.j2h = float(b.J2 + self.p.hub_inertia)
        self.J1f = float(self.J1)
        self.gravity = float(self.p.gravity)
        self.g1f = float(self.g1)

    def rhs(self, t: float, y: np.ndarray, tau: np.ndarray,
            controller: Controller | None = None, contact: ContactModel | None = None) -> np.ndarray:
        if (contact is not None and contact.active) or (controller is not None and controller.rate_hz == 0):
            return super().rhs(t, y, tau, controller, contact)
        d, n = self.d, self.n
        l1, sx = self.l1, self.sx
        r = self.P @ y
        rl = r.tolist()
        yl = y.tolist()
        aq, au, bq, ka, kb = rl[:5]
        cq = rl[5:5 + n]
        qcq = sum(map(operator.mul, cq, yl[2:d]))
        qcu = sum(map(operator.mul, cq, yl[d + 2:]))
        th1, th2, w1, w2 = yl[0], yl[1], yl[d], yl[d + 1]
        c2, s2 = math.cos(th2), math.sin(th2)
        w12 = w1 + w2
        w12sq = w12 * w12
        ls2 = l1 * s2
        lc2 = l1 * c2
        # Joint rows of f = tau - Mdot v + 1/2 [v^T dM/da_k v]_k - dV/da (CarefulArm).
        jq_dot = 2.0 * qcu
        dh2 = -l1 * (sx * s2 + aq * c2)
        h_dot = dh2 * w2 - ls2 * au
        f0 = float(tau[0]) - ((jq_dot + 2.0 * h_dot) * w1 + (jq_dot + h_dot) * w2 - ls2 * w2 * au)
        f1 = float(tau[1]) - ((jq_dot + h_dot) * w1 + jq_dot * w2) + dh2 * w1 * w12 - ls2 * w1 * au
        # Modal rows f_q = C q w12^2 - ga A - (K q + D u), ga = l1 sin theta2 w1^2
        # (+ g cos theta12 with gravity).
        ga = ls2 * w1 * w1
        if self.gravity != 0.0:
            c12, s12 = math.cos(th1 + th2), math.sin(th1 + th2)
            d12 = self.gravity * (sx * c12 - aq * s12)
            f0 -= self.gravity * self.g1f * math.cos(th1) + d12
            f1 -= d12
            ga += self.gravity * c12
        # CiA.f_q and CiB.f_q (CiA.C q = A.q since C is symmetric).
        af = w12sq * aq - ga * self.aca - ka
        bf = w12sq * bq - ga * self.acb - kb
        # Schur complement of C in M, closed-form 2 x 2 solve.
        jq = self.j2h + qcq
        h = l1 * (sx * c2 - aq * s2)
        s11 = jq - self.bcb
        s01 = jq + h - self.bcb - lc2 * self.acb
        s00 = self.J1f + jq + 2.0 * h - self.bcb - 2.0 * lc2 * self.acb - lc2 * lc2 * self.aca
        b0 = f0 - bf - lc2 * af
        b1 = f1 - bf
        det = s00 * s11 - s01 * s01
        x0 = (s11 * b0 - s01 * b1) / det
        x1 = (s00 * b1 - s01 * b0) / det
        # x_q = C^-1 f_q - C^-1 M_qj x_j = [w12^2, -(ga + lc2 x0), -(x0 + x1)] @
        # [q; CiA; CiB] - C^-1 (K q + D u), one product on a kept (3, n) stack.
        stack, coef = self._stack, self._coef
        stack[0] = y[2:d]
        coef[0], coef[1], coef[2] = w12sq, -(ga + lc2 * x0), -(x0 + x1)
        out = np.empty(2 * d)
        out[:d] = y[d:]
        out[d] = x0
        out[d + 1] = x1
        out[d + 2:] = coef @ stack - r[5 + n:]
        return out


# The three writes of the baseline, slowest first (--variant).
VARIANTS: dict[str, type[Arm]] = {"first": Arm, "careful": CarefulArm, "tuned": TunedArm}


@dataclass
class ScipyRun:
    """What simulate_scipy returns: Y (len(t_eval), 2d) = [a, a_dot] at t_eval, the
    RHS evaluations, and with a surface the normal force at t_eval (N, with the
    torque held over each sample's period), the first touch (s) and the events."""
    Y: np.ndarray
    nfev: int
    normal_force: np.ndarray | None = None
    first_touch: float | None = None
    touch_speed: float = 0.0
    events: int = 0
    max_radius_error: float = 0.0


def simulate_scipy(arm: Arm, sd: SimData, t_eval: np.ndarray,
                   controller: Controller | None = None,
                   contact: ContactModel | None = None, carry_step: bool = False) -> ScipyRun:
    """Integrates from the scenario's initial state to sd.duration with
    solve_ivp(RK45).

    Without a controller or a surface one solve_ivp call covers the run. A sampled
    controller is integrated period by period with its torque held, one solve_ivp
    call per period (the torque jumps between periods, so the integrator must
    restart there, as flexarm's does). With a rigid surface every solve_ivp call
    carries the terminal event of its mode (touch in free motion, mu < 0 in
    contact); at an event the call stops, the transition is made (impact, release)
    and a new call goes on to the end of the period. Each period, in contact, starts
    with the projection onto g = g_dot = 0 and a release check with the new torque.
    The controller samples at the period's end: state, and the normal force there
    with the torque of the period that ends.

    Every solve_ivp call picks its first step afresh (`select_initial_step`, two
    RHS evaluations and a cautious step), so SciPy takes 2.4 to 2.9 steps per 1 ms
    period in the paper case where flexarm, which keeps its step size across the
    torque change, takes 1.1 to 1.3. `carry_step=True` (--carry-step) passes the previous call's largest
    step as `first_step`: what a researcher tuning the script might do next."""
    d = arm.d
    y0 = np.concatenate([sd.a0, sd.v0])
    opts = dict(method="RK45", rtol=sd.rtol, atol=sd.atol, max_step=sd.dt)
    if contact is None and (controller is None or controller.rate_hz == 0):
        sol = solve_ivp(arm.rhs, (0.0, sd.duration), y0, t_eval=t_eval,
                        args=(np.zeros(2), controller, contact), **opts)
        if not sol.success:
            raise RuntimeError(sol.message)
        return ScipyRun(sol.y.T, sol.nfev)
    if controller is not None and controller.rate_hz == 0:
        raise NotImplementedError("a continuous controller with a surface in the baseline")
    period = 1.0 / controller.rate_hz if controller is not None else sd.dt
    nt = len(t_eval)
    Y = np.empty((nt, 2 * d))
    nf = np.zeros(nt)
    i = 0  # next log sample

    def record(t_hi: float, dense, y_end: np.ndarray, t_end: float, tau: np.ndarray) -> None:
        nonlocal i
        j = i
        while j < nt and t_eval[j] <= t_hi:
            j += 1
        if j == i:
            return
        ts = t_eval[i:j]
        Ys = dense(ts).T if dense is not None else np.tile(y_end, (j - i, 1))
        if dense is not None:
            at_end = ts >= t_end  # the step's own end state, as flexarm logs it
            Ys[at_end] = y_end
        Y[i:j] = Ys
        if contact is not None and contact.active:
            nf[i:j] = [contact.normal_force(yk, tau) for yk in Ys]
        i = j

    def sample(t: float, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if controller is None:
            return np.zeros(2)
        nfc = contact.normal_force(y, tau) if contact is not None else 0.0
        in_contact = contact is not None and contact.active
        return np.asarray(controller(t, y[:d], y[d:], nfc, in_contact), dtype=float)

    y, t0, k, nfev, h = y0, 0.0, 0, 0, 0.0
    tau = sample(0.0, y, np.zeros(2))
    record(0.0, None, y, 0.0, tau)
    while t0 < sd.duration:
        k += 1
        t1 = min(k * period, sd.duration)
        last = t1 >= sd.duration
        if contact is not None and contact.active:
            y = contact.project(y, t0)
            if contact.multiplier(y, tau) < 0:
                y = contact.transition(t0, y, tau)
        t = t0
        while t < t1:
            events = None
            if contact is not None:
                events = contact.release_event if contact.active else contact.touch_event
            first = dict(first_step=min(h, t1 - t)) if carry_step and h > 0 else {}
            sol = solve_ivp(arm.rhs, (t, t1), y, dense_output=True, events=events,
                            args=(tau, None, contact), **opts, **first)
            if not sol.success:
                raise RuntimeError(sol.message)
            nfev += sol.nfev
            if carry_step and sol.t.size > 1 and sol.status == 0:
                h = float(np.max(np.diff(sol.t)))
            t, y = float(sol.t[-1]), sol.y[:, -1]
            if sol.status == 1:  # a terminal event: stopped at it
                record(t, sol.sol, y, np.inf, tau)
                y = contact.transition(t, y, tau)
                if t1 - t <= 1e-13 * max(1.0, t1):
                    t = t1
            else:
                record(np.inf if last else t1, sol.sol, y, t, tau)
            if contact is not None and contact.active:
                contact.max_radius_error = max(contact.max_radius_error, abs(contact.radius_error(y[:d])))
        de = arm.beam.tip @ y[2:d]
        if not abs(de) <= sd.arm.l2:
            raise RuntimeError(f"t = {t1}: the tip deflection {de:.3e} m exceeds the link length")
        t0 = t1
        if not last:
            tau = sample(t0, y, tau)
    if i != nt:
        raise RuntimeError(f"{nt - i} log samples not reached")
    if contact is None:
        return ScipyRun(Y, nfev)
    return ScipyRun(Y, nfev, nf, contact.first_touch, contact.touch_speed, contact.events,
                    contact.max_radius_error)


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


def compare_contact(log: dict, stats: dict, run: ScipyRun, arm: Arm, sd: SimData,
                    periods: float) -> dict:
    """The contact quantities, same rule and format as compare():
    - first touch time: a position difference e (m) at the touch moves it by
      e / |r_dot|; bound (l1 + l2) theta_tol / |r_dot|, theta_tol the theta bound
      of the run up to the touch (peak and N counted to the touch) and r_dot SciPy's
      radial tip speed just before it (0.0136 m/s in the paper case: the approach
      aims 1 cm past the surface, overdamped, so the tip arrives slowly);
    - the number of touches and releases: equal;
    - final normal force and final tip deflection: AGREE_FACTOR (rtol peak + atol) N
      with peak the largest |value| logged (the normal force depends on the state
      only through the smooth constrained dynamics once both runs are on the surface,
      so it inherits the state's relative error; atol = 0 for the force)."""
    res = {}
    ft, fs = stats.get("first_touch"), run.first_touch
    if ft is None or fs is None:
        res["first_touch"] = {"max_diff": 0.0 if ft == fs else float("inf"), "peak": ft or 0.0,
                              "tol": 0.0, "unit": "s", "ok": ft == fs}
    else:
        # The theta bound of the run up to the touch (its peak and periods).
        pre = np.asarray(log["t"]) <= ft
        peak = float(np.max(np.abs(np.asarray(log["theta"])[pre])))
        n_touch = max(1.0, float(arm.beam.omega.max()) / (2 * np.pi) * ft)
        theta_tol = AGREE_FACTOR * (sd.rtol * peak + sd.atol) * n_touch
        tol = (sd.arm.l1 + sd.arm.l2) * theta_tol / max(run.touch_speed, 1e-12)
        err = abs(ft - fs)
        res["first_touch"] = {"max_diff": float(err), "peak": ft, "tol": float(tol), "unit": "s",
                              "ok": bool(err <= tol)}
    ev_f, ev_s = int(stats.get("contact_events", run.events)), run.events
    res["contact_events"] = {"max_diff": float(abs(ev_f - ev_s)), "peak": float(ev_f), "tol": 0.0,
                             "unit": "", "ok": ev_f == ev_s}
    nf = np.asarray(log["normal_force"])
    err = abs(nf[-1] - run.normal_force[-1])
    tol = AGREE_FACTOR * sd.rtol * float(np.max(np.abs(nf))) * periods
    res["final_normal_force"] = {"max_diff": float(err), "peak": float(nf[-1]), "tol": float(tol), "unit": "N",
                                 "ok": bool(err <= tol)}
    de_f = np.asarray(log["tip_deflection"])
    de_s = run.Y[:, 2:arm.d] @ arm.beam.tip
    err = abs(de_f[-1] - de_s[-1])
    tol = AGREE_FACTOR * (sd.rtol * float(np.max(np.abs(de_f))) + sd.atol) * periods
    res["final_tip_deflection"] = {"max_diff": float(err), "peak": float(de_f[-1]), "tol": float(tol),
                                   "unit": "m", "ok": bool(err <= tol)}
    return res


def bench_scenario(path: Path, repeat: int, duration: float | None, quiet: bool = False,
                   carry_step: bool = False, variant: str = "first") -> dict:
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
    arm = VARIANTS[variant](sd.arm)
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
        run = simulate_scipy(arm, sd, log["t"], make_controller(sd, arm), make_contact(sd, arm),
                             carry_step=carry_step)
        Y, nfev = run.Y, run.nfev
        c_scipy.append(time.thread_time() - c0)
        t_scipy.append(time.perf_counter() - t0)
    assert log is not None and stats is not None and Y is not None  # repeat >= 1
    periods = agreement_periods(arm, sd)
    agree = compare(log, Y, sd, periods)
    contact_info = {}
    if run.normal_force is not None:
        agree.update(compare_contact(log, stats, run, arm, sd, periods))
        nf = np.asarray(log["normal_force"])
        contact_info = {
            "flexarm_first_touch_s": stats.get("first_touch"),
            "scipy_first_touch_s": run.first_touch,
            "flexarm_final_normal_force_N": float(nf[-1]),
            "scipy_final_normal_force_N": float(run.normal_force[-1]),
            "normal_force_max_diff_N": float(np.max(np.abs(nf - run.normal_force))),
            "flexarm_max_contact_radius_error_m": stats.get("max_contact_radius_error"),
            "scipy_max_contact_radius_error_m": run.max_radius_error,
        }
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
        "carry_step": carry_step,
        "variant": variant,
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
        "contact": contact_info,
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
    print(f"  scipy    ({r['variant']} write) median wall {r['scipy_s'] * 1e3:10.2f} ms, CPU {r['scipy_cpu_s'] * 1e3:10.2f} ms"
          f"  ({r['scipy_rhs_evals']} RHS{', carried step' if r['carry_step'] else ''}; energy drift {r['scipy_energy_rel_drift']:.1e})")
    print(f"  ratio: flexarm is {r['speedup_cpu']:.0f}x faster than SciPy by CPU time, "
          f"{r['speedup']:.0f}x by wall time (medians of {r['repeat']})")
    print(f"  agreement at {r['samples']} samples (bound {AGREE_FACTOR:g} (rtol peak + atol) N, "
          f"N = {r['agreement_periods']:.0f} periods of the fastest mode):")
    for name, g in r["agreement"].items():
        print(f"    {name:9s} diff {g['max_diff']:.2e} {g['unit']:5s} (peak {g['peak']:.2e}, "
              f"bound {g['tol']:.1e}) {'ok' if g['ok'] else 'DISAGREE'}")
    c = r.get("contact")
    if c:
        print(f"  contact: first touch flexarm {c['flexarm_first_touch_s']!r} s, scipy {c['scipy_first_touch_s']!r} s; "
              f"final normal force {c['flexarm_final_normal_force_N']:.9f} / {c['scipy_final_normal_force_N']:.9f} N; "
              f"normal force max diff over the log {c['normal_force_max_diff_N']:.1e} N; "
              f"max |tip| - R in contact {c['flexarm_max_contact_radius_error_m']:.1e} / "
              f"{c['scipy_max_contact_radius_error_m']:.1e} m")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", type=Path, default=[DEFAULT_SCENARIO],
                    help="scenario files; default examples/free-vibration.toml")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each (median); default 3")
    ap.add_argument("--duration", type=float, default=None,
                    help="override sim.duration, s (both codes)")
    ap.add_argument("--carry-step", action="store_true",
                    help="SciPy: start each control period's solve_ivp with the previous step size")
    ap.add_argument("--variant", choices=list(VARIANTS), default="first",
                    help="the write of the SciPy model: first (einsum on dM/da, the default), "
                         "careful (closed-form velocity terms), tuned (block elimination)")
    ap.add_argument("--json", action="store_true", help="print one JSON object per scenario")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    ok = True
    for path in args.scenarios:
        if not path.is_file():
            ap.error(f"{path}: no such file")
        r = bench_scenario(path, args.repeat, args.duration, quiet=args.json, carry_step=args.carry_step,
                           variant=args.variant)
        if args.json:
            print(json.dumps(r))
        ok &= r["agree"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
