//! Stage `control`, the paper's printed law rebuilt from its definitions
//! (`controller.kind = "hamiltonian-literal"`); docs/controller-literal.md derives
//! every step.
//!
//! Over the whole phase space `x = (a, p)` (joints and modes) the law uses four
//! functions `C = (Phi1, Phi2, Psi1, Psi2)`:
//!
//! - `Phi1 = k (theta2 - f(dE))`, `Phi2 = {Phi1, H} = dPhi1/da . M^-1 p` (the
//!   contact constraint, [`crate::constraint`]);
//! - `Psi1 = (M^-1 p)_1` (theta1_dot in phase space) and `Psi2 = theta1`, the
//!   position functions of the free degree of freedom (the OCR's "Psi1 = theta" lost
//!   a dot: two functions of position alone would make S singular).
//!
//! The total Hamiltonian is `H_T = H + sum_k m_k C_k` with four multipliers `m`:
//!
//! 1. **Tangency** (lemma eq. 22, Theorems 1 and 2, eq. 27 and 36): `q` solves
//!    `sum_k {C_j, C_k} q_k = {H, C_j}`, so that the flow of `H + q.C` keeps every
//!    `C_j` constant. The cross brackets `{Phi_i, Psi_j}` are not zero, so the four
//!    are solved together ([`MultiplierSolve::Joint`]); the printed block form
//!    ([`MultiplierSolve::Block`]) is kept for comparison. `lambda = q_Phi` is the
//!    constraint multiplier, Theorem 1's force controller is `u = lambda - lambda*`
//!    and eq. 39 adds `e = lambda* - lambda`, which cancels it.
//! 2. **Linear feedback** (eq. 43-45): `mu*` such that the joint rows of the flow
//!    read `theta_dot_i = theta_dot_i* - ki e_i - kp (theta_i - theta_i*)` and
//!    `p_dot_i = p_dot_i* - ki e_{2+i} - kp (p_i - p_i*)`, where `e` are the
//!    integral errors of the Lyapunov function (43), so that its derivative is the
//!    negative definite form (45).
//! 3. **Joint torques** (eq. 46-49): the joint rows of the generalised force of the
//!    control multipliers `c = m - [lambda, 0]` (the constraint multiplier is the
//!    surface's): `tau = -sum_k c_k dC_k/dtheta + d/dt (c_Phi2 dPhi1/dtheta +
//!    c_Psi1 e1)`, the second term being the rate of the momentum that the
//!    velocity-form multipliers inject (`M a_dot = p + c_Phi2 dPhi1/da + c_Psi1 e1`).
//!
//! Before the first touch the linear controllers alone steer the tip onto the
//! surface (the joint error dynamics of eq. 44 as a computed torque, aimed
//! `approach_margin` past the surface, like [`crate::control::Realisable`]).
//!
//! The law is kept to show that it does not stabilise the physical plant: see
//! [`crate::analysis`] and tests/literal.rs.

// `!(x < limit)` is meant: NaN must fail the check. Index loops mirror the maths.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::constraint::{bracket, BracketWork, Brackets, JointConstraint};
use super::{hamiltonian_nominal_force, hamiltonian_report, ControlPhase, Controller, ControllerSettings, Report, Sensors};
use crate::error::Error;
use crate::linalg::{dot, mat_vec};
use crate::model::{Data, Model};

/// `|z|` at or above this is treated as the singular (straight or folded) elbow.
pub const Z_LIMIT: f64 = 1.0 - 1e-9;

/// A 4 x 4 system whose pivot falls below this (relative to the matrix's largest
/// entry) is singular.
pub const PIVOT_TOL: f64 = 1e-12;

/// Which desired joint momenta `p*` the linear feedback uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MomentumReference {
    /// The joint rows of the momentum of the desired joint motion with the modes at
    /// rest: `p*_i = sum_j M_ij(a) theta_dot_j*` (i, j joints). The default.
    JointMotion,
    /// `p* = 0`.
    Zero,
}

/// How the tangency multipliers are solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultiplierSolve {
    /// All four together: `[{C_j, C_k}] q = [{H, C_j}]` (the definition).
    Joint,
    /// As printed: Phi block by the lemma (ignoring Psi), then the Psi block with
    /// `S_PsiPsi v = [{H + lambda.Phi, Psi_j}]`; leaves `{Phi_j, H_T} != 0`.
    Block,
}

/// The readings of the law that the study compares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiteralOptions {
    /// Desired momenta.
    pub momentum_reference: MomentumReference,
    /// Tangency solve.
    pub solve: MultiplierSolve,
    /// Include the time-derivative (injected momentum rate) terms of eq. 46-49.
    pub rate_terms: bool,
    /// Make eq. 45 exact on the designed flow: the linear multipliers also cancel
    /// the joint rows of the tangent flow (the printed eq. 41-42 assume those are 0).
    pub compensate: bool,
}

impl Default for LiteralOptions {
    fn default() -> Self {
        Self { momentum_reference: MomentumReference::JointMotion, solve: MultiplierSolve::Joint, rate_terms: true, compensate: false }
    }
}

/// Phase-space gradients of H and of the four functions C = (Phi1, Phi2, Psi1, Psi2)
/// at one state. Vectors have length d; allocated once.
#[derive(Clone, Debug)]
pub struct PhaseFunctions {
    /// H, Phi1, Phi2 (constraint/brackets.rs).
    pub brackets: Brackets,
    /// dPsi1/da_k = -(M^-1 e1)^T dM/da_k M^-1 p.
    pub psi1_a: Vec<f64>,
    /// dPsi1/dp = M^-1 e1.
    pub psi1_p: Vec<f64>,
    /// e1 = dPsi2/da.
    pub e1: Vec<f64>,
    zero: Vec<f64>,
    /// Psi1 = (M^-1 p)_1, rad/s.
    pub psi1: f64,
    /// Psi2 = theta1, rad.
    pub psi2: f64,
    work: BracketWork,
    dm: Vec<f64>,
    tmp: Vec<f64>,
}

impl PhaseFunctions {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        let mut e1 = vec![0.0; d];
        e1[0] = 1.0;
        Self {
            brackets: Brackets::new(model),
            psi1_a: vec![0.0; d],
            psi1_p: vec![0.0; d],
            e1,
            zero: vec![0.0; d],
            psi1: 0.0,
            psi2: 0.0,
            work: BracketWork::new(model),
            dm: vec![0.0; d * d],
            tmp: vec![0.0; d],
        }
    }

    /// Evaluates every gradient at `(a, p)`. Errors at the singular elbow
    /// (`|z| >= Z_LIMIT`) or out of reach. Allocates nothing on success.
    pub fn evaluate(&mut self, model: &Model, data: &mut Data, constraint: &JointConstraint, a: &[f64], p: &[f64]) -> Result<(), Error> {
        let d = model.dof();
        self.brackets.evaluate(model, data, &mut self.work, constraint, a, p)?;
        if let Some(e) = self.brackets.elbow {
            if !(e.z.abs() < Z_LIMIT) {
                return Err(Error::InvalidArgument(format!("singular joint constraint: |z| = {} -> 1 (elbow straight or folded)", e.z.abs())));
            }
        }
        // The factor of M(a) is still in `data` (Brackets::evaluate factored it).
        self.psi1 = self.brackets.h_p[0];
        self.psi2 = a[0];
        self.psi1_p.copy_from_slice(&self.e1);
        model.solve_factored(data, &mut self.psi1_p);
        self.psi1_a[0] = 0.0;
        for k in 1..d {
            model.mass_matrix_partial_into(a, k, &mut self.dm);
            mat_vec(&self.dm, d, d, &self.brackets.h_p, &mut self.tmp);
            self.psi1_a[k] = -dot(&self.psi1_p, &self.tmp);
        }
        Ok(())
    }

    /// `(dC_j/da, dC_j/dp)` for j = 0..4 (Phi1, Phi2, Psi1, Psi2).
    pub fn grad(&self, j: usize) -> (&[f64], &[f64]) {
        let b = &self.brackets;
        match j {
            0 => (&b.phi1_a, &self.zero),
            1 => (&b.phi2_a, &b.phi2_p),
            2 => (&self.psi1_a, &self.psi1_p),
            _ => (&self.e1, &self.zero),
        }
    }

    /// The values `[Phi1, Phi2, Psi1, Psi2]`.
    pub fn values(&self) -> [f64; 4] {
        [self.brackets.phi1, self.brackets.phi2, self.psi1, self.psi2]
    }

    /// The bracket matrix `B_jk = {C_j, C_k}` (antisymmetric).
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        let mut b = [[0.0; 4]; 4];
        for j in 0..4 {
            for k in (j + 1)..4 {
                let (fa, fp) = self.grad(j);
                let (ga, gp) = self.grad(k);
                let v = bracket(fa, fp, ga, gp);
                b[j][k] = v;
                b[k][j] = -v;
            }
        }
        b
    }

    /// `[{H, C_j}]`: minus the rates of the C_j along the free flow.
    pub fn h_brackets(&self) -> [f64; 4] {
        let b = &self.brackets;
        let mut r = [0.0; 4];
        for (j, rj) in r.iter_mut().enumerate() {
            let (ga, gp) = self.grad(j);
            *rj = bracket(&b.h_a, &b.h_p, ga, gp);
        }
        r
    }

    /// The Pfaffian of B: `det B = Pf^2`, and a scale to judge it against.
    pub fn pfaffian(&self) -> (f64, f64) {
        let b = self.matrix();
        let t = [b[0][1] * b[2][3], b[0][2] * b[1][3], b[0][3] * b[1][2]];
        (t[0] - t[1] + t[2], t[0].abs() + t[1].abs() + t[2].abs())
    }

    /// The tangency multipliers `q` by the joint 4 x 4 solve
    /// `[{C_j, C_k}] q = [{H, C_j}]`. Errors when the matrix is singular.
    pub fn joint_multipliers(&self) -> Result<[f64; 4], Error> {
        let (pf, scale) = self.pfaffian();
        if !(pf.is_finite() && pf.abs() > 1e-10 * scale && scale > 0.0) {
            return Err(Error::InvalidArgument(format!("singular 4 x 4 Poisson bracket matrix: Pfaffian {pf:e} (scale {scale:e})")));
        }
        solve4(self.matrix(), self.h_brackets())
    }

    /// The printed block form: `[lambda1, lambda2]` by the lemma (the Phi block
    /// alone), then `S_PsiPsi v = [{H + lambda.Phi, Psi_j}]` with `S_PsiPsi =
    /// [[0, {Psi1, Psi2}], [-{Psi1, Psi2}, 0]]`, `{Psi1, Psi2} = -(M^-1)_11`.
    pub fn block_multipliers(&self) -> Result<[f64; 4], Error> {
        let lam = self.brackets.lemma_multipliers(None)?;
        let b = self.matrix();
        let hb = self.h_brackets();
        let s = b[2][3];
        if !(s.is_finite() && s.abs() > 0.0) {
            return Err(Error::InvalidArgument(format!("singular S_PsiPsi: {{Psi1, Psi2}} = {s:e}")));
        }
        // {H + lam.Phi, Psi_j} = {H, Psi_j} + sum_k lam_k {Phi_k, Psi_j}.
        let r2 = hb[2] + lam[0] * b[0][2] + lam[1] * b[1][2];
        let r3 = hb[3] + lam[0] * b[0][3] + lam[1] * b[1][3];
        // [[0, s], [-s, 0]] [v1, v2] = [r2, r3].
        Ok([lam[0], lam[1], -r3 / s, r2 / s])
    }
}

/// Solves the 4 x 4 system `b x = r` by Gaussian elimination with partial pivoting.
pub fn solve4(mut b: [[f64; 4]; 4], mut r: [f64; 4]) -> Result<[f64; 4], Error> {
    let scale = b.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::InvalidArgument("singular 4 x 4 system: zero or non-finite matrix".into()));
    }
    for c in 0..4 {
        let mut piv = c;
        for i in c + 1..4 {
            if b[i][c].abs() > b[piv][c].abs() {
                piv = i;
            }
        }
        if !(b[piv][c].abs() > PIVOT_TOL * scale) {
            return Err(Error::InvalidArgument(format!("singular 4 x 4 system: pivot {:e} (scale {scale:e})", b[piv][c])));
        }
        b.swap(c, piv);
        r.swap(c, piv);
        for i in c + 1..4 {
            let f = b[i][c] / b[c][c];
            for k in c..4 {
                b[i][k] -= f * b[c][k];
            }
            r[i] -= f * r[c];
        }
    }
    let mut x = [0.0; 4];
    for i in (0..4).rev() {
        let mut s = r[i];
        for k in i + 1..4 {
            s -= b[i][k] * x[k];
        }
        x[i] = s / b[i][i];
    }
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(Error::InvalidArgument("singular 4 x 4 system: non-finite solution".into()))
    }
}

/// Every intermediate of the contact law at one state (for tests and the docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactTerms {
    /// Tangency multipliers q (joint or block solve), `[Phi1, Phi2, Psi1, Psi2]`.
    pub q: [f64; 4],
    /// Constraint multipliers lambda = q_Phi (the lemma), N m and N m s.
    pub lambda: [f64; 2],
    /// Desired multipliers lambda* in joint form.
    pub lambda_desired: [f64; 2],
    /// The set normal force lambda* asks for, N.
    pub force_desired: f64,
    /// Theorem 1's force controller u = lambda - lambda* (eq. 27-30).
    pub u: [f64; 2],
    /// eq. 39's multiplier error e = lambda* - lambda.
    pub e_force: [f64; 2],
    /// Linear multipliers `[u1*, u2*, v1*, v2*]` (eq. 44).
    pub mu_star: [f64; 4],
    /// Control multipliers c = m - [lambda, 0, 0]: `[u1 + e1 + u1*, u2 + e2 + u2*,
    /// v1 + v1*, v2 + v2*]`.
    pub c: [f64; 4],
    /// References `[theta1*, theta2*]`, rad.
    pub theta_desired: [f64; 2],
    /// Their rates, rad/s.
    pub theta_dot_desired: [f64; 2],
    /// Desired joint momenta p*.
    pub p_desired: [f64; 2],
    /// Rates of the four integral errors e of eq. 43: `[theta - theta*, p - p*]`.
    pub integral_rate: [f64; 4],
    /// Joint torques, N m.
    pub tau: [f64; 2],
}

/// The literal controller.
#[derive(Clone, Debug)]
pub struct Literal {
    /// The `[controller]` settings.
    pub settings: ControllerSettings,
    /// The joint constraint.
    pub constraint: JointConstraint,
    /// Phase (latched at first touch).
    pub phase: ControlPhase,
    /// Which reading of the printed law.
    pub options: LiteralOptions,
    /// Integral errors e1..e4 of the Lyapunov function (43): of theta1 - theta1*,
    /// theta2 - theta2*, p1 - p1*, p2 - p2*; integrated at each sample in contact.
    pub integral: [f64; 4],
    /// The set normal force of the last contact evaluation (before the touch, the
    /// nominal one, [`hamiltonian_nominal_force`]), N: what the log reports.
    set_force: f64,
    funcs: PhaseFunctions,
    data: Data,
    m: Vec<f64>,
    p: Vec<f64>,
    a2: Vec<f64>,
    p2: Vec<f64>,
    da: Vec<f64>,
    dp: Vec<f64>,
}

impl Literal {
    /// A controller in the approach phase, with the default reading.
    pub fn new(model: &Model, settings: ControllerSettings, constraint: JointConstraint) -> Self {
        Self::with_options(model, settings, constraint, LiteralOptions::default())
    }

    /// A controller in the approach phase with the reading `options`.
    pub fn with_options(model: &Model, settings: ControllerSettings, constraint: JointConstraint, options: LiteralOptions) -> Self {
        let d = model.dof();
        let set_force = hamiltonian_nominal_force(&settings, &constraint, model);
        Self {
            settings,
            constraint,
            phase: ControlPhase::Approach,
            options,
            integral: [0.0; 4],
            set_force,
            funcs: PhaseFunctions::new(model),
            data: Data::new(model),
            m: vec![0.0; d * d],
            p: vec![0.0; d],
            a2: vec![0.0; d],
            p2: vec![0.0; d],
            da: vec![0.0; d],
            dp: vec![0.0; d],
        }
    }

    /// The references `[theta1*, theta2*]`: theta1* = offset + rate t; theta2* the
    /// elbow on the surface for the measured deflection (`acos z(dE)`), in the
    /// approach on the circle `approach_margin` past it (clamped to reach).
    pub fn theta_desired(&self, model: &Model, t: f64, a: &[f64]) -> [f64; 2] {
        crate::control::references(&self.settings, &self.constraint, self.phase, model, t, a)
    }

    /// Latches the phase at first touch (resetting the integral errors), returns the
    /// torques and then integrates the integral errors over the period `dt`.
    pub fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        if self.phase == ControlPhase::Approach && s.in_contact {
            self.phase = ControlPhase::Contact;
            self.integral = [0.0; 4];
        }
        match self.phase {
            ControlPhase::Approach => self.torque(model, s.t, s.a, s.a_dot, s.normal_force),
            ControlPhase::Contact => {
                let terms = self.contact_terms(model, s.t, s.a, s.a_dot)?;
                for (e, r) in self.integral.iter_mut().zip(terms.integral_rate) {
                    *e += dt * r;
                }
                Ok(terms.tau)
            }
        }
    }

    /// The torques at time t and state (a, a_dot) with the current controller state
    /// (no state change). `normal_force` is not used: the law takes lambda from the
    /// lemma (eq. 39's e = lambda* - lambda then cancels Theorem 1's u).
    pub fn torque(&mut self, model: &Model, t: f64, a: &[f64], v: &[f64], _normal_force: f64) -> Result<[f64; 2], Error> {
        match self.phase {
            ControlPhase::Approach => {
                let c = &self.settings;
                let [th1d, th2d] = self.theta_desired(model, t, a);
                let (mjj, n) = model.joint_terms(a, v)?;
                let u1 = -c.kp[0] * (v[0] - c.theta1_desired.rate) - c.ki[0] * (a[0] - th1d);
                let u2 = -c.kp[1] * v[1] - c.ki[1] * (a[1] - th2d);
                Ok([mjj[0] * u1 + mjj[1] * u2 + n[0], mjj[1] * u1 + mjj[2] * u2 + n[1]])
            }
            ControlPhase::Contact => Ok(self.contact_terms(model, t, a, v)?.tau),
        }
    }

    /// The contact law at (t, a, a_dot) with every intermediate. Allocates nothing.
    pub fn contact_terms(&mut self, model: &Model, t: f64, a: &[f64], v: &[f64]) -> Result<ContactTerms, Error> {
        model.momentum_into(&mut self.data, a, v, &mut self.p)?;
        let p = std::mem::take(&mut self.p);
        let out = self.contact_terms_phase(model, t, a, &p);
        self.p = p;
        out
    }

    /// The contact law at the phase-space state (t, a, p) with the current integral
    /// errors. Allocates nothing.
    pub fn contact_terms_phase(&mut self, model: &Model, t: f64, a: &[f64], p: &[f64]) -> Result<ContactTerms, Error> {
        let integral = self.integral;
        let (mut terms, m_total) = self.multipliers(model, t, a, p, &integral)?;
        self.set_force = terms.force_desired;
        let d = model.dof();
        // Joint rows of -sum_k c_k dC_k/da.
        let mut tau = [0.0; 2];
        for (i, ti) in tau.iter_mut().enumerate() {
            for k in 0..4 {
                *ti -= terms.c[k] * self.funcs.grad(k).0[i];
            }
        }
        if self.options.rate_terms {
            // d/dt (c_Phi2 dPhi1/da + c_Psi1 e1), joint rows: [c_Psi1_dot, k c_Phi2_dot]
            // (dPhi1/dtheta = [0, k] is constant), the rates along the designed flow
            // x_dot = X_H + sum_k m_k X_{C_k}, by a central difference of step h.
            for i in 0..d {
                let (mut sa, mut sp) = (self.funcs.brackets.h_p[i], -self.funcs.brackets.h_a[i]);
                for (k, mk) in m_total.iter().enumerate() {
                    let (ga, gp) = self.funcs.grad(k);
                    sa += mk * gp[i];
                    sp -= mk * ga[i];
                }
                self.da[i] = sa;
                self.dp[i] = sp;
            }
            let h = 1e-6;
            let mut c_pm = [[0.0; 4]; 2];
            for (s, sign) in [1.0f64, -1.0].into_iter().enumerate() {
                for i in 0..d {
                    self.a2[i] = a[i] + sign * h * self.da[i];
                    self.p2[i] = p[i] + sign * h * self.dp[i];
                }
                let mut e2 = integral;
                for (e, r) in e2.iter_mut().zip(terms.integral_rate) {
                    *e += sign * h * r;
                }
                let (a2, p2) = (std::mem::take(&mut self.a2), std::mem::take(&mut self.p2));
                let r = self.multipliers(model, t + sign * h, &a2, &p2, &e2);
                self.a2 = a2;
                self.p2 = p2;
                c_pm[s] = r?.0.c;
            }
            let k = self.constraint.k();
            tau[0] += (c_pm[0][2] - c_pm[1][2]) / (2.0 * h);
            tau[1] += k * (c_pm[0][1] - c_pm[1][1]) / (2.0 * h);
            // Restore the gradients at (a, p) for callers reading them.
            self.funcs.evaluate(model, &mut self.data, &self.constraint, a, p)?;
        }
        terms.tau = tau;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::InvalidArgument("non-finite literal torque".into()));
        }
        Ok(terms)
    }

    /// The gradients of the last evaluation.
    pub fn functions(&self) -> &PhaseFunctions {
        &self.funcs
    }

    /// Steps 1 and 2 (tangency, linear feedback) at (t, a, p) with integral errors
    /// `e`: the terms and the total multipliers `m` of `H_T = H + m.C`.
    fn multipliers(&mut self, model: &Model, t: f64, a: &[f64], p: &[f64], e: &[f64; 4]) -> Result<(ContactTerms, [f64; 4]), Error> {
        let d = model.dof();
        let c = &self.settings;
        self.funcs.evaluate(model, &mut self.data, &self.constraint, a, p)?;
        let f = &self.funcs;
        let q = match self.options.solve {
            MultiplierSolve::Joint => f.joint_multipliers()?,
            MultiplierSolve::Block => f.block_multipliers()?,
        };
        // lambda* in joint form: the set force (or the lambda_desired override) as
        // the multiplier of Phi1.
        let surface = self.constraint.surface;
        let mu_desired = c.normal_force_desired(|| surface.gap_elbow_derivative(model, a));
        let lambda_desired = [surface.joint_multiplier(model, a, mu_desired), c.lambda_desired.as_ref().map_or(0.0, |l| l[1])];
        let lambda = [q[0], q[1]];
        let u = [lambda[0] - lambda_desired[0], lambda[1] - lambda_desired[1]];
        let e_force = [lambda_desired[0] - lambda[0], lambda_desired[1] - lambda[1]];
        // References.
        let elbow = f.brackets.elbow.ok_or_else(|| Error::InvalidArgument("no elbow on the surface".into()))?;
        let v = &f.brackets.h_p;
        let th_d = [c.theta1_desired.offset + c.theta1_desired.rate * t, elbow.theta2];
        let mut th_dot_d = [c.theta1_desired.rate, elbow.d1 * model.beam.tip_deflection(&v[2..])];
        if model.has_axial_shortening() {
            // theta2* = f(dE, u_l): its rate gains f_ul u_l_dot.
            let n = model.link2_modes();
            let mut du = [0.0; crate::beam::MAX_MODES];
            model.tip_shortening_gradient_into(a, &mut du[..n]);
            th_dot_d[1] += elbow.d_ul * crate::linalg::dot(&du[..n], &v[2..2 + n]);
        }
        model.mass_matrix_into(a, &mut self.m);
        let p_d = match self.options.momentum_reference {
            MomentumReference::JointMotion => {
                [self.m[0] * th_dot_d[0] + self.m[1] * th_dot_d[1], self.m[d] * th_dot_d[0] + self.m[d + 1] * th_dot_d[1]]
            }
            MomentumReference::Zero => [0.0; 2],
        };
        let integral_rate = [a[0] - th_d[0], a[1] - th_d[1], p[0] - p_d[0], p[1] - p_d[1]];
        // Desired joint rows of the flow (eq. 44 from 43 and 45).
        let mut rhs = [
            th_dot_d[0] - c.ki[0] * e[0] - c.kp[0] * (a[0] - th_d[0]),
            th_dot_d[1] - c.ki[1] * e[1] - c.kp[1] * (a[1] - th_d[1]),
            -c.ki[2] * e[2] - c.kp[2] * (p[0] - p_d[0]),
            -c.ki[3] * e[3] - c.kp[3] * (p[1] - p_d[1]),
        ];
        // The joint-row map of the multipliers: theta_dot_i += m_k dC_k/dp_i,
        // p_dot_i -= m_k dC_k/da_i.
        let mut amat = [[0.0; 4]; 4];
        for k in 0..4 {
            let (ga, gp) = f.grad(k);
            amat[0][k] = gp[0];
            amat[1][k] = gp[1];
            amat[2][k] = -ga[0];
            amat[3][k] = -ga[1];
        }
        if self.options.compensate {
            // Subtract the joint rows of the tangent flow X_H + sum q_k X_{C_k}.
            let b = &f.brackets;
            let mut flow = [b.h_p[0], b.h_p[1], -b.h_a[0], -b.h_a[1]];
            for (r, fr) in flow.iter_mut().enumerate() {
                for k in 0..4 {
                    *fr += amat[r][k] * q[k];
                }
            }
            for r in 0..4 {
                rhs[r] -= flow[r];
            }
        }
        let mu_star = solve4(amat, rhs)?;
        let cm = [
            u[0] + e_force[0] + mu_star[0],
            u[1] + e_force[1] + mu_star[1],
            q[2] + mu_star[2],
            q[3] + mu_star[3],
        ];
        let m_total = [lambda[0] + cm[0], lambda[1] + cm[1], cm[2], cm[3]];
        let terms = ContactTerms {
            q,
            lambda,
            lambda_desired,
            force_desired: mu_desired,
            u,
            e_force,
            mu_star,
            c: cm,
            theta_desired: th_d,
            theta_dot_desired: th_dot_d,
            p_desired: p_d,
            integral_rate,
            tau: [0.0; 2],
        };
        Ok((terms, m_total))
    }
}

impl Controller for Literal {
    fn name(&self) -> &str {
        "hamiltonian-literal"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        Literal::sample(self, model, s, dt)
    }

    fn continuous(&self) -> bool {
        true
    }

    fn continuous_torque(&mut self, model: &Model, s: &Sensors) -> Result<[f64; 2], Error> {
        self.torque(model, s.t, s.a, s.a_dot, s.normal_force)
    }

    /// The four integral errors of eq. 43.
    fn contact_states(&self) -> usize {
        4
    }

    fn set_contact_states(&mut self, w: &[f64]) -> Result<(), Error> {
        super::check_internal_state(self.name(), w, 4)?;
        self.integral.copy_from_slice(w);
        Ok(())
    }

    /// Their rates `[theta - theta*, p - p*]` of the contact law.
    fn contact_state_rates(&mut self, model: &Model, s: &Sensors, rates: &mut [f64]) -> Result<(), Error> {
        super::check_internal_state(self.name(), rates, 4)?;
        let terms = self.contact_terms(model, s.t, s.a, s.a_dot)?;
        rates.copy_from_slice(&terms.integral_rate);
        Ok(())
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        let surface = self.constraint.surface.into();
        hamiltonian_report(&self.settings, &surface, model, a, self.theta_desired(model, t, a), self.phase, self.set_force)
    }
}
