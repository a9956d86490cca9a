#!/usr/bin/env python3
"""The comparison study of the force laws with tuning effort equal
(docs/comparison.md, "The study"; issue 26, points 4 and 5).

Every law is tuned by ``flexarm.tune`` with the same budget, objective
(``flexarm.tuning.default_objective``, its default weights) and seed on a training
set of scenarios, then judged on a held-out set the tuning never saw (other radii,
the wall, other set forces, other sensor seeds), under two loops:

- ``ideal``: examples/choi1998.toml (exact states, torques as commanded);
- ``rig``: examples/rig-loop.toml, the same arm behind its ``[sensors]`` and
  ``[actuator]`` (encoder counts, differenced rates through a 40 Hz filter, gauge
  noise, a one-period delay, torque limits). As shipped, with the Hamiltonian
  law's own gains, that loop goes unstable and stops at 2.78 s: the ``shipped``
  row of the objective table runs the file as it is, so that finding stays shown.

In both loops joint 2 carries a rotor inertia (``arm.link2.hub_inertia``, which
sets the damping limit behind every baseline's joint-2 gains): motor 2's rotor of
the Quanser 2 DOF Serial Flexible Link, J21 = 0.00302 kg m^2 through its gear
(docs/validation.md, "The rig's parameters"), scaled to this arm by the ratio of
the two link-2 inertias about joint 2, so that the rotor is the same fraction of
the load it turns: the rig's link 2 (steel strip 0.20185 m x 38.1 x 0.889 mm,
7850 kg/m^3, tip body 0.157 kg + 3.25e-5 kg m^2) has 7.16e-3 kg m^2 about joint 2,
this arm's (the paper's Table 1: rho A l^3 / 3 + m_tip l^2) 2.168e-2 kg m^2, so
J_h = 0.00302 x 2.168e-2 / 7.16e-3 = 9.15e-3 kg m^2 (``HUB_INERTIA``, computed
below from those numbers).

Every run goes through the Python API (``flexarm.tune``, ``flexarm.sweep``,
``Scenario.replace``; the ``eigen`` case's linearised loops ``Simulator.linearize``,
what ``flexarm linearize`` computes).

    python3 scripts/comparison_study.py OUTDIR [--quick] [--laws hybrid,pd,...]
        [--loops ideal,rig] [--cases tune,heldout,pareto,stability,robust,eigen]
        [--executor threads|processes|dask] [--workers N] [--budget N] [--seed S]

``--quick``: budget 10 (two generations of 5), 6 s runs (the wall's: 8 s), a
2-scenario training set and a 2-scenario held-out set, a 3 x 3 stability grid,
four robustness cases: a check that the driver works (well under a minute), not a
study. The full setting: budget 200 (10 generations of 20) for every law, 15 s
runs, training sets of 2 (ideal) and 4 (rig) scenarios, held-out sets of 5 and
10, a 9 x 9 grid, the nine robustness cases.

Outputs under OUTDIR (per loop L and law W):
  tuned/L-W.toml         the tuned scenario (``TuneResult.to_toml()``); ``flexarm run`` reads it
  history/L-W.json       the tuning history (gains, objective, per-scenario objective and figures)
  objectives.csv/.json   train and held-out objective, tuned and untuned, and the run counts
  runs.csv               every judged run (train, held-out; tuned, untuned): status and figures
  pareto.csv             the non-dominated candidates of each history (force error, tracking,
                         peak torque), pareto_all.csv every candidate; pareto-L.png with matplotlib
  stability/L-W.csv      two gains on a grid, each point ok / beyond-range / failed / no-touch;
                         stability/L-W.png with matplotlib
  robust.csv             the robustness cases with the tuned gains
  eigen.csv              the linearised sampled loops (``eigen`` case)
  tables.md              the markdown tables for docs/comparison.md
  summary.json           the setting, the laws and loops run, wall times

A run is ``ok`` only if it ran to the end, touched, and stayed in the linear beam
model's range (``beyond_linear_range`` false); ``beyond-range`` runs are flagged
and never counted as ok, nor are ``no-touch`` or ``failed`` ones.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import sys
import time
from typing import Any

import numpy as np

import flexarm
from flexarm import tuning

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LOOP_FILES = {
    "ideal": os.path.join(ROOT, "examples", "choi1998.toml"),
    "rig": os.path.join(ROOT, "examples", "rig-loop.toml"),
}
ALL_LAWS = ["hamiltonian", "hybrid", "impedance", "force-pi", "pd", "composite"]
ALL_CASES = ["tune", "heldout", "pareto", "stability", "robust", "eigen"]

# -- joint 2's rotor (the module docstring says where each number comes from) --
RIG_J21 = 0.00302  # kg m^2, motor 2's rotor through its gear (Quanser 2DSFL)
RIG_LINK2 = 7850.0 * 38.1e-3 * 0.889e-3 * 0.20185**3 / 3.0 + 0.157 * 0.20185**2 + 3.25e-5
ARM_LINK2 = 2800.0 * 1.43e-4 * 0.5**3 / 3.0 + 0.02 * 0.5**2
HUB_INERTIA = round(RIG_J21 * ARM_LINK2 / RIG_LINK2, 5)

#: The gains each law is tuned over, with their bounds (``flexarm.tune``'s
#: ``params``; "auto" scale: ln x where the bounds span a decade). Each range
#: holds the law's own default, so the untuned gains are the first candidate.
#: The first two keys are the law's gain-stability map.
#:
#: Widened after the first full run (five laws, bounds a decade either side of
#: each default), where the tuned gains sat on a bound: the Hamiltonian law's
#: force_integral_gain at 9.35 of 10 and joint2_damping at 0.98 of 1 (upper
#: bounds now 40 and 4), hybrid's position_gain at 0.55-0.57 of 0.5 (lower bound
#: now 0.05; the composite law shares it), force-pi's integral gain at 18.5-18.9
#: of 20 (upper bound now 80), impedance's normal_stiffness at 2.5 of 2 (lower
#: bound now 0.2). A bound a tuned gain still reaches is reported in tables.md.
TUNED: dict[str, dict[str, Any]] = {
    "hamiltonian": {
        "controller.ki[0]": (0.5, 50.0),
        "controller.kp[0]": (0.5, 50.0),
        "controller.force_integral_gain": (0.1, 40.0),
        "controller.joint2_damping": (0.01, 4.0),
    },
    "hybrid": {
        "controller.hybrid.force_integral_gain": (0.2, 20.0),
        "controller.hybrid.normal_damping": (0.05, 5.0),
        "controller.hybrid.position_gain": (0.05, 50.0),
        "controller.hybrid.velocity_gain": (0.5, 50.0),
    },
    "impedance": {
        "controller.impedance.normal_stiffness": (0.2, 200.0),
        "controller.impedance.damping": (0.5, 50.0),
        "controller.impedance.tangential_stiffness": (4.5, 450.0),
    },
    "force-pi": {
        "controller.force_pi.force_integral_gain": (0.2, 80.0),
        "controller.force_pi.normal_damping": (0.05, 5.0),
        "controller.force_pi.tangential_stiffness": (1.15, 115.0),
        "controller.force_pi.tangential_damping": (1.15, 115.0),
    },
    "pd": {
        "controller.pd.stiffness[1]": (0.1, 10.0),
        "controller.pd.damping[1]": (0.01, 1.0),
        "controller.pd.stiffness[0]": (2.0, 200.0),
        "controller.pd.damping[0]": (1.0, 100.0),
    },
}
# The composite law: hybrid's gains (its slow law reads [controller.hybrid]) plus
# the fast gain on the deflection rate, default 0.2 N s/m (docs/controller.md,
# section 5a: the ideal loop stops holding the surface at 0.5 N s/m, so the range
# reaches past that limit, as every other law's does).
TUNED["composite"] = {"controller.composite.fast_gain": (0.01, 2.0), **TUNED["hybrid"]}

# Optional figures of metrics that later builds add (reported when present).
EXTRA_METRICS = ["impact_impulse_ns", "impact_energy_loss_j", "force_noise_floor_n",
                 "steady_force_error_rms_at_noise_floor", "tracking_error_rigid_rms_m"]


def wall_keys() -> dict[str, Any]:
    """The wall of tests/baselines.rs: X = 0.7 m (free side inside), the tip
    sliding along +Y at 0.1 m/s from Y = -0.25 m, 8 s (the reference leaves the
    arm's reach at 9.65 s)."""
    return {
        "surface.shape": "line", "surface.point": [0.7, 0.0], "surface.normal": [1.0, 0.0],
        "surface.side": "inside", "initial.theta": [-1.26, 1.73],
        "controller.arc_length_desired.offset": -0.25, "controller.arc_length_desired.rate": 0.1,
        "controller.lambda_form": "cartesian", "sim.duration": 8.0,
    }


def modes_keys(n: int, zeta: float) -> dict[str, Any]:
    return {"arm.link2.modes": n, "arm.link2.damping_ratio": zeta,
            "initial.q": [0.0] * n, "initial.q_dot": [0.0] * n}


class Setting:
    """The study's sizes: --quick or the full setting."""

    def __init__(self, quick: bool, budget: int | None, seed: int) -> None:
        self.quick, self.seed = quick, seed
        self.budget = budget if budget is not None else (10 if quick else 200)
        self.population = 5 if quick else 20
        # The tip first touches the circle at about 3.6 s: a quick run has 2.4 s
        # of contact, a full one the paper's 15 s horizon.
        self.duration = 6.0 if quick else 15.0
        self.grid = 3 if quick else 9

    def train(self, loop: str) -> list[tuple[str, dict[str, Any]]]:
        """(label, overrides) of the training set: the paper's circle R = 0.5 m
        at F* = 1 and 2.31 N, under the rig loop with sensor seeds 1 and 2."""
        forces = [1.0, 2.31]
        if loop == "ideal":
            return [(f"R 0.5, F* {f:g}", {"controller.force_desired": f}) for f in forces]
        if self.quick:
            return [(f"R 0.5, F* {f:g}, seed {s}", {"controller.force_desired": f, "sensors.seed": s})
                    for f, s in zip(forces, [1, 2])]
        return [(f"R 0.5, F* {f:g}, seed {s}", {"controller.force_desired": f, "sensors.seed": s})
                for f in forces for s in [1, 2]]

    def heldout(self, loop: str) -> list[tuple[str, dict[str, Any]]]:
        """(label, overrides) of the held-out set: radii 0.45 and 0.6 m, the wall,
        F* = 0.5 and 3 N; under the rig loop with sensor seeds 3 and 4."""
        base = [("R 0.45, F* 1", {"surface.radius": 0.45, "controller.force_desired": 1.0}),
                ("R 0.6, F* 1", {"surface.radius": 0.6, "controller.force_desired": 1.0}),
                ("wall X 0.7, F* 1", {**wall_keys(), "controller.force_desired": 1.0}),
                ("R 0.5, F* 0.5", {"controller.force_desired": 0.5}),
                ("R 0.5, F* 3", {"controller.force_desired": 3.0})]
        if self.quick:
            base = [base[1], base[2]]
        if loop == "ideal":
            return base
        seeds = [3] if self.quick else [3, 4]
        return [(f"{lab}, seed {s}", {**kw, "sensors.seed": s}) for lab, kw in base for s in seeds]

    def nominal(self, loop: str) -> dict[str, Any]:
        """The one scenario of the stability maps and the robustness cases."""
        return {"controller.force_desired": 1.0, **({"sensors.seed": 1} if loop == "rig" else {})}

    def robust(self) -> list[tuple[str, dict[str, Any]]]:
        cases = [("surface error 5 mm", {"controller.surface_error": 0.005})]
        for n in [1, 4, 8]:
            for zeta in [0.0, 0.01]:
                cases.append((f"{n} modes, zeta {zeta:g}", modes_keys(n, zeta)))
        cases += [("tip mass x2", {"arm.link2.tip_mass": 0.04}),
                  ("250 Hz", {"controller.rate_hz": 250.0})]
        if self.quick:
            cases = [cases[0], cases[1], cases[7], cases[8]]
        return cases


# -- scenarios -------------------------------------------------------------------


def unfilter(text: str) -> str:
    """A scenario's TOML with ``[sensors.joint_rate]``'s filter removed
    (``cutoff_hz = 0``, no ``damping``: the filter's damping needs a corner)."""
    m = re.search(r"(?ms)^\[sensors\.joint_rate\]\n(.*?)(?=^\[|\Z)", text)
    if m is None:
        raise ValueError("unfilter: no [sensors.joint_rate] table")
    body = re.sub(r"(?m)^(cutoff_hz|damping)\s*=.*\n?", "", m.group(1))
    return text[:m.start(1)] + "cutoff_hz = 0.0\n" + body + text[m.end(1):]


def loop_base(loop: str, duration: float, unfiltered: bool = False) -> flexarm.Scenario:
    """The loop's file without ``lambda_desired`` (so that every law, the
    Hamiltonian one included, presses with ``controller.force_desired``), joint 2
    with the rotor, ``duration`` s; ``unfiltered``: without the rate filter
    (``unfilter``)."""
    with open(LOOP_FILES[loop]) as f:
        text = f.read()
    text = re.sub(r"(?m)^lambda_desired\s*=.*$", "", text)
    if unfiltered:
        text = unfilter(text)
    sc = flexarm.Scenario.from_toml(text)
    return sc.replace({"name": f"study-{loop}", "arm.link2.hub_inertia": HUB_INERTIA, "sim.duration": duration})


def law_scenario(base: flexarm.Scenario, law: str) -> flexarm.Scenario:
    return base.replace({"controller.kind": law})


def law_known(law: str) -> bool:
    """Whether this build of flexarm has the law (composite lands later)."""
    try:
        flexarm.Scenario.load(LOOP_FILES["ideal"]).replace({"controller.kind": law})
    except ValueError:
        return False
    return True


def _get(d: dict[str, Any], key: str) -> Any:
    for part in key.split("."):
        d = d[part]
    return d


def gain_edits(sc: flexarm.Scenario, values: dict[str, float]) -> dict[str, Any]:
    """Overrides of ``sc`` that set each gain (``key[i]`` sets the element of the
    scenario's own list)."""
    d = sc.to_dict()
    out: dict[str, Any] = {}
    for name, v in values.items():
        m = re.fullmatch(r"(.+)\[(\d+)\]", name)
        if m:
            key, i = m.group(1), int(m.group(2))
            lst = list(out.get(key, _get(d, key)))
            lst[i] = v
            out[key] = lst
        else:
            out[name] = v
    return out


# -- runs, statuses, figures -----------------------------------------------------

METRICS: dict[str, Any] = {}


def metrics() -> dict[str, Any]:
    if not METRICS:
        METRICS.update({m: m for m in flexarm.metric_names()})
        METRICS[tuning.FORCE_COLUMN] = tuning._force_desired_n
        METRICS[CONTACT_TORQUE] = tau_peak_after_touch
    return METRICS


#: A finite number of a row, or None (a missing figure, NaN, a bool): the
#: tuner's own reading, so that the tables and the objective agree.
num = tuning._number


def status(row: dict[str, Any]) -> str:
    """ok / beyond-range / no-touch / failed: only ``ok`` is a success."""
    if not row.get("ok", False):
        return "failed"
    if row.get("beyond_linear_range"):
        return "beyond-range"
    if num(row.get("first_touch_s")) is None:
        return "no-touch"
    return "ok"


def failed_at(row: dict[str, Any]) -> str:
    m = re.search(r"stopped at t = ([0-9.eE+-]+) s", str(row.get("error") or ""))
    return f" at {float(m.group(1)):.3g} s" if m else ""


def torque_peak(row: dict[str, Any]) -> float | None:
    p = [num(row.get(k)) for k in ("tau1_peak_nm", "tau2_peak_nm")]
    return None if any(x is None for x in p) else max(p)  # type: ignore[type-var]


#: The larger peak joint torque from the first touch on (a column of every run
#: of the study, tuning included, read from the run's log).
CONTACT_TORQUE = "tau_peak_after_touch_nm"


def tau_peak_after_touch(log: dict[str, Any]) -> float:
    """max_j max |tau_j(t)| over the logged rows from the first one in contact
    on (NaN without a touch). The whole run's peak (``tau1_peak_nm``) is the
    approach's for every law that shares the approach (11.2 N m at its start
    on the paper's circle), so only this one says what a law's contact phase
    costs in torque; it includes the impact's transient."""
    contact = np.asarray(log.get("in_contact", []), dtype=bool)
    tau = np.asarray(log.get("tau", []), dtype=float)
    if not contact.any() or tau.size == 0:
        return math.nan
    first = int(np.argmax(contact))
    return float(np.max(np.abs(tau[first:])))


def torque_contact(row: dict[str, Any]) -> float | None:
    return num(row.get(CONTACT_TORQUE))


def force_rel(row: dict[str, Any]) -> float | None:
    e, f = num(row.get("steady_force_error_rms_n")), num(row.get(tuning.FORCE_COLUMN))
    return None if e is None or f is None or f <= 0 else e / f


def run_set(sc: flexarm.Scenario, members: list[tuple[str, dict[str, Any]]], executor: Any) -> list[dict[str, Any]]:
    """One sweep of ``sc`` over the members' overrides; each row gains its label,
    status and per-run objective."""
    res = flexarm.sweep(sc, [kw for _, kw in members], metrics=metrics(), executor=executor)
    rows = []
    for (label, _), r in zip(members, res.rows):
        r = {k: v for k, v in r.items() if k != "wall_time_s"}
        r["member"], r["status"] = label, status(r)
        r["objective"] = tuning.default_objective(r)
        rows.append(r)
    return rows


FIG_COLS = ["status", "objective", "first_touch_s", "steady_force_error_mean_n", "steady_force_error_rms_n",
            "settling_time_s", "tracking_error_rms_m", "tau1_peak_nm", "tau2_peak_nm", "tip_deflection_peak_mm",
            "deflection_ratio_max", "lift_offs", "impact_peak_n", CONTACT_TORQUE]


def fig_cols() -> list[str]:
    names = set(flexarm.metric_names())
    return FIG_COLS + [m for m in EXTRA_METRICS if m in names]


def write_csv(path: str, rows: list[dict[str, Any]], cols: list[str]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})


def fmt(v: Any, digits: int = 4) -> str:
    x = num(v)
    if x is None:
        return "-" if not isinstance(v, bool) else str(v).lower()
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    out = {"ok": 0, "beyond-range": 0, "no-touch": 0, "failed": 0}
    for r in rows:
        out[r["status"]] += 1
    return out


def mean_objective(rows: list[dict[str, Any]]) -> float:
    return float(sum(r["objective"] for r in rows) / len(rows))


def status_cell(r: dict[str, Any]) -> str:
    s = r["status"]
    if s == "ok":
        # ran, touched, in range: a success by the rule, but a force that
        # never stays in its 5 % band (a bouncing tip) is said so
        if num(r.get("settling_time_s")) is None:
            return f"ok, **never settles** (lift-offs: {fmt(r.get('lift_offs'))})"
        return "ok"
    if s == "failed":
        return f"**failed{failed_at(r)}**"
    if s == "beyond-range":
        return f"**beyond range** ({fmt(r.get('deflection_ratio_max'), 3)} l)"
    return "**no touch**"


# -- Pareto ---------------------------------------------------------------------

PARETO_AXES = ("force_error_rel", "tracking_rms_m", "torque_contact_nm")


def candidate_figures(h: dict[str, Any]) -> dict[str, Any] | None:
    """A candidate's three figures, the means over its set; None unless every run
    of the set is ok (a candidate with a failed or beyond-range run is no trade)."""
    rows = h["rows"]
    if any(status(r) != "ok" for r in rows):
        return None
    f = [force_rel(r) for r in rows]
    t = [num(r.get("tracking_error_rms_m")) for r in rows]
    q = [torque_contact(r) for r in rows]
    qa = [torque_peak(r) for r in rows]
    if any(x is None for x in f + t + q + qa):
        return None
    n = len(rows)
    return {"force_error_rel": sum(f) / n, "tracking_rms_m": sum(t) / n,  # type: ignore[arg-type]
            "torque_contact_nm": sum(q) / n, "torque_peak_nm": sum(qa) / n}  # type: ignore[arg-type]


def dominates(a: dict[str, float], b: dict[str, float]) -> bool:
    return all(a[k] <= b[k] for k in PARETO_AXES) and any(a[k] < b[k] for k in PARETO_AXES)


def pareto_front(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The non-dominated points (minimising every axis); equal points kept once."""
    front: list[dict[str, Any]] = []
    for p in points:
        if any(dominates(q, p) for q in points):
            continue
        if any(all(q[k] == p[k] for k in PARETO_AXES) for q in front):
            continue
        front.append(p)
    return front


# -- executors ------------------------------------------------------------------


def make_executor(name: str, workers: int) -> tuple[Any, Any]:
    """(executor for flexarm.sweep / tune, close function)."""
    if name == "threads":
        return None, lambda: None
    if name == "processes":
        from concurrent.futures import ProcessPoolExecutor

        ex = ProcessPoolExecutor(max_workers=workers)
        return ex, ex.shutdown
    if name == "dask":
        import distributed

        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = distributed.Client(cluster, timeout=60)

        def close() -> None:
            client.close()
            cluster.close()

        return client, close
    raise ValueError(f"--executor: {name!r} is not threads, processes or dask")


# -- the study ------------------------------------------------------------------


class Study:
    def __init__(self, outdir: str, setting: Setting, laws: list[str], loops: list[str], executor: Any,
                 out: Any) -> None:
        self.outdir, self.s, self.laws, self.loops, self.ex, self.out = outdir, setting, laws, loops, executor, out
        self.tuned: dict[tuple[str, str], Any] = {}  # (loop, law) -> TuneResult
        self.runs: list[dict[str, Any]] = []
        self.objectives: list[dict[str, Any]] = []
        self.walls: dict[str, float] = {}
        for d in ["tuned", "history", "stability"]:
            os.makedirs(os.path.join(outdir, d), exist_ok=True)

    def timed(self, name: str, t0: float) -> None:
        self.walls[name] = self.walls.get(name, 0.0) + time.monotonic() - t0
        print(f"  {name}: {self.walls[name]:.1f} s", file=sys.stderr)

    def scenario(self, loop: str, law: str) -> flexarm.Scenario:
        """The tuned scenario of (loop, law) if tuned, else the law's own gains."""
        res = self.tuned.get((loop, law))
        return res.scenario if res is not None else law_scenario(loop_base(loop, self.s.duration), law)

    # tuning ---------------------------------------------------------------
    def tune(self) -> None:
        for loop in self.loops:
            base = loop_base(loop, self.s.duration)
            train = self.s.train(loop)
            for law in self.laws:
                t0 = time.monotonic()
                res = flexarm.tune(law_scenario(base, law), TUNED[law], scenarios=[kw for _, kw in train],
                                   budget=self.s.budget, seed=self.s.seed, executor=self.ex,
                                   population=self.s.population,
                                   metrics={CONTACT_TORQUE: tau_peak_after_touch})
                self.tuned[(loop, law)] = res
                tag = f"{loop}-{law}"
                with open(os.path.join(self.outdir, "tuned", f"{tag}.toml"), "w") as f:
                    f.write(res.to_toml())
                hist = [{"candidate": h["candidate"], "generation": h["generation"], "params": h["params"],
                         "objective": h["objective"], "objectives": h["objectives"],
                         "figures": [{k: r.get(k) for k in ["member", *fig_cols()] if k in r} | {"status": status(r)}
                                     for r in h["rows"]]}
                        for h in res.history]
                with open(os.path.join(self.outdir, "history", f"{tag}.json"), "w") as f:
                    json.dump({"loop": loop, "law": law, "params": {k: list(v) for k, v in TUNED[law].items()},
                               "training_set": [lab for lab, _ in train], "budget": res.budget, "seed": res.seed,
                               "population": res.population, "best": res.best, "baseline": res.baseline,
                               "best_objective": res.best_objective, "baseline_objective": res.baseline_objective,
                               "history": hist}, f, indent=1, default=str)
                for which, rows in (("tuned", res.best_rows), ("untuned", res.baseline_rows)):
                    for (label, _), r in zip(train, rows):
                        r = dict(r)
                        r["member"], r["status"] = label, status(r)
                        r["objective"] = tuning.default_objective(r)
                        self.runs.append({"loop": loop, "law": law, "gains": which, "set": "train", **r})
                print(f"{tag}: {res!r}", file=sys.stderr)
                self.timed(f"tune {tag}", t0)

    # held-out -------------------------------------------------------------
    def heldout(self) -> None:
        for loop in self.loops:
            base = loop_base(loop, self.s.duration)
            held = self.s.heldout(loop)
            for law in self.laws:
                t0 = time.monotonic()
                res = self.tuned.get((loop, law))
                pairs = [("untuned", law_scenario(base, law))]
                if res is not None:
                    pairs.insert(0, ("tuned", res.scenario))
                for which, sc in pairs:
                    for r in run_set(sc, held, self.ex):
                        self.runs.append({"loop": loop, "law": law, "gains": which, "set": "heldout", **r})
                self.timed(f"held-out {loop}-{law}", t0)
            if loop == "rig":
                # examples/rig-loop.toml as shipped: its Hamiltonian law, its own gains
                t0 = time.monotonic()
                shipped = flexarm.Scenario.load(LOOP_FILES["rig"])
                for r in run_set(shipped, [("examples/rig-loop.toml as shipped", {})], self.ex):
                    self.runs.append({"loop": loop, "law": "hamiltonian", "gains": "shipped", "set": "shipped", **r})
                self.timed("shipped rig-loop", t0)
                t0 = time.monotonic()
                for r in self.unfiltered_runs():
                    self.runs.append(r)
                self.timed("rig loop, rate filter removed", t0)
        for loop in self.loops:
            for law in self.laws:
                rec: dict[str, Any] = {"loop": loop, "law": law}
                for which in ("tuned", "untuned"):
                    for st in ("train", "heldout"):
                        rows = [r for r in self.runs if (r["loop"], r["law"], r["gains"], r["set"]) == (loop, law, which, st)]
                        if rows:
                            rec[f"{which}_{st}_objective"] = mean_objective(rows)
                            for k, n in counts(rows).items():
                                rec[f"{which}_{st}_{k}"] = n
                res = self.tuned.get((loop, law))
                if res is not None:
                    rec["tuned_gains"] = res.best
                    rec["own_gains"] = res.baseline
                self.objectives.append(rec)

    def unfiltered_runs(self) -> list[dict[str, Any]]:
        """The rig loop with its rate filter removed (``sensors.joint_rate.cutoff_hz``
        = 0: rates and the gauge's deflection rate as backward differences of the
        noisy, quantised readings), on the nominal circle, for the laws that read
        the gauge's rate (composite) and, for contrast, the one that does not
        (hybrid, the composite law's slow law): own and tuned gains."""
        out: list[dict[str, Any]] = []
        for law in [w for w in ("composite", "hybrid") if w in self.laws]:
            res = self.tuned.get(("rig", law))
            pairs = [("untuned", law_scenario(loop_base("rig", self.s.duration, unfiltered=True), law))]
            if res is not None:
                pairs.append(("tuned", flexarm.Scenario.from_toml(unfilter(res.scenario.to_toml()))))
            for which, sc in pairs:
                for r in run_set(sc, [("rig loop, no rate filter, R 0.5, F* 1, seed 1", self.s.nominal("rig"))], self.ex):
                    out.append({"loop": "rig", "law": law, "gains": f"{which}, no rate filter", "set": "shown", **r})
        return out

    def write_runs(self) -> None:
        cols = ["loop", "law", "gains", "set", "member"] + fig_cols() + ["error"]
        write_csv(os.path.join(self.outdir, "runs.csv"), self.runs, cols)
        keys: list[str] = []
        for rec in self.objectives:
            keys += [k for k in rec if k not in keys and not isinstance(rec[k], dict)]
        write_csv(os.path.join(self.outdir, "objectives.csv"), self.objectives, keys)
        with open(os.path.join(self.outdir, "objectives.json"), "w") as f:
            json.dump(self.objectives, f, indent=1)

    def tables_objectives(self) -> None:
        o = self.out
        o(f"## Tuning with equal effort: budget {self.s.budget}, seed {self.s.seed}, the default objective")
        o()
        o("Mean objective (flexarm.tuning.default_objective) over each set; counts of the held-out runs "
          "(ok / beyond range / no touch / failed: only ok is a success).")
        o()
        body = []
        for rec in self.objectives:
            def cnt(p: str) -> str:
                return "/".join(str(rec.get(f"{p}_{k}", "-")) for k in ("ok", "beyond-range", "no-touch", "failed"))

            body.append([rec["loop"], rec["law"], fmt(rec.get("untuned_train_objective")),
                         fmt(rec.get("tuned_train_objective")), fmt(rec.get("untuned_heldout_objective")),
                         fmt(rec.get("tuned_heldout_objective")), cnt("untuned_heldout"), cnt("tuned_heldout")])
        o(table(["loop", "law", "own gains, train", "tuned, train", "own gains, held-out", "tuned, held-out",
                 "held-out own (ok/beyond/no touch/failed)", "held-out tuned"], body))
        o()
        shipped = [r for r in self.runs if r["gains"] == "shipped"]
        for r in shipped:
            o(f"examples/rig-loop.toml as shipped (the Hamiltonian law, its own gains, no rotor): {status_cell(r)}.")
            o()
        shown = [r for r in self.runs if r["set"] == "shown"]
        if shown:
            o("The rig loop with its 40 Hz rate filter removed (`sensors.joint_rate.cutoff_hz = 0`: the rates, "
              "and the composite law's deflection rate from the 5e-4 rad gauge noise, as one-period differences):")
            o()
            body = [[r["law"], r["gains"], status_cell(r), fmt(r.get("lift_offs")), fmt(r.get("steady_force_error_mean_n")),
                     fmt(r.get("steady_force_error_rms_n")), fmt(r.get("tip_deflection_peak_mm"))] for r in shown]
            o(table(["law", "gains", "status", "lift-offs", "F err mean (N)", "F err RMS (N)", "deflection peak (mm)"], body))
            o()
        body = []
        for (loop, law), res in self.tuned.items():
            for k, v in res.best.items():
                body.append([loop, law, f"`{k}`", fmt(res.baseline.get(k)), fmt(v), res.scales[k],
                             at_bound(v, TUNED[law][k])])
        if body:
            o("### The tuned gains")
            o()
            o("A gain within 2 % of its range (of ln x on a log scale) from a bound is marked: the optimum may "
              "lie past it.")
            o()
            o(table(["loop", "law", "key", "own", "tuned", "searched", "at a bound"], body))
            o()
        held = [r for r in self.runs if r["set"] == "heldout" and r["gains"] == "tuned"]
        if held:
            o("### The held-out runs, tuned gains")
            o()
            extra = [m for m in EXTRA_METRICS if m in flexarm.metric_names()][:2]
            body = [[r["loop"], r["law"], r["member"], status_cell(r), fmt(r["objective"]),
                     fmt(r.get("steady_force_error_mean_n")), fmt(r.get("steady_force_error_rms_n")),
                     fmt(r.get("tracking_error_rms_m")), fmt(torque_peak(r)), fmt(torque_contact(r)),
                     fmt(r.get("tip_deflection_peak_mm"))]
                    + [fmt(r.get(m)) for m in extra] for r in held]
            o(table(["loop", "law", "scenario", "status", "objective", "F err mean (N)", "F err RMS (N)",
                     "tracking RMS (m)", "peak torque (N m)", "peak torque after touch (N m)",
                     "deflection peak (mm)"] + extra, body))
            o()

    # Pareto ---------------------------------------------------------------
    def pareto(self) -> None:
        t0 = time.monotonic()
        allp, fronts = [], []
        for (loop, law), res in self.tuned.items():
            pts = []
            for h in res.history:
                fig = candidate_figures(h)
                if fig is not None:
                    pts.append({"loop": loop, "law": law, "candidate": h["candidate"], "objective": h["objective"],
                                **fig, "gains": json.dumps(h["params"])})
            front = pareto_front(pts)
            ids = {p["candidate"] for p in front}
            for p in pts:
                p["on_front"] = p["candidate"] in ids
            allp += pts
            fronts += sorted(front, key=lambda p: p["force_error_rel"])
        cols = ["loop", "law", "candidate", "objective", *PARETO_AXES, "torque_peak_nm", "on_front", "gains"]
        write_csv(os.path.join(self.outdir, "pareto_all.csv"), allp, cols)
        write_csv(os.path.join(self.outdir, "pareto.csv"), fronts, cols)
        o = self.out
        o("## The Pareto fronts of the tuning histories")
        o()
        o("Candidates whose every training run is ok; the means over the training set of the steady force "
          "error RMS / F*, the tracking RMS and the larger peak joint torque from the first touch on "
          "(the axes); the non-dominated set. The whole run's peak torque (the approach's) is shown beside "
          "it for the front.")
        o()
        body = []
        for (loop, law), res in self.tuned.items():
            n_ok = sum(1 for p in allp if (p["loop"], p["law"]) == (loop, law))
            fr = [p for p in fronts if (p["loop"], p["law"]) == (loop, law)]
            rng = (lambda k: f"{fmt(min(p[k] for p in fr))} to {fmt(max(p[k] for p in fr))}") if fr else (lambda k: "-")
            body.append([loop, law, f"{n_ok} of {len(res.history)}", str(len(fr)), rng("force_error_rel"),
                         rng("tracking_rms_m"), rng("torque_contact_nm"), rng("torque_peak_nm")])
        o(table(["loop", "law", "candidates all ok", "on the front", "F err RMS / F*", "tracking RMS (m)",
                 "peak torque after touch (N m)", "whole-run peak torque (N m)"], body))
        o()
        plot_pareto(self.outdir, allp, self.loops)
        self.timed("pareto", t0)

    # stability maps ---------------------------------------------------------
    def stability(self) -> None:
        o = self.out
        o(f"## Gain-stability maps ({self.s.grid} x {self.s.grid}, the other gains tuned)")
        o()
        o("`.` ok, `b` beyond the linear range, `x` failed, `-` never touched; rows: the first gain "
          "(low to high), columns: the second.")
        o()
        for loop in self.loops:
            for law in self.laws:
                t0 = time.monotonic()
                sc = self.scenario(loop, law).replace(self.s.nominal(loop))
                (k1, b1), (k2, b2) = list(TUNED[law].items())[:2]
                g1, g2 = axis(b1, self.s.grid), axis(b2, self.s.grid)
                res = self.tuned.get((loop, law))
                own = dict(res.best) if res is not None else {}
                members = []
                for x in g1:
                    for y in g2:
                        vals = {**own, k1: x, k2: y}
                        members.append((f"{x:.4g},{y:.4g}", gain_edits(sc, vals)))
                rows = run_set(sc, members, self.ex)
                pts = [{"loop": loop, "law": law, k1: x, k2: y, **{c: r.get(c) for c in fig_cols()}}
                       for (x, y), r in zip([(x, y) for x in g1 for y in g2], rows)]
                tag = f"{loop}-{law}"
                write_csv(os.path.join(self.outdir, "stability", f"{tag}.csv"), pts, ["loop", "law", k1, k2] + fig_cols())
                mark = {"ok": ".", "beyond-range": "b", "failed": "x", "no-touch": "-"}
                o(f"**{loop}, {law}**: `{k1}` (rows, {fmt(g1[0])} to {fmt(g1[-1])}) x `{k2}` "
                  f"(columns, {fmt(g2[0])} to {fmt(g2[-1])}); {counts(rows)['ok']} of {len(rows)} ok")
                o()
                o("```text")
                for i in range(len(g1)):
                    o(f"{fmt(g1[i]):>9} " + " ".join(mark[rows[i * len(g2) + j]["status"]] for j in range(len(g2))))
                o("```")
                o()
                plot_stability(self.outdir, tag, k1, k2, g1, g2, rows)
                self.timed(f"stability {tag}", t0)

    # robustness -------------------------------------------------------------
    def robust(self) -> None:
        rows_all = []
        for loop in self.loops:
            for law in self.laws:
                t0 = time.monotonic()
                sc = self.scenario(loop, law)
                nominal = self.s.nominal(loop)
                cases = self.s.robust()
                rows = run_set(sc, [(lab, {**nominal, **kw}) for lab, kw in cases], self.ex)
                for r in rows:
                    rows_all.append({"loop": loop, "law": law,
                                     "gains": "tuned" if (loop, law) in self.tuned else "untuned", **r})
                self.timed(f"robust {loop}-{law}", t0)
        write_csv(os.path.join(self.outdir, "robust.csv"), rows_all, ["loop", "law", "gains", "member"] + fig_cols() + ["error"])
        o = self.out
        o("## Robustness with the tuned gains (R 0.5 m, F* = 1 N)")
        o()
        body = [[r["loop"], r["member"], r["law"], status_cell(r), fmt(r.get("steady_force_error_mean_n")),
                 fmt(r.get("settling_time_s")), fmt(r.get("tracking_error_rms_m")), fmt(r.get("lift_offs")),
                 fmt(torque_peak(r)), fmt(torque_contact(r)), fmt(r.get("tip_deflection_peak_mm"))]
                for r in sorted(rows_all, key=lambda r: (r["loop"], r["member"]))]
        o(table(["loop", "case", "law", "status", "F err mean (N)", "settling 5 % (s)", "tracking RMS (m)",
                 "lift-offs", "peak torque (N m)", "after touch (N m)", "deflection peak (mm)"], body))
        o()

    # eigen ------------------------------------------------------------------
    def eigen_scenario(self, loop: str, law: str, own: bool = False) -> flexarm.Scenario:
        """The nominal scenario of (loop, law) for a linearisation: under the rig
        loop with the encoders' quantiser as a unit gain (resolution 0), since a
        staircase has slope 0 between its steps and the linearised law would
        see no angle at all. ``own``: the law's own gains, tuned or not."""
        sc = law_scenario(loop_base(loop, self.s.duration), law) if own else self.scenario(loop, law)
        sc = sc.replace(self.s.nominal(loop))
        if loop == "rig":
            sc = sc.replace({"sensors.joint_angle.resolution": 0.0})
        return sc

    def eigen(self) -> None:
        """The linearised sampled loops (``Simulator.linearize``): each law at its
        tuned gains (own gains where not tuned) on the nominal circle, in contact
        late in the run, and force-pi's integral gain across its range."""
        at = self.s.duration - 1.0
        body, rows = [], []
        for loop in self.loops:
            for law in self.laws:
                sc = self.eigen_scenario(loop, law)
                js, err = linearize(sc, at)
                r = eigen_row(f"{loop}, R 0.5, F* 1", law, js, err)
                body.append(r)
        if "force-pi" in self.laws:
            # The integral gain across its bounds, the other gains tuned, and at
            # the law's own gains (normal damping 0.5 N s/m, where the stability
            # map shows the integral gain's limit).
            lo, hi = TUNED["force-pi"]["controller.force_pi.force_integral_gain"]
            for loop in self.loops:
                for which in ("tuned", "own"):
                    if which == "tuned" and (loop, "force-pi") not in self.tuned:
                        continue
                    sc = self.eigen_scenario(loop, "force-pi", own=(which == "own"))
                    for g in axis((lo, hi), self.s.grid):
                        js, err = linearize(sc.replace({"controller.force_pi.force_integral_gain": g}), at)
                        body.append(eigen_row(f"{loop}, force-pi ki = {g:.4g} 1/s, other gains {which}", "force-pi", js, err))
        header = ["case", "law", "t (s)", "contact", "spectral radius", "largest multiplier", "least damped pair",
                  "pairs under 50 Hz (f, zeta)", "verdict"]
        for r in body:
            rows.append(dict(zip(header, r)))
        write_csv(os.path.join(self.outdir, "eigen.csv"), rows, header)
        o = self.out
        o(f"## The linearised sampled loops at t = {at:g} s (`Simulator.linearize`, as `flexarm linearize`)")
        o()
        o("The rig loop linearised with its encoders' quantiser as a unit gain. A spectral radius within "
          f"{MARGINAL:g} of 1 is marginal: a state the loop does not move, not a verdict.")
        o()
        o(table(header, body))
        o()


def at_bound(v: float, bounds: tuple[float, float]) -> str:
    """"low"/"high" if ``v`` lies within 2 % of its search range (in ln x where
    the range spans a decade, as tune searches it) of a bound, else ""."""
    lo, hi = float(bounds[0]), float(bounds[1])
    if lo > 0 and hi / lo >= 10.0:
        u, ulo, uhi = math.log(v), math.log(lo), math.log(hi)
    else:
        u, ulo, uhi = v, lo, hi
    tol = 0.02 * (uhi - ulo)
    return "**low**" if u - ulo <= tol else "**high**" if uhi - u <= tol else ""


def axis(bounds: tuple[float, float], n: int) -> list[float]:
    lo, hi = float(bounds[0]), float(bounds[1])
    if lo > 0 and hi / lo >= 10.0:
        return [lo * (hi / lo) ** (i / (n - 1)) for i in range(n)]
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def linearize(sc: flexarm.Scenario, at: float) -> tuple[dict[str, Any] | None, str | None]:
    """The linearised sampled loop (``Simulator.linearize``, as ``flexarm
    linearize``) at the first period boundary at or after ``at``: (its figures,
    None) or (None, why not)."""
    try:
        sim = flexarm.Simulator(sc)
        while sim.t < at - 1e-9 and not sim.finished:
            sim.step()
        d = sim.linearize()
    except (flexarm.SimulationError, ValueError) as e:
        return None, str(e)
    T = d["period"]
    mus = [complex(m) for m in d["multipliers"] if abs(m) > 0]
    lams = [np.log(m) / T for m in mus]

    def zeta(lam: complex) -> float:
        return -lam.real / abs(lam)

    top = max(range(len(mus)), key=lambda i: abs(mus[i]))
    # An oscillatory pair: above 1 mHz (the slowest pair of these loops is near
    # 0.08 Hz; below, a real double root split by rounding).
    pairs = [i for i, lam in enumerate(lams) if lam.imag / (2 * math.pi) > 1e-3]
    least = min(pairs, key=lambda i: zeta(lams[i])) if pairs else None
    return {
        "t": d["t"], "contact": "free" if "theta2" in d["states"] else "rigid",
        "spectral_radius": float(d["spectral_radius"]),
        "largest": (f"{abs(lams[top].imag) / (2 * math.pi):.3g} Hz, zeta {zeta(lams[top]):.3g}"
                    if abs(lams[top].imag) / (2 * math.pi) > 1e-3 else f"real, {lams[top].real:.3g} 1/s"),
        "least_damped": (f"{lams[least].imag / (2 * math.pi):.4g} Hz, zeta {zeta(lams[least]):.3g}"
                         if least is not None else "-"),
        # every oscillatory pair below 50 Hz (the contact modes), by frequency
        "pairs": "; ".join(f"{lams[i].imag / (2 * math.pi):.4g} Hz, {zeta(lams[i]):.3g}"
                           for i in sorted((i for i in pairs if lams[i].imag / (2 * math.pi) < 50.0),
                                           key=lambda i: lams[i].imag)) or "-",
    }, None


def eigen_row(label: str, law: str, js: dict[str, Any] | None, err: str | None) -> list[str]:
    """case, law, t, contact, spectral radius, the largest multiplier (real: its
    rate; a pair: f and zeta), the least damped oscillatory pair (f, zeta), verdict."""
    if js is None:
        short = err or "-"
        m = re.search(r"stopped at t = ([0-9.]+) s", short)
        if m:
            short = f"run failed at {float(m.group(1)):.4g} s"
        elif "crossed a contact event" in short:
            short = "perturbation crosses a contact event"
        return [label, law, "-", "-", "-", "-", "-", "-", short.replace("|", "/")]
    rho = js["spectral_radius"]
    return [label, law, f"{js['t']:.4g}", js["contact"], f"{rho:.6f}", js["largest"], js["least_damped"],
            js["pairs"], verdict(rho)]


#: |mu| within this of 1 is "marginal": a state the loop does not move (the
#: difference filter's held sample, an integrator frozen out of contact), not a
#: verdict the linearisation's rounding can settle.
MARGINAL = 1e-6


def verdict(rho: float) -> str:
    if rho > 1.0 + MARGINAL:
        return "**unstable**"
    if rho >= 1.0 - MARGINAL:
        return "marginal (|mu| = 1 to 1e-6)"
    return "stable"


# -- figures (with matplotlib only) -----------------------------------------------


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def plot_pareto(outdir: str, pts: list[dict[str, Any]], loops: list[str]) -> None:
    plt = _pyplot()
    if plt is None:
        return
    for loop in loops:
        sel = [p for p in pts if p["loop"] == loop]
        if not sel:
            continue
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        for law in dict.fromkeys(p["law"] for p in sel):
            lp = [p for p in sel if p["law"] == law]
            fr = [p for p in lp if p["on_front"]]
            for ax, yk in zip(axes, ("tracking_rms_m", "torque_contact_nm")):
                line = ax.plot([p["force_error_rel"] for p in lp], [p[yk] for p in lp], ".", alpha=0.3)[0]
                ax.plot([p["force_error_rel"] for p in fr], [p[yk] for p in fr], "o", color=line.get_color(), label=law)
        for ax, yl in zip(axes, ("tracking RMS (m)", "peak torque after the touch (N m)")):
            ax.set_xlabel("steady force error RMS / F*")
            ax.set_ylabel(yl)
            ax.set_xscale("log")
            ax.set_yscale("log")
        axes[0].legend()
        fig.suptitle(f"Tuning histories, {loop} loop (filled: the non-dominated set)")
        fig.tight_layout()
        fig.savefig(os.path.join(outdir, f"pareto-{loop}.png"), dpi=110)
        plt.close(fig)


def plot_stability(outdir: str, tag: str, k1: str, k2: str, g1: list[float], g2: list[float],
                   rows: list[dict[str, Any]]) -> None:
    plt = _pyplot()
    if plt is None:
        return
    colour = {"ok": "tab:green", "beyond-range": "tab:orange", "failed": "tab:red", "no-touch": "tab:gray"}
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for st, c in colour.items():
        xs = [g2[i % len(g2)] for i, r in enumerate(rows) if r["status"] == st]
        ys = [g1[i // len(g2)] for i, r in enumerate(rows) if r["status"] == st]
        if xs:
            ax.scatter(xs, ys, c=c, s=60, label=st, marker="s")
    ax.set_xlabel(k2)
    ax.set_ylabel(k1)
    for set_scale, g in ((ax.set_xscale, g2), (ax.set_yscale, g1)):
        if g[0] > 0 and g[-1] / g[0] >= 10:
            set_scale("log")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.set_title(tag)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "stability", f"{tag}.png"), dpi=110)
    plt.close(fig)


# -- main -----------------------------------------------------------------------


#: The cases of the fixed-gain study over ``flexarm compare`` that this driver
#: replaced (docs/comparison.md's tables before the tuned study came from it:
#: ``git show a4e2446:docs/comparison.md``).
FIXED_GAIN_CASES = {"circle", "force1", "wall", "error5", "wall5", "modes", "tipmass", "rate250", "sweep", "diagnose"}


def parse_list(s: str, valid: list[str], what: str) -> list[str]:
    out = [x.strip() for x in s.split(",") if x.strip()]
    bad = [x for x in out if x not in valid]
    if bad or not out:
        old = [x for x in bad if what == "--cases" and x in FIXED_GAIN_CASES]
        hint = (f"; {', '.join(old)}: a case of the fixed-gain study, "
                "git show 25014d1:scripts/comparison_study.py (docs/comparison.md, 'The study')") if old else ""
        raise SystemExit(f"comparison_study.py: {what}: {', '.join(bad) or 'empty'} not in {', '.join(valid)}{hint}")
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("outdir")
    ap.add_argument("--quick", action="store_true", help="a small budget, 6 s runs, 2-scenario sets")
    ap.add_argument("--laws", default=",".join(ALL_LAWS), help="default: every law this build has")
    ap.add_argument("--loops", default="ideal,rig")
    ap.add_argument("--cases", default=",".join(ALL_CASES))
    ap.add_argument("--executor", default="threads", choices=["threads", "processes", "dask"])
    ap.add_argument("--workers", type=int, default=2, help="processes or Dask workers (default 2)")
    ap.add_argument("--budget", type=int, help="candidates per law (default 10 quick, 200 full)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    laws = parse_list(a.laws, ALL_LAWS, "--laws")
    skipped = [law for law in laws if not law_known(law)]
    for law in skipped:
        print(f"comparison_study.py: this build of flexarm has no controller.kind = {law!r}: skipped", file=sys.stderr)
    laws = [law for law in laws if law not in skipped]
    if not laws:
        raise SystemExit("comparison_study.py: no law to study")
    loops = parse_list(a.loops, list(LOOP_FILES), "--loops")
    cases = parse_list(a.cases, ALL_CASES, "--cases")
    setting = Setting(a.quick, a.budget, a.seed)
    os.makedirs(a.outdir, exist_ok=True)
    md: list[str] = []

    def out(s: str = "") -> None:
        print(s)
        md.append(s)

    t_start = time.monotonic()
    executor, close = make_executor(a.executor, a.workers)
    try:
        st = Study(a.outdir, setting, laws, loops, executor, out)
        out(f"# flexarm comparison study ({'quick' if a.quick else 'full'} setting)")
        out()
        out(f"Laws {', '.join(laws)}; loops {', '.join(loops)}; joint 2's rotor hub_inertia = {HUB_INERTIA} kg m^2; "
            f"{setting.duration:g} s runs." + (f" Not in this build: {', '.join(skipped)}." if skipped else ""))
        out()
        if "tune" in cases:
            st.tune()
        if "heldout" in cases:
            st.heldout()
        if st.runs:
            st.write_runs()
            st.tables_objectives()
        if "pareto" in cases and st.tuned:
            st.pareto()
        if "stability" in cases:
            st.stability()
        if "robust" in cases:
            st.robust()
        if "eigen" in cases:
            t0 = time.monotonic()
            st.eigen()
            st.timed("eigen", t0)
    finally:
        close()
    total = time.monotonic() - t_start
    out(f"Wall time: {total:.1f} s ({a.executor}, {os.cpu_count()} cores).")
    print(f"wall time {total:.1f} s", file=sys.stderr)
    with open(os.path.join(a.outdir, "tables.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    summary = {"quick": a.quick, "budget": setting.budget, "seed": setting.seed, "duration_s": setting.duration,
               "laws": laws, "skipped_laws": skipped, "loops": loops, "cases": cases, "executor": a.executor,
               "hub_inertia": HUB_INERTIA, "tuned_params": {law: {k: list(v) for k, v in TUNED[law].items()} for law in laws},
               "train": {loop: [lab for lab, _ in setting.train(loop)] for loop in loops},
               "heldout": {loop: [lab for lab, _ in setting.heldout(loop)] for loop in loops},
               "wall_time_s": total, "wall_times_s": st.walls}
    with open(os.path.join(a.outdir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    return summary


if __name__ == "__main__":
    main()
