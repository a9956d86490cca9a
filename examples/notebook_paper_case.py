# %% [markdown]
# # The paper case with Python
#
# Choi, Lee and Thompson, "Compliant control of a two-link flexible manipulator by
# constraint Hamiltonian system", Mech. Mach. Theory 33(3), 1998: the scenario of
# `examples/choi1998.toml` simulated with `flexarm.Simulator`, and the paper's
# figures drawn with matplotlib:
#
# - Fig. 3: joint angles theta1, theta2 and their references theta*;
# - Fig. 4a: the tip path on the surface circle; Fig. 4b: normal force and the
#   multipliers lambda against lambda*;
# - Fig. 5: tip deflection; Fig. 6: joint torques.
#
# Run it as a script, `python examples/notebook_paper_case.py [OUTDIR] [SCENARIO]`
# (PNG files in OUTDIR, default `plots/`; SCENARIO default `examples/choi1998.toml`),
# or cell by cell (`# %%`) in an editor that runs such cells. It needs the `flexarm`
# module (`pip install ./crates/flexarm-py`), numpy and matplotlib.
#
# Importing it runs nothing.

# %%
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

import flexarm

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "choi1998.toml"


# %% [markdown]
# ## Simulate
# `Simulator.run()` returns the log as a dict of arrays, the MCAP fields by name.


# %%
def simulate(path: Path) -> tuple[flexarm.Scenario, dict[str, Any]]:
    """The scenario at `path` and the log of its whole run."""
    sc = flexarm.Scenario.load(path)
    sim = flexarm.Simulator(sc)
    log = sim.run()
    stats = sim.stats()
    print(f"{sc.name}: {stats['samples']} samples, {stats['steps']} steps, {stats['rhs_evals']} RHS evaluations")
    return sc, dict(log)


def surface_radius(sc: flexarm.Scenario) -> float | None:
    """The surface circle's radius, m, when `surface.shape = "circle"` (read from the
    scenario text with the standard library's TOML reader)."""
    import tomllib

    surface = tomllib.loads(sc.text).get("surface", {})
    if surface.get("shape", "none") != "circle":
        return None
    return float(surface.get("radius", 0.5))


def contact_switch(log: dict[str, Any]) -> float | None:
    """Time of the first sample in the contact phase, s, if any."""
    for t, phase in zip(log["t"], log["phase"]):
        if phase == "contact":
            return float(t)
    return None


# %% [markdown]
# ## The paper's figures


# %%
def paper_figures(log: dict[str, Any], radius: float | None, outdir: Path) -> list[Path]:
    """Draws Figs. 3-6 of the paper from `log` into `outdir`; returns the files."""
    import matplotlib

    matplotlib.use("Agg")  # files only, no display needed
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    t = log["t"]
    switch = contact_switch(log)
    controlled = any(p != "free" for p in log["phase"])
    written = []

    def mark_switch(ax: Any) -> None:
        if switch is not None:
            ax.axvline(switch, color="0.4", linestyle="--", linewidth=0.8, label=f"contact from {switch:.3g} s")

    def save(fig: Any, name: str) -> None:
        path = outdir / name
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)

    # Fig. 3: joint angles and references.
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for k, ax in enumerate(axes):
        ax.plot(t, log["theta"][:, k], label=f"θ{k + 1}")
        if controlled:
            ax.plot(t, log["theta_desired"][:, k], "r--", label=f"θ{k + 1}*")
        mark_switch(ax)
        ax.set_ylabel(f"θ{k + 1} (rad)")
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Joint angles (Fig. 3)")
    save(fig, "fig3_joint_angles.png")

    # Fig. 4a: tip path on the surface, equal scales.
    fig, ax = plt.subplots(figsize=(6, 6))
    if radius is not None:
        phi = np.linspace(0.0, 2.0 * np.pi, 361)
        ax.plot(radius * np.cos(phi), radius * np.sin(phi), color="0.4", label=f"surface, R = {radius} m")
    ax.plot(log["tip"][:, 0], log["tip"][:, 1], label="tip")
    ax.plot(*log["tip"][0], "ko", label="start")
    ax.plot(*log["tip"][-1], "o", color="tab:red", label="end")
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.legend(loc="upper right")
    ax.set_title("Tip path (Fig. 4a)")
    save(fig, "fig4a_tip_path.png")

    # Fig. 4b: normal force and multipliers.
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    axes[0].plot(t, log["normal_force"], label="normal force")
    axes[0].set_ylabel("normal force (N)")
    for k in range(2):
        ax = axes[k + 1]
        ax.plot(t, log["lambda"][:, k], label=f"λ{k + 1}")
        ax.plot(t, log["lambda_desired"][:, k], "r--", label=f"λ{k + 1}*")
        ax.set_ylabel(f"λ{k + 1}")
    for ax in axes:
        mark_switch(ax)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Contact force and multipliers (Fig. 4b)")
    save(fig, "fig4b_contact_force.png")

    # Fig. 5: tip deflection.
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, 1e3 * log["tip_deflection"])
    mark_switch(ax)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tip deflection (mm)")
    ax.set_title("Tip deflection (Fig. 5)")
    save(fig, "fig5_tip_deflection.png")

    # Fig. 6: joint torques.
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for k, ax in enumerate(axes):
        ax.plot(t, log["tau"][:, k])
        mark_switch(ax)
        ax.set_ylabel(f"τ{k + 1} (N m)")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Joint torques (Fig. 6)")
    save(fig, "fig6_torques.png")
    return written


# %% [markdown]
# ## Run


# %%
def main(argv: list[str]) -> int:
    outdir = Path(argv[1]) if len(argv) > 1 else Path("plots")
    path = Path(argv[2]) if len(argv) > 2 else SCENARIO
    sc, log = simulate(path)
    for p in paper_figures(log, surface_radius(sc), outdir):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
