"""Shared pieces of the Quanser 2 DOF Serial Flexible Link comparisons
(docs/validation.md): where the measurements are, the rig's deflection filter,
the ringing-frequency estimators and the flexarm model of stage 1.

The measurements are not part of the project: they are read from the directory
``$FLEXARM_VALIDATION_DIR`` names (docs/validation.md says what it holds and where
the data come from).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from scipy import signal


#: The rig's deflection low-pass: wc^2 / (s^2 + 2 zeta wc s + wc^2).
FILTER_WC = 2.0 * np.pi * 2.0  # rad/s
FILTER_ZETA = 0.9


def data_dir() -> Path:
    """The measurements' directory, $FLEXARM_VALIDATION_DIR. Unset, a path that
    does not exist (``FLEXARM_VALIDATION_DIR-unset``): every reader then reports
    the data as not found and says to set the variable."""
    env = os.environ.get("FLEXARM_VALIDATION_DIR")
    return Path(env) if env else Path("FLEXARM_VALIDATION_DIR-unset")


def params() -> dict:
    """params_2dsfl.json (values under "value")."""
    return json.loads((data_dir() / "params_2dsfl.json").read_text())


def deflection_filter(y: np.ndarray, dt: float, wc: float = FILTER_WC, zeta: float = FILTER_ZETA) -> np.ndarray:
    """The rig's deflection filter applied to samples ``y`` taken every ``dt`` s.

    Exact for a signal held between samples (zero-order-hold discretisation of
    wc^2 / (s^2 + 2 zeta wc s + wc^2)); the filter starts at rest at ``y[0]``
    (its steady state for a constant input), as the rig's does at a run's start.
    """
    y = np.asarray(y, dtype=float)
    num, den = [wc * wc], [1.0, 2.0 * zeta * wc, wc * wc]
    bd, ad, _ = signal.cont2discrete((num, den), dt, method="zoh")
    bd = np.ravel(bd)
    zi = signal.lfilter_zi(bd, ad) * y[0]
    out, _ = signal.lfilter(bd, ad, y, zi=zi)
    return out


def zero_crossing_frequency(t: np.ndarray, y: np.ndarray, threshold: float = 0.0) -> tuple[float, int]:
    """Frequency (Hz) from the mean spacing of the zero crossings of ``y`` and the
    number of crossings used (NaN when fewer than 3). A crossing counts only once
    ``y`` has left the band ``|y| <= threshold`` on the other side (hysteresis, so
    that noise around zero adds none); its time is the linear interpolation of the
    sign change."""
    tc = []
    side = 0
    for i in range(len(y) - 1):
        if y[i] > threshold:
            new = 1
        elif y[i] < -threshold:
            new = -1
        else:
            continue
        if side != 0 and new != side:
            # the last sign change before i
            j = i
            while j > 0 and np.sign(y[j - 1]) == np.sign(y[i]):
                j -= 1
            j -= 1
            tc.append(t[j] - y[j] * (t[j + 1] - t[j]) / (y[j + 1] - y[j]))
        side = new
    if len(tc) < 3:
        return float("nan"), len(tc)
    return float(1.0 / (2.0 * np.diff(tc).mean())), len(tc)


def damped_sine_fit(t: np.ndarray, y: np.ndarray, f0: float) -> dict:
    """Least-squares fit of ``c + A exp(-sigma t) sin(2 pi f t + phi)`` to (t, y),
    started at frequency ``f0`` Hz: f (Hz), zeta (the damping ratio
    sigma / sqrt(sigma^2 + (2 pi f)^2)), the rms residual and the rms of y."""
    from scipy.optimize import curve_fit

    tt = t - t[0]

    def model(tt, c, a, sigma, f, phi):
        return c + a * np.exp(-sigma * tt) * np.sin(2 * np.pi * f * tt + phi)

    amp = 0.5 * (y.max() - y.min())
    best = None
    for phi0 in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        try:
            p, _ = curve_fit(model, tt, y, p0=[float(np.mean(y)), amp, 2.0, f0, phi0], maxfev=20000)
        except RuntimeError:
            continue
        r = float(np.sqrt(np.mean((model(tt, *p) - y) ** 2)))
        if best is None or r < best[1]:
            best = (p, r)
    if best is None:
        return {"f": float("nan"), "zeta": float("nan"), "rms_residual": float("nan"), "rms": float(np.std(y))}
    p, r = best
    w = 2 * np.pi * abs(p[3])
    return {"f": float(abs(p[3])), "zeta": float(p[2] / np.hypot(p[2], w)), "rms_residual": r,
            "rms": float(np.std(y)), "params": [float(v) for v in p]}


def stage1_scenario_toml(p: dict, *, tip_inertia: float, length: float | None = None,
                         gauge_position: float = 0.0, modes: int = 6, hub_friction: float | None = None) -> str:
    """Stage 1 of the rig as flexarm's arm: link 1 rigid and locked (a stand-in:
    its values do not enter with joint 1 locked), link 2 = stage 1's steel strip
    clamped on joint 2's hub (J11, B11), its tip body = the locked stage-2 assembly
    (M12 and a rotary inertia about its centre of mass, taken at the strip's tip)."""
    l1 = p["link1"]
    b, h = l1["width_m"]["value"], l1["thickness_m"]["value"]
    length = l1["length_m"]["value"] if length is None else length
    drive = p["drive1"]
    body = p["stage2_body_on_link1_tip"]
    b11 = drive["B11_Nms_rad"]["value"] if hub_friction is None else hub_friction
    return f"""
name = "quanser-2dsfl-stage1"
[arm]
gravity = 0.0
joint_damping = [0.0, {b11!r}]
[arm.link1]
mass = 1.0
length = 0.1
inertia = 0.0
[arm.link2]
length = {length!r}
density = {p["material"]["density_kg_m3"]["value"]!r}
area = {b * h!r}
area_moment = {b * h ** 3 / 12.0!r}
youngs_modulus = {p["material"]["E_Pa"]["value"]!r}
tip_mass = {body["M12_kg"]["value"]!r}
tip_inertia = {tip_inertia!r}
hub_inertia = {drive["J11_hub_kgm2"]["value"]!r}
gauge_position = {gauge_position!r}
modes = {modes}
boundary = "clamped-mass"
[surface]
shape = "none"
[controller]
kind = "none"
[sim]
duration = 1.0
"""


def stage1_frequencies(toml: str) -> dict:
    """First flexible mode of the stage-1 model with the hub held (both joints
    locked) and free (joint 1 locked, joint 2 free with B11): Hz and damping ratio."""
    import flexarm

    model = flexarm.Model(flexarm.Scenario.from_toml(toml))
    d = model.dof
    out = {}
    for name, locked in (("hub_held", (True, True)), ("hub_free", (True, False))):
        lin = model.linearize(np.zeros(d), np.zeros(d), [0.0, 0.0], locked=locked)
        f = np.asarray(lin["frequencies_hz"])
        z = np.asarray(lin["damping_ratios"])
        out[name] = {"f_hz": float(f[0]), "zeta": float(z[0]), "f2_hz": float(f[1]) if len(f) > 1 else float("nan")}
    return out


# --- The two-stage arm (both strips flexible): docs/validation.md section 8 ---

def twostage_mapping(p: dict, *, j_tip: float | None = None, housing: str = "hub", density: float | None = None,
                     e_scale: float = 1.0, clamp: tuple[float, float] = (0.0, 0.0)) -> dict:
    """The rig's values as flexarm's two-flexible-link arm (the numbers behind
    `twostage_scenario`), each with where it comes from.

    The stage-2 lump (M12 at stage 1's tip, rotary inertia J_tip about it) is split
    as in section 7's FE check: link 2's strip (rho A2 l2) and its tip body (M22,
    J22 about its own centre) are modelled as such, the rest of M12 is motor 2's
    housing, `hub_mass = M12 - rho A2 l2 - M22`, a point mass at link 1's tip, and
    the rest of J_tip is the housing's rotary inertia,
    `J_tip - (rho A2 l2^3 / 3 + J22_own + M22 l2^2)` (link 2 straight along link 1).
    Where the housing's rotary inertia goes: `housing = "link1"` puts it in
    `arm.link1.tip_inertia`, a body turning with link 1's tip slope, as on the rig
    (flexarm has it since this comparison asked for it); `housing = "hub"`
    (nominal, section 7's) puts it in `hub_inertia`, turning with link 2, so that
    joint 2's motor also turns it (the same body with joint 2 locked);
    `housing = "omit"` leaves it out (joint 2 right, link 1's tip body too light)."""
    body = p["stage2_body_on_link1_tip"]
    rho = p["material"]["density_kg_m3"]["value"] if density is None else density
    e = p["material"]["E_Pa"]["value"] * e_scale
    strips = []
    for i, key in enumerate(("link1", "link2")):
        s = p[key]
        b, h = s["width_m"]["value"], s["thickness_m"]["value"]
        strips.append({"length": s["length_m"]["value"] + clamp[i], "area": b * h, "area_moment": b * h ** 3 / 12.0,
                       "density": rho, "youngs_modulus": e})
    j_tip = body["J_tip_about_link1_tip_kgm2"]["value"][0] if j_tip is None else j_tip
    m12 = body["M12_kg"]["value"]
    tip = p["link2_tip_body"]
    m22, j22 = tip["M22_kg"]["value"], tip["J_about_own_CoM_kgm2"]["value"]
    l2 = strips[1]["length"]
    beam2 = rho * strips[1]["area"] * l2
    hub_mass = m12 - beam2 - m22
    housing_j = j_tip - (beam2 * l2 ** 2 / 3.0 + j22 + m22 * l2 ** 2)
    if hub_mass <= 0 or housing_j <= 0:
        raise ValueError(f"derived motor-2 housing not positive: {hub_mass} kg, {housing_j} kg m^2")
    j21 = p["drive2"]["J21_hub_kgm2"]["value"]
    return {"strips": strips, "j11": p["drive1"]["J11_hub_kgm2"]["value"], "m22": m22, "j22_own": j22,
            "hub_mass": hub_mass, "housing_inertia": housing_j, "j21": j21,
            "hub_inertia": j21 + (housing_j if housing == "hub" else 0.0),
            "link1_tip_inertia": housing_j if housing == "link1" else 0.0,
            "b11": p["drive1"]["B11_Nms_rad"]["value"], "b21": p["drive2"]["B21_Nms_rad"]["value"],
            "ktg": [p["drive1"]["Ktg_Nm_A"]["value"], p["drive2"]["Ktg_Nm_A"]["value"]]}


def twostage_scenario(p: dict, *, modes: tuple[int, int] = (5, 5), gauge_positions: tuple[float, float] = (0.0, 0.0),
                      friction: bool = True, damping_ratio: float = 0.0, **mapping) -> dict:
    """The two-stage rig as a flexarm scenario dict (`to_toml` writes it):
    [arm.link1] = stage 1's strip clamped at joint 1 with J11 as its root body,
    [arm.link2] = stage 2's strip clamped at joint 2, tip body M22 / J22_own,
    hub = motor 2's housing and rotor (`twostage_mapping`), joint damping B11, B21
    (`friction=False`: none), structural damping `damping_ratio` on both strips'
    modes (default 0, none). No controller, no surface; callers add [controller]
    (and [actuator], [initial], [sim])."""
    m = twostage_mapping(p, **mapping)
    s1, s2 = m["strips"]
    link1 = {"mass": 0.0, "com": 0.0, "inertia": m["j11"], **s1, "modes": modes[0], "boundary": "clamped-mass",
             "damping_ratio": damping_ratio}
    link2 = {**s2, "tip_mass": m["m22"], "tip_inertia": m["j22_own"], "hub_mass": m["hub_mass"],
             "hub_inertia": m["hub_inertia"], "gauge_position": gauge_positions[1], "modes": modes[1],
             "boundary": "clamped-mass", "damping_ratio": damping_ratio}
    if gauge_positions[0]:
        link1["gauge_position"] = gauge_positions[0]
    if m["link1_tip_inertia"]:
        link1["tip_inertia"] = m["link1_tip_inertia"]
    return {"name": "quanser-2dsfl-two-stage",
            "arm": {"gravity": 0.0, "joint_damping": [m["b11"], m["b21"]] if friction else [0.0, 0.0],
                    "link1": link1, "link2": link2},
            "surface": {"shape": "none"}, "controller": {"kind": "none"}, "sim": {"duration": 1.0}}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def to_toml(d: dict, prefix: str = "") -> str:
    """A scenario dict (nested tables, numbers, strings, lists) as TOML text."""
    scalars = [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    out = ("[" + prefix + "]\n" if prefix and scalars else "") + "".join(s + "\n" for s in scalars)
    for k, v in d.items():
        if isinstance(v, dict):
            out += to_toml(v, f"{prefix}.{k}" if prefix else k)
    return out


def read_twostage(path: Path) -> dict:
    """A two-stage run's table ({fsf,psf}.csv, fsf_window.csv): columns in SI
    (angles rad), time from 0."""
    d = np.genfromtxt(path, delimiter=",", names=True)
    out = {k: np.asarray(d[k], dtype=float) for k in d.dtype.names}
    for k in list(out):
        if k.endswith("_deg"):
            out[k[:-4]] = np.radians(out.pop(k))
    out["t"] = out.pop("t_s")
    out["t0"] = float(out["t"][0])
    out["t"] = out["t"] - out["t0"]
    return out


# --- The rig's sensor and actuator chains (docs/validation.md section 13) ---

#: The rig's motor encoders: 4 x 1024 lines, 4096 counts per motor turn, read at
#: the hubs through the harmonic drives (100:1 on stage 1, 50:1 on stage 2).
ENCODER_COUNTS = 4096
#: The rig's hub-rate filter, s wr^2 / (s^2 + 2 zeta_r wr s + wr^2) on the encoder
#: angle (params_2dsfl.json "velocity_filters").
RATE_FILTER_HZ = 40.0
RATE_FILTER_ZETA = 0.9


def hub_resolution(p: dict, drive: str) -> float:
    """A hub's encoder resolution (rad per count at the hub): 2 pi / 4096 / gear,
    `drive` "drive1" or "drive2" (1.534e-5 and 3.068e-5 rad)."""
    return float(2.0 * np.pi / ENCODER_COUNTS / p[drive]["gear_ratio"]["value"])


def rig_chains(p: dict, *, resolution: float, torque_constant: list[float], current_limit: list[float],
               delay_periods: int = 0) -> dict:
    """`[sensors]` and `[actuator]` of the rig's loop, as scenario tables: the hub
    angles as encoder counts (`resolution` rad per count at the hub: flexarm has
    one resolution for both joints), the hub rates the encoder angle differenced
    through the rig's 40 Hz second-order filter (damping 0.9), the gauges ideal
    (the state-space law filters them itself, at 2 Hz, as the rig does), the
    current clipped at `current_limit` and turned into torque by
    `torque_constant`, the command applied `delay_periods` control periods late.
    The noise sources are off (seed 0), so a run is deterministic."""
    return {"sensors": {"seed": 0, "joint_angle": {"resolution": float(resolution)},
                        "joint_rate": {"source": "difference", "cutoff_hz": RATE_FILTER_HZ,
                                       "damping": RATE_FILTER_ZETA}},
            "actuator": {"torque_constant": [float(v) for v in torque_constant],
                         "current_limit": [float(v) for v in current_limit],
                         "delay_periods": int(delay_periods)}}
