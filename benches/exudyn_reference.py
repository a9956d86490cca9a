#!/usr/bin/env python3
"""The geometrically exact reference of the arm: Exudyn (PyPI `exudyn`), link 2 as
ANCF cable elements (ObjectANCFCable2D: Euler-Bernoulli, exact kinematics, the
material curvature r' x r'' / |r'|^2, axial strain |r'| - 1 with the physical axial
stiffness E A), the rigid link 1 with its mass and inertia, revolute joints at the
base and at joint 2, the tip mass on the last node; integrated by Exudyn's
generalised-alpha (or trapezoidal index-2) solver at a fixed step. It is refined
until converged and gives the tip trajectories that flexarm and the Python
reference (benches/axial_reference.py) are measured against.

    python benches/exudyn_reference.py converge [--case free|driven] [--out DIR]
    python benches/exudyn_reference.py run --elements 16 --step 2.5e-5 [--case ...] [--out FILE.csv]

`converge` halves the element length (16, 32, 64 elements at a step of 1.25e-5 s),
then the step (2.5e-5 s down to 1.5625e-6 s at 32 elements), then runs 64 elements
at the finest step (the reference), and reports for each refinement how far the tip
moves (max over the run); converged when the last step change plus the final
element change is below a tenth of the tolerance 3e-7 m (3e-8 m). It prints the table with CPU times and writes the finest run's tip
trajectory (`exudyn-CASE.csv`: t, tip_x, tip_y; every run's as
`exudyn-CASE-ELEMENTS-STEP.csv`, reused when present) and the table
(`exudyn-CASE-convergence.json`) in DIR (default out/axial, git-ignored). About 5
minutes of CPU for the free case.

The cases (docs/performance.md, "Against a geometrically exact beam"), on
benches/paper-free.toml's arm (the paper's link 1, link 2 and tip mass):
- free: the elbow bent (theta = [1.5, 0.7]), link 1 turning at 4 rad/s, link 2
  straight and at rest relative to link 1; no torque, 2 s. The centrifugal field
  bends link 2 by about 1 mm;
- spin2: the free case at 2 rad/s (0.28 mm), 2 s;
- driven: from rest in the same pose, a constant torque of 4 N m on joint 1
  (joint 2 free) spins the arm up, 1 s (later the passive elbow's swing amplifies
  every difference exponentially);
- release: benches/paper-free.toml's own initial state (link 2 released from its
  first mode bent by 2 mm while the arm turns at 0.5 rad/s): with joint 2 free the
  release excites the coupled arm's high modes, and 8 and 12 assumed modes differ
  by 2e-6 m within 0.2 s (9e-4 m over 2 s), so it measures the modal truncation
  more than the shortening;
- vibration, rest: examples/free-vibration.toml's start over 2 s and the paper's
  pose released from rest bent by 2 mm, tried as issue 30's own free case and not
  it (the same modal truncation; docs/performance.md).

The arm's initial shape: the point at arc length x of link 2 at (x + u(x), w(x)) in
link 2's frame, w = phi(x).q with the exact clamped-mass mode shapes (from
benches/axial_reference.py) and u(x) = int_0^x (sqrt(1 - w'^2) - 1), so that the
initial axial strain is zero (the inextensible beam of the assumed-modes model; its
second-order u = -1/2 int w'^2 differs by O(w'^4), 1e-11 m here); nodal slopes
(1 + u', w') are unit vectors; velocities are the rigid motion's.
Units SI.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import axial_reference as ar  # noqa: E402  (benches/ is not a package)

ROOT = Path(__file__).resolve().parent.parent
PAPER_FREE = ROOT / "benches" / "paper-free.toml"
TOL = 3e-7          # the tolerance on the tip, m
CONVERGED = TOL / 10
SAMPLE = 2e-3       # the tip is compared at these instants (flexarm's 500 Hz log), s
# Axial damping of the cable, N s (Exudyn's axialDamping: N += d eps_dot). The
# arm's initial state has no axial strain, so the centrifugal and inertial axial
# loads ring the beam's axial mode (2.4 kHz, 7e-8 m at the tip in the free case):
# undamped, that ringing never converges in the step (its phase error grows as
# (omega h)^2 omega t) and leaves 1e-7 m of noise. 700 N s damps it within a few
# periods; the bending motion's axial strain rates are below 1e-8 /s, so the
# damper takes nothing measurable from it (the inextensible models have no axial
# mode at all).
AXIAL_DAMPING = 700.0
NEWTON_TOL = 1e-12  # m, the increment of the "increment" Newton (`_settings`)


@dataclass
class Case:
    name: str
    theta: tuple[float, float]
    theta_dot: tuple[float, float]
    q: tuple[float, ...]          # link 2's modal amplitudes, m (clamped-mass modes)
    tau: tuple[float, float]
    duration: float


CASES = {
    # Free motion: the elbow bent, link 1 spinning, link 2 straight and at rest
    # relative to link 1; the centrifugal field bends link 2 (about 1 mm at the tip).
    "free": Case("free", (1.5, 0.7), (4.0, 0.0), (0.0,), (0.0, 0.0), 2.0),
    # The same at half the rate: the case where an 8-mode second-order model can
    # meet 3e-7 m over 2 s (at 4 rad/s the beam's stretch, the modal truncation and
    # the dropped higher-order terms add up to 7.7e-7 m).
    "spin2": Case("spin2", (1.5, 0.7), (2.0, 0.0), (0.0,), (0.0, 0.0), 2.0),
    # Driven: from rest, straight, the elbow bent; a constant torque on joint 1
    # spins the arm up (joint 2 free: a torque step at joint 2, a moment on the
    # beam's root, excites modes 8 to 12 at 1e-5 m, which no 8-mode model follows).
    # 1 s: past 1.2 s the passive elbow's swing amplifies any difference by e
    # every 0.13 s (32 and 64 elements: 1e-9 m at 1 s, 5e-7 m at 1.8 s).
    "driven": Case("driven", (1.5, 0.7), (0.0, 0.0), (0.0,), (4.0, 0.0), 1.0),
    # benches/paper-free.toml: link 2 released from its first clamped-mass mode
    # (2 mm) while the arm turns at 0.5 rad/s. With joint 2 free the release
    # excites the coupled arm's high modes: 8 and 12 modes differ by 2e-6 m.
    "release": Case("release", (1.5, 0.0), (0.5, 0.0), (0.002,), (0.0, 0.0), 2.0),
    # Candidates for issue 30's own free case (docs/performance.md, "The issue's
    # free case"), neither of which it is: examples/free-vibration.toml's start
    # over 2 s (the links turning in opposite senses, link 1 at 0.5 rad/s and
    # link 2 at 0.2 rad/s absolute, the first mode bent by 2 mm), and the paper's
    # pose released from rest bent by 2 mm. Like "release", both excite the high
    # modes (8 and 12 modes differ by about 1e-3 m over 2 s).
    "vibration": Case("vibration", (0.0, 0.0), (0.5, -0.3), (0.002,), (0.0, 0.0), 2.0),
    "rest": Case("rest", (1.5, 0.0), (0.0, 0.0), (0.002,), (0.0, 0.0), 2.0),
}


def arm_params(path: Path = PAPER_FREE) -> ar.ArmParams:
    p, _, _, _ = ar.ArmParams.from_toml(path)
    return p


def initial_shape(p: ar.ArmParams, q: tuple[float, ...], x: np.ndarray):
    """(u, w, u', w') of link 2 at arc lengths x for the modal amplitudes q:
    the inextensible beam, u' = sqrt(1 - w'^2) - 1 integrated exactly enough
    (composite Gauss per interval)."""
    beam = ar.Beam(p.l2, p.rho_a2, p.ei2, max(len(q), 1), p.tip_mass, p.tip_inertia)
    qv = np.asarray(q, float)
    w = qv @ beam.eval(x, 0)
    dw = qv @ beam.eval(x, 1)
    gx, gw = np.polynomial.legendre.leggauss(16)
    u = np.zeros_like(x)
    for i in range(1, x.size):
        a, b = x[i - 1], x[i]
        xs = (a + b) / 2 + (b - a) / 2 * gx
        d = qv @ beam.eval(xs, 1)
        u[i] = u[i - 1] + (b - a) / 2 * gw @ (np.sqrt(1 - d**2) - 1)
    return u, w, np.sqrt(1 - dw**2) - 1, dw


def build(p: ar.ArmParams, case: Case, elements: int, axial_damping: float = AXIAL_DAMPING):
    """The Exudyn system of the arm for `case` with `elements` ANCF cable elements on
    link 2: (SystemContainer, mbs, sensor of the tip node, sensors of theta1 and the
    root slope)."""
    import exudyn as exu  # noqa: PLC0415
    from exudyn.itemInterface import (  # noqa: PLC0415
        LoadTorqueVector, MarkerBodyPosition, MarkerBodyRigid, MarkerNodePosition, NodePoint2DSlope1,
        NodeRigidBody2D, ObjectANCFCable2D, ObjectGround, ObjectJointRevolute2D, ObjectMassPoint2D,
        ObjectRigidBody2D, SensorNode)

    if p.n1:
        raise ValueError("the Exudyn reference models a rigid link 1")
    if p.hub_mass or p.hub_inertia or p.link1_tip_inertia or p.tip_inertia or p.gravity:
        raise ValueError("the Exudyn reference models the paper's arm: no hub, housing, tip inertia or gravity")
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    th1, th2 = case.theta
    w1, w2 = case.theta_dot
    th12, om = th1 + th2, w1 + w2
    e1 = np.array([math.cos(th1), math.sin(th1)])
    n1 = np.array([-e1[1], e1[0]])
    e2 = np.array([math.cos(th12), math.sin(th12)])
    n2 = np.array([-e2[1], e2[0]])
    # Link 1: a rigid body with its node at the centre of mass.
    com = p.r1 * e1
    vcom = w1 * p.r1 * n1
    nl1 = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[com[0], com[1], th1],
                                      initialVelocities=[vcom[0], vcom[1], w1]))
    ol1 = mbs.AddObject(ObjectRigidBody2D(mass=p.m1, inertia=p.i1, nodeNumber=nl1))
    og = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    mg = mbs.AddMarker(MarkerBodyPosition(bodyNumber=og, localPosition=[0, 0, 0]))
    ml1a = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ol1, localPosition=[-p.r1, 0, 0]))
    ml1b = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ol1, localPosition=[p.l1 - p.r1, 0, 0]))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[mg, ml1a]))
    # Link 2: ANCF cable elements from joint 2, reference configuration straight
    # along link 2's axis (stress-free), initial coordinates the bent shape.
    P = p.l1 * e1
    vP = w1 * p.l1 * n1
    h = p.l2 / elements
    xs = np.linspace(0.0, p.l2, elements + 1)
    u, w, du, dw = initial_shape(p, case.q, xs)
    nodes = []
    for i, x in enumerate(xs):
        ref = np.concatenate([P + x * e2, e2])
        rho = np.array([x + u[i], w[i]])
        pos = P + rho[0] * e2 + rho[1] * n2
        slope = (1 + du[i]) * e2 + dw[i] * n2
        # Rigid motion: v = v_P + om z x (pos - P); slope rate om z x slope.
        rel = pos - P
        vel = vP + om * np.array([-rel[1], rel[0]])
        sd = om * np.array([-slope[1], slope[0]])
        cur = np.concatenate([pos, slope]) - ref
        nodes.append(mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=ref.tolist(), initialCoordinates=cur.tolist(),
                                                   initialVelocities=np.concatenate([vel, sd]).tolist())))
    cables = []
    for i in range(elements):
        cables.append(mbs.AddObject(ObjectANCFCable2D(
            length=h, massPerLength=p.rho_a2, bendingStiffness=p.ei2, axialStiffness=p.ea2,
            axialDamping=axial_damping, nodeNumbers=[nodes[i], nodes[i + 1]],
            useReducedOrderIntegration=0)))
    mroot = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[0]))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[ml1b, mroot]))
    # The tip mass on the last node's position coordinates (no constraint).
    mbs.AddObject(ObjectMassPoint2D(mass=p.tip_mass, nodeNumber=nodes[-1]))
    # Joint torques: tau1 on link 1 from the ground; tau2 on link 2's root cross
    # section from link 1 (and its reaction on link 1).
    if case.tau != (0.0, 0.0):
        mr1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ol1, localPosition=[0, 0, 0]))
        mr2 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=cables[0], localPosition=[0, 0, 0]))
        mbs.AddLoad(LoadTorqueVector(markerNumber=mr1, loadVector=[0, 0, case.tau[0] - case.tau[1]]))
        mbs.AddLoad(LoadTorqueVector(markerNumber=mr2, loadVector=[0, 0, case.tau[1]]))
    tip = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                   outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    return SC, mbs, tip


def _settings(case: Case, duration: float, step: float, rho_inf: float, newton: str, tol: float):
    """Exudyn's settings for a fixed-step run, with one of two Newton iterations:

    - "full" (the converged reference): full Newton, stopped on the residual, the
      absolute tolerance four times the residual's round-off floor (`newton_floor`).
      The floor grows with the axial stiffness per element (E A / h, up to 1e9 N/m):
      below it the iteration stalls (Exudyn's default 1e-10: it cuts the step and
      drifts); above it full Newton's quadratic convergence leaves nothing
      measurable (4 and 64 times the floor: the same tip to the last digit);
    - "increment" (the peer benchmark; tol 1e-12 m): Exudyn's default modified
      Newton, stopped on the increment. At steps of 1.25e-5 s and above it gives full
      Newton's tip to 9e-11 m at a third of the cost; at 1.5625e-6 s it stops
      short (3e-7 m off), and the modified Newton on the residual stops 1e-8 to
      1e-7 m short at any step (2e-7 m between 4 and 64 times the floor).
    """
    import exudyn as exu  # noqa: PLC0415

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = int(round(duration / step))
    ti.endTime = duration
    ti.verboseMode = 0
    # A fixed step: a failed Newton stops the run instead of cutting the step.
    ti.adaptiveStep = False
    # The sparse solver: 2 to 3 times faster than dense at 32 elements.
    if newton == "full":
        ti.newton.useModifiedNewton = False
        ti.newton.residualMode = 0
        ti.newton.relativeTolerance = 1e-14
        ti.newton.absoluteTolerance = tol
    else:
        ti.newton.useModifiedNewton = True
        ti.newton.residualMode = 1
        ti.newton.relativeTolerance = tol
        ti.newton.absoluteTolerance = tol
    ti.newton.maxIterations = 25
    ti.generalizedAlpha.spectralRadius = rho_inf
    ti.generalizedAlpha.computeInitialAccelerations = True
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.parallel.numberOfThreads = 1
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = SAMPLE
    ss.show.statistics = False
    ss.show.computationTime = False
    return ss


def _solver_type(solver: str):
    import exudyn as exu  # noqa: PLC0415

    return {"alpha": exu.DynamicSolverType.GeneralizedAlpha,
            "index2": exu.DynamicSolverType.TrapezoidalIndex2}[solver]


def newton_floor(p: ar.ArmParams, case: Case, elements: int, step: float, solver: str = "index2",
                 rho_inf: float = 1.0) -> float:
    """The smallest absolute residual tolerance (factors of 2 from 1e-9) with which
    20 steps of full Newton converge: the residual's round-off floor."""
    import exudyn as exu  # noqa: PLC0415

    tol = 1e-9
    while tol < 1e-3:
        _, mbs, _ = build(p, case, elements)
        ss = _settings(case, 20 * step, step, rho_inf, "full", tol)
        exu.config.printToConsole = False
        try:
            if exu.SolveDynamic(mbs, ss, solverType=_solver_type(solver)):
                return tol
        except Exception:  # noqa: BLE001  (Exudyn raises on a failed Newton)
            pass
        finally:
            exu.config.printToConsole = True
        tol *= 2
    raise RuntimeError("no Newton tolerance below 1e-3 converges")


def simulate(p: ar.ArmParams, case: Case, elements: int, step: float, solver: str = "index2",
             rho_inf: float = 1.0, newton: str = "full", duration: float | None = None):
    """Tip trajectory of `case` (rows t every SAMPLE, tip_x, tip_y), the CPU seconds
    of the solve (process time: Exudyn's solver runs in this process) and the
    Newton tolerance used (`_settings`: "full" or "increment")."""
    import exudyn as exu  # noqa: PLC0415

    duration = duration or case.duration
    tol = 4 * newton_floor(p, case, elements, step, solver, rho_inf) if newton == "full" else NEWTON_TOL
    _, mbs, tip = build(p, case, elements)
    ss = _settings(case, duration, step, rho_inf, newton, tol)
    c0 = time.process_time()
    ok = exu.SolveDynamic(mbs, ss, solverType=_solver_type(solver))
    cpu = time.process_time() - c0
    if not ok:
        raise RuntimeError(f"Exudyn did not solve ({elements} elements, step {step})")
    data = mbs.GetSensorStoredData(tip)
    # Keep the samples on the SAMPLE grid (Exudyn may add the last step's row).
    t = data[:, 0]
    k = np.round(t / SAMPLE)
    keep = np.abs(t - k * SAMPLE) < 1e-9
    t, xy = k[keep] * SAMPLE, data[keep, 1:3]
    _, first = np.unique(t, return_index=True)
    return np.column_stack([t[first], xy[first]]), cpu, tol


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("run", "converge"):
        s = sub.add_parser(name)
        s.add_argument("--case", default="free", choices=sorted(CASES))
        s.add_argument("--solver", default="index2", choices=["alpha", "index2"],
                       help="index2: Exudyn's trapezoidal rule, velocity-level constraints, no numerical "
                            "damping (default); alpha: generalised-alpha, index 3, --rho-inf < 1")
        s.add_argument("--rho-inf", type=float, default=1.0)
        s.add_argument("--newton", default="full", choices=["full", "increment"],
                       help="full: full Newton on the residual (the reference); increment: modified Newton "
                            "stopped on a 1e-12 m increment (faster; accurate at steps >= 1.25e-5 s)")
        s.add_argument("--duration", type=float, default=None)
    r = sub.choices["run"]
    r.add_argument("--elements", type=int, default=8)
    r.add_argument("--step", type=float, default=1e-4)
    r.add_argument("--out", default=None)
    c = sub.choices["converge"]
    c.add_argument("--elements", default="16,32,64",
                   help="element counts halving the element length, at the --element-step")
    c.add_argument("--element-step", type=float, default=1.25e-5)
    c.add_argument("--steps", default="2.5e-5,1.25e-5,6.25e-6,3.125e-6,1.5625e-6",
                   help="steps halved at the middle element count (the reference is the last)")
    c.add_argument("--out", default=str(ROOT / "out" / "axial"))
    args = ap.parse_args(argv)
    p = arm_params()
    case = CASES[args.case]
    if args.cmd == "run":
        tr, cpu, tol = simulate(p, case, args.elements, args.step, args.solver, args.rho_inf, args.newton,
                                duration=args.duration)
        print(f"{args.case}: {args.elements} elements, step {args.step:g} s: {cpu:.2f} s CPU, "
              f"tip at the end {tr[-1, 1]:.12f} {tr[-1, 2]:.12f}")
        if args.out:
            np.savetxt(args.out, tr, delimiter=",", header="t,tip_x,tip_y", comments="", fmt="%.17g")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    elements = [int(x) for x in args.elements.split(",")]
    steps = [float(x) for x in args.steps.split(",")]
    el_ref = elements[len(elements) // 2] if len(elements) > 2 else elements[-1]
    # Two sequences: the element length halved at a fine step (ANCF's cubic
    # interpolation converges as h^4), then the step halved at the middle element
    # count (the trapezoidal rule converges as dt^2). The spatial and temporal
    # errors add, each measured by its sequence's last change.
    runs: dict[tuple[int, float], np.ndarray] = {}
    rows = []

    def level(el: int, st: float, prev: tuple[int, float] | None, sequence: str):
        path = out / f"exudyn-{case.name}-{el}-{st:g}.csv"
        meta = path.with_suffix(".json")
        if path.exists():
            tr = np.loadtxt(path, delimiter=",", skiprows=1)
            m = json.loads(meta.read_text()) if meta.exists() else {}
            cpu, tol = m.get("cpu_s"), m.get("newton_tol")
        else:
            tr, cpu, tol = simulate(p, case, el, st, args.solver, args.rho_inf, args.newton, duration=args.duration)
            np.savetxt(path, tr, delimiter=",", header="t,tip_x,tip_y", comments="", fmt="%.17g")
            meta.write_text(json.dumps({"cpu_s": cpu, "newton": args.newton, "newton_tol": tol}))
        runs[(el, st)] = tr
        change = None if prev is None else float(np.hypot(*(tr[:, 1:] - runs[prev][:, 1:]).T).max())
        rows.append({"sequence": sequence, "elements": el, "step": st, "newton": args.newton, "newton_tol": tol,
                     "cpu_s": cpu,
                     "change_m": change})
        shown = "-" if change is None else f"{change:.3e}"
        cpu_s = "cached" if cpu is None else f"{cpu:8.2f} s"
        print(f"{sequence:9s} {el:4d} elements  step {st:9.4g} s  CPU {cpu_s}  change {shown} m", flush=True)
        return change

    prev = None
    for el in elements:
        level(el, args.element_step, prev, "elements")
        prev = (el, args.element_step)
    prev = None
    for st in steps:
        level(el_ref, st, prev, "step")
        prev = (el_ref, st)
    st_change = rows[-1]["change_m"]
    # The reference: the finest step at the largest element count, its change from
    # the middle count at that step being the element check at the finest step.
    final = (elements[-1], steps[-1])
    el_change = level(*final, prev, "final") if final != prev else 0.0
    converged = st_change is not None and el_change + st_change < CONVERGED
    print(f"converged to {CONVERGED:g} m: {converged} (last step change {st_change:.2e}, "
          f"elements at the finest step {el_change:.2e})")
    np.savetxt(out / f"exudyn-{case.name}.csv", runs[final], delimiter=",", header="t,tip_x,tip_y", comments="",
               fmt="%.17g")
    (out / f"exudyn-{case.name}-convergence.json").write_text(json.dumps(
        {"rows": rows, "reference": {"elements": final[0], "step": final[1]}, "converged": converged}, indent=1))
    return 0 if converged else 1


if __name__ == "__main__":
    sys.exit(main())
