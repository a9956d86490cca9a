"""Coulomb friction at the joints (`arm.joint_coulomb`, regularised over
`arm.joint_coulomb_speed`) against closed forms on a rotor: joint 1 held by a
huge link-1 inertia, link 2 stiff, so that joint 2 turns a rigid body of inertia
J2. Coasting from w0 it decelerates at c2 / J2 and stops at J2 w0 / c2; under a
held torque below c2 it creeps at v_s atanh(tau / c2) (the regularised law's
steady state); the energy it takes is in `dissipation_friction` (the balance's
convergence: tests/energy_balance.rs). Bad values name the key."""

import numpy as np
import pytest

import flexarm

ARM = """
name = "coulomb-rotor"
[arm]
joint_coulomb = [0.0, {c2!r}]
joint_coulomb_speed = {vs!r}
[arm.link1]
mass = 1.0
length = 0.3
inertia = 1e6
[arm.link2]
length = 0.3
density = 2700
area = 1e-4
area_moment = 1e-9
youngs_modulus = 7e10
tip_mass = 0.1
hub_inertia = 0.01
modes = 2
[surface]
shape = "none"
[controller]
kind = "{kind}"
rate_hz = 1000.0
[initial]
theta_dot = [0.0, {w0!r}]
[sim]
duration = {duration!r}
rtol = 1e-10
atol = 1e-13
log_rate_hz = 1000.0
"""
# Rigid link 2 about joint 2: hub + rho A l^3 / 3 + m_tip l^2.
J2 = 0.01 + 2700 * 1e-4 * 0.3**3 / 3 + 0.1 * 0.3**2


def scenario(c2: float, vs: float, w0: float, duration: float, kind: str = "none") -> flexarm.Scenario:
    return flexarm.Scenario.from_toml(ARM.format(c2=c2, vs=vs, w0=w0, duration=duration, kind=kind))


def test_a_coasting_joint_decelerates_at_c_over_j_and_stops() -> None:
    c2, w0, vs = 0.02, 1.0, 1e-4
    t_stop = J2 * w0 / c2  # 1.07 s
    log = flexarm.Simulator(scenario(c2, vs, w0, 1.6)).run()
    t, w = np.asarray(log["t"]), np.asarray(log["theta_dot"])[:, 1]
    coasting = t < 0.9 * t_stop
    # Exactly: joint 2's conjugate momentum p2 = (M(a) a_dot)[1] falls at c2 (the
    # joint-1 reaction is 1e-6 of it), whatever link 2's ringing.
    model = flexarm.Model(scenario(c2, vs, w0, 1.6))
    a, ad = np.hstack([log["theta"], log["q"]]), np.hstack([log["theta_dot"], log["q_dot"]])
    p2 = np.array([(model.mass_matrix(a[i]) @ ad[i])[1] for i in range(len(t))])
    dp = np.max(np.abs(p2[coasting] - (p2[0] - c2 * t[coasting])))
    err = np.max(np.abs(w[coasting] - (w0 - c2 / J2 * t[coasting])))
    print(f"J2 = {J2:.5f} kg m^2, stop at {t_stop:.4f} s; max error while coasting: p2 {dp:.2e} N m s, "
          f"speed {err:.2e} rad/s")
    assert dp < 1e-6 * p2[0]
    # The hub's speed follows the rigid rotor's ramp but rings with link 2 (first
    # mode ~44 Hz), excited by the friction's onset: a few 1e-3 of w0.
    assert err < 5e-3 * w0
    # It stops where the closed form says, and stays stopped.
    stopped = t[np.argmax(w < 0.01 * w0)]
    assert stopped == pytest.approx(t_stop * 0.99, abs=0.01)
    assert np.all(np.abs(w[t > t_stop + 0.1]) < 10 * vs)
    # The energy taken is the rotor's kinetic energy, in the friction term.
    d = np.asarray(log["dissipation_friction"])
    assert d[-1] == pytest.approx(0.5 * J2 * w0**2, rel=2e-3)
    assert np.all(np.asarray(log["dissipation_modal"]) == 0.0)


def test_a_torque_below_the_friction_creeps_at_the_regularised_speed() -> None:
    c2, vs = 0.02, 1e-3
    sim = flexarm.Simulator(scenario(c2, vs, 0.0, 1.0, kind="external"))
    for frac in (0.5, -0.9):
        for _ in range(300):
            sim.step([0.0, frac * c2])
        creep = vs * np.arctanh(frac)
        assert sim.sensors().theta_dot[1] == pytest.approx(creep, rel=1e-3), frac


def test_bad_friction_values_name_the_key() -> None:
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.joint_coulomb.*>= 0.*joint 2"):
        scenario(-0.1, 1e-3, 0.0, 0.1)
    with pytest.raises(flexarm.ScenarioError, match=r"arm\.joint_coulomb_speed"):
        scenario(0.1, 0.0, 0.0, 0.1)
