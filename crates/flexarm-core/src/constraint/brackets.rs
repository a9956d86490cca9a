//! Poisson brackets of the constraint Hamiltonian system over the whole phase space
//! and the lemma (paper eq. 22) rebuilt from its definition.

use super::{ElbowOnSurface, JointConstraint};
use crate::error::Error;
use crate::model::{Data, Model};

/// Scratch space of [`Brackets`]: everything is allocated once, from the model.
#[derive(Clone, Debug)]
pub struct BracketWork {
    dm: Vec<f64>,
    tmp: Vec<f64>,
}

impl BracketWork {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self { dm: vec![0.0; d * d], tmp: vec![0.0; d] }
    }
}

/// Phase-space gradients of H, Phi1 and Phi2 at one state, and the brackets built
/// from them. All vectors have length d.
#[derive(Clone, Debug)]
pub struct Brackets {
    /// dH/da.
    pub h_a: Vec<f64>,
    /// dH/dp = M^-1 p.
    pub h_p: Vec<f64>,
    /// dPhi1/da (dPhi1/dp = 0).
    pub phi1_a: Vec<f64>,
    /// dPhi2/da.
    pub phi2_a: Vec<f64>,
    /// dPhi2/dp = M^-1 dPhi1/da.
    pub phi2_p: Vec<f64>,
    /// Phi1, rad.
    pub phi1: f64,
    /// Phi2, rad/s.
    pub phi2: f64,
    /// The elbow on the surface at this state's deflection.
    pub elbow: Option<ElbowOnSurface>,
}

/// `{F, G}` from the phase-space gradients of F and G.
pub fn bracket(f_a: &[f64], f_p: &[f64], g_a: &[f64], g_p: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..f_a.len() {
        s += f_a[i] * g_p[i] - f_p[i] * g_a[i];
    }
    s
}

impl Brackets {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self {
            h_a: vec![0.0; d],
            h_p: vec![0.0; d],
            phi1_a: vec![0.0; d],
            phi2_a: vec![0.0; d],
            phi2_p: vec![0.0; d],
            phi1: 0.0,
            phi2: 0.0,
            elbow: None,
        }
    }

    /// Evaluates every gradient at `(a, p)`. Allocates nothing.
    ///
    /// `dPhi2/da_k = (Hess Phi1 v)_k - (M^-1 dPhi1/da)^T (dM/da_k) v` with
    /// `v = M^-1 p` and `Hess Phi1 = -k f'' phi(l) phi(l)^T` in the modal block
    /// (with the axial shortening, the Hessian of `f(dE, u_l(q))`).
    pub fn evaluate(
        &mut self,
        model: &Model,
        data: &mut Data,
        work: &mut BracketWork,
        constraint: &JointConstraint,
        a: &[f64],
        p: &[f64],
    ) -> Result<(), Error> {
        let d = model.dof();
        model.hamiltonian_gradient_into(data, a, p, &mut self.h_a, &mut self.h_p)?;
        let (phi1, elbow) = constraint.phi1_into(model, a, &mut self.phi1_a)?;
        self.phi1 = phi1;
        self.elbow = Some(elbow);
        self.phi2 = crate::linalg::dot(&self.phi1_a, &self.h_p);
        // dPhi2/dp = M^-1 dPhi1/da (the factor of M is still in `data`).
        self.phi2_p.copy_from_slice(&self.phi1_a);
        model.solve_factored(data, &mut self.phi2_p);
        // Hessian part: only the modal block, rank one along phi(l).
        let k = constraint.k();
        let de_dot = model.beam.tip_deflection(&self.h_p[2..]);
        self.phi2_a[0] = 0.0;
        self.phi2_a[1] = 0.0;
        for (j, t) in model.beam.tip.iter().enumerate() {
            self.phi2_a[2 + j] = -k * elbow.d2 * t * de_dot;
        }
        if model.has_axial_shortening() {
            self.add_shortening_hessian(model, k, &elbow, a, de_dot);
        }
        // Inertia part: -(phi2_p)^T (dM/da_k) v.
        for kk in 1..d {
            model.mass_matrix_partial_into(a, kk, &mut work.dm);
            crate::linalg::mat_vec(&work.dm, d, d, &self.h_p, &mut work.tmp);
            self.phi2_a[kk] -= crate::linalg::dot(&self.phi2_p, &work.tmp);
        }
        Ok(())
    }

    /// The rest of `Hess Phi1 v` with the tip's axial shortening u_l(q): with `w =
    /// du_l/dq = -S_l q`, `Hess f = f_EE phi phi^T + f_Eu (phi w^T + w phi^T) + f_uu w
    /// w^T - f_u S_l`, so `(Hess f) v_q = phi (f_Eu u_l_dot) + w (f_Eu dE_dot + f_uu
    /// u_l_dot) - f_u S_l v_q` beyond the `f_EE` term.
    fn add_shortening_hessian(&mut self, model: &Model, k: f64, e: &ElbowOnSurface, a: &[f64], de_dot: f64) {
        let n = model.link2_modes();
        let mut w = [0.0; crate::beam::MAX_MODES];
        let mut sv = [0.0; crate::beam::MAX_MODES];
        model.tip_shortening_gradient_into(a, &mut w[..n]);
        let vq = &self.h_p[2..2 + n];
        crate::linalg::mat_vec(&model.beam.s_l, n, n, vq, &mut sv[..n]);
        let ul_dot = crate::linalg::dot(&w[..n], vq);
        for j in 0..n {
            let h = model.beam.tip[j] * e.d2_de_ul * ul_dot + w[j] * (e.d2_de_ul * de_dot + e.d2_ul * ul_dot) - e.d_ul * sv[j];
            self.phi2_a[2 + j] -= k * h;
        }
    }

    /// `{Phi1, Phi2} = dPhi1/da M^-1 dPhi1/da^T`, rad^2/(kg m^2) (> 0 off the
    /// singular elbow).
    pub fn phi1_phi2(&self) -> f64 {
        crate::linalg::dot(&self.phi1_a, &self.phi2_p)
    }

    /// `{Phi2, H}`: the rate of Phi2 along the free Hamiltonian flow, rad/s^2.
    pub fn phi2_h(&self) -> f64 {
        bracket(&self.phi2_a, &self.phi2_p, &self.h_a, &self.h_p)
    }

    /// The lemma (paper eq. 22) rebuilt from its definition: the multipliers
    /// `[lambda1, lambda2]` that keep the flow of `H + lambda1 Phi1 + lambda2 Phi2`
    /// tangent to the surface, solving `sum_k {Phi_j, Phi_k} lambda_k = -dPhi_j/dt`
    /// with the bracket matrix `[[0, W], [-W, 0]]`, `W = {Phi1, Phi2}`.
    ///
    /// `force` is a non-Hamiltonian generalised force acting too (joint torques,
    /// modal damping; length d), or `None`. Then `lambda1 = (dPhi2/dt)_free / W`
    /// and `lambda2 = -Phi2 / W` (zero on the surface). The contact force on the
    /// arm is `-lambda1 dPhi1/da` (N m on theta2).
    pub fn lemma_multipliers(&self, force: Option<&[f64]>) -> Result<[f64; 2], Error> {
        let w = self.phi1_phi2();
        if !(w.is_finite() && w > 0.0) {
            return Err(Error::InvalidArgument(format!("singular Poisson bracket matrix: {{Phi1, Phi2}} = {w:e}")));
        }
        let mut rate = self.phi2_h();
        if let Some(f) = force {
            rate += crate::linalg::dot(&self.phi2_p, f);
        }
        Ok([rate / w, -self.phi2 / w])
    }
}
