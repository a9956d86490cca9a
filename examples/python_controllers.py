"""Bring your own controller from Python: a joint PD law against the paper case,
run twice, as a callback (`Simulator(sc, controller=f)`) and as a loop of
`step(tau)` with `controller.kind = "external"`; the two runs are identical to the
bit. docs/python.md walks through it.

    python examples/python_controllers.py [OUTDIR]

writes joint_angles.png, contact_force.png and tip_path.png to OUTDIR (default
docs/figures/python) when matplotlib is installed, and prints the figures of merit.
Importing it runs nothing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import flexarm

ROOT = Path(__file__).resolve().parent.parent

# The PD law: hold theta1, fold the elbow past the surface (theta2 = 2.094 rad puts
# the undeformed tip on the circle of radius 0.5 m), so that the tip presses on it.
TARGET = np.array([1.5, 2.25])   # rad
KP = np.array([40.0, 1.0])       # N m / rad
KD = np.array([15.0, 0.1])       # N m s / rad: more on joint 2 excites the beam at 1 kHz


def pd(s: flexarm.Sensors) -> np.ndarray:
    """Joint PD: the torques [tau1, tau2] (N m) from one sensor sample."""
    return KP * (TARGET - s.theta) - KD * s.theta_dot


def run_callback(sc: flexarm.Scenario) -> dict:
    """The law as a callback: called once per control period by run()."""
    return flexarm.Simulator(sc, controller=pd).run()


def run_steps(sc: flexarm.Scenario) -> dict:
    """The same law, the loop written out: step(tau) holds tau for one period and
    returns the sensors at its end."""
    sim = flexarm.Simulator(sc.replace({"controller.kind": "external"}))
    s = sim.sensors()
    while not sim.finished:
        s = sim.step(pd(s))
    return sim.log()


def static_balance(log: dict, l1: float = 0.5) -> tuple[float, float]:
    """At rest on the circle, the joint-2 torque balances the moment of the tip
    force about joint 2. The force is along the radius from joint 1, n = tip /
    |tip|, so its moment about joint 2 is |elbow x n| F (tip x n = 0, bent beam or
    not). Returns (tau2, |elbow x n| F) at the last row, N m."""
    th1 = log["theta"][-1, 0]
    elbow = l1 * np.array([np.cos(th1), np.sin(th1)])
    n = log["tip"][-1] / np.linalg.norm(log["tip"][-1])
    lever = abs(elbow[0] * n[1] - elbow[1] * n[0])
    return float(log["tau"][-1, 1]), lever * float(log["normal_force"][-1])


def summary(log: dict) -> dict:
    touching = log["in_contact"]
    return {
        "first_touch_s": float(log["t"][np.argmax(touching)]) if touching.any() else None,
        "normal_force_final_n": float(log["normal_force"][-1]),
        "radius_error_final_m": float(log["radius_error"][-1]),
        "tip_deflection_final_mm": 1e3 * float(log["tip_deflection"][-1]),
        "theta_final_rad": log["theta"][-1].tolist(),
        "tau_peak_nm": np.abs(log["tau"]).max(axis=0).tolist(),
        "tau2_and_moment_of_the_tip_force_nm": static_balance(log),
    }


def plot(log: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    t = log["t"]
    paths = []

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, style in ((0, "-"), (1, "--")):
        ax.plot(t, log["theta"][:, k], style, label=f"theta{k + 1}")
        ax.axhline(TARGET[k], color="grey", lw=0.8, ls=style)
    ax.axhline(np.arccos(-0.5), color="tab:red", lw=0.8, ls=":", label="elbow on the circle")
    ax.set(xlabel="t (s)", ylabel="rad", title="Joint PD against the paper case: joint angles")
    ax.legend(loc="center right")
    paths.append(outdir / "joint_angles.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, log["normal_force"], label="normal force (N)")
    ax.plot(t, 1e2 * log["tip_deflection"], label="tip deflection (cm)")
    peak = float(log["normal_force"].max())
    ax.set_ylim(-6.0, 6.0)
    ax.set(xlabel="t (s)", title=f"Pressing on the circle (impact peak {peak:.0f} N, clipped)")
    ax.legend()
    paths.append(outdir / "contact_force.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.plot(0.5 * np.cos(phi), 0.5 * np.sin(phi), color="grey", lw=0.8, label="surface")
    ax.plot(log["tip"][:, 0], log["tip"][:, 1], label="tip")
    ax.set(xlabel="X (m)", ylabel="Y (m)", aspect="equal", title="Tip path")
    ax.legend()
    paths.append(outdir / "tip_path.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close("all")
    return paths


def main(argv: list[str]) -> None:
    outdir = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "figures" / "python"
    sc = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml").replace({"sim.duration": 5.0})
    a, b = run_callback(sc), run_steps(sc)
    same = all(np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in ("t", "theta", "q", "tau", "normal_force"))
    print("callback and step(tau) runs identical:", same)
    for key, value in summary(a).items():
        print(f"{key}: {value}")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("matplotlib is not installed: no figures", file=sys.stderr)
        return
    for p in plot(a, outdir):
        print("wrote", p)


if __name__ == "__main__":
    main(sys.argv)
