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
       [--quick] (no flexarm time runs: the linear ones only, seconds) [--sensitivity]
       [--runs fsf,psf,ctu_fsf] (the runs of flexarm's time runs)
Reads the data from the directory $FLEXARM_VALIDATION_DIR names (docs/validation.md).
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
#: Current limits (A). Motor 1: the rig models' 0.94 A (never reached: measured |Im1| <= 0.755 A,
#: commanded <= 0.770 A).
#: Motor 2: the 2011 PSF run commands up to 1.18 A, above 0.94, so the limit of
#: those runs is not 0.94; set above every measured current (an assumption).
CURRENT_LIMIT = (0.94, 1.5)
#: The replay's servos: critically damped at 30 Hz on each hub's own inertia
#: (J11; motor 2's hub_inertia), sampled at 2 kHz, as stage 1's (section 4).
SERVO_HZ = 30.0
SERVO_RATE_HZ = 2000.0
#: The 2011 runs' th12 reads exactly 0 until 1.004 s (the gauge's channel not yet
#: live, while th22 rings from 0.2 s): their metrics, and the ringing windows, start
#: after this (the first transition, at 0 s, is left out).
SKIP = {"fsf": 1.5, "psf": 1.5, "ctu_fsf": 0.0}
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


def ringing(run: dict, tr: list[dict], skip: float = 0.0) -> list[dict]:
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
        if b - a < int(0.8 / dt) or t[a] < skip:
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


def link1_tip_slopes(sc: dict) -> np.ndarray:
    """psi_i'(l1), link 1's modes' slopes at its tip, from flexarm's own tip
    position: with theta = (0, pi/2) and link 2 straight, tip_x = l1 - l2 sin(s),
    s = psi'(l1).q1, so d tip_x / d q1_i = -l2 psi_i'(l1) (central differences,
    1e-6 m)."""
    import flexarm

    sim = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(sc)))
    n1, l2 = sc["arm"]["link1"]["modes"], sc["arm"]["link2"]["length"]
    d = 2 + n1 + sc["arm"]["link2"]["modes"]
    out = np.zeros(n1)
    h = 1e-6
    for i in range(n1):
        x = []
        for sgn in (1.0, -1.0):
            a = np.zeros(d)
            a[1], a[2 + i] = np.pi / 2, sgn * h
            sim.reset(a=a, a_dot=np.zeros(d))
            x.append(sim.sensors().tip[0])
        out[i] = -(x[0] - x[1]) / (2 * h) / l2
    return out


def housing_on_link1(p: dict, overrides: dict | None = None, **kw) -> tuple:
    """The linearised plant (A, B) at rest at elbow 0 with motor 2's housing
    turning with link 1's tip slope, as it does on the rig, built without flexarm's
    `arm.link1.tip_inertia` (which it predates; test_twostage.py checks the two
    agree): its hub_inertia turns with link 2. Assembled here from flexarm's own
    matrices of the nominal ("hub") mapping, whose clamped-mass modes of link 1
    carry the housing's inertia at the tip, as the rig's do: the hub inertia's
    kinetic energy 1/2 J_h (e.a_dot)^2, e = [1, 1, psi'(l1), 0], becomes the
    housing's 1/2 J_h (e_s.a_dot)^2, e_s = [1, 0, psi'(l1), 0], for the housing's
    part J_h of hub_inertia (J21 stays with link 2): M gains J_h (e_s e_s^T -
    e e^T); K, D and the input map are unchanged (M A21, M A22, M B). Returns
    A, B, the scenario dict and (M, K, D)."""
    o = {**(overrides or {}), "housing": "hub"}
    sc = scenario(p, o, **kw)
    m = model_of(sc)
    d = m.dof
    M = np.asarray(m.mass_matrix(np.zeros(d)))
    jh = q.twostage_mapping(p, **{k: o[k] for k in ("j_tip", "density", "e_scale", "clamp") if k in o})["housing_inertia"]
    n1 = sc["arm"]["link1"]["modes"]
    e = np.zeros(d)
    e[0], e[1], e[2:2 + n1] = 1.0, 1.0, link1_tip_slopes(sc)
    es = e.copy()
    es[1] = 0.0
    Mt = M + jh * (np.outer(es, es) - np.outer(e, e))
    lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
    A, B = np.asarray(lin["A"]), np.asarray(lin["B"])
    K, D, S = -M @ A[d:, :d], -M @ A[d:, d:], M @ B[d:]
    At = np.zeros_like(A)
    At[:d, d:] = np.eye(d)
    At[d:, :d], At[d:, d:] = -np.linalg.solve(Mt, K), -np.linalg.solve(Mt, D)
    Bt = np.zeros_like(B)
    Bt[d:] = np.linalg.solve(Mt, S)
    return At, Bt, sc, (Mt, K, D)


def plant_frequencies(mkd: tuple, locked: tuple[bool, bool]) -> dict:
    """Frequencies (Hz) and damping ratios of M a'' + D a' + K a = 0 with the
    locked joints' rows and columns removed."""
    M, K, D = mkd
    d = M.shape[0]
    keep = [i for i in range(d) if not (i < 2 and locked[i])]
    ix = np.ix_(keep, keep)
    n = len(keep)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n], A[n:, n:] = -np.linalg.solve(M[ix], K[ix]), -np.linalg.solve(M[ix], D[ix])
    lam = np.linalg.eigvals(A)
    osc = sorted((abs(v) / (2 * np.pi), -v.real / abs(v)) for v in lam if v.imag > 1e-9)
    return {"f_hz": [float(f) for f, _ in osc[:3]], "zeta": [float(z) for _, z in osc[:3]]}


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


def closed_loop_linear(sc: dict, p: dict, law: str, plant: tuple[np.ndarray, np.ndarray] | None = None,
                       rate_filter: bool = False, delay_periods: int = 0, delay_fraction: float = 0.0) -> dict:
    """The loop the rig runs, linearised at rest at elbow 0 and assembled here:
    the continuous plant of Model.linearize (joint friction in it), held over the
    500 Hz period (exact ZOH), the two deflection filters (their value at a sample
    the state before that sample's input, as flexarm's state-space law), the LQR
    current times Ktg. `rate_filter`: the law reads the hub rates through the rig's
    40 Hz filter on the hub angles (the same discretisation and one-period lag,
    flexarm's `theta1_dot_filtered` and `[sensors.joint_rate]`'s "difference");
    `delay_periods`: the current applied that many periods after its sample
    (`actuator.delay_periods`), and `delay_fraction` (0 <= f < 1) of a period more
    (exact: the held current switches f T into the period; flexarm's delay is whole
    periods only). Frequencies and damping ratios from ln(mu) / T."""
    from scipy.linalg import expm

    if plant is None:
        m = model_of(sc)
        d = m.dof
        lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
        A, B = np.asarray(lin["A"]), np.asarray(lin["B"])
    else:
        A, B = plant
        d = A.shape[0] // 2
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
    # X = [x (n), z1 (2), z2 (2), (w1 (2), w2 (2): with the rate filter),
    # (u[k-1] .. u[k-delay], 2 each)]; tau_j = -Ktg_j K_j [theta_j, z_j0, rate_j,
    # z_j1], rate_j the true theta_j_dot or w_j1, the 40 Hz filter's rate state.
    nw = 4 if rate_filter else 0
    nd = int(delay_periods)
    frac = float(delay_fraction)
    if not 0.0 <= frac < 1.0:
        raise ValueError(f"delay_fraction: 0 <= f < 1, not {frac!r}")
    # the delay line holds u[k-1] .. u[k-m]
    m_line = nd + (1 if frac > 0 else 0)
    iu = n + 4 + nw
    N = iu + 2 * m_line
    F = np.zeros((2, N))
    for j, (k, kt) in enumerate(((k1, ktg[0]), (k2, ktg[1]))):
        F[j, j] = -kt * k[0]
        F[j, (n + 4 + 2 * j + 1) if rate_filter else (d + j)] = -kt * k[2]
        F[j, n + 2 * j] = -kt * k[1]
        F[j, n + 2 * j + 1] = -kt * k[3]
    M = np.zeros((N, N))
    if frac > 0:
        # within a period the plant holds u[k-nd-1] for f T, then u[k-nd]
        def held(tau: float) -> tuple[np.ndarray, np.ndarray]:
            bg = np.zeros((n + 2, n + 2))
            bg[:n, :n], bg[:n, n:] = A * tau, B * tau
            ee = expm(bg)
            return ee[:n, :n], ee[:n, n:]
        a_new, g_new = held((1.0 - frac) * T)
        _, g_old = held(frac * T)
        g_old = a_new @ g_old
    else:
        g_new, g_old = Bd, None
    if nd == 0:
        M[:n, :] = g_new @ F
    else:
        # the plant takes command u[k-nd] from the delay line
        M[:n, iu + 2 * (nd - 1):iu + 2 * nd] = g_new
    if g_old is not None:
        M[:n, iu + 2 * nd:iu + 2 * nd + 2] = g_old
    if m_line:
        # the newest command enters the delay line, the others move down it
        M[iu:iu + 2, :] += F
        for i in range(1, m_line):
            M[iu + 2 * i:iu + 2 * i + 2, iu + 2 * i - 2:iu + 2 * i] = np.eye(2)
    M[:n, :n] += Ad
    if rate_filter:
        Ar, Br = discrete_filter(2.0 * np.pi * q.RATE_FILTER_HZ, q.RATE_FILTER_ZETA, T)
        for j in range(2):
            M[n + 4 + 2 * j:n + 6 + 2 * j, n + 4 + 2 * j:n + 6 + 2 * j] = Ar
            M[n + 4 + 2 * j:n + 6 + 2 * j, j] += Br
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
            "f_hz": [float(f) for f, _ in osc[:4]], "zeta": [float(z) for _, z in osc[:4]],
            "all": [(float(f), float(z)) for f, z in osc]}


def closed_loop_sampled_map(sc: dict, p: dict, law: str, rate: str = "true") -> dict:
    """The same loop through flexarm's own Simulator.linearize() (the map over one
    control period by central differences of the simulator's step) with the LQR
    as controller.kind = "state-space", at rest at elbow 0 (t = 0), the law's
    filter states in its state (docs/scenario.md); the poles of the filters the law
    does not read (2 Hz and 40 Hz, zeta 0.9) are left out. Tight tolerances
    (rtol 1e-11, atol 1e-14): at the defaults (1e-8, and atol's) the differences
    of the step are integration noise for this 12-coordinate arm (found on the
    way: spectral radius 86 instead of 1 after a step and a reset)."""
    import flexarm

    s = dict(sc)
    s.update(state_space_law(p, law, reference=None, rate=rate))
    s["sim"] = {"duration": 1.0, "rtol": 1e-11, "atol": 1e-14}
    lin = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(s))).linearize()
    pairs = sorted((f, z) for f, z in zip(lin["frequencies_hz"], lin["damping_ratios"])
                   if not (abs(z - q.FILTER_ZETA) < 1e-6 and min(abs(f - 2.0), abs(f - 40.0)) < 1e-6))
    return {"kind": lin["kind"], "spectral_radius": float(lin["spectral_radius"]),
            "f_hz": [float(f) for f, _ in pairs[:4]], "zeta": [float(z) for _, z in pairs[:4]],
            "frozen": list(lin["frozen"]), "all": [(float(f), float(z)) for f, z in pairs]}


def state_space_law(p: dict, law: str, reference: str | None, rate: str = "true") -> dict:
    """[actuator] and [controller] of the rig's LQR, Im_j = -K_j (X_j - X_j_ref),
    X_j = [hub angle, filtered deflection angle, hub rate, filtered deflection
    rate], X_j_ref = [reference, 0, 0, 0], stages decoupled; PSF: K_j * [1, 0, 1, 0].
    `rate`: "true" the law reads the true hub rates (sections 8-12), "filtered" the
    hub angles through the rig's 40 Hz filter (`theta1_dot_filtered`, in the law's
    state, so that `Simulator.linearize()` has it: section 13)."""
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
    if rate == "filtered":
        inputs = [(x + "_filtered" if x in ("theta1_dot", "theta2_dot") else x) for x in inputs]
    elif rate != "true":
        raise ValueError(f"rate: \"true\" or \"filtered\", not {rate!r}")
    ss = {"a": [], "b": [], "c": [[], []], "d": [[float(v) for v in r] for r in d], "inputs": inputs, "joints": [1, 2]}
    if reference is not None:
        ss["reference"] = reference
    return {"actuator": {"torque_constant": [p["drive1"]["Ktg_Nm_A"]["value"], p["drive2"]["Ktg_Nm_A"]["value"]],
                         "current_limit": list(CURRENT_LIMIT)},
            "controller": {"kind": "state-space", "rate_hz": RATE_HZ, "state_space": ss}}


#: The loop's current limits as the data's README gives them (A): 0.94 A on both
#: motors (the rig's Simulink models). The 2011 PSF run's measured motor-2 current
#: exceeds it (1.12 A), so its amplifier did not clip there (CURRENT_LIMIT above
#: keeps 1.5 A on motor 2 for that reason; section 13 runs both).
README_CURRENT_LIMIT = (0.94, 0.94)


def rig_loop(p: dict, law: str, reference: str | None, delay_periods: int = 0,
             current_limit: tuple[float, float] = README_CURRENT_LIMIT) -> dict:
    """The rig's LQR behind flexarm's sensor and actuator chains
    (`quanser_2dsfl.rig_chains`): the law reads the hub encoders' counts and the
    counts differenced through the 40 Hz filter (`[sensors.joint_rate]`) as its
    `theta_j`, `theta_j_dot`, and its current goes through `[actuator]` (Ktg, the
    limit, `delay_periods`). flexarm has one encoder resolution for both joints:
    joint 2's 3.068e-5 rad (the coarser; joint 1's is 1.534e-5, section 13)."""
    d = state_space_law(p, law, reference)
    ch = q.rig_chains(p, resolution=q.hub_resolution(p, "drive2"),
                      torque_constant=d["actuator"]["torque_constant"], current_limit=list(current_limit),
                      delay_periods=delay_periods)
    d.update(ch)
    return d


def write_angles(path: Path, t: np.ndarray, th1: np.ndarray, th2: np.ndarray) -> None:
    with open(path, "w") as f:
        f.write("t,theta1,theta2\n")
        for tk, a, b in zip(t, th1, th2):
            f.write(f"{float(tk)!r},{float(a)!r},{float(b)!r}\n")


def log_signals(log: dict, t: np.ndarray, ktg: list[float]) -> dict:
    ts = np.asarray(log["t"])
    th = np.asarray(log["theta"])
    tau = np.asarray(log["tau"])
    g2 = np.interp(t, ts, np.asarray(log["strain_gauge_angle"]))
    g1 = np.interp(t, ts, np.asarray(log["link1_strain_gauge_angle"])) if "link1_strain_gauge_angle" in log else None
    dt = t[1] - t[0]
    return {"hub1": np.interp(t, ts, th[:, 0]), "hub2": np.interp(t, ts, th[:, 1]),
            "gauge1": g1, "gauge2": g2,
            "gauge1_filtered": None if g1 is None else q.deflection_filter(g1, dt),
            "gauge2_filtered": q.deflection_filter(g2, dt),
            "current1": np.interp(t, ts, tau[:, 0]) / ktg[0], "current2": np.interp(t, ts, tau[:, 1]) / ktg[1]}


def replay_run(sc: dict, run: dict, tmp: Path, tag: str, j21: float) -> dict:
    """Both hubs along the measured th11, th21 (smoothed, zero phase, 20 Hz) by
    the servo at 2 kHz, critically damped at 30 Hz on J11 (joint 1) and on motor
    2's rotor J21 (joint 2: on the housing's inertia of the nominal mapping the
    gains make the sampled servo diverge, because the relative angle theta2 reacts
    on link 1's tip, which has little rotary inertia of its own in the model); the
    model's gauge angles through the rig's filter."""
    import flexarm
    from scipy import signal

    t = run["t"]
    dt = t[1] - t[0]
    b, a = signal.butter(4, SMOOTH_HZ, fs=1.0 / dt)
    r1, r2 = signal.filtfilt(b, a, run["th11"]), signal.filtfilt(b, a, run["th21"])
    path = tmp / f"{tag}_angles.csv"
    write_angles(path, t, r1, r2)
    w = 2 * np.pi * SERVO_HZ
    j = [sc["arm"]["link1"]["inertia"], j21]
    s = dict(sc)
    s["controller"] = {"kind": "servo", "rate_hz": SERVO_RATE_HZ,
                       "servo": {"reference": str(path), "stiffness": [ji * w * w for ji in j],
                                 "damping": [2.0 * ji * w for ji in j]}}
    n = sc["arm"]["link1"]["modes"] + sc["arm"]["link2"]["modes"]
    s["initial"] = {"theta": [float(r1[0]), float(r2[0])],
                    "theta_dot": [float((r1[1] - r1[0]) / dt), float((r2[1] - r2[0]) / dt)], "q": [0.0] * n}
    s["sim"] = {"duration": float(t[-1]), "log_rate_hz": 1.0 / dt}
    log = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(s))).run()
    out = log_signals(log, t, [1.0, 1.0])
    out["reference1"], out["reference2"] = r1, r2
    return out


def closed_loop_run(sc: dict, p: dict, run: dict, law: str, tmp: Path, tag: str, chains: dict | None = None) -> dict:
    """The rig's LQR (law "fsf" or "psf") as controller.kind = "state-space" at
    500 Hz on the model, the reference columns th11_ref, th21_ref as its angle
    file; the plant starts at rest at the first measured hub angles. `chains`:
    keyword arguments of `rig_loop` (the law behind the sensor and actuator
    chains, section 13); None: the true hub angles and rates (sections 10-12)."""
    import flexarm

    t = run["t"]
    path = tmp / f"{tag}_ref.csv"
    write_angles(path, t, run["th11_ref"], run["th21_ref"])
    s = dict(sc)
    if chains is None:
        s.update(state_space_law(p, law, reference=str(path)))
    else:
        s.update(rig_loop(p, law, reference=str(path), **chains))
    s["initial"] = {"theta": [float(run["th11"][0]), float(run["th21"][0])]}
    s["sim"] = {"duration": float(t[-1]), "log_rate_hz": 1.0 / (t[1] - t[0])}
    log = flexarm.Simulator(flexarm.Scenario.from_toml(q.to_toml(s))).run()
    return log_signals(log, t, s["actuator"]["torque_constant"])


def first_peak(t: np.ndarray, y: np.ndarray, i0: int, span: float = 1.5) -> tuple[float, float]:
    """The first extremum after index i0 of at least half the largest within
    `span` s, about the value at i0: (value, time after i0)."""
    dt = t[1] - t[0]
    w = y[i0:min(len(y), i0 + int(span / dt))] - y[i0]
    big = 0.5 * np.abs(w).max()
    dw = np.diff(w)
    for k in range(1, len(w) - 1):
        if abs(w[k]) >= big and dw[k - 1] * dw[k] <= 0 and abs(w[k]) >= abs(w[k - 1]):
            return float(w[k]), float(k * dt)
    k = int(np.argmax(np.abs(w)))
    return float(w[k]), float(k * dt)


def deflection_metrics(run: dict, sim: dict, tr: list[dict], skip: float = 0.0) -> dict:
    """NRMS (RMS of the difference over the RMS of the measured about its mean)
    and correlation over the run (from `skip` s), and the first peak after each
    transition, for both deflection angles."""
    t = run["t"]
    k0 = int(round(skip / (t[1] - t[0])))
    out = {}
    for meas, model in (("th12", "gauge1_filtered"), ("th22", "gauge2_filtered")):
        m, s = run[meas][k0:], sim[model]
        if s is None:
            out[meas] = None
            continue
        s = s[k0:]
        peaks = []
        for x in tr:
            if t[x["i0"]] < skip:
                continue
            pm, tm = first_peak(t, run[meas], x["i0"])
            ps, tps = first_peak(t, sim[model], x["i0"])
            peaks.append({"stage": x["stage"], "t_start": float(t[x["i0"]]), "meas_deg": float(np.degrees(pm)),
                          "t_meas": tm, "model_deg": float(np.degrees(ps)), "t_model": tps,
                          "ratio": ps / pm if pm else float("nan")})
        out[meas] = {"nrms": float(np.sqrt(np.mean((s - m) ** 2)) / np.std(m)),
                     "corr": float(np.corrcoef(m, s)[0, 1]), "peaks": peaks}
    return out


def hub_metrics(run: dict, sim: dict, tr: list[dict], skip: float = 0.0) -> dict:
    """Per transition: 10..90 % rise from the ramp's start, overshoot (% of the
    step), error at the next transition (deg), measured and model; RMS of the
    hub's difference model - measured over the run; the currents' RMS and
    correlation against the measured."""
    t = run["t"]
    dt = t[1] - t[0]
    k0 = int(round(skip / dt))
    rows = []
    for k, x in enumerate(tr):
        if t[x["i0"]] < skip:
            continue
        hub, ref = ("th11", "th11_ref") if x["stage"] == 1 else ("th21", "th21_ref")
        key = "hub1" if x["stage"] == 1 else "hub2"
        b = tr[k + 1]["i0"] if k + 1 < len(tr) else len(t)
        r0, r1 = run[ref][x["i0"]], run[ref][x["i1"]]
        row = {"stage": x["stage"], "t_start": float(t[x["i0"]]), "step_deg": float(np.degrees(r1 - r0))}
        for name, y in (("meas", run[hub]), ("model", sim[key])):
            z = (y[x["i0"]:b] - r0) / (r1 - r0)
            tt = t[x["i0"]:b] - t[x["i0"]]
            try:
                rise = float(tt[np.nonzero(z >= 0.9)[0][0]] - tt[np.nonzero(z >= 0.1)[0][0]])
            except IndexError:
                rise = float("nan")
            row[name] = {"rise_s": rise, "overshoot_pct": float(100 * max(0.0, z.max() - 1.0)),
                         "final_err_deg": float(np.degrees(y[b - 1] - r1))}
        rows.append(row)
    cur = {}
    for j in (1, 2):
        m, s = run[f"Im{j}_A"][k0:], sim[f"current{j}"][k0:]
        cur[f"Im{j}"] = {"rms_meas_A": float(np.sqrt(np.mean(m ** 2))), "rms_model_A": float(np.sqrt(np.mean(s ** 2))),
                         "max_meas_A": float(np.abs(m).max()), "max_model_A": float(np.abs(s).max()),
                         "corr": float(np.corrcoef(m, s)[0, 1])}
    hubs = {f"th{j}1_rms_diff_deg": float(np.degrees(np.sqrt(np.mean((sim[f"hub{j}"][k0:] - run[f"th{j}1"][k0:]) ** 2))))
            for j in (1, 2)}
    return {"transitions": rows, "currents": cur, **hubs}


#: The model variants of comparisons 1 and 2 that flexarm runs (comparison 3 adds more).
VARIANTS = {"nominal": {}, "housing omitted": {"housing": "omit"}, "flexarm, housing on link 1": {"housing": "link1"}}


def linear_plants(p: dict, o: dict | None = None, **kw) -> dict:
    """The linear plants of the time comparisons: flexarm's nominal mapping and
    the housing on link 1's tip, each (A, B), (M, K, D) and the gauge rows."""
    o = dict(o or {})
    sc = scenario(p, {**o, "housing": "hub"}, **kw)
    m = model_of(sc)
    d = m.dof
    lin = m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])
    G = gauge_rows(sc)
    A, B, _, mkd = housing_on_link1(p, o, **kw)
    return {"nominal (linear)": {"plant": (np.asarray(lin["A"]), np.asarray(lin["B"])), "mkd": nominal_mkd(sc), "G": G},
            "housing on link 1 (linear)": {"plant": (A, B), "mkd": mkd, "G": G}}


def linear_metrics(p: dict, runs: dict, trs: dict, plants: dict) -> dict:
    """Replay (hub angles imposed) and closed loop (the run's law) of every run on
    the linear plants: deflection and hub metrics, and the traces."""
    out, traces = {}, {}
    for rk, run in runs.items():
        for name, pl in plants.items():
            G = pl["G"]
            rep = linear_replay(pl["mkd"], np.nan_to_num(G, nan=0.0), run)
            if not np.all(np.isfinite(G[0])):
                rep["gauge1_filtered"] = None
            r = {"replay": deflection_metrics(run, rep, trs[rk], SKIP[rk])}
            law = LAW[rk]
            cl = None
            if law == "psf" or np.all(np.isfinite(G[0])):
                cl = linear_closed_loop(pl["plant"], np.nan_to_num(G, nan=0.0), p, law, run)
                if not np.all(np.isfinite(G[0])):
                    cl["gauge1_filtered"] = None
                r["closed_loop"] = {"hub": hub_metrics(run, cl, trs[rk], SKIP[rk]),
                                    "deflection": deflection_metrics(run, cl, trs[rk], SKIP[rk])}
            out.setdefault(rk, {})[name] = r
            traces[(rk, name)] = (rep, cl)
    return out, traces


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot-dir", type=Path)
    ap.add_argument("--quick", action="store_true", help="no flexarm time runs (the linear ones only): seconds")
    ap.add_argument("--sensitivity", action="store_true", help="comparison 3's one-at-a-time table")
    ap.add_argument("--runs", default=",".join(RUNS), help="the runs of flexarm's time runs (default: all)")
    ap.add_argument("--housing", choices=("hub", "link1"), default="hub",
                    help="where flexarm's time runs put motor 2's housing: hub_inertia (the nominal mapping of "
                    "sections 8-10) or arm.link1.tip_inertia")
    ap.add_argument("--traces", type=Path, help="directory: write flexarm's time runs there (RUN.npz, RUN.json), or, "
                    "with --quick, read them from there for the plots and the tables")
    args = ap.parse_args()
    if not (q.data_dir() / RUNS["fsf"]).is_file():
        print(f"measurements not found: {q.data_dir() / RUNS['fsf']} (set FLEXARM_VALIDATION_DIR)", file=sys.stderr)
        return 2
    p = q.params()
    runs = {k: q.read_twostage(q.data_dir() / f) for k, f in RUNS.items()}
    trs = {k: transitions(r) for k, r in runs.items()}
    res: dict = {"measured_ringing": {k: ringing(runs[k], trs[k], SKIP[k]) for k in runs}, "model": {},
                 "has_gauge1": HAS_GAUGE1}
    for name, o in VARIANTS.items():
        sc = scenario(p, o)
        res["model"][name] = {"mapping": {k: v for k, v in q.twostage_mapping(p, **o).items() if k != "strips"},
                              "open_loop": open_loop_frequencies(sc),
                              "open_loop_no_friction": open_loop_frequencies(scenario(p, o, friction=False)),
                              "closed_loop": {law: closed_loop_linear(sc, p, law) for law in ("fsf", "psf")}}
    res["model"]["housing on link 1 (linear)"] = housing_variant(p, {})
    res["model"]["flexarm, housing on link 1"]["sampled_map"] = {
        law: closed_loop_sampled_map(scenario(p, {"housing": "link1"}), p, law) for law in ("psf", "fsf")}
    res["model"]["nominal"]["sampled_map"] = {
        law: closed_loop_sampled_map(scenario(p), p, law) for law in ("psf", "fsf") if law == "psf" or HAS_GAUGE1}
    res["model"]["nominal"]["sampled_map_2x2"] = {
        law: closed_loop_sampled_map(scenario(p, modes=(2, 2)), p, law) for law in ("psf", "fsf") if law == "psf" or HAS_GAUGE1}
    res["model"]["nominal"]["closed_loop_2x2"] = {
        law: closed_loop_linear(scenario(p, modes=(2, 2)), p, law) for law in ("psf", "fsf")}
    res["linear"], ltraces = linear_metrics(p, runs, trs, linear_plants(p))
    traces = {}
    res["replay"], res["closed_loop"] = {}, {}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        j21 = p["drive2"]["J21_hub_kgm2"]["value"]
        for rk in (() if args.quick else [r for r in args.runs.split(",") if r]):
            run, tr = runs[rk], trs[rk]
            sc = scenario(p, {"housing": args.housing})
            sim = replay_run(sc, run, tmp, rk, j21)
            m = deflection_metrics(run, sim, tr, SKIP[rk])
            m["servo_max_err_deg"] = [float(np.degrees(np.abs(sim[f"hub{j}"] - sim[f"reference{j}"]).max())) for j in (1, 2)]
            res["replay"][rk] = {"nominal": m}
            law = LAW[rk]
            cl = None
            if law == "psf" or HAS_GAUGE1:
                cl = closed_loop_run(sc, p, run, law, tmp, rk)
                res["closed_loop"][rk] = {"nominal": {"hub": hub_metrics(run, cl, tr, SKIP[rk]),
                                                      "deflection": deflection_metrics(run, cl, tr, SKIP[rk])}}
            traces[rk] = (sim, cl)
            if args.traces:
                args.traces.mkdir(parents=True, exist_ok=True)
                arrays = {f"replay_{k}": v for k, v in sim.items() if isinstance(v, np.ndarray)}
                if cl is not None:
                    arrays.update({f"closed_{k}": v for k, v in cl.items() if isinstance(v, np.ndarray)})
                np.savez(args.traces / f"{rk}.npz", **arrays)
                (args.traces / f"{rk}.json").write_text(json.dumps(
                    {"replay": res["replay"][rk], "closed_loop": res["closed_loop"].get(rk)}, default=float))
            print(f"  done: {rk}", file=sys.stderr)
        if args.quick and args.traces:
            for rk in RUNS:
                f = args.traces / f"{rk}.npz"
                if not f.is_file():
                    continue
                z = np.load(f)
                sim = {k[7:]: z[k] for k in z.files if k.startswith("replay_")}
                cl = {k[7:]: z[k] for k in z.files if k.startswith("closed_")} or None
                for sig in (sim, cl):
                    if sig is not None:
                        for key in ("gauge1_filtered", "gauge1"):
                            sig.setdefault(key, None)
                traces[rk] = (sim, cl)
                saved = json.loads((args.traces / f"{rk}.json").read_text())
                res["replay"][rk] = saved["replay"]
                if saved["closed_loop"] is not None:
                    res["closed_loop"][rk] = saved["closed_loop"]
    if args.sensitivity:
        res["sensitivity"] = sensitivity(p, runs, trs)
    report(res)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=float) + "\n")
    if args.plot_dir:
        plot(args.plot_dir, runs, traces, ltraces, res)
    return 0


def _has_gauge1() -> bool:
    try:
        import flexarm
    except ImportError:
        return False
    return hasattr(flexarm.Sensors, "link1_strain_gauge_angle")


HAS_GAUGE1 = _has_gauge1()


def housing_variant(p: dict, o: dict, **kw) -> dict:
    """Comparison 1's numbers for the plant of `housing_on_link1` (linear only)."""
    A, B, sc, mkd = housing_on_link1(p, o, **kw)
    _, _, _, mkd0 = housing_on_link1(p, o, friction=False)
    names = (("locked", (True, True)), ("free", (False, False)), ("joint1_locked", (True, False)),
             ("joint2_locked", (False, True)))
    return {"mapping": q.twostage_mapping(p, **{k: o[k] for k in ("j_tip", "density", "e_scale", "clamp") if k in o}),
            "open_loop": {k: plant_frequencies(mkd, lk) for k, lk in names},
            "open_loop_no_friction": {k: plant_frequencies(mkd0, lk) for k, lk in names},
            "closed_loop": {law: closed_loop_linear(sc, p, law, plant=(A, B)) for law in ("fsf", "psf")}}


def nominal_mkd(sc: dict) -> tuple:
    """(M, K, D) of flexarm's plant linearised at rest at elbow 0 (M from
    Model.mass_matrix, K and D from Model.linearize's A = [[0, I], [-M^-1 K, -M^-1 D]])."""
    m = model_of(sc)
    d = m.dof
    M = np.asarray(m.mass_matrix(np.zeros(d)))
    A = np.asarray(m.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0])["A"])
    return M, -M @ A[d:, :d], -M @ A[d:, d:]


def linear_replay(mkd: tuple, G: np.ndarray, run: dict) -> dict:
    """The replay on a linear plant with the hub angles imposed exactly (a
    kinematic constraint, not a servo): M_qq q'' + D_qq q' + K_qq q =
    -M_qtheta theta'' - D_qtheta theta' with theta the measured hub angles smoothed
    as for the servo (rates and accelerations by differences of the smoothed
    angle), integrated by scipy's lsim; the gauge angles G a through the rig's
    filter."""
    from scipy import signal

    M, K, D = mkd
    t = run["t"]
    dt = t[1] - t[0]
    b, a = signal.butter(4, SMOOTH_HZ, fs=1.0 / dt)
    th = np.stack([signal.filtfilt(b, a, run["th11"]), signal.filtfilt(b, a, run["th21"])])
    thd = np.gradient(th, dt, axis=1)
    thdd = np.gradient(thd, dt, axis=1)
    d = M.shape[0]
    qi = list(range(2, d))
    Mq, Kq, Dq = M[np.ix_(qi, qi)], K[np.ix_(qi, qi)], D[np.ix_(qi, qi)]
    n = len(qi)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n], A[n:, n:] = -np.linalg.solve(Mq, Kq), -np.linalg.solve(Mq, Dq)
    Bm = np.zeros((2 * n, 4))
    Bm[n:, :2] = -np.linalg.solve(Mq, M[np.ix_(qi, [0, 1])])
    Bm[n:, 2:] = -np.linalg.solve(Mq, D[np.ix_(qi, [0, 1])])
    C = np.zeros((2, 2 * n))
    C[:, :n] = G[:, 2:]
    u = np.vstack([thdd, thd]).T
    _, y, _ = signal.lsim((A, Bm, C, np.zeros((2, 4))), u, t)
    return {"hub1": th[0], "hub2": th[1], "gauge1": y[:, 0], "gauge2": y[:, 1],
            "gauge1_filtered": q.deflection_filter(y[:, 0], dt), "gauge2_filtered": q.deflection_filter(y[:, 1], dt)}


def linear_closed_loop(plant: tuple, G: np.ndarray, p: dict, law: str, run: dict) -> dict:
    """The rig's LQR on a linear plant (A, B continuous, x = [a, a_dot]) in time:
    the plant held over each 2 ms period (exact ZOH), the deflection filters as
    flexarm's state-space law runs them (the value at a sample the state before
    that sample's input), the current clipped at CURRENT_LIMIT, the reference
    columns of the run; from rest at the first measured hub angles."""
    from scipy.linalg import expm

    A, B = plant
    n = A.shape[0]
    d = n // 2
    T = 1.0 / RATE_HZ
    big = np.zeros((n + 2, n + 2))
    big[:n, :n], big[:n, n:] = A * T, B * T
    e = expm(big)
    Ad, Bd = e[:n, :n], e[:n, n:]
    Af, Bf = discrete_filter()
    k1, k2 = lqr_gains(p, law)
    ktg = np.array([p["drive1"]["Ktg_Nm_A"]["value"], p["drive2"]["Ktg_Nm_A"]["value"]])
    t = run["t"]
    N = len(t)
    x = np.zeros(n)
    x[0], x[1] = run["th11"][0], run["th21"][0]
    z = [np.array([G[j] @ x[:d], 0.0]) for j in range(2)]
    out = {k: np.zeros(N) for k in ("hub1", "hub2", "gauge1", "gauge2", "current1", "current2")}
    for k in range(N):
        g = G @ x[:d]
        cur = np.zeros(2)
        for j, kk in enumerate((k1, k2)):
            r = run["th11_ref" if j == 0 else "th21_ref"][k]
            cur[j] = -(kk[0] * (x[j] - r) + kk[1] * z[j][0] + kk[2] * x[d + j] + kk[3] * z[j][1])
        cur = np.clip(cur, -np.array(CURRENT_LIMIT), np.array(CURRENT_LIMIT))
        out["hub1"][k], out["hub2"][k] = x[0], x[1]
        out["gauge1"][k], out["gauge2"][k] = g
        out["current1"][k], out["current2"][k] = cur
        z = [Af @ z[j] + Bf * g[j] for j in range(2)]
        x = Ad @ x + Bd @ (ktg * cur)
    dt = t[1] - t[0]
    out["gauge1_filtered"] = q.deflection_filter(out["gauge1"], dt)
    out["gauge2_filtered"] = q.deflection_filter(out["gauge2"], dt)
    return out


def ringing_mode(cl: dict) -> tuple[float, float]:
    """The lowest closed-loop mode that rings (damping ratio below 0.3), the
    filters' own idle poles left out: what a ringing after a transition shows."""
    for f, z in zip(cl["f_hz"], cl["zeta"]):
        if z < 0.3:
            return f, z
    return float("nan"), float("nan")


def first_mode(cl: dict) -> tuple[float, float]:
    """The lowest closed-loop mode that is not one of the deflection filters'
    own poles (2 Hz, zeta 0.9, left exactly where they are when the law does not
    read the filter)."""
    for f, z in zip(cl["f_hz"], cl["zeta"]):
        if not (abs(f - q.FILTER_WC / (2 * np.pi)) < 1e-6 and abs(z - q.FILTER_ZETA) < 1e-6):
            return f, z
    return float("nan"), float("nan")


def sensitivity(p: dict, runs: dict, trs: dict) -> list:
    """One at a time from the nominal values: flexarm's first locked frequency and
    the nominal mapping's PSF loop, and, on the plant with the housing on link 1's
    tip, the locked frequency, the PSF and FSF loops' first mode, the linear replay
    of CTU's FSF window (NRMS of th12, th22 and the mean first-peak ratio) and the
    PSF run's linear closed loop (NRMS of th22, stage 2's mean overshoot)."""
    body = p["stage2_body_on_link1_tip"]["J_tip_about_link1_tip_kgm2"]["value"]
    rho = p["material"]["density_kg_m3"]["value"]
    cases = [("nominal", {}, {}),
             ("J_tip from J12_cad (0.1159)", {"j_tip": body[1]}, {}),
             ("J_tip FITTED on stage 1 (0.083, section 3)", {"j_tip": J_TIP_FITTED}, {}),
             ("J_tip -10 %", {"j_tip": 0.9 * body[0]}, {}),
             ("both gauges 1 cm from the clamp", {"gauge_positions": (0.01, 0.01)}, {}) if HAS_GAUGE1 else
             ("link 2's gauge 1 cm from the clamp", {"gauge_positions": (0.0, 0.01)}, {}),
             ("density -20 %", {"density": 0.8 * rho}, {}), ("density +20 %", {"density": 1.2 * rho}, {}),
             ("both clamps 1 cm behind the gauges", {"clamp": (0.01, 0.01),
                                                     "gauge_positions": (0.01 if HAS_GAUGE1 else 0.0, 0.01)}, {}),
             ("no joint friction (B11 = B21 = 0)", {}, {"friction": False}),
             # Assumed, not fitted: of the order of the measured closed-loop ringing's zeta.
             ("structural damping 2 % on both strips (assumed)", {}, {"damping_ratio": 0.02}),
             # The motors' torque without Quanser's empirical 0.75 (Ktg / 0.75).
             ("Ktg1, Ktg2 without the 0.75 factor (x 4/3)", {"ktg_scale": 4.0 / 3.0}, {})]
    rows = []
    p0 = p
    for name, o, kw in cases:
        p = json.loads(json.dumps(p0))
        o = dict(o)
        scale = o.pop("ktg_scale", 1.0)
        for drive in ("drive1", "drive2"):
            p[drive]["Ktg_Nm_A"]["value"] *= scale
        sc = scenario(p, o, **kw)
        row = {"case": name, "f_locked_hz": open_loop_frequencies(sc)["locked"]["f_hz"][0]}
        row["nominal_psf_f_hz"], row["nominal_psf_zeta"] = first_mode(closed_loop_linear(sc, p, "psf"))
        hv = housing_variant(p, o, **kw)
        for law in ("psf", "fsf"):
            cl = hv["closed_loop"][law]
            row[f"h1_{law}_f_hz"], row[f"h1_{law}_zeta"] = ringing_mode(cl) if cl["available"] else (float("nan"),) * 2
        lm, _ = linear_metrics(p, {k: runs[k] for k in ("psf", "ctu_fsf")}, {k: trs[k] for k in ("psf", "ctu_fsf")},
                               {"h1": linear_plants(p, o, **kw)["housing on link 1 (linear)"]})
        r = lm["ctu_fsf"]["h1"]
        for g in ("th12", "th22"):
            x = r["replay"][g]
            row[f"replay_nrms_{g}"] = x["nrms"] if x else float("nan")
            row[f"replay_peak_ratio_{g}"] = float(np.mean([y["ratio"] for y in x["peaks"]])) if x else float("nan")
        c = lm["psf"]["h1"]["closed_loop"]
        row["psf_cl_nrms_th22"] = c["deflection"]["th22"]["nrms"]
        st2 = [x for x in c["hub"]["transitions"] if x["stage"] == 2]
        row["psf_stage2_overshoot_pct"] = float(np.mean([x["model"]["overshoot_pct"] for x in st2]))
        row["psf_stage2_rise_s"] = float(np.mean([x["model"]["rise_s"] for x in st2]))
        rows.append(row)
    return rows


def report(res: dict) -> None:
    print("Comparison 1, measured ringing after each transition (window from 0.5 s after the ramp):")
    print(f"{'run':8} {'stage':>5} {'t':>6} | th12: f0 (n) fit zeta resid rms | th22: f0 (n) fit zeta resid rms")
    for rk, rows in res["measured_ringing"].items():
        for r in rows:
            cells = [f"{r[g]['f_zero_hz']:6.3f} ({r[g]['crossings']}) {r[g]['f_fit_hz']:6.3f} {r[g]['zeta_fit']:6.3f} "
                     f"{r[g]['fit_residual']:4.2f} {r[g]['rms_deg']:6.3f}" for g in ("th12", "th22")]
            print(f"{rk:8} {r['stage']:5d} {r['t_start']:6.2f} | {cells[0]} | {cells[1]}")
    for name, m in res["model"].items():
        print(f"\nModel ({name}): housing {m['mapping']['housing_inertia']:.4f} kg m^2, hub_mass {m['mapping']['hub_mass']:.4f} kg, "
              f"hub_inertia {m['mapping']['hub_inertia']:.5f} kg m^2")
        for k, v in m["open_loop"].items():
            print(f"  {k:14} f {np.round(v['f_hz'], 4)} Hz zeta {np.round(v['zeta'], 3)}; "
                  f"no friction: {np.round(m['open_loop_no_friction'][k]['f_hz'], 4)}")
        for law, cl in m["closed_loop"].items():
            if cl["available"]:
                print(f"  closed loop {law}: f {np.round(cl['f_hz'], 4)} Hz zeta {np.round(cl['zeta'], 4)}, "
                      f"spectral radius {cl['spectral_radius']:.6f}")
            else:
                print(f"  closed loop {law}: {cl['reason']}")
        for law, sm in m.get("sampled_map", {}).items():
            print(f"  Simulator.linearize() {law}: f {np.round(sm['f_hz'], 4)} zeta {np.round(sm['zeta'], 4)}, "
                  f"spectral radius {sm['spectral_radius']:.6f}")
    def defl(label: str, dm: dict) -> None:
        print(label)
        for g in ("th12", "th22"):
            if dm[g] is None:
                print(f"  {g}: n/a (no link-1 gauge sensor in this build)")
                continue
            print(f"  {g}: nrms {dm[g]['nrms']:.3f} corr {dm[g]['corr']:.3f}; first peaks meas/model deg (s): " +
                  "; ".join(f"st{x['stage']}@{x['t_start']:.1f} {x['meas_deg']:+.3f}/{x['model_deg']:+.3f} "
                            f"({x['t_meas']:.2f}/{x['t_model']:.2f})" for x in dm[g]["peaks"]))

    def hubs(h: dict) -> None:
        print(f"  hub rms diff th11 {h['th11_rms_diff_deg']:.3f} deg th21 {h['th21_rms_diff_deg']:.3f} deg")
        for j, c in h["currents"].items():
            print(f"  {j}: rms meas {c['rms_meas_A']:.3f} model {c['rms_model_A']:.3f} A, max meas {c['max_meas_A']:.3f} "
                  f"model {c['max_model_A']:.3f} A, corr {c['corr']:.3f}")
        for r in h["transitions"]:
            print(f"   stage {r['stage']} at {r['t_start']:.1f} s, step {r['step_deg']:+.0f}: rise "
                  f"{r['meas']['rise_s']:.3f}/{r['model']['rise_s']:.3f} s, overshoot "
                  f"{r['meas']['overshoot_pct']:.1f}/{r['model']['overshoot_pct']:.1f} %, final "
                  f"{r['meas']['final_err_deg']:+.2f}/{r['model']['final_err_deg']:+.2f} deg")

    for rk, m in res.get("replay", {}).items():
        defl(f"\nflexarm servo replay {rk} (nominal), servo max error {np.round(m['nominal']['servo_max_err_deg'], 3)} deg",
             m["nominal"])
    for rk, m in res.get("closed_loop", {}).items():
        defl(f"\nflexarm closed loop {rk} (nominal)", m["nominal"]["deflection"])
        hubs(m["nominal"]["hub"])
    for rk, vs in res.get("linear", {}).items():
        for name, m in vs.items():
            defl(f"\nlinear replay {rk} ({name})", m["replay"])
            if "closed_loop" in m:
                defl(f"linear closed loop {rk} ({name})", m["closed_loop"]["deflection"])
                hubs(m["closed_loop"]["hub"])
    for r in res.get("sensitivity", []):
        print("sensitivity", {k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()})


def plot(d: Path, runs: dict, traces: dict, ltraces: dict, res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d.mkdir(parents=True, exist_ok=True)
    # Comparison 1: every window's frequency against the model's lines.
    fig, ax = plt.subplots(figsize=(9, 4.5))
    marks = {"fsf": "o", "psf": "s", "ctu_fsf": "^"}
    for rk, rows in res["measured_ringing"].items():
        for g, col in (("th12", "C0"), ("th22", "C1")):
            x = [r["t_start"] for r in rows]
            ax.plot(x, [r[g]["f_zero_hz"] for r in rows], marks[rk], mfc="none", color=col, ms=8)
            ax.plot(x, [r[g]["f_fit_hz"] if r[g]["fit_residual"] < 0.3 else np.nan for r in rows], marks[rk],
                    color=col, ms=4, label=f"measured, {rk} {g} (open: zero crossings, filled: fit)")
    m = res["model"]["nominal"]
    h1 = res["model"]["housing on link 1 (linear)"]
    lines = [("locked", m["open_loop"]["locked"]["f_hz"][0], "k", "-"),
             ("PSF loop, nominal", first_mode(m["closed_loop"]["psf"])[0], "C3", "--"),
             ("PSF loop, housing on link 1", first_mode(h1["closed_loop"]["psf"])[0], "C3", "-")]
    if h1["closed_loop"]["fsf"]["available"]:
        lines.append(("FSF loop's ringing mode, housing on link 1", ringing_mode(h1["closed_loop"]["fsf"])[0], "C2", "-"))
        lines.append(("FSF loop's ringing mode, nominal", ringing_mode(m["closed_loop"]["fsf"])[0], "C2", "--"))
    mo = res["model"]["housing omitted"]
    lines.append(("PSF loop, housing omitted", first_mode(mo["closed_loop"]["psf"])[0], "C3", ":"))
    for lab, f, c, ls in lines:
        ax.axhline(f, color=c, ls=ls, lw=1, label=f"model {lab}: {f:.2f} Hz")
    ax.set_xlabel("transition start (s into the run)")
    ax.set_ylabel("ringing frequency (Hz)")
    ax.set_xlim(0, 20)
    ax.set_ylim(1.0, 3.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left", ncol=2)
    fig.tight_layout()
    fig.savefig(d / "twostage_frequencies.png", dpi=100)
    plt.close(fig)
    # Comparison 2: per run, hubs, deflections, currents.
    for rk, run in runs.items():
        t = run["t"]
        fig, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True)
        for j, (hub, ref) in enumerate((("th11", "th11_ref"), ("th21", "th21_ref"))):
            axes[j].plot(t, np.degrees(run[ref]), color="0.6", lw=1, label="reference")
            axes[j].plot(t, np.degrees(run[hub]), "k", lw=1.4, label=f"measured {hub}")
        for j, g in enumerate(("th12", "th22")):
            axes[2 + j].plot(t, np.degrees(run[g]), "k", lw=1.4, label=f"measured {g} (filtered)")
        for j in (1, 2):
            axes[4].plot(t, run[f"Im{j}_A"], color="k" if j == 1 else "0.5", lw=1, label=f"measured Im{j}")
        curves = []
        if rk in traces:
            sim, cl = traces[rk]
            curves += [(sim, "replay, flexarm servo (nominal)", "C0", "--"),
                       (cl, "closed loop, flexarm (nominal)", "C3", "--")]
        rep, lcl = ltraces[(rk, "housing on link 1 (linear)")]
        curves += [(rep, "replay, linear, housing on link 1", "C0", "-"),
                   (lcl, "closed loop, linear, housing on link 1", "C3", "-")]
        for sig, lab, col, ls in curves:
            if sig is None:
                continue
            for j, key in enumerate(("gauge1_filtered", "gauge2_filtered")):
                if sig.get(key) is not None:
                    axes[2 + j].plot(t, np.degrees(sig[key]), color=col, ls=ls, lw=1, label=lab)
            if "closed" in lab:
                axes[0].plot(t, np.degrees(sig["hub1"]), color=col, ls=ls, lw=1, label=lab)
                axes[1].plot(t, np.degrees(sig["hub2"]), color=col, ls=ls, lw=1, label=lab)
                for j in (1, 2):
                    axes[4].plot(t, sig[f"current{j}"], color="C3" if j == 1 else "C1", ls=ls, lw=0.8,
                                 label=f"Im{j}, {lab}")
        for ax, lab in zip(axes, ("hub 1 (deg)", "hub 2, relative (deg)", "deflection th12 (deg)",
                                  "deflection th22 (deg)", "current (A)")):
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, loc="upper right", ncol=2)
        axes[0].set_title(f"two-stage {rk} run ({'PSF' if LAW[rk] == 'psf' else 'FSF'} LQR): measured against flexarm")
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(d / f"twostage_{rk}.png", dpi=80)
        plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
