//! Stage `energy`: the energy balance of a run.
//!
//! With `p_dot = -dH/da + Q` and `a_dot = dH/dp`, the free Hamiltonian changes at
//! the rate `dH/dt = a_dot . Q`, the power of the generalised forces that are not
//! in H (Goldstein, Classical Mechanics, sec. 8.2):
//!
//! `dH/dt = tau . theta_dot - q_dot^T D q_dot - b . theta_dot^2 + F_n g_dot + F_t v_s`
//!
//! (joint torques; modal damping D; the contact force's normal part on the gap
//! rate and its tangential part on the slip speed). Between events, integrated
//! along the trajectory, and across events, the jump of H at each impact:
//!
//! `H(t) - H(0) = W_tau - D_modal - D_friction - D_impact - W_contact + residual`
//!
//! where every term is cumulative from the start, in J:
//!
//! - `W_tau = int tau . theta_dot dt`, the work of the joint torques on the arm. With
//!   the zero-order hold the torque is constant over a period and its work is exactly
//!   `tau . (theta(t_end) - theta(t_start))`; a continuous-time law (`rate_hz = 0`)
//!   is integrated by quadrature.
//! - `D_modal = int (q_dot^T D q_dot + b1 theta1_dot^2 + b2 theta2_dot^2) dt >= 0`,
//!   the viscous damping: modal (structural) and at the joints (`arm.joint_damping`;
//!   one term, since both are viscous dampers, and the log's field keeps its name).
//! - `D_friction = -int F_t v_s dt`, the friction's dissipation (>= 0 for slip
//!   against the force; a sticking contact's tangential force does the work of the
//!   stick's drift control, which is tiny).
//! - `D_impact = sum (H_before - H_after)` over the contact events that change the
//!   state (impacts at touch, the stick impulse at a stick's end), >= 0 for
//!   restitution < 1.
//! - `W_contact = -int F_n g_dot dt = int F_n delta_dot dt`, the work the arm does on
//!   a compliant surface (penetration `delta = -g`), split into its stored spring
//!   energy `V_c = k delta^2 / 2` (while `delta > 0`) and its dissipation
//!   `D_contact = W_contact - (V_c - V_c(0))` (the damper `c delta_dot^2`, and the
//!   spring energy not returned while the force `max(0, k delta + c delta_dot)` is
//!   clamped at zero); both >= 0. A rigid surface's normal force does no work on an
//!   exact trajectory (`g_dot = 0`); its drift control's work is left in the
//!   residual.
//! - `residual = H(t) - H(0) - W_tau + D_modal + D_friction + D_impact + W_contact`:
//!   zero for the exact solution; what is left is the integrator's error (and the
//!   rigid contact's drift control and projection), so it falls with `sim.rtol`.
//!
//! The simulator accumulates the terms after each accepted step on the integrator's
//! dense output by 3-point Gauss–Legendre quadrature ([`GAUSS3`], exact for
//! polynomials of degree 5), only where there is something to integrate (damping, a
//! continuous-time law, a compliant contact, friction); the torque work of the
//! zero-order hold needs none.

use crate::contact::ContactForce;
use crate::model::Model;

/// Nodes (on [-1, 1]) and weights of 3-point Gauss–Legendre quadrature.
pub const GAUSS3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Cumulative energy flows since the start of a run, J (signs: see the module's
/// documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBalance {
    /// `W_tau`: work of the joint torques on the arm, J.
    pub work_torque: f64,
    /// `D_modal`: energy dissipated by the viscous damping, modal and at the
    /// joints (`arm.joint_damping`), J (>= 0).
    pub dissipation_modal: f64,
    /// `D_friction`: energy dissipated by friction, J: the contact's and the
    /// joints' Coulomb friction (`arm.joint_coulomb`).
    pub dissipation_friction: f64,
    /// `D_impact`: energy lost in impacts, J (the jumps of H at contact events).
    pub dissipation_impact: f64,
    /// `W_contact`: work the arm did on a compliant surface, J.
    pub work_contact: f64,
}

impl EnergyBalance {
    /// `self + rate * dt` term by term.
    pub fn add_scaled(&mut self, rate: &EnergyBalance, dt: f64) {
        self.work_torque += rate.work_torque * dt;
        self.dissipation_modal += rate.dissipation_modal * dt;
        self.dissipation_friction += rate.dissipation_friction * dt;
        self.dissipation_impact += rate.dissipation_impact * dt;
        self.work_contact += rate.work_contact * dt;
    }

    /// The residual `dH - W_tau + D_modal + D_friction + D_impact + W_contact`, J, for
    /// a change of the free Hamiltonian `dh` (J) since the start.
    pub fn residual(&self, dh: f64) -> f64 {
        dh - self.work_torque + self.dissipation_modal + self.dissipation_friction + self.dissipation_impact + self.work_contact
    }
}

/// The rates of the balance's terms (W, as an [`EnergyBalance`] of powers) at one
/// state: velocities `v` (length d), torques `tau` (N m, counted only when
/// `torque`), the contact force `contact` (its tangential part counted only when
/// `friction`, its normal part only when `compliant`). No impact rate.
pub fn power(model: &Model, v: &[f64], tau: [f64; 2], contact: &ContactForce, torque: bool, friction: bool, compliant: bool) -> EnergyBalance {
    let n = model.modes();
    let mut p = EnergyBalance::default();
    if torque {
        p.work_torque = tau[0] * v[0] + tau[1] * v[1];
    }
    if model.has_modal_damping() {
        let dmat = model.damping_matrix();
        let vq = &v[2..];
        let mut s = 0.0;
        for j in 0..n {
            s += vq[j] * crate::linalg::dot(&dmat[j * n..(j + 1) * n], vq);
        }
        p.dissipation_modal = s;
    }
    // Joint viscous friction (arm.joint_damping) dissipates b_i theta_i_dot^2: in
    // the same damping term (the modal and the joint dampers are both viscous).
    let [b1, b2] = model.params.joint_damping;
    if b1 != 0.0 || b2 != 0.0 {
        p.dissipation_modal += b1 * v[0] * v[0] + b2 * v[1] * v[1];
    }
    if friction {
        p.dissipation_friction = -contact.tangential_force * contact.slip_speed;
    }
    // Joint Coulomb friction (arm.joint_coulomb), c_i v_i tanh(v_i / v_s): with the
    // contact's in the friction term (both are dry friction).
    let [c1, c2] = model.params.joint_coulomb;
    if c1 != 0.0 || c2 != 0.0 {
        let vs = model.params.joint_coulomb_speed;
        p.dissipation_friction += c1 * v[0] * (v[0] / vs).tanh() + c2 * v[1] * (v[1] / vs).tanh();
    }
    if compliant {
        p.work_contact = -contact.normal_force * contact.gap_rate;
    }
    p
}

/// Spring energy stored in a compliant surface of stiffness `k` (N/m) at the
/// penetration `delta` (m): `k delta^2 / 2` for `delta > 0`, else 0; J.
pub fn contact_potential(stiffness: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        0.5 * stiffness * delta * delta
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss3_integrates_quintics_exactly() {
        // int_{-1}^{1} x^k dx for k = 0..5.
        for k in 0..=5 {
            let q: f64 = GAUSS3.iter().map(|(x, w)| w * x.powi(k)).sum();
            let exact = if k % 2 == 0 { 2.0 / (k as f64 + 1.0) } else { 0.0 };
            assert!((q - exact).abs() < 1e-15, "x^{k}: {q} vs {exact}");
        }
    }

    #[test]
    fn residual_signs() {
        let b = EnergyBalance { work_torque: 3.0, dissipation_modal: 0.5, dissipation_friction: 0.25, dissipation_impact: 0.125, work_contact: 1.0 };
        // H rose by what the torques put in, less what was dissipated or stored.
        assert_eq!(b.residual(3.0 - 0.5 - 0.25 - 0.125 - 1.0), 0.0);
        assert_eq!(contact_potential(2.0, -1.0), 0.0);
        assert_eq!(contact_potential(2.0, 0.5), 0.25);
    }
}
