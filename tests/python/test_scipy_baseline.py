"""The SciPy baseline (benches/scipy_baseline.py) is an independent model of the
same arm: it must agree with flexarm, model and trajectory, on a short run."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def baseline():
    path = ROOT / "benches" / "scipy_baseline.py"
    spec = importlib.util.spec_from_file_location("scipy_baseline", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["scipy_baseline"] = mod  # dataclasses look the module up by name
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("scenario", ["examples/free-vibration.toml", "benches/paper-free.toml"])
def test_baseline_agrees_with_flexarm(baseline, scenario: str) -> None:
    r = baseline.bench_scenario(ROOT / scenario, repeat=1, duration=0.2, quiet=True)
    mc = r["model_check"]
    assert mc["omega_rel"] < 1e-12 and mc["mass_matrix_rel"] < 1e-12 and mc["stiffness_rel"] < 1e-10, mc
    bad = {k: g for k, g in r["agreement"].items() if not g["ok"]}
    assert not bad, bad
    assert r["samples"] == 101
    # Energy of the undamped, torque-free arm is conserved by the SciPy run too.
    assert r["scipy_energy_rel_drift"] < 1e-6


def test_with_duration_rewrites_only_sim_duration(baseline) -> None:
    text = "[arm]\nduration = 1\n[sim]\nrtol = 1e-8\nduration = 5.0\n[initial]\n"
    out = baseline.with_duration(text, 0.2)
    assert "[arm]\nduration = 1\n" in out and "duration = 0.2" in out and "5.0" not in out
    assert baseline.with_duration("[sim]\nrtol = 1e-8\n", 0.2).endswith("duration = 0.2\n")
    assert baseline.with_duration("name = 'x'\n", 0.2).endswith("[sim]\nduration = 0.2\n")


def test_baseline_runs_the_paper_case_like_flexarm(baseline) -> None:
    """examples/choi1998.toml, first 4 s: approach, the touch at 3.64 s (plastic
    impact, a release and a second touch), pressing contact. The SciPy model, its
    realisable controller and its rigid circle agree with flexarm: trajectory,
    touch time, events, final normal force and tip deflection."""
    r = baseline.bench_scenario(ROOT / "examples" / "choi1998.toml", repeat=1, duration=4.0, quiet=True)
    bad = {k: g for k, g in r["agreement"].items() if not g["ok"]}
    assert not bad, bad
    g, c = r["agreement"], r["contact"]
    assert r["samples"] == 2001
    assert abs(c["flexarm_first_touch_s"] - 3.641) < 1e-3
    assert g["contact_events"]["peak"] >= 2  # touch, release, touch again
    # Tighter than the general bounds (measured 2026-12-12: 1.4e-7 s, 3.0e-8 rad,
    # 5.5e-8 N, 2.1e-10 m): the touch moves by the free-motion position error
    # (3e-8 m) over the radial speed at the touch (~0.1 m/s).
    assert g["first_touch"]["max_diff"] < 1e-5
    assert g["theta"]["max_diff"] < 1e-6
    assert g["final_normal_force"]["max_diff"] < 1e-5 * abs(c["flexarm_final_normal_force_N"])
    assert g["final_tip_deflection"]["max_diff"] < 1e-8
    assert c["scipy_max_contact_radius_error_m"] < 1e-9


def _random_states(rng, d: int, count: int):
    """States [a; a_dot] over the whole circle of theta2, bent up to 2 cm, moving."""
    import numpy as np

    for _ in range(count):
        a = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.uniform(-0.02, 0.02, d - 2)])
        v = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-1.0, 1.0, d - 2)])
        yield np.concatenate([a, v]), rng.uniform(-1.0, 1.0, 2)


@pytest.mark.parametrize("scenario", ["benches/paper-free.toml", "examples/free-vibration.toml"])
@pytest.mark.parametrize("extras", [{}, {"gravity": 9.81, "damping_ratio": 0.02, "hub_inertia": 1e-3,
                                         "hub_mass": 0.3, "boundary": "clamped-free", "modes": 4}])
def test_careful_and_tuned_rhs_equal_the_first_write(baseline, scenario: str, extras: dict) -> None:
    """The three writes of the SciPy right-hand side are the same equations: equal to
    1e-12 relative at random states and torques, with the optional terms too (gravity,
    modal damping, hub mass and inertia, clamped-free shapes whose C has off-diagonal
    terms, 4 modes)."""
    import dataclasses

    import numpy as np

    sd = baseline.read_scenario(ROOT / scenario)
    arm_data = dataclasses.replace(sd.arm, **extras)
    arms = {k: V(arm_data) for k, V in baseline.VARIANTS.items()}
    assert list(arms) == ["first", "careful", "tuned"]
    first = arms["first"]
    rng = np.random.default_rng(14)
    for y, tau in _random_states(rng, first.d, 50):
        ref = first.rhs(0.0, y, tau)
        scale = np.max(np.abs(ref))
        for name in ("careful", "tuned"):
            got = arms[name].rhs(0.0, y, tau)
            assert got.shape == ref.shape
            assert np.max(np.abs(got - ref)) <= 1e-12 * scale, (name, y, got - ref)
        # The careful write's generalised force equals the einsum one.
        a, v = y[:first.d], y[first.d:]
        f_ref = first.free_force(a, v, tau)
        f = arms["careful"].free_force(a, v, tau)
        assert np.max(np.abs(f - f_ref)) <= 1e-12 * np.max(np.abs(f_ref))


@pytest.mark.parametrize("variant", ["careful", "tuned"])
def test_careful_and_tuned_agree_with_flexarm(baseline, variant: str) -> None:
    """flexarm exposes no RHS: each write's trajectory (0.2 s of the paper arm's free
    motion) agrees with flexarm's within the baseline's bounds, and with the first
    write's far below them."""
    r = baseline.bench_scenario(ROOT / "benches" / "paper-free.toml", repeat=1, duration=0.2,
                                quiet=True, variant=variant)
    assert r["variant"] == variant
    bad = {k: g for k, g in r["agreement"].items() if not g["ok"]}
    assert not bad, bad
    assert r["scipy_energy_rel_drift"] < 1e-6


def test_tuned_write_follows_the_first_trajectory(baseline) -> None:
    """Same steps, same trajectory: 0.2 s of the paper arm by solve_ivp RK45 with the
    first and the tuned writes differ by rounding only (the accepted steps are the
    same ones, the RHS counts equal): measured 6.7e-11 rad/s in theta2_dot of 1.9
    rad/s, where the integration error itself is of order 1e-7."""
    import numpy as np
    from scipy.integrate import solve_ivp

    sd = baseline.read_scenario(ROOT / "benches" / "paper-free.toml", duration=0.2)
    y0 = np.concatenate([sd.a0, sd.v0])
    runs = {}
    for k in ("first", "tuned"):
        arm = baseline.VARIANTS[k](sd.arm)
        runs[k] = solve_ivp(arm.rhs, (0.0, sd.duration), y0, method="RK45", rtol=sd.rtol, atol=sd.atol,
                            args=(np.zeros(2), None, None))
    assert runs["first"].nfev == runs["tuned"].nfev
    diff = np.abs(runs["first"].y[:, -1] - runs["tuned"].y[:, -1])
    assert np.max(diff) < 1e-9 * np.max(np.abs(runs["first"].y[:, -1]))


def test_tip_position_equals_flexarm(baseline) -> None:
    """The tip the equal-accuracy study measures (benches/equal_accuracy.py) is
    flexarm's tip (paper eq. 12) of the same coordinates."""
    import numpy as np

    import flexarm

    path = ROOT / "benches" / "paper-free.toml"
    sd = baseline.read_scenario(path)
    arm = baseline.VARIANTS["tuned"](sd.arm)
    model = flexarm.Model(flexarm.Scenario.load(path))
    rng = np.random.default_rng(3)
    for y, _ in _random_states(rng, arm.d, 20):
        a = y[:arm.d]
        assert np.max(np.abs(arm.tip_position(a) - model.tip_position(a))) < 1e-14


def test_each_write_obeys_flexarms_hamiltonian(baseline) -> None:
    """The module exposes no RHS, but it exposes M(a) and H(a, p): with p = M v,
    flexarm's equations of motion are p_dot = -dH/da at fixed p (no torque, no
    damping). Each write's accelerations, mapped to p_dot = M a_ddot + Mdot v, match
    -dH/da by central differences of flexarm's Hamiltonian (measured 3e-12 to
    6e-11 relative, the differences' own error)."""
    import numpy as np

    import flexarm

    path = ROOT / "benches" / "paper-free.toml"
    sd = baseline.read_scenario(path)
    model = flexarm.Model(flexarm.Scenario.load(path))
    arms = {k: V(sd.arm) for k, V in baseline.VARIANTS.items()}
    d = arms["first"].d
    rng = np.random.default_rng(5)
    for y, _ in _random_states(rng, d, 5):
        a, v = y[:d], y[d:]
        M = np.asarray(model.mass_matrix(a))
        p = M @ v
        grad = np.empty(d)
        for k in range(d):
            h = 1e-5 if k < 2 else 1e-7  # rad, m
            e = np.zeros(d)
            e[k] = h
            grad[k] = (model.hamiltonian(a + e, p) - model.hamiltonian(a - e, p)) / (2 * h)
        mdot_v = np.einsum("ijk,k,j->i", arms["first"].mass_matrix_partials(a), v, v)
        for name, arm in arms.items():
            acc = arm.rhs(0.0, y, np.zeros(2))[d:]
            p_dot = M @ acc + mdot_v
            assert np.max(np.abs(p_dot + grad)) <= 1e-8 * np.max(np.abs(grad)), name
