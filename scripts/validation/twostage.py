"""The two-stage Quanser 2DSFL (both strips flexible) against flexarm
(docs/validation.md, sections 8-11).

Comparison 1: the ringing frequencies of both measured deflection angles (th12,
th22) after every transition of the FSF and PSF runs (Quanser 2011) and CTU's FSF
window (2026), against the model's frequencies: the closed loop with the rig's
LQR (FSF: full state, PSF: hub angle and rate) on the model linearised, and for
orientation the hubs locked and free.

Comparison 2: (a) replay: both hubs driven along the measured th11, th21 by stiff
servos (controller.kind = "servo", the angle file in a temporary directory), both
model deflection angles through the rig's 2 Hz filter against th12, th22: NRMS,
correlation, first peak after each transition; (b) closed loop: the rig's LQR as
controller.kind = "state-space" at 500 Hz with the current through [actuator],
the hub responses against th11, th21 and the currents against Im1, Im2.

Comparison 3 (--sensitivity): the figures' sensitivity to the motor-2 housing's
inertia (where it turns), J12 against J12_cad, the gauge positions, the density and
the clamp length.

Usage: python scripts/validation/twostage.py [--json out.json] [--plot-dir docs/figures/validation]
       [--quick] (comparison 1 and the FSF run only) [--sensitivity]
Reads the data from ../shared/validation/quanser-2dsfl/ (or $FLEXARM_VALIDATION_DIR).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quanser_2dsfl as q  # noqa: E402

RUNS = {"fsf": "quanser2011_twostage/fsf.csv", "psf": "quanser2011_twostage/psf.csv",
        "ctu_fsf": "ctu2026_twostage_lqr/fsf_window.csv"}
#: The law of each run: "fsf" full-state LQR, "psf" hub angle and rate only.
LAW = {"fsf": "fsf", "psf": "psf", "ctu_fsf": "fsf"}
RATE_HZ = 500.0
#: The ringing window: from this long after a transition's ramp ends to the next
#: transition's start (the forced response of the ramp left out).
WINDOW_DELAY = 0.5
#: Current limits (A). Motor 1: the rig models' 0.94 A (never reached: |Im1| <= 0.77 A).
#: Motor 2: the 2011 PSF run commands up to 1.18 A, above 0.94, so the limit of
#: those runs is not 0.94; set above every measured current (an assumption).
CURRENT_LIMIT = (0.94, 1.5)
#: The replay's servos: critically damped at 30 Hz on each hub's own inertia
#: (J11; motor 2's hub_inertia), sampled at 2 kHz, as stage 1's (section 4).
SERVO_HZ = 30.0
SERVO_RATE_HZ = 2000.0
SMOOTH_HZ = 20.0
#: Section 3's FITTED tip-body inertia of stage 1 (J_tip about the strip's tip).
J_TIP_FITTED = 0.083


def transitions(run: dict) -> list[dict]:
    """The reference's ramps of both stages, in time order: stage, start and end
    index."""
    out = []
    for stage, key in ((1, "th11_ref"), (2, "th21_ref")):
        ch = np.nonzero(np.abs(np.diff(run[key])) > 1e-12)[0]
        groups, g = [], [ch[0]]
        for c in ch[1:]:
            if c - g[-1] > 5:
                groups.append(g)
                g = [c]
            else:
                g.append(c)
        groups.append(g)
        for g in groups:
            out.append({"stage": stage, "i0": int(g[0]), "i1": int(g[-1] + 1),
                        "step": float(run[key][g[-1] + 1] - run[key][g[0]])})
    out.sort(key=lambda x: x["i0"])
    return out


def ringing(run: dict, tr: list[dict]) -> list[dict]:
    """Comparison 1, measured: per transition, the frequency of th12 and th22 in
    the window from WINDOW_DELAY after the ramp's end to the next transition,
    about the window's mean: zero crossings (hysteresis 0.3 standard deviations)
    and a damped-sine fit."""
    t = run["t"]
    dt = t[1] - t[0]
    rows = []
    for k, x in enumerate(tr):
        a = x["i1"] + int(round(WINDOW_DELAY / dt))
        b = tr[k + 1]["i0"] if k + 1 < len(tr) else len(t)
        if b - a < int(0.8 / dt):
            continue
        row = {"stage": x["stage"], "t_start": float(t[x["i0"]]), "window": [float(t[a]), float(t[b - 1])]}
        for name in ("th12", "th22"):
            y = run[name][a:b] - run[name][a:b].mean()
            fz, n = q.zero_crossing_frequency(t[a:b], y, threshold=0.3 * float(np.std(y)))
            fit = q.damped_sine_fit(t[a:b], y, fz if np.isfinite(fz) else 2.0)
            row[name] = {"f_zero_hz": fz, "crossings": n, "f_fit_hz": fit["f"], "zeta_fit": fit["zeta"],
                         "fit_residual": fit["rms_residual"] / fit["rms"] if fit["rms"] else float("nan"),
                         "rms_deg": float(np.degrees(np.std(y)))}
        rows.append(row)
    return rows


def scenario(p: dict, overrides: dict | None = None, **kw) -> dict:
    o = dict(overrides or {})
    mapping = {k: o[k] for k in ("j_tip", "housing", "density", "e_scale", "clamp") if k in o}
    gp = o.get("gauge_positions", (0.0, 0.0))
    return q.twostage_scenario(p, gauge_positions=gp, **mapping, **kw)


def model_of(sc: dict):
    import flexarm

    return flexarm.Model(flexarm.Scenario.from_toml(q.to_toml(sc)))


def open_loop_frequencies(sc: dict) -> dict:
    """The first three flexible modes at elbow 0, hubs locked / free (with the
    joint friction B11, B21 of the scenario)."""
    m = model_of(sc)
    d = m.dof
    out = {}
    for name, locked in (("locked", (True, True)), ("free", (False, False)),
                         ("joint1_locked", (True, False)), ("joint2_locked", (False, True))):
        lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=locked)
        out[name] = {"f_hz": [float(v) for v in lin["frequencies_hz"][:3]],
                     "zeta": [float(v) for v in lin["damping_ratios"][:3]]}
    return out


def gauge_rows(sc: dict) -> np.ndarray:
    """The gauge angles' linear maps from a = [theta, q] (rows: link 1's gauge,
    link 2's), read from flexarm's own sensors at unit modal coordinates (both
    sensors are linear in q)."""
    import flexarm

    s = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(sc)))
    d = flexarm.Model(flexarm.Scenario.from_toml(q.to_toml(sc))).dof
    rows = np.zeros((2, d))
    for k in range(2, d):
        a = np.zeros(d)
        a[k] = 1e-3
        s.reset(a=a, a_dot=np.zeros(d))
        sen = s.sensors()
        rows[1, k] = sen.strain_gauge_angle / 1e-3
        g1 = getattr(sen, "link1_strain_gauge_angle", None)
        rows[0, k] = np.nan if g1 is None else g1 / 1e-3
    return rows


def lqr_gains(p: dict, law: str) -> tuple[np.ndarray, np.ndarray]:
    c = p["controller_quanser_lqr"]
    k1, k2 = np.asarray(c["K1"], dtype=float), np.asarray(c["K2"], dtype=float)
    if law == "psf":
        k1, k2 = k1 * [1, 0, 1, 0], k2 * [1, 0, 1, 0]
    return k1, k2


def discrete_filter(wc: float = q.FILTER_WC, zeta: float = q.FILTER_ZETA, T: float = 1.0 / RATE_HZ):
    """The deflection filter's states [y_f, y_f_dot] discretised for an input held
    over T: z+ = Af z + Bf g."""
    from scipy.linalg import expm

    a = np.array([[0.0, 1.0], [-wc * wc, -2.0 * zeta * wc]])
    b = np.array([0.0, wc * wc])
    big = np.zeros((3, 3))
    big[:2, :2], big[:2, 2] = a * T, b * T
    e = expm(big)
    return e[:2, :2], e[:2, 2]


def closed_loop_linear(sc: dict, p: dict, law: str) -> dict:
    """The loop the rig runs, linearised at rest at elbow 0 and assembled here:
    the continuous plant of Model.linearize (joint friction in it), held over the
    500 Hz period (exact ZOH), the two deflection filters (their value at a sample
    the state before that sample's input, as flexarm's state-space law), the LQR
    current times Ktg. Frequencies and damping ratios from ln(mu) / T."""
    from scipy.linalg import expm

    m = model_of(sc)
    d = m.dof
    lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
    A, B = np.asarray(lin["A"]), np.asarray(lin["B"])
    T = 1.0 / RATE_HZ
    n = A.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n], big[:n, n:] = A * T, B * T
    e = expm(big)
    Ad, Bd = e[:n, :n], e[:n, n:]
    G = gauge_rows(sc)
    Af, Bf = discrete_filter()
    k1, k2 = lqr_gains(p, law)
    ktg = [p["drive1"]["Ktg_Nm_A"]["value"], p["drive2"]["Ktg_Nm_A"]["value"]]
    # X = [x (n), z1 (2), z2 (2)]; tau_j = -Ktg_j K_j [theta_j, z_j0, theta_j_dot, z_j1].
    N = n + 4
    F = np.zeros((2, N))
    for j, (k, kt) in enumerate(((k1, ktg[0]), (k2, ktg[1]))):
        F[j, j] = -kt * k[0]
        F[j, d + j] = -kt * k[2]
        F[j, n + 2 * j] = -kt * k[1]
        F[j, n + 2 * j + 1] = -kt * k[3]
    M = np.zeros((N, N))
    M[:n, :] = Bd @ F
    M[:n, :n] += Ad
    needs1 = bool(k1[1] or k1[3])
    if needs1 and not np.all(np.isfinite(G[0])):
        return {"available": False, "reason": "link 1's gauge angle is not a flexarm sensor in this build"}
    G = np.nan_to_num(G)
    for j in range(2):
        M[n + 2 * j:n + 2 * j + 2, n + 2 * j:n + 2 * j + 2] = Af
        M[n + 2 * j:n + 2 * j + 2, :d] += np.outer(Bf, G[j])
    mu = np.linalg.eigvals(M)
    lam = np.log(mu.astype(complex)) / T
    osc = [(abs(v) / (2 * np.pi), -v.real / abs(v)) for v in lam if v.imag > 1e-9]
    osc.sort()
    return {"available": True, "spectral_radius": float(np.abs(mu).max()),
            "f_hz": [float(f) for f, _ in osc[:4]], "zeta": [float(z) for _, z in osc[:4]]}


def closed_loop_sampled_map(sc: dict, p: dict, law: str, tmp: Path) -> dict:
    """The same loop through flexarm's own Simulator.linearize() (the map over one
    control period, central differences of the simulator's step), with the LQR as
    controller.kind = "state-space". Its state is the plant's only: the
    state-space law's filter states are not in it (docs/scenario.md)."""
    import flexarm

    s = dict(sc)
    s.update(state_space_law(p, law, reference=None))
    s["sim"] = {"duration": 1.0}
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(s)))
    sim.step()
    d = flexarm.Model(flexarm.Scenario.from_toml(q.to_toml(s))).dof
    sim.reset(a=np.zeros(d), a_dot=np.zeros(d))
    lin = sim.linearize()
    return {"kind": lin["kind"], "spectral_radius": float(lin["spectral_radius"]),
            "f_hz": [float(v) for v in lin["frequencies_hz"][:4]], "zeta": [float(v) for v in lin["damping_ratios"][:4]],
            "frozen": list(lin["frozen"])}


def state_space_law(p: dict, law: str, reference: str | None) -> dict:
    """[actuator] and [controller] of the rig's LQR, Im_j = -K_j (X_j - X_j_ref),
    X_j = [hub angle, filtered deflection angle, hub rate, filtered deflection
    rate], X_j_ref = [reference, 0, 0, 0], stages decoupled; PSF: K_j * [1, 0, 1, 0]."""
    k1, k2 = lqr_gains(p, law)
    if law == "psf":
        inputs = ["theta1", "theta1_dot", "ref_theta1", "theta2", "theta2_dot", "ref_theta2"]
        d = [[-k1[0], -k1[2], k1[0], 0, 0, 0], [0, 0, 0, -k2[0], -k2[2], k2[0]]]
    else:
        inputs = ["theta1", "gauge1_filtered", "theta1_dot", "gauge1_rate_filtered", "ref_theta1",
                  "theta2", "gauge_filtered", "theta2_dot", "gauge_rate_filtered", "ref_theta2"]
        d = [list(-k1) + [k1[0]] + [0] * 5, [0] * 5 + list(-k2) + [k2[0]]]
    if reference is None:
        inputs = [("zero" if x.startswith("ref_") else x) for x in inputs]
    ss = {"a": [], "b": [], "c": [[], []], "d": [[float(v) for v in r] for r in d], "inputs": inputs, "joints": [1, 2]}
    if reference is not None:
        ss["reference"] = reference
    return {"actuator": {"torque_constant": [p["drive1"]["Ktg_Nm_A"]["value"], p["drive2"]["Ktg_Nm_A"]["value"]],
                         "current_limit": list(CURRENT_LIMIT)},
            "controller": {"kind": "state-space", "rate_hz": RATE_HZ, "state_space": ss}}
