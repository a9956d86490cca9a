"""flexarm's axial shortening (`arm.link2.axial_shortening`,
`arm.link1.axial_shortening`) against the independent reference
benches/axial_reference.py, whose "second" kinematics is written from the
derivation in docs/model.md and not from flexarm's code (its own eigenproblem,
mode shapes, quadrature, equations of motion): the inertia matrix, the tip and the
energy at random states (rigid link 1 with a tip body, a hub and gravity; both
links flexible with either key), the linearisation against central differences of
the reference's right-hand side, and a trajectory."""

import sys
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches"))
import axial_reference as ar  # noqa: E402  (benches/ is not a package)

PAPER_FREE = ROOT / "benches" / "paper-free.toml"
TWO_LINKS = ROOT / "examples" / "two-flexible-links.toml"
RIGID_EXTRAS = {"arm.link2.tip_inertia": 1e-5, "arm.link2.hub_mass": 0.1, "arm.link2.hub_inertia": 1e-4}


def pair(tmp_path: Path, path: Path, edits: dict) -> tuple[flexarm.Model, ar.ReferenceArm]:
    """flexarm's model of the scenario with `edits`, and the reference's of the same
    resolved file (the keys as flexarm resolved them)."""
    sc = flexarm.Scenario.load(str(path)).replace(edits)
    f = tmp_path / "scenario.toml"
    f.write_text(sc.to_toml())
    ref, _, _ = ar.ReferenceArm.from_scenario(f, "second")
    return flexarm.Model(sc), ref


def random_states(rng: np.random.Generator, model: flexarm.Model, n1: int, count: int):
    """States with millimetre deflections falling as 1/k^2 in the k-th mode of each
    link, rates of a few rad/s."""
    d = model.dof
    k = np.array([0, 0] + list(range(1, n1 + 1)) + list(range(1, d - 1 - n1)), float)
    for _ in range(count):
        a = np.concatenate([rng.uniform(-1.5, 1.5, 2), rng.uniform(-4e-3, 4e-3, d - 2) / k[2:] ** 2])
        v = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-0.2, 0.2, d - 2) / k[2:]])
        yield a, v


def modes(n: int) -> dict:
    return {"arm.link2.modes": n, "initial.q": [0.0] * n, "initial.q_dot": [0.0] * n}


CASES = {
    "rigid link 1": (PAPER_FREE, {**modes(4), "arm.link2.axial_shortening": True, **RIGID_EXTRAS}, 0),
    "rigid link 1, gravity": (PAPER_FREE, {**modes(3), "arm.link2.axial_shortening": True,
                                           "arm.gravity": 9.81, **RIGID_EXTRAS}, 0),
    "both links, both keys": (TWO_LINKS, {"arm.link1.axial_shortening": True, "arm.link2.axial_shortening": True}, 2),
    "both links, link 1's key": (TWO_LINKS, {"arm.link1.axial_shortening": True}, 2),
    "both links, link 2's key": (TWO_LINKS, {"arm.link2.axial_shortening": True}, 2),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_mass_matrix_tip_and_energy_equal_the_reference(tmp_path: Path, case: str) -> None:
    path, edits, n1 = CASES[case]
    model, ref = pair(tmp_path, path, edits)
    rng = np.random.default_rng(30)
    for a, v in random_states(rng, model, n1, 6):
        mf, mr = np.asarray(model.mass_matrix(a)), ref.mass_matrix(a)
        assert np.abs(mf - mr).max() < 1e-13 * np.abs(mr).max(), f"{case}: M {np.abs(mf - mr).max():.2e}"
        assert np.abs(np.asarray(model.tip_position(a)) - ref.tip_position(a)).max() < 1e-14, case
        e_f, e_r = model.hamiltonian(a, mf @ v), ref.energy(a, v)
        assert abs(e_f - e_r) < 1e-13 * (abs(e_r) + 1.0), f"{case}: H {e_f} vs {e_r}"
    # The comparison can tell the keys apart: without them M differs at 1e-6 of itself.
    a, _ = next(random_states(rng, model, n1, 1))
    off = flexarm.Model(flexarm.Scenario.load(str(path)).replace(
        {k: v for k, v in edits.items() if not k.endswith("axial_shortening")}))
    assert np.abs(np.asarray(off.mass_matrix(a)) - ref.mass_matrix(a)).max() > 1e-9 * np.abs(ref.mass_matrix(a)).max()


@pytest.mark.parametrize("case", ["rigid link 1, gravity", "both links, both keys"])
def test_linearisation_equals_differences_of_the_reference(tmp_path: Path, case: str) -> None:
    """flexarm's linearisation of its right-hand side with the key (at a bent,
    spinning state under torques) against central differences of the reference's
    right-hand side, which are independent of flexarm's closed forms."""
    path, edits, n1 = CASES[case]
    model, ref = pair(tmp_path, path, edits)
    d = model.dof
    a = np.zeros(d)
    a[:2] = [0.4, 0.9]
    a[2] = 2e-3
    a[2 + n1] = 1.5e-3
    v = np.zeros(d)
    v[:2] = [3.0, -1.0]
    v[2 + n1] = 0.05
    tau = np.array([0.7, -0.2])
    lin = model.linearize(a, v, tau, locked=(False, False))
    am = np.asarray(lin["A"])
    y0 = np.concatenate([a, v])
    fd = np.empty((2 * d, 2 * d))
    for j in range(2 * d):
        h = 1e-6 * (1.0 + abs(y0[j])) if j < 2 or j >= d else 1e-7
        yp, ym = y0.copy(), y0.copy()
        yp[j] += h
        ym[j] -= h
        fd[:, j] = (ref.rhs(0.0, yp, tau) - ref.rhs(0.0, ym, tau)) / (2 * h)
    err = np.abs(am - fd).max() / np.abs(fd).max()
    assert err < 1e-6, f"{case}: {err:.2e}"
    # Without the keys the linearisation differs from the reference's far beyond that.
    off = flexarm.Model(flexarm.Scenario.load(str(path)).replace(
        {k: val for k, val in edits.items() if not k.endswith("axial_shortening")}))
    err_off = np.abs(np.asarray(off.linearize(a, v, tau, locked=(False, False))["A"]) - fd).max() / np.abs(fd).max()
    assert err_off > 100 * err, f"{case}: {err_off:.2e} vs {err:.2e}"


def test_trajectory_follows_the_reference(tmp_path: Path) -> None:
    """The free case of the Exudyn comparison (the elbow bent, link 1 at 4 rad/s)
    at 4 modes for 0.5 s: flexarm (rk853, rtol 1e-12) against the reference (DOP853,
    rtol 1e-12), tip over the run."""
    n, duration = 4, 0.5
    edits = {**modes(n), "arm.link2.axial_shortening": True, "initial.theta": [1.5, 0.7],
             "initial.theta_dot": [4.0, 0.0],
             "sim.duration": duration, "sim.integrator": "rk853", "sim.rtol": 1e-12, "sim.atol": 1e-14,
             "sim.log_rate_hz": 500.0}
    model, ref = pair(tmp_path, PAPER_FREE, edits)
    sc = flexarm.Scenario.load(str(PAPER_FREE)).replace(edits)
    log = flexarm.Simulator(sc).run()
    t = np.asarray(log["t"])
    a0 = np.array([1.5, 0.7] + [0.0] * n)
    v0 = np.array([4.0, 0.0] + [0.0] * n)
    sol = ref.simulate(a0, v0, duration, (0.0, 0.0), t, rtol=1e-12, atol=1e-14)
    err = np.hypot(*(np.asarray(log["tip"]) - ref.tips(sol.y)).T).max()
    # The deflection the run reaches (the shortening's effect is its square's order).
    bend = np.abs(np.asarray(log["tip_deflection"])).max()
    print(f"0.5 s, 4 modes: max |tip - reference tip| = {err:.2e} m (tip deflection up to {bend:.2e} m)")
    assert bend > 5e-4
    assert err < 1e-11, err
