"""Model.linearize and Simulator.linearize: the plant's A, B, C, D against numpy's
closed form at rest, the clamped frequencies, and the sampled loop's map."""

from pathlib import Path

import numpy as np
import pytest

import flexarm
from conftest import paper_toml

ROOT = Path(__file__).resolve().parents[2]


def test_model_linearize_at_rest_is_the_closed_form(model):
    d = model.dof
    a = np.array([0.4, 1.1, 0.0, 0.0])
    lin = model.linearize(a, np.zeros(d), [0.0, 0.0])
    assert lin["kind"] == "continuous"
    assert lin["A"].shape == (2 * d, 2 * d) and lin["B"].shape == (2 * d, 2)
    assert lin["C"].shape == (7, 2 * d) and lin["D"].shape == (7, 2) and not lin["D"].any()
    assert lin["states"] == ["theta1", "theta2", "q1", "q2", "theta1_dot", "theta2_dot", "q1_dot", "q2_dot"]
    assert lin["outputs"] == ["theta1", "theta2", "theta1_dot", "theta2_dot", "tip_x", "tip_y", "tip_deflection"]
    m = model.mass_matrix(a)
    k = model.stiffness_matrix()
    np.testing.assert_array_equal(lin["A"][:d, :d], 0.0)
    np.testing.assert_array_equal(lin["A"][:d, d:], np.eye(d))
    want = -np.linalg.solve(m, k)
    np.testing.assert_allclose(lin["A"][d:, :d], want, rtol=0, atol=1e-8 * np.abs(want).max())
    np.testing.assert_allclose(lin["A"][d:, d:], 0.0, atol=1e-9)
    np.testing.assert_allclose(lin["B"][d:], np.linalg.solve(m, np.eye(d)[:, :2]), rtol=1e-9)
    # Undamped: the flexible pairs are on the imaginary axis, two per mode.
    assert lin["frequencies_hz"].shape == (2,) and np.all(np.diff(lin["frequencies_hz"]) > 0)
    np.testing.assert_allclose(lin["damping_ratios"], 0.0, atol=1e-6)
    # Their frequencies are the pinned arm's (Model.linearized_frequencies' Rust twin):
    # the generalised eigenproblem of the Schur complement of M's joint block.
    mjj, mjq, mqq = m[:2, :2], m[:2, 2:], m[2:, 2:]
    s = mqq - mjq.T @ np.linalg.solve(mjj, mjq)
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(s, k[2:, 2:])).real))
    np.testing.assert_allclose(lin["frequencies_hz"] * 2 * np.pi, w, rtol=1e-8)


def test_locked_joints_give_the_clamped_frequencies(make_scenario):
    model = flexarm.Model(make_scenario(modes=3, extra="damping_ratio = 0.02\ntip_inertia = 1e-4"))
    lin = model.linearize([0.1, 0.2, 0.0, 0.0, 0.0], np.zeros(5), [0.0, 0.0], locked=(True, True))
    assert lin["states"] == ["q1", "q2", "q3", "q1_dot", "q2_dot", "q3_dot"] and lin["locked"] == [True, True]
    np.testing.assert_allclose(lin["frequencies_hz"] * 2 * np.pi, model.natural_frequencies(), rtol=1e-8)
    np.testing.assert_allclose(lin["damping_ratios"], 0.02, atol=1e-8)
    with pytest.raises(ValueError, match="locked"):
        model.linearize([0.1, 0.2, 0.0, 0.0, 0.0], [1.0, 0, 0, 0, 0], [0.0, 0.0], locked=(True, False))
    with pytest.raises(ValueError, match="tau"):
        model.linearize([0.1, 0.2, 0.0, 0.0, 0.0], np.zeros(5), [0.0])


def test_simulator_linearize_open_loop_and_sampled():
    # No law: the open-loop plant at the current state.
    sim = flexarm.Simulator(flexarm.Scenario.load(ROOT / "examples" / "free-vibration.toml"))
    for _ in range(5):
        sim.step()
    lin = sim.linearize()
    assert lin["kind"] == "continuous"
    np.testing.assert_allclose(lin["x"], np.concatenate([sim.a, sim.a_dot]), rtol=0, atol=0)
    direct = flexarm.Model(sim.scenario).linearize(sim.a, sim.a_dot, sim.tau)
    np.testing.assert_array_equal(lin["A"], direct["A"])
    # A sampled law: the map over one period (what `flexarm linearize` prints),
    # off the surface with the open-loop plant beside it.
    sim = flexarm.Simulator(flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml"))
    for _ in range(50):
        sim.step()
    m = sim.linearize()
    assert m["kind"] == "sampled" and m["period"] == 1e-3 and abs(m["t"] - 0.05) < 1e-12
    n = len(m["states"])
    assert m["matrix"].shape == (n, n)
    assert m["spectral_radius"] == pytest.approx(np.abs(m["multipliers"]).max(), rel=1e-12)
    assert m["plant"]["kind"] == "continuous" and m["plant"]["A"].shape == (8, 8)


def test_geometric_stiffening_raises_the_spinning_beams_frequency(make_scenario):
    # arm.link2.geometric_stiffening (docs/model.md): link 2 spun at Omega about
    # joint 2 (joint 1 locked at rest, joint 2 free on a heavy hub). Without it the
    # linear model softens exactly as omega^2 = omega_0^2 - Omega^2; with it the
    # frequency rises (crates/flexarm-core/tests/geometric_stiffening.rs checks Southwell's coefficient).
    extra = "hub_inertia = 1.0e4"
    off = flexarm.Model(make_scenario(modes=3, extra=extra))
    on = flexarm.Model(make_scenario(modes=3, extra=extra + "\ngeometric_stiffening = true"))

    def lowest(m: flexarm.Model, omega: float) -> float:
        lin = m.linearize(np.zeros(5), [0.0, omega, 0.0, 0.0, 0.0], [0.0, 0.0], locked=(True, False))
        return float(lin["frequencies_hz"][0] * 2 * np.pi)

    w0 = lowest(off, 0.0)
    assert lowest(on, 0.0) == pytest.approx(w0, rel=1e-9)
    om = 0.5 * w0
    assert lowest(off, om) == pytest.approx(np.sqrt(w0**2 - om**2), rel=1e-5)
    assert lowest(on, om) > 1.01 * w0


def test_geometric_stiffening_with_a_surface_is_refused():
    # The contact kinematics omit the beam's axial shortening: refused, naming the key.
    text = paper_toml(extra='geometric_stiffening = true\n[surface]\nshape = "circle"\nradius = 0.6')
    with pytest.raises(flexarm.ScenarioError, match="arm.link2.geometric_stiffening"):
        flexarm.Scenario.from_toml(text)
    sc = flexarm.Scenario.from_toml(paper_toml(extra="geometric_stiffening = true"))
    assert sc.to_dict()["arm"]["link2"]["geometric_stiffening"] is True


def test_the_open_loop_plant_in_rigid_contact_linearises_on_the_manifold_with_the_force_as_an_output():
    """kind = "none" in rigid contact (the arm falls onto a floor under gravity): the
    plant on the constraint manifold, one joint angle eliminated, the normal force
    an output that the torques feed through. What is checked here is that structure
    (states, shapes, the feed-through); tests/linearize_contact.rs checks A against
    the simulator's flow."""
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    sc = flexarm.Scenario.load(root / "examples" / "choi1998.toml").replace({
        "controller.kind": "none",
        "surface.shape": "line",
        "surface.point": [0.0, -0.5],
        "surface.normal": [0.0, 1.0],
        "arm.gravity": 9.81,
        "initial.theta": [-0.3, 0.0],
        "sim.duration": 3.0,
    })
    sim = flexarm.Simulator(sc)
    while sim.sensors().t < 2.0:
        sim.step()
    lin = sim.linearize()
    assert lin["kind"] == "continuous" and lin["eliminated"] in ("theta1", "theta2")
    assert lin["A"].shape == (6, 6) and lin["B"].shape == (6, 2)
    assert lin["outputs"][-1] == "normal_force" and lin["C"].shape == (8, 6) and lin["D"].shape == (8, 2)
    assert np.abs(lin["D"][-1]).max() > 1e-3 and np.all(lin["D"][:-1] == 0.0)
    assert lin["eliminated"] + "_dot" not in lin["states"]
