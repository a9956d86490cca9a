"""flexarm.Scenario and flexarm.Model: the paper's arm, cross-checked in numpy."""

import math
from pathlib import Path

import numpy as np
import pytest

import flexarm
from conftest import PAPER, paper_toml

# A generic configuration: joint angles away from 0 and pi, small modal amplitudes.
A = np.array([0.3, -0.7, 0.002, -0.0007])


def gauss(n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, l2]: exact for the smooth modes."""
    x, w = np.polynomial.legendre.leggauss(n)
    l2 = PAPER["l2"]
    return 0.5 * l2 * (x + 1.0), 0.5 * l2 * w


# --- frequencies ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("boundary", "expected"),
    [("clamped-mass", [34.29, 223.60]), ("clamped-free", [40.61, 254.52])],
)
def test_paper_frequencies(make_scenario, boundary, expected):
    omega = flexarm.Model(make_scenario(boundary=boundary)).natural_frequencies()
    assert isinstance(omega, np.ndarray) and omega.shape == (2,)
    # The paper prints two decimals.
    np.testing.assert_allclose(omega, expected, atol=0.006)


def test_clamped_free_closed_form(make_scenario):
    # omega_j = (beta_j l)^2 / l^2 sqrt(E I / (rho A)), beta l the roots of
    # 1 + cos L cosh L = 0 (Meirovitch 2001, sec. 8.7).
    beta_l = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
    p = PAPER
    c = math.sqrt(p["youngs_modulus"] * p["area_moment"] / (p["rho"] * p["area"]))
    expected = beta_l**2 / p["l2"] ** 2 * c
    omega = flexarm.Model(make_scenario(boundary="clamped-free", modes=3)).natural_frequencies()
    np.testing.assert_allclose(omega, expected, rtol=1e-12)


# --- mode shapes ---------------------------------------------------------------


def test_mode_shapes_clamped_at_joint2(model):
    h = 1e-4
    for j in range(model.modes):
        assert abs(model.mode_shape(j, 0.0)) < 1e-12
        # Zero slope at the clamp: phi(h) = O(h^2).
        assert abs(float(model.mode_shape(j, h))) < 1e3 * h**2
        assert model.mode_shape(j, PAPER["l2"]) > 0.0  # sign convention


def test_mode_shape_shapes(model):
    assert model.mode_shape(0, 0.25).shape == ()
    x = np.linspace(0.0, PAPER["l2"], 12).reshape(3, 4)
    phi = model.mode_shape(1, x)
    assert phi.shape == (3, 4) and phi.dtype == np.float64
    np.testing.assert_array_equal(phi.ravel(), model.mode_shape(1, x.ravel()))
    np.testing.assert_array_equal(model.mode_shape(1, [0, 0.5]), model.mode_shape(1, [0.0, 0.5]))


def test_mode_shapes_orthonormal_in_eigenproblem_mass(model):
    # int rho A phi_i phi_j dx + m_t phi_i(l) phi_j(l) = rho A l delta_ij.
    p = PAPER
    x, w = gauss()
    rho_a = p["rho"] * p["area"]
    phi = np.array([model.mode_shape(j, x) for j in range(model.modes)])
    tip = np.array([model.mode_shape(j, p["l2"]) for j in range(model.modes)])
    gram = rho_a * (phi * w) @ phi.T + p["tip_mass"] * np.outer(tip, tip)
    np.testing.assert_allclose(gram, rho_a * p["l2"] * np.eye(model.modes), atol=1e-12)


# --- inertia, stiffness, Hamiltonian ---------------------------------------------


def mass_matrix_from_kinetic_energy(model: flexarm.Model, a: np.ndarray) -> np.ndarray:
    """M(a) = (I1 + m1 r1^2) e1 e1^T + int J(x)^T J(x) dm, J = dr/da the Jacobian
    of the point at x on link 2, dm = rho A dx + m_t delta(x - l2)."""
    p = PAPER
    n = model.modes
    d = 2 + n
    th1, th12, q = a[0], a[0] + a[1], a[2:]
    e12 = np.array([math.cos(th12), math.sin(th12)])
    n1 = np.array([-math.sin(th1), math.cos(th1)])
    n12 = np.array([-math.sin(th12), math.cos(th12)])

    def jacobian(x: float) -> np.ndarray:
        phi = np.array([float(model.mode_shape(j, x)) for j in range(n)])
        delta = phi @ q
        jac = np.zeros((2, d))
        jac[:, 1] = x * n12 - delta * e12
        jac[:, 0] = p["l1"] * n1 + jac[:, 1]
        jac[:, 2:] = np.outer(n12, phi)
        return jac

    m = np.zeros((d, d))
    m[0, 0] = p["i1"] + p["m1"] * p["r1"] ** 2
    xs, ws = gauss()
    for x, w in zip(xs, ws):
        jac = jacobian(x)
        m += p["rho"] * p["area"] * w * jac.T @ jac
    jac = jacobian(p["l2"])
    m += p["tip_mass"] * jac.T @ jac
    return m


@pytest.mark.parametrize("boundary", ["clamped-mass", "clamped-free"])
def test_mass_matrix_symmetric_positive_definite_and_from_kinetic_energy(make_scenario, boundary):
    model = flexarm.Model(make_scenario(boundary=boundary))
    m = model.mass_matrix(A)
    assert m.shape == (model.dof, model.dof) and m.dtype == np.float64
    np.testing.assert_array_equal(m, m.T)
    np.linalg.cholesky(m)  # raises LinAlgError unless positive definite
    np.testing.assert_allclose(m, mass_matrix_from_kinetic_energy(model, A), rtol=1e-11, atol=1e-13)


def test_mass_matrix_positive_definite_over_random_states(make_scenario):
    # A property test: M(a) is SPD for any angle and any physically small deflection.
    rng = np.random.default_rng(1998)
    model = flexarm.Model(make_scenario(modes=4))
    for _ in range(200):
        a = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.normal(scale=0.01, size=4)])
        m = model.mass_matrix(a)
        np.testing.assert_array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_stiffness_matrix(model):
    k = model.stiffness_matrix()
    d = model.dof
    assert k.shape == (d, d)
    np.testing.assert_array_equal(k, k.T)
    assert not k[:2, :].any() and not k[:, :2].any()
    # Clamped-mass modes are the eigenfunctions: K_qq = rho A l diag(omega^2).
    p = PAPER
    modal_mass = p["rho"] * p["area"] * p["l2"]
    expected = modal_mass * np.diag(model.natural_frequencies() ** 2)
    np.testing.assert_allclose(k[2:, 2:], expected, rtol=1e-9, atol=1e-9 * expected.max())


def test_hamiltonian_matches_numpy(model):
    rng = np.random.default_rng(7)
    for _ in range(5):
        a = A + rng.normal(scale=[0.5, 0.5, 1e-3, 1e-3])
        p = rng.normal(size=model.dof)
        m = model.mass_matrix(a)
        k = model.stiffness_matrix()
        q = a[2:]
        expected = 0.5 * p @ np.linalg.solve(m, p) + 0.5 * q @ k[2:, 2:] @ q
        assert model.hamiltonian(a, p) == pytest.approx(expected, rel=1e-12)


def test_tip_position(model):
    p = PAPER
    np.testing.assert_allclose(model.tip_position([0, 0, 0, 0]), [p["l1"] + p["l2"], 0.0], atol=1e-15)
    # Straight up at theta1 = pi/2; the deflection displaces the tip along -X.
    q = np.array([0.002, -0.001])
    tip_defl = sum(model.mode_shape(j, p["l2"]) * q[j] for j in range(2))
    xy = model.tip_position([math.pi / 2, 0.0, *q])
    assert xy.shape == (2,)
    np.testing.assert_allclose(xy, [-tip_defl, p["l1"] + p["l2"]], atol=1e-15)


def test_properties(model):
    assert (model.modes, model.dof) == (2, 4)
    assert "Model(" in repr(model)


# --- scenarios -------------------------------------------------------------------


def test_scenario_properties(tmp_path: Path):
    text = paper_toml(modes=3)
    sc = flexarm.Scenario.from_toml(text)
    assert (sc.name, sc.modes, sc.text, sc.path) == ("paper-arm", 3, text, None)
    f = tmp_path / "arm.toml"
    f.write_text(text)
    for path in (f, str(f)):
        loaded = flexarm.Scenario.load(path)
        assert loaded.path == str(f) and loaded.text == text and loaded.modes == 3
        assert flexarm.Model(loaded).dof == 5


def test_choi1998_example_if_present():
    example = Path(__file__).resolve().parents[2] / "examples" / "choi1998.toml"
    if not example.exists():
        pytest.skip("examples/choi1998.toml not written yet")
    sc = flexarm.Scenario.load(example)
    assert sc.modes >= 1 and flexarm.Model(sc).natural_frequencies()[0] > 0


# --- errors ----------------------------------------------------------------------


def test_scenario_error_is_value_error():
    assert issubclass(flexarm.ScenarioError, ValueError)
    assert issubclass(flexarm.SimulationError, RuntimeError)


def test_bad_toml_names_line_and_column():
    with pytest.raises(flexarm.ScenarioError, match=r"^<scenario>:\d+:\d+: ") as info:
        flexarm.Scenario.from_toml(paper_toml() + "\n[sim\nduration = 1\n")
    assert isinstance(info.value, ValueError)


def test_unknown_key():
    with pytest.raises(flexarm.ScenarioError, match="youngs_modulu"):
        flexarm.Scenario.from_toml(paper_toml(extra="youngs_modulu = 1.0"))


def test_invalid_value_names_key():
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.link2\.modes"):
        flexarm.Scenario.from_toml(paper_toml(modes=0))


def test_missing_file_names_it(tmp_path: Path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(flexarm.ScenarioError, match="nope.toml"):
        flexarm.Scenario.load(missing)


@pytest.mark.parametrize(
    "bad",
    [
        [0.0, 0.0, 0.0],  # too short
        [0.0] * 5,  # too long
        np.zeros((2, 2)),  # 2-D
        [0.0, 0.0, "x", 0.0],  # non-numeric
        "abcd",
        None,
    ],
)
def test_bad_state_vectors_raise_value_error_naming_length(model, bad):
    for call in (model.mass_matrix, model.tip_position, lambda a: model.hamiltonian(a, np.zeros(4))):
        with pytest.raises(ValueError, match=r"\ba\b.*length 4"):
            call(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_raises_value_error(model, value):
    with pytest.raises(ValueError, match=r"a\[2\] must be finite"):
        model.mass_matrix([0.0, 0.0, value, 0.0])
    with pytest.raises(ValueError, match=r"p\[0\] must be finite"):
        model.hamiltonian(A, [value, 0.0, 0.0, 0.0])


def test_wrong_momentum_length_names_p(model):
    with pytest.raises(ValueError, match=r"p must have length 4 .*got length 2"):
        model.hamiltonian(A, [1.0, 2.0])


def test_ints_lists_tuples_and_strided_arrays_accepted(model):
    expected = model.mass_matrix(np.zeros(4))
    strided = np.zeros(8)[::2]
    assert not strided.flags.c_contiguous
    for a in ([0, 0, 0, 0], (0, 0, 0, 0), np.zeros(4, dtype=np.int32), strided, np.zeros(4, np.float32)):
        np.testing.assert_array_equal(model.mass_matrix(a), expected)
    np.testing.assert_array_equal(model.tip_position([1, 0, 0, 0]), model.tip_position([1.0, 0.0, 0.0, 0.0]))
    assert model.hamiltonian([0, 0, 0, 0], [1, 0, 0, 0]) == model.hamiltonian(np.zeros(4), [1.0, 0, 0, 0])


@pytest.mark.parametrize("j", [2, -1, 100])
def test_mode_index_out_of_range(model, j):
    with pytest.raises(IndexError, match="j must be in 0..=1"):
        model.mode_shape(j, 0.1)


@pytest.mark.parametrize("x", [-0.1, 0.6, math.nan, [0.1, math.inf], "x"])
def test_mode_shape_bad_positions(model, x):
    with pytest.raises(ValueError, match=r"\bx\b"):
        model.mode_shape(0, x)


def test_model_needs_a_scenario():
    with pytest.raises(TypeError):
        flexarm.Model("not a scenario")  # type: ignore[arg-type]
