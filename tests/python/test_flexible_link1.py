"""A flexible link 1 (issue 16) from Python: the two-flexible-link example builds a
model with both links' modes, its locked linearisation is the modal eigenproblem
of the two links coupled through joint 2, it simulates with energy conserved, and what is not derived with it
raises flexarm.ScenarioError naming arm.link1.modes."""

import math
from pathlib import Path

import numpy as np
import pytest

import flexarm

TWO = Path(__file__).resolve().parents[2] / "examples" / "two-flexible-links.toml"


def test_the_example_has_both_links_modes():
    sc = flexarm.Scenario.load(TWO)
    m = flexarm.Model(sc)
    assert (sc.modes, m.modes, m.dof) == (4, 4, 6)
    # Link 2's modes only in mode_shape (two of them).
    assert m.mode_shape(1, 0.5) != 0.0
    with pytest.raises(IndexError):
        m.mode_shape(2, 0.5)
    a = np.zeros(6)
    mm = m.mass_matrix(a)
    assert mm.shape == (6, 6) and np.array_equal(mm, mm.T)
    assert np.all(np.linalg.eigvalsh(mm) > 0.0)


def test_the_locked_linearisation_is_the_modal_eigenproblem_and_a_free_run_conserves_energy():
    sc = flexarm.Scenario.load(TWO).replace({"sim.duration": 0.2})
    m = flexarm.Model(sc)
    lin = m.linearize(np.zeros(6), np.zeros(6), [0.0, 0.0], locked=(True, True))
    hz = np.sort(np.asarray(lin["frequencies_hz"]))
    assert len(hz) == 4
    # Both joints locked: what is left is the four modal coordinates (two per link)
    # coupled through joint 2, K_qq q = omega^2 M_qq q, solved here from the model's
    # own mass and stiffness matrices.
    from scipy.linalg import eigh

    mm, kk = m.mass_matrix(np.zeros(6)), m.stiffness_matrix()
    w2 = eigh(kk[2:, 2:], mm[2:, 2:], eigvals_only=True)
    np.testing.assert_allclose(hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-8)
    # Coupled through joint 2: not the links' own clamped-mass frequencies (link 1's
    # 3.40 Hz, link 2's 5.46 Hz).
    assert np.all(np.abs(hz - 3.40) > 1e-2) and np.all(np.abs(hz - 5.46) > 1e-2)
    log = flexarm.Simulator(sc).run()
    e = np.asarray(log["energy"])
    assert abs(e[-1] - e[0]) < 1e-8 * e[0]


@pytest.mark.parametrize(
    "edits, needle",
    [
        ({"controller.kind": "hamiltonian"}, "hamiltonian"),
        ({"arm.gravity": 9.81}, "arm.gravity"),
        ({"arm.link2.geometric_stiffening": True}, "geometric_stiffening"),
    ],
)
def test_what_is_not_derived_is_refused(edits, needle):
    with pytest.raises(flexarm.ScenarioError, match="arm.link1.modes") as e:
        flexarm.Scenario.load(TWO).replace(edits)
    assert needle in str(e.value)


def test_the_servo_moves_the_two_flexible_link_arm_to_its_reference(tmp_path):
    """Prescribed joint motion (controller.kind = "servo") on the two-flexible-link
    arm: a 1 s smooth move, then held; over the last second of 4 both joints rest,
    on average, at the reference (no gravity, no load: the PD's static error is
    zero; what is left is the lightly damped ringing about it), and link 1 has bent
    on the way (its modes moved)."""
    ref = tmp_path / "ref.csv"
    ts = np.linspace(0.0, 4.0, 401)
    s = np.clip(ts, 0.0, 1.0)
    smooth = s * s * (3.0 - 2.0 * s)  # 0 -> 1 with zero rate at both ends
    ref.write_text("t,theta1,theta2\n" + "".join(f"{float(t)!r},{float(0.3 * x)!r},{float(0.2 * x)!r}\n" for t, x in zip(ts, smooth)))
    sc = flexarm.Scenario.load(TWO).replace({
        "controller.kind": "servo",
        "controller.rate_hz": 1000.0,
        "controller.servo.reference": str(ref),
        "controller.servo.stiffness": [50.0, 5.0],
        "controller.servo.damping": [2.0, 0.2],
        "sim.duration": 4.0,
    })
    log = flexarm.Simulator(sc).run()
    t, theta = np.asarray(log["t"]), np.asarray(log["theta"])
    last = theta[t >= 3.0].mean(axis=0)
    assert abs(last[0] - 0.3) < 2e-3 and abs(last[1] - 0.2) < 2e-3, last
    q = np.asarray(log["q"])
    n1 = 2  # the example's link 1 modes come first in q
    assert np.abs(q[:, :n1]).max() > 1e-5
