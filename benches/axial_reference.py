#!/usr/bin/env python3
"""An independent assumed-modes model of the arm with the beams' axial shortening
(docs/model.md, "Axial shortening"), written from the derivation and not from
flexarm's code: its own clamped-mass eigenproblem, mode shapes, quadrature and
equations of motion. It is the reference that flexarm's `arm.link2.axial_shortening`
(and `arm.link1.axial_shortening`) is compared with: inertia matrix, energy, tip
position, trajectories in free motion and under constant joint torques.

    python benches/axial_reference.py [SCENARIO.toml] [--kinematics K] [--modes N]
        [--duration T] [--tau T1,T2] [--rtol R] [--out FILE.csv] [--check]

Three kinematics of a point at arc length x along a beam (link 2: from joint 2, in
link 2's rotating frame; link 1 likewise from joint 1):
- "none": the transverse deflection w(x) = phi(x).q only, `(x, w)`: flexarm today
  (key off). Its inertia matrix equals flexarm's to rounding (`--check`).
- "second": the point at `(x + u(x), w(x))` with the axial shortening
  `u(x) = -1/2 q^T S(x) q`, `S_jk(x) = int_0^x phi_j' phi_k'`, and the kinetic energy
  kept to second order in the deflection: T = T_none + dT, dT the second-order
  terms of docs/model.md written out (`delta_mass_matrix`). This is what
  `axial_shortening = true` implements; the velocity terms of dT come by the
  complex step (exact to rounding, independent of the hand-derived partials), and
  for a rigid link 1 also in the closed forms of docs/model.md
  (`closed_form_velocity_terms`), which `--check` compares.
- "full": the same point kinematics with every velocity term, T = 1/2 int |r_dot|^2 dm
  by quadrature over the points, equations of motion in virtual-power form
  `M a_ddot + int J^T (J_dot a_dot) dm = Q`: the second-order model plus the terms of
  third and fourth order that it drops (their size: docs/performance.md's study).
  With `curvature=True` (`--curvature`) also the exact curvature in the strain
  energy, to fourth order: what the geometrically exact beam has beyond it.
- "stiffening": "none" plus only the Southwell term -1/2 Omega^2 q^T G q (flexarm's
  `arm.link2.geometric_stiffening`; rigid link 1 only).

The state is y = [a; a_dot] (Lagrangian form), integrated by scipy's DOP853. Units SI.
As a module: `ReferenceArm.from_scenario(path, kinematics=...)`, `arm.simulate(...)`.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "benches" / "paper-free.toml"
KINEMATICS = ("none", "second", "full", "stiffening")


# --------------------------------------------------------------------------------
# A uniform beam clamped at x = 0 with a tip body in its eigenproblem.
# --------------------------------------------------------------------------------
class Beam:
    """The first `n` modes of a uniform Euler-Bernoulli beam (length l, mass per
    length rho_a, bending stiffness ei) clamped at x = 0, whose eigenproblem carries
    a tip body of mass `mt` and rotary inertia `jt` (zero for clamped-free).

    Tip conditions: E I phi''(l) = jt omega^2 phi'(l), E I phi'''(l) = -mt omega^2 phi(l).
    Shapes phi = (cosh bx - cos bx) - sigma (sinh bx - sin bx), scaled so that
    int rho_a phi_i phi_j dx + mt phi_i(l) phi_j(l) + jt phi_i'(l) phi_j'(l) = rho_a l delta_ij
    and phi_j(l) > 0. Tabulated at the nodes of a composite Gauss rule (`panels` x
    `order`), with the shortening matrices S(x) = int_0^x phi' phi'^T at every node
    (by a Gauss rule on [panel start, x] for the part of the node's own panel) and at
    the tip.
    """

    def __init__(self, length: float, rho_a: float, ei: float, n: int, mt: float = 0.0,
                 jt: float = 0.0, panels: int = 12, order: int = 12):
        self.l, self.rho_a, self.ei, self.n = length, rho_a, ei, n
        l = length
        self.mu = mt / (rho_a * l)
        self.kappa = jt / (rho_a * l**3)
        self.roots = self._roots(n)
        self.beta = self.roots / l
        self.omega = self.beta**2 * math.sqrt(ei / rho_a)
        self.sigma = np.array([self._sigma(L) for L in self.roots])
        self.scale = np.ones(n)
        # Normalise with a fine rule of its own.
        gx, gw = leggauss(order)
        edges = np.linspace(0.0, l, panels + 1)
        x = ((edges[:-1, None] + edges[1:, None]) / 2 + (edges[1:, None] - edges[:-1, None]) / 2 * gx).ravel()
        w = ((edges[1:, None] - edges[:-1, None]) / 2 * gw).ravel()
        phi = self.eval(x, 0)
        tip, slope = self.eval(np.array([l]), 0)[:, 0], self.eval(np.array([l]), 1)[:, 0]
        norm2 = rho_a * (phi**2 @ w) + mt * tip**2 + jt * slope**2
        self.scale = np.sign(tip) * np.sqrt(rho_a * l / norm2)
        self.x, self.w = x, w
        self.phi = self.eval(x, 0)          # (n, nq)
        self.dphi = self.eval(x, 1)
        self.ddphi = self.eval(x, 2)
        self.tip = self.eval(np.array([l]), 0)[:, 0]
        self.tip_slope = self.eval(np.array([l]), 1)[:, 0]
        # S(x) at the nodes: whole panels before the node's panel, then a Gauss rule
        # on [panel start, x].
        dp = self.dphi.reshape(n, panels, order)
        wp = w.reshape(panels, order)
        panel_int = np.einsum("jpi,kpi,pi->pjk", dp, dp, wp)      # (panels, n, n)
        before = np.concatenate([np.zeros((1, n, n)), np.cumsum(panel_int, axis=0)[:-1]])
        s_nodes = np.empty((x.size, n, n))
        for i, xi in enumerate(x):
            p = min(i // order, panels - 1)
            a = edges[p]
            xs = a + (xi - a) / 2 * (gx + 1)
            ws = (xi - a) / 2 * gw
            d = self.eval(xs, 1)
            s_nodes[i] = before[p] + (d * ws) @ d.T
        self.s_nodes = s_nodes                                     # (nq, n, n)
        self.s_tip = panel_int.sum(axis=0)                          # S(l)

    # The frequency equation det = 0 of the two tip conditions on the clamped shape,
    # each row divided by cosh L (bounded terms).
    def _rows(self, L: float) -> tuple[float, float, float, float]:
        e = math.exp(-2 * L)
        ch, sh = (1 + e) / 2, (1 - e) / 2          # cosh L, sinh L over e^L
        c, s = math.cos(L) * math.exp(-L), math.sin(L) * math.exp(-L)
        # phi = C1 (ch - c) + C2 (sh - s), and its derivatives (per beta^k):
        f0 = (ch - c, sh - s)
        f1 = (sh + s, ch - c)
        f2 = (ch + c, sh + s)
        f3 = (sh - s, ch + c)
        mu_l, ka_l3 = self.mu * L, self.kappa * L**3
        # Moment: phi'' - kappa L^3 phi' = 0; shear: phi''' + mu L phi = 0.
        m = (f2[0] - ka_l3 * f1[0], f2[1] - ka_l3 * f1[1])
        v = (f3[0] + mu_l * f0[0], f3[1] + mu_l * f0[1])
        return m[0], m[1], v[0], v[1]

    def _det(self, L: float) -> float:
        """The determinant of the two rows, expanded and divided by 2 cosh L so that
        every term is bounded (the rows' product itself is of order e^-L, and would
        lose L / ln 10 digits to cancellation):
        sech L + cos L + mu L (cos L tanh L - sin L) - kappa L^3 (cos L tanh L + sin L)
        + mu kappa L^4 (sech L - cos L)."""
        e2 = math.exp(-2 * L)
        sech, tanh = 2 * math.exp(-L) / (1 + e2), (1 - e2) / (1 + e2)
        c, s = math.cos(L), math.sin(L)
        mu_l, ka_l3 = self.mu * L, self.kappa * L**3
        return sech + c + mu_l * (c * tanh - s) - ka_l3 * (c * tanh + s) + mu_l * ka_l3 * (sech - c)

    def _roots(self, n: int) -> np.ndarray:
        roots: list[float] = []
        step = 0.01
        a = 1e-6
        fa = self._det(a)
        while len(roots) < n:
            b = a + step
            fb = self._det(b)
            if fa == 0.0:
                roots.append(a)
            elif fa * fb < 0:
                roots.append(brentq(self._det, a, b, xtol=1e-16, rtol=8.9e-16, maxiter=200))
            a, fa = b, fb
        return np.array(roots)

    def _sigma(self, L: float) -> float:
        # From the shear row: C2 / C1 = -v0 / v1, sigma = -C2 / C1.
        _, _, v0, v1 = self._rows(L)
        return v0 / v1

    def eval(self, x: np.ndarray, k: int) -> np.ndarray:
        """d^k phi_j / dx^k at the points x: (n, len(x)), in 1/m^k."""
        x = np.asarray(x, dtype=float)
        out = np.empty((self.n, x.size))
        for j in range(self.n):
            b, sg, L = self.beta[j], self.sigma[j], self.roots[j]
            u = b * x
            # cosh u - sigma sinh u = [(1 - sigma) e^u + (1 + sigma) e^-u] / 2, with
            # (1 - sigma) e^L from the shear row without cancellation:
            # 1 - sigma = (v1 - v0) / v1 and v1 - v0 = e^-L (...) exactly.
            ep, em = self._growing(j) * np.exp(u - L), 0.5 * (1 + sg) * np.exp(-u)
            c, s = np.cos(u), np.sin(u)
            if k == 0:
                f = (ep + em) - c + sg * s
            elif k == 1:
                f = (ep - em) + s + sg * c
            elif k == 2:
                f = (ep + em) + c - sg * s
            else:
                f = (ep - em) - s - sg * c
            out[j] = self.scale[j] * b**k * f
        return out

    def _growing(self, j: int) -> float:
        """(1 - sigma) e^L / 2 for mode j, without cancellation: 1 - sigma =
        (v1 - v0) / v1 with the shear row's v0, v1 (over e^L, as in `_rows`), and
        (v1 - v0) e^L = e^-L + cos L + sin L + mu L (cos L - sin L - e^-L) exactly
        (cosh L - sinh L = e^-L)."""
        L = self.roots[j]
        e = math.exp(-L)
        c, s = math.cos(L), math.sin(L)
        mu_l = self.mu * L
        _, _, _, v1 = self._rows(L)
        return 0.5 * (e + c + s + mu_l * (c - s - e)) / v1


# --------------------------------------------------------------------------------
# Arm parameters, from a flexarm scenario file.
# --------------------------------------------------------------------------------
@dataclass
class ArmParams:
    l1: float
    m1: float          # rigid link 1's mass, or the root body's with a flexible link 1
    i1: float          # about its centre of mass
    r1: float
    l2: float
    rho_a2: float
    ei2: float
    tip_mass: float
    tip_inertia: float
    n2: int
    boundary2: str
    hub_mass: float = 0.0
    hub_inertia: float = 0.0
    link1_tip_inertia: float = 0.0
    gravity: float = 0.0
    # Flexible link 1 (n1 > 0).
    n1: int = 0
    rho_a1: float = 0.0
    ei1: float = 0.0
    boundary1: str = "clamped-mass"
    axial1: bool = False   # arm.link1.axial_shortening
    axial2: bool = True    # arm.link2.axial_shortening (with kinematics "second"/"full")
    ea2: float = 0.0       # link 2's axial stiffness E A, N: not in this (inextensible) model,
                           # used by the Exudyn reference (benches/exudyn_reference.py)

    @staticmethod
    def from_toml(path: Path) -> tuple["ArmParams", np.ndarray, np.ndarray, dict]:
        doc = tomllib.loads(Path(path).read_text())
        arm = doc["arm"]
        a1, a2 = arm["link1"], arm["link2"]
        p = ArmParams(
            l1=a1["length"], m1=a1.get("mass", 0.0), i1=a1.get("inertia", 0.0), r1=a1.get("com", 0.0),
            l2=a2["length"], rho_a2=a2["density"] * a2["area"], ei2=a2["youngs_modulus"] * a2["area_moment"],
            tip_mass=a2.get("tip_mass", 0.0), tip_inertia=a2.get("tip_inertia", 0.0), n2=a2["modes"],
            boundary2=a2.get("boundary", "clamped-mass"), hub_mass=a2.get("hub_mass", 0.0),
            hub_inertia=a2.get("hub_inertia", 0.0), link1_tip_inertia=a1.get("tip_inertia", 0.0),
            gravity=arm.get("gravity", 0.0),
            axial1=a1.get("axial_shortening", False), axial2=a2.get("axial_shortening", True),
            ea2=a2["youngs_modulus"] * a2["area"],
        )
        if "modes" in a1:
            p = replace(p, n1=a1["modes"], rho_a1=a1["density"] * a1["area"],
                        ei1=a1["youngs_modulus"] * a1["area_moment"], boundary1=a1.get("boundary", "clamped-mass"))
        ini = doc.get("initial", {})
        nq = p.n1 + p.n2
        a0 = np.concatenate([ini.get("theta", [0.0, 0.0]), ini.get("q", [0.0] * nq)])
        v0 = np.concatenate([ini.get("theta_dot", [0.0, 0.0]), ini.get("q_dot", [0.0] * nq)])
        return p, a0, v0, doc


def rot(t):
    """Rotation matrix of angle t (real or complex)."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s], [s, c]])


def zcross(v):
    """z x v for planar vectors v (..., 2)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


# --------------------------------------------------------------------------------
# The reference model.
# --------------------------------------------------------------------------------
class ReferenceArm:
    """The arm with kinematics "none", "second", "full" or "stiffening" (module doc).

    Coordinates a = [theta1, theta2, q1 (n1, link 1's modes), q2 (n2, link 2's)] as
    flexarm's (theta2 relative to link 1's tip tangent; q in metres).
    """

    def __init__(self, p: ArmParams, kinematics: str = "second", panels: int = 12, order: int = 12,
                 curvature: bool = False):
        """`curvature`: with kinematics "full", also the exact curvature of the
        inextensible beam, kappa = w'' / sqrt(1 - w'^2), in the strain energy to fourth
        order: V += 1/2 EI int w''^2 w'^2 dx (link 2; what the geometrically exact beam
        has beyond the assumed-modes models)."""
        if curvature and kinematics != "full":
            raise ValueError("curvature=True needs kinematics 'full'")
        self.curvature = curvature
        if kinematics not in KINEMATICS:
            raise ValueError(f"kinematics must be one of {KINEMATICS}, got {kinematics!r}")
        if kinematics == "stiffening" and p.n1:
            raise ValueError("kinematics 'stiffening' is flexarm's geometric_stiffening: rigid link 1 only")
        if p.gravity and p.n1:
            raise ValueError("gravity with a flexible link 1 is not derived (as in flexarm)")
        self.p, self.kin = p, kinematics
        self.n1, self.n2 = p.n1, p.n2
        self.d = 2 + p.n1 + p.n2
        mt, jt = (p.tip_mass, p.tip_inertia) if p.boundary2 == "clamped-mass" else (0.0, 0.0)
        self.b2 = Beam(p.l2, p.rho_a2, p.ei2, p.n2, mt, jt, panels, order)
        b2 = self.b2
        self.m2 = p.rho_a2 * p.l2 + p.tip_mass
        self.sx = p.rho_a2 * p.l2**2 / 2 + p.tip_mass * p.l2
        self.j2 = p.rho_a2 * p.l2**3 / 3 + p.tip_mass * p.l2**2 + p.tip_inertia
        self.md = p.hub_mass + self.m2
        # Link 2's mass points: the Gauss nodes (weights rho A w) and the tip mass.
        self.x2 = np.append(b2.x, p.l2)
        self.w2 = np.append(p.rho_a2 * b2.w, p.tip_mass)
        self.phi2 = np.concatenate([b2.phi, b2.tip[:, None]], axis=1)       # (n2, N2)
        self.s2 = np.concatenate([b2.s_nodes, b2.s_tip[None]], axis=0)      # (N2, n2, n2)
        w = self.w2
        # Second-order integrals, straight from S(x): G1 = int S dm, G = int x S dm.
        self.g1_2 = np.einsum("i,ijk->jk", w, self.s2)
        self.g_2 = np.einsum("i,i,ijk->jk", w, self.x2, self.s2)
        self.k2 = p.ei2 * np.einsum("ji,ki,i->jk", b2.ddphi, b2.ddphi, b2.w)
        # The rigid link 1's closed form (kinematics none, second, stiffening):
        # A = int phi dm, B = int x phi dm + J_t phi'(l), C = int phi phi^T dm +
        # J_t phi'(l) phi'(l)^T, Cd = int phi phi^T dm.
        self.A = self.phi2 @ w
        self.B = self.phi2 @ (w * self.x2) + p.tip_inertia * b2.tip_slope
        self.Cd = np.einsum("ji,ki,i->jk", self.phi2, self.phi2, w)
        self.C = self.Cd + p.tip_inertia * np.outer(b2.tip_slope, b2.tip_slope)
        self.J1 = p.i1 + p.m1 * p.r1**2 + (p.hub_mass + self.m2) * p.l1**2 + p.link1_tip_inertia
        self.g1 = p.m1 * p.r1 + (p.hub_mass + self.m2) * p.l1
        if self.n1:
            jd = p.hub_inertia + self.j2 + p.link1_tip_inertia
            mt1, jt1 = (self.md, jd) if p.boundary1 == "clamped-mass" else (0.0, 0.0)
            self.b1 = Beam(p.l1, p.rho_a1, p.ei1, p.n1, mt1, jt1, panels, order)
            b1 = self.b1
            self.x1, self.w1 = b1.x, p.rho_a1 * b1.w
            self.phi1, self.s1 = b1.phi, b1.s_nodes
            self.k1 = p.ei1 * np.einsum("ji,ki,i->jk", b1.ddphi, b1.ddphi, b1.w)
            # Link 1's own centrifugal shortening with the distal mass at its tip.
            self.g_1 = np.einsum("i,i,ijk->jk", self.w1, self.x1, self.s1) + self.md * p.l1 * b1.s_tip
        # Generalised-coordinate index helpers.
        self.iq1 = slice(2, 2 + self.n1)
        self.iq2 = slice(2 + self.n1, self.d)

    @staticmethod
    def from_scenario(path, kinematics: str = "second", modes: int | None = None, axial1: bool | None = None,
                      axial2: bool | None = None, **kw):  # kw: panels, order, curvature
        """The model of a scenario file and its initial state (a0, v0); `modes`
        overrides link 2's mode count (extra modes start at zero), `axial1`/`axial2`
        the keys (default: the file's `axial_shortening`, link 2 on, link 1 off)."""
        p, a0, v0, doc = ArmParams.from_toml(Path(path))
        if axial1 is not None:
            p = replace(p, axial1=axial1)
        if axial2 is not None:
            p = replace(p, axial2=axial2)
        if modes is not None and modes != p.n2:
            # Same physical initial state: the extra modes start at zero.
            q = np.zeros(modes)
            q[: min(modes, p.n2)] = a0[2 + p.n1:][: min(modes, p.n2)]
            qd = np.zeros(modes)
            qd[: min(modes, p.n2)] = v0[2 + p.n1:][: min(modes, p.n2)]
            a0 = np.concatenate([a0[: 2 + p.n1], q])
            v0 = np.concatenate([v0[: 2 + p.n1], qd])
            p = replace(p, n2=modes)
        return ReferenceArm(p, kinematics, **kw), a0, v0

    # ---------------------------------------------------------------- kinematics
    def _link1_tip(self, a):
        """Joint 2 in link 1's root frame, pi = (l1 + U, u), its slope s, and the
        gradients of U (n1) (a real or complex)."""
        p = self.p
        if not self.n1:
            z = a[0] * 0
            return np.array([p.l1 + z, z]), z, np.zeros(0), np.zeros(0), np.zeros(0)
        q1 = a[self.iq1]
        b1 = self.b1
        u = b1.tip @ q1
        s = b1.tip_slope @ q1
        short = self.kin == "full" and p.axial1
        sq = b1.s_tip @ q1 if short else 0 * q1
        big_u = -0.5 * (q1 @ sq)
        return np.array([p.l1 + big_u, u]), s, sq, b1.tip, b1.tip_slope

    def points(self, a, v, shortening: bool):
        """Every mass point of the arm that bends or moves with joint 2: positions r
        (N, 2, base frame), Jacobians J (N, 2, d), velocity-product accelerations
        b = J_dot v (N, 2) and masses (N). shortening: link 2's points at (x + u, w)."""
        p, d = self.p, self.d
        th1, th2 = a[0], a[1]
        q2 = a[self.iq2]
        v2 = v[self.iq2]
        w1 = v[0]
        pi, s, sq1, psi, dpsi = self._link1_tip(a)
        R1 = rot(th1)
        P = R1 @ pi
        phi_ang = th1 + th2 + s
        R2 = rot(phi_ang)
        om = v[0] + v[1] + (dpsi @ v[self.iq1] if self.n1 else 0.0)
        # Link 2: rho = (x + u, w) in link 2's frame.
        w = q2 @ self.phi2                                       # (N2,)
        if shortening:
            sq = self.s2 @ q2                                     # (N2, n2): (S(x) q)_j
            u = -0.5 * sq @ q2
            ud = -(sq @ v2)
            udd_v = -np.einsum("j,ijk,k->i", v2, self.s2, v2)     # -v^T S v
        else:
            sq = np.zeros((self.x2.size, self.n2))
            u = ud = udd_v = np.zeros(self.x2.size)
        rho = np.stack([self.x2 + u, w], axis=-1)                 # (N2, 2)
        rho_d = np.stack([ud, self.phi2.T @ v2], axis=-1)
        # Joint 2's motion: pi_dot and its velocity-product part.
        if self.n1:
            v1q = v[self.iq1]
            pi_d = np.array([-(sq1 @ v1q) if sq1.size else 0.0, psi @ v1q])
            pi_dd = np.array([-(v1q @ self.b1.s_tip @ v1q) if (self.kin == "full" and p.axial1) else 0.0, 0.0])
        else:
            pi_d = np.zeros(2)
            pi_dd = np.zeros(2)
        # Base-frame vectors.
        rr = (R2 @ rho.T).T                                       # R2 rho
        r = P + rr
        J = np.zeros((self.x2.size, 2, d))
        J[:, :, 0] = zcross(r)
        J[:, :, 1] = zcross(rr)
        for j in range(self.n2):
            J[:, :, 2 + self.n1 + j] = (R2 @ np.stack([-sq[:, j], self.phi2[j]], axis=-1).T).T
        if self.n1:
            for i in range(self.n1):
                dpi = np.array([-(sq1[i] if sq1.size else 0.0), psi[i]])
                J[:, :, 2 + i] = R1 @ dpi + dpsi[i] * zcross(rr)
        b = (R1 @ (pi_dd + 2 * w1 * zcross(pi_d) - w1**2 * pi))[None, :] + (
            R2 @ (np.stack([udd_v, np.zeros_like(udd_v)], axis=-1) + 2 * om * zcross(rho_d) - om**2 * rho).T).T
        pts_r, pts_J, pts_b, pts_m = [r], [J], [b], [self.w2]
        # Joint 2's point mass (hub), carried by link 1.
        Jp = np.zeros((1, 2, d))
        Jp[0, :, 0] = zcross(P)
        for i in range(self.n1):
            dpi = np.array([-(sq1[i] if sq1.size else 0.0), psi[i]])
            Jp[0, :, 2 + i] = R1 @ dpi
        bp = R1 @ (pi_dd + 2 * w1 * zcross(pi_d) - w1**2 * pi)
        pts_r.append(P[None]); pts_J.append(Jp); pts_b.append(bp[None]); pts_m.append(np.array([p.hub_mass]))
        # Link 1's points (flexible link 1).
        if self.n1:
            q1, v1q = a[self.iq1], v[self.iq1]
            w1x = q1 @ self.phi1
            short1 = self.kin == "full" and p.axial1
            if short1:
                sq1x = self.s1 @ q1
                u1 = -0.5 * sq1x @ q1
                u1d = -(sq1x @ v1q)
                u1dd = -np.einsum("j,ijk,k->i", v1q, self.s1, v1q)
            else:
                sq1x = np.zeros((self.x1.size, self.n1))
                u1 = u1d = u1dd = np.zeros(self.x1.size)
            rho1 = np.stack([self.x1 + u1, w1x], axis=-1)
            rho1_d = np.stack([u1d, self.phi1.T @ v1q], axis=-1)
            r1 = (R1 @ rho1.T).T
            J1 = np.zeros((self.x1.size, 2, d))
            J1[:, :, 0] = zcross(r1)
            for i in range(self.n1):
                J1[:, :, 2 + i] = (R1 @ np.stack([-sq1x[:, i], self.phi1[i]], axis=-1).T).T
            b1 = (R1 @ (np.stack([u1dd, np.zeros_like(u1dd)], axis=-1) + 2 * w1 * zcross(rho1_d) - w1**2 * rho1).T).T
            pts_r.append(r1); pts_J.append(J1); pts_b.append(b1); pts_m.append(self.w1)
        return (np.concatenate(pts_r), np.concatenate(pts_J), np.concatenate(pts_b), np.concatenate(pts_m))

    def _rotation_rows(self):
        """(inertia, row c) of every body that only turns, at rate c . a_dot."""
        p, d = self.p, self.d
        rows = []
        e_link1 = np.zeros(d); e_link1[0] = 1.0
        e_om = np.zeros(d); e_om[0] = e_om[1] = 1.0
        if self.n1:
            e_om[self.iq1] = self.b1.tip_slope
        # Link 1's rigid body (the whole rigid link 1, or a flexible link 1's root body).
        rows.append((p.i1 + p.m1 * p.r1**2, e_link1))
        # The housing on link 1's tip: with link 1's tip slope.
        e_s = e_link1.copy()
        if self.n1:
            e_s[self.iq1] = self.b1.tip_slope
        rows.append((p.link1_tip_inertia, e_s))
        rows.append((p.hub_inertia, e_om))
        e_t = e_om.copy()
        e_t[self.iq2] = self.b2.tip_slope
        rows.append((p.tip_inertia, e_t))
        return rows

    # -------------------------------------------------------------- inertia
    def _shortening_points(self) -> bool:
        return self.kin == "full" and self.p.axial2

    def mass_matrix(self, a) -> np.ndarray:
        """M(a), d x d: kg m^2 (joint block), kg m (joint-modal), kg (modal)."""
        a = np.asarray(a, float)
        _, J, _, m = self.points(a, np.zeros(self.d), self._shortening_points())
        M = np.einsum("i,iak,ial->kl", m, J, J)
        for jr, c in self._rotation_rows():
            M += jr * np.outer(c, c)
        if self.kin in ("second", "stiffening"):
            M = M + self.delta_mass_matrix(a)
        return 0.5 * (M + M.T)

    def delta_mass_matrix(self, a):
        """dM(a) of the second-order shortening (docs/model.md), real or complex a:
        1/2 v^T dM v = -1/2 th1_dot^2 q1^T G1h q1 + sx Om (th1_dot U ca - U_dot sa)
        - l1 th1_dot (sa (G1 q2).q2_dot + ca Om gamma/2) - 1/2 Om^2 q2^T G q2."""
        p, d = self.p, self.d
        dt = np.result_type(a, float)
        dM = np.zeros((d, d), dtype=dt)
        q2 = a[self.iq2]
        e0 = np.zeros(d, dtype=dt); e0[0] = 1.0
        eom = np.zeros(d, dtype=dt); eom[0] = eom[1] = 1.0
        alpha = a[1]
        if self.n1:
            q1 = a[self.iq1]
            eom[self.iq1] = self.b1.tip_slope
            alpha = a[1] + self.b1.tip_slope @ q1
        sa, ca = np.sin(alpha), np.cos(alpha)

        def sym(c, x, y):
            return c * (np.outer(x, y) + np.outer(y, x))

        if self.kin == "stiffening":
            return -(q2 @ self.g_2 @ q2) * np.outer(eom, eom)
        if p.axial2:
            g1q = self.g1_2 @ q2
            gamma = q2 @ g1q
            eg = np.zeros(d, dtype=dt); eg[self.iq2] = g1q
            dM += sym(-p.l1 * sa, e0, eg)
            dM += sym(-p.l1 * ca * gamma / 2, e0, eom)
            dM += -(q2 @ self.g_2 @ q2) * np.outer(eom, eom)
        if self.n1 and p.axial1:
            q1 = a[self.iq1]
            sq = self.b1.s_tip @ q1
            big_u = -0.5 * (q1 @ sq)
            eu = np.zeros(d, dtype=dt); eu[self.iq1] = -sq         # U_dot = eu . v
            dM[0, 0] += -(q1 @ self.g_1 @ q1)
            dM += sym(self.sx * big_u * ca, eom, e0)
            dM += sym(-self.sx * sa, eom, eu)
        return dM

    # -------------------------------------------------------------- energies
    def kinetic_energy(self, a, v) -> float:
        return 0.5 * v @ self.mass_matrix(a) @ v

    def potential(self, a) -> float:
        p = self.p
        q2 = a[self.iq2]
        v = 0.5 * q2 @ self.k2 @ q2
        if self.curvature:
            w1, w2 = q2 @ self.b2.dphi, q2 @ self.b2.ddphi
            v += 0.5 * p.ei2 * (self.b2.w @ (w2**2 * w1**2))
        if self.n1:
            q1 = a[self.iq1]
            v += 0.5 * q1 @ self.k1 @ q1
        if p.gravity:
            r, _, _, m = self.points(a, np.zeros(self.d), self._shortening_points())
            v += p.gravity * (m @ r[:, 1] + p.m1 * p.r1 * math.sin(a[0]))
            if self.kin == "second" and p.axial2:
                # The second-order first moment: sx -> sx - gamma/2 along link 2's axis.
                g1q = self.g1_2 @ q2
                v += p.gravity * (-0.5 * (q2 @ g1q)) * math.sin(a[0] + a[1])
        return v

    def potential_gradient(self, a) -> np.ndarray:
        p = self.p
        g = np.zeros(self.d)
        q2 = a[self.iq2]
        g[self.iq2] = self.k2 @ q2
        if self.curvature:
            w1, w2 = q2 @ self.b2.dphi, q2 @ self.b2.ddphi
            g[self.iq2] += p.ei2 * ((self.b2.ddphi * (w2 * w1**2) + self.b2.dphi * (w2**2 * w1)) @ self.b2.w)
        if self.n1:
            g[self.iq1] = self.k1 @ a[self.iq1]
        if p.gravity:
            _, J, _, m = self.points(a, np.zeros(self.d), self._shortening_points())
            g += p.gravity * np.einsum("i,ik->k", m, J[:, 1, :])
            g[0] += p.gravity * p.m1 * p.r1 * math.cos(a[0])
            if self.kin == "second" and p.axial2:
                g1q = self.g1_2 @ q2
                t12 = a[0] + a[1]
                g[0] += -0.5 * p.gravity * (q2 @ g1q) * math.cos(t12)
                g[1] += -0.5 * p.gravity * (q2 @ g1q) * math.cos(t12)
                g[self.iq2] += -p.gravity * math.sin(t12) * g1q
        return g

    def energy(self, a, v) -> float:
        return self.kinetic_energy(a, v) + self.potential(a)

    # -------------------------------------------------------------- tip
    def tip_position(self, a) -> np.ndarray:
        """The tip (link 2 at x = l2), base frame, m; with the shortening (kinematics
        "second" or "full" and the key) at (l2 + u(l2), w(l2)) in link 2's frame."""
        p = self.p
        a = np.asarray(a, float)
        pi = np.array([p.l1, 0.0])
        s = 0.0
        if self.n1:
            q1 = a[self.iq1]
            big_u = -0.5 * q1 @ self.b1.s_tip @ q1 if (self.kin in ("second", "full") and p.axial1) else 0.0
            pi = np.array([p.l1 + big_u, self.b1.tip @ q1])
            s = self.b1.tip_slope @ q1
        q2 = a[self.iq2]
        ul = -0.5 * q2 @ self.b2.s_tip @ q2 if (self.kin in ("second", "full") and p.axial2) else 0.0
        return rot(a[0]) @ pi + rot(a[0] + a[1] + s) @ np.array([p.l2 + ul, self.b2.tip @ q2])

    # -------------------------------------------------------------- dynamics
    def _delta_velocity_terms(self, a, v):
        """(dM_dot v - d(dT)/da) of the second-order terms, by the complex step."""
        h = 1e-30
        d = self.d
        mdot_v = (self.delta_mass_matrix(a + 1j * h * v).imag / h) @ v
        dtda = np.empty(d)
        for k in range(d):
            e = np.zeros(d, complex)
            e[k] = 1j * h
            dtda[k] = 0.5 * v @ (self.delta_mass_matrix(a + e).imag / h) @ v
        return mdot_v - dtda

    def closed_form_velocity_terms(self, a, v):
        """Rigid link 1, kinematics "second": (dM_dot v, w = [v^T (d dM / da_k) v]_k)
        from the closed forms of docs/model.md (what flexarm implements)."""
        assert self.n1 == 0 and self.kin == "second"
        l1 = self.p.l1
        q, vq = a[2:], v[2:]
        s2, c2 = math.sin(a[1]), math.cos(a[1])
        w1, w2 = v[0], v[1]
        om = w1 + w2
        g = self.g1_2 @ q
        gd = self.g1_2 @ vq
        gamma = q @ g
        G = self.g_2
        # w_k = v^T (d dM/da_k) v.
        w = np.zeros(self.d)
        w[1] = 2 * l1 * w1 * (-c2 * (g @ vq) + s2 * om * gamma / 2)
        w[2:] = -2 * om**2 * (G @ q) - 2 * l1 * w1 * (s2 * gd + c2 * om * g)
        # dM_dot v: dM11 = -l1 c2 gamma - q^T G q, dM12 = -l1 c2 gamma / 2 - q^T G q,
        # dM22 = -q^T G q, dM1q = -l1 s2 g.
        jq_d = -2 * (q @ G @ vq)
        h_d = l1 * (s2 * w2 * gamma / 2 - c2 * (g @ vq))       # d/dt(-l1 c2 gamma/2)
        m1q_d = -l1 * (c2 * w2 * g + s2 * gd)
        out = np.zeros(self.d)
        out[0] = (jq_d + 2 * h_d) * w1 + (jq_d + h_d) * w2 + m1q_d @ vq
        out[1] = (jq_d + h_d) * w1 + jq_d * w2
        out[2:] = m1q_d * w1
        return out, w

    def _closed_form(self, a, v):
        """Rigid link 1, kinematics none, second or stiffening: M(a) and the velocity
        terms n = M_dot v - 1/2 [v^T (dM/da_k) v]_k from the kinetic energy

        T = 1/2 J1 w1^2 + l1 w1 [s2 (-(G1 q).q_dot - Om A.q) + c2 (A.q_dot + Om (sx - gamma/2))]
            + 1/2 Jq Om^2 + Om B.q_dot + 1/2 q_dot^T C q_dot,
        Jq = J2 + J_h + q^T (Cd - G) q, gamma = q^T G1 q, Om = w1 + w2

        (G and G1 only with the second-order shortening; G alone with stiffening)."""
        p, d = self.p, self.d
        l1 = p.l1
        q, vq = a[2:], v[2:]
        s2, c2 = math.sin(a[1]), math.cos(a[1])
        w1, w2 = v[0], v[1]
        om = w1 + w2
        short = self.kin == "second" and p.axial2
        cr = self.Cd - self.g_2 if self.kin in ("second", "stiffening") and (p.axial2 or self.kin == "stiffening") else self.Cd
        crq = cr @ q
        jq = self.j2 + p.hub_inertia + q @ crq
        aq = self.A @ q
        g = self.g1_2 @ q if short else np.zeros_like(q)
        gamma = q @ g
        sxe = self.sx - gamma / 2           # the first moment along link 2's axis
        h = l1 * (sxe * c2 - aq * s2)
        m1q = self.B + l1 * (c2 * self.A - s2 * g)
        M = np.empty((d, d))
        M[0, 0] = self.J1 + jq + 2 * h
        M[0, 1] = M[1, 0] = jq + h
        M[1, 1] = jq
        M[0, 2:] = M[2:, 0] = m1q
        M[1, 2:] = M[2:, 1] = self.B
        M[2:, 2:] = self.C
        # w_k = 2 dT/da_k at fixed v.
        gd = self.g1_2 @ vq if short else np.zeros_like(q)
        avq = self.A @ vq
        w = np.zeros(d)
        w[1] = 2 * l1 * w1 * (c2 * (-(g @ vq) - om * aq) - s2 * (avq + om * sxe))
        w[2:] = 2 * om**2 * crq + 2 * l1 * w1 * (s2 * (-gd - om * self.A) - c2 * om * g)
        # M_dot v.
        jq_d = 2 * (crq @ vq)
        h_d = l1 * (-(g @ vq) * c2 - sxe * s2 * w2 - avq * s2 - aq * c2 * w2)
        m1q_d = l1 * (-s2 * w2 * self.A - c2 * w2 * g - s2 * gd)
        mdv = np.empty(d)
        mdv[0] = (jq_d + 2 * h_d) * w1 + (jq_d + h_d) * w2 + m1q_d @ vq
        mdv[1] = (jq_d + h_d) * w1 + jq_d * w2
        mdv[2:] = m1q_d * w1
        return M, mdv - 0.5 * w

    def _closed_potential_gradient(self, a):
        p = self.p
        q = a[2:]
        g = np.zeros(self.d)
        g[2:] = self.k2 @ q
        if p.gravity:
            short = self.kin == "second" and p.axial2
            gq = self.g1_2 @ q if short else np.zeros_like(q)
            sxe = self.sx - 0.5 * (q @ gq)
            aq = self.A @ q
            t12 = a[0] + a[1]
            s12, c12 = math.sin(t12), math.cos(t12)
            d12 = p.gravity * (sxe * c12 - aq * s12)
            g[0] = p.gravity * self.g1 * math.cos(a[0]) + d12
            g[1] = d12
            g[2:] += p.gravity * (self.A * c12 - gq * s12)
        return g

    def acceleration(self, a, v, tau, closed_form: bool | None = None) -> np.ndarray:
        """a_ddot from M a_ddot = Q - int J^T J_dot v dm - (dM_dot v - d(dT)/da) - dV/da;
        for a rigid link 1 with kinematics none, second or stiffening by the closed
        forms (`_closed_form`, the same equations; `--check` compares the two)."""
        if closed_form is None:
            closed_form = self.n1 == 0 and self.kin != "full"
        if closed_form:
            M, n = self._closed_form(a, v)
            rhs = -n - self._closed_potential_gradient(a)
            rhs[0] += tau[0]
            rhs[1] += tau[1]
            return np.linalg.solve(M, rhs)
        _, J, b, m = self.points(a, v, self._shortening_points())
        M = np.einsum("i,iak,ial->kl", m, J, J)
        for jr, c in self._rotation_rows():
            M += jr * np.outer(c, c)
        rhs = -np.einsum("i,iak,ia->k", m, J, b) - self.potential_gradient(a)
        rhs[0] += tau[0]
        rhs[1] += tau[1]
        if self.kin in ("second", "stiffening"):
            M = M + self.delta_mass_matrix(a)
            if self.kin == "second" and self.n1 == 0:
                mdv, w = self.closed_form_velocity_terms(a, v)
                rhs -= mdv - 0.5 * w
            else:
                rhs -= self._delta_velocity_terms(a, v)
        return np.linalg.solve(0.5 * (M + M.T), rhs)

    def rhs(self, t, y, tau):
        d = self.d
        a, v = y[:d], y[d:]
        return np.concatenate([v, self.acceleration(a, v, tau)])

    def simulate(self, a0, v0, duration: float, tau=(0.0, 0.0), t_eval=None, rtol=1e-12, atol=1e-14,
                 method="DOP853"):
        """solve_ivp of y = [a; a_dot] from (a0, v0) under constant joint torques tau."""
        y0 = np.concatenate([a0, v0])
        tau = np.asarray(tau, float)
        sol = solve_ivp(self.rhs, (0.0, duration), y0, method=method, rtol=rtol, atol=atol, t_eval=t_eval,
                        args=(tau,), dense_output=False)
        if not sol.success:
            raise RuntimeError(sol.message)
        return sol

    def tips(self, ys: np.ndarray) -> np.ndarray:
        """Tip positions (k, 2) of the states ys (2d, k)."""
        return np.array([self.tip_position(ys[: self.d, i]) for i in range(ys.shape[1])])


# --------------------------------------------------------------------------------
# Checks (--check): the reference against itself and against flexarm.
# --------------------------------------------------------------------------------
def self_check(path: Path, modes: int | None = None) -> dict:
    """Numbers that show the reference is what it says (printed by --check)."""
    out: dict = {}
    rng = np.random.default_rng(1)
    # Both keys on (link 1's only matters with a flexible link 1).
    arm_n, a0, v0 = ReferenceArm.from_scenario(path, "none", modes, axial1=True)
    arm_s, _, _ = ReferenceArm.from_scenario(path, "second", modes, axial1=True)
    arm_f, _, _ = ReferenceArm.from_scenario(path, "full", modes, axial1=True)
    d = arm_n.d
    b2 = arm_n.b2
    # 1. The second-order integrals two ways: straight from S(x) (used) and with the
    #    order of integration swapped, int (int_x^l xi dm) phi' phi'^T dx.
    p = arm_n.p
    ax1 = p.rho_a2 * (p.l2 - b2.x) + p.tip_mass
    axx = p.rho_a2 * (p.l2**2 - b2.x**2) / 2 + p.tip_mass * p.l2
    g1_sw = np.einsum("i,ji,ki->jk", b2.w * ax1, b2.dphi, b2.dphi)
    g_sw = np.einsum("i,ji,ki->jk", b2.w * axx, b2.dphi, b2.dphi)
    out["G1_two_ways_rel"] = float(np.abs(g1_sw - arm_n.g1_2).max() / np.abs(g1_sw).max())
    out["G_two_ways_rel"] = float(np.abs(g_sw - arm_n.g_2).max() / np.abs(g_sw).max())
    # 2. Orthonormality in the eigenproblem's mass.
    mt, jt = (p.tip_mass, p.tip_inertia) if p.boundary2 == "clamped-mass" else (0.0, 0.0)
    orth = p.rho_a2 * np.einsum("ji,ki,i->jk", b2.phi, b2.phi, b2.w) + mt * np.outer(b2.tip, b2.tip) \
        + jt * np.outer(b2.tip_slope, b2.tip_slope)
    out["orthonormality_err"] = float(np.abs(orth / (p.rho_a2 * p.l2) - np.eye(b2.n)).max())
    out["omega"] = b2.omega.tolist()
    # 3. The second-order model against the full kinematics, on the kinetic energy
    #    at q and q_dot scaled together by sc: T_second - T_none is of second order
    #    in the deflection (falls 4x per halving), T_full - T_second of third (8x).
    a = a0.copy()
    a[2:] = rng.normal(size=d - 2) * 3e-3
    a[1] = 0.7
    v = np.concatenate([[0.5, -0.3], rng.normal(size=d - 2) * 0.1])
    rows = []
    # (With a flexible link 1 this checks link 1's terms too: examples/two-flexible-links.toml.)
    for sc in (1.0, 0.5, 0.25, 0.125):
        ax, vx = a.copy(), v.copy()
        ax[2:] *= sc
        vx[2:] *= sc
        tn, ts, tf = (m.kinetic_energy(ax, vx) for m in (arm_n, arm_s, arm_f))
        rows.append((sc, float(ts - tn), float(tf - ts)))
    out["dT_second_and_full_minus_second"] = rows
    # 4. Closed-form velocity terms against the complex step (rigid link 1).
    if arm_s.n1 == 0:
        v = rng.normal(size=d)
        mdv, w = arm_s.closed_form_velocity_terms(a, v)
        cs = arm_s._delta_velocity_terms(a, v)
        out["closed_form_vs_complex_step"] = float(np.abs((mdv - 0.5 * w) - cs).max() / np.abs(cs).max())
    # 5. The closed-form path against the points path (rigid link 1): M and a_ddot.
    if arm_s.n1 == 0:
        v = np.concatenate([[0.5, -0.3], rng.normal(size=d - 2) * 0.1])
        tau = np.array([0.7, -0.1])
        for name, m in (("none", arm_n), ("second", arm_s)):
            mc, _ = m._closed_form(a, v)
            out[f"closed_form_M_{name}_rel"] = float(np.abs(mc - m.mass_matrix(a)).max() / np.abs(mc).max())
            ac, ap = m.acceleration(a, v, tau, True), m.acceleration(a, v, tau, False)
            out[f"closed_form_acc_{name}_rel"] = float(np.abs(ac - ap).max() / np.abs(ap).max())
    # 6. Against flexarm with the key off (modes, integrals, M, tip).
    try:
        import flexarm  # noqa: PLC0415
    except ImportError:
        out["flexarm"] = "not installed"
        return out
    sc = flexarm.Scenario.load(str(path))
    if modes is not None:
        sc = sc.replace({"arm.link2.modes": modes, "initial.q": list(a0[2 + p.n1:]),
                         "initial.q_dot": list(v0[2 + p.n1:])})
    fm = flexarm.Model(sc)
    out["flexarm_omega_rel"] = float(np.abs(fm.natural_frequencies() / b2.omega - 1).max())
    mf = np.asarray(fm.mass_matrix(a))
    mn = arm_n.mass_matrix(a)
    out["flexarm_mass_matrix_rel"] = float(np.abs(mf - mn).max() / np.abs(mf).max())
    out["flexarm_tip_err_m"] = float(np.abs(np.asarray(fm.tip_position(a)) - arm_n.tip_position(a)).max())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--kinematics", default="second", choices=KINEMATICS)
    ap.add_argument("--modes", type=int, default=None, help="link 2's modes (default: the scenario's)")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--tau", default="0,0", help="constant joint torques T1,T2 (N m)")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--atol", type=float, default=1e-14)
    ap.add_argument("--rate", type=float, default=500.0, help="output samples per second")
    ap.add_argument("--out", default=None, help="CSV of t, tip_x, tip_y, a, a_dot")
    ap.add_argument("--check", action="store_true", help="run the self-checks and exit")
    args = ap.parse_args(argv)
    if args.check:
        for k, v in self_check(Path(args.scenario), args.modes).items():
            print(f"{k}: {v}")
        return 0
    arm, a0, v0 = ReferenceArm.from_scenario(args.scenario, args.kinematics, args.modes)
    doc = tomllib.loads(Path(args.scenario).read_text())
    duration = args.duration or doc["sim"]["duration"]
    tau = [float(x) for x in args.tau.split(",")]
    k = int(round(duration * args.rate))
    t_eval = np.linspace(0.0, duration, k + 1)
    c0 = time.process_time()
    sol = arm.simulate(a0, v0, duration, tau, t_eval, args.rtol, args.atol)
    cpu = time.process_time() - c0
    tips = arm.tips(sol.y)
    e = np.array([arm.energy(sol.y[: arm.d, i], sol.y[arm.d:, i]) for i in (0, -1)])
    print(f"{args.kinematics}: {sol.nfev} RHS evaluations, {cpu:.1f} s CPU; energy {e[0]:.12g} -> {e[1]:.12g} J")
    if args.out:
        cols = np.column_stack([sol.t, tips, sol.y.T])
        hdr = "t,tip_x,tip_y," + ",".join(f"a{i}" for i in range(arm.d)) + "," + ",".join(f"v{i}" for i in range(arm.d))
        np.savetxt(args.out, cols, delimiter=",", header=hdr, comments="", fmt="%.17g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
