//! Stage `axial shortening`: link 2's axial shortening to second order in its
//! deflection (`ArmParams::axial_shortening`; docs/model.md, "Axial shortening").
//! A point at x along link 2 sits at `(x + u(x), w(x))` in link 2's frame,
//! `u(x) = -1/2 q^T S(x) q`; with `g = G1 q` and `gamma = q^T G1 q` the kinetic
//! energy of the arm on the rigid link 1 is
//!
//! ```text
//! T = 1/2 J1 w1^2 + l1 w1 [s2 (-g.q_dot - Om A.q) + c2 (A.q_dot + Om (sx - gamma/2))]
//!   + 1/2 Jq Om^2 + Om B.q_dot + 1/2 q_dot^T C q_dot,    Jq = J2 + J_h + q^T (Cd - G) q
//! ```
//!
//! (w1 = theta1_dot, Om = theta1_dot + theta2_dot), so that M keeps the rigid
//! model's blocks with `ht = l1 ((sx - gamma/2) c2 - (A.q) s2)` for h and
//! `M1q = B + l1 (c2 A - s2 g)`, linear in q: the modal block is still the
//! constant C and the block elimination still applies, with `C^-1 G1` constant.
//! The tip is at `(l2 + u_l, dE)` in link 2's frame, `u_l = -1/2 q^T S_l q`.
//!
//! This file holds the rigid link 1's bodies of every stage with these terms
//! (`axial_*`), and the dispatch (`slow_*`) of the paths other than the paper's: a
//! public hot function tests `Model::slow` once and, when it is set, calls its
//! `slow_*` here, which picks the flexible link 1's body (`flex_link1.rs`, which
//! carries the shortening of either link itself) or the rigid link 1's with the
//! shortening. The paper's path keeps its arithmetic (its logs are identical to
//! the bit) and its instruction count within 1 % (docs/performance.md).

use super::inertia::{Block, Factor};
use super::kinematics::Trig;
use super::{Data, Model};
use crate::beam::{quadratic_form, BeamModes, ShorteningTable, MAX_MODES};
use crate::error::Error;
use crate::linalg::{dot, mat_vec};

/// Constants of link 2's axial shortening, built once in [`Model::new`].
#[derive(Clone, Debug)]
pub(super) struct Axial {
    /// `C^-1 G1`, n x n row-major, 1/m (the block elimination's `C^-1 g = (C^-1 G1) q`).
    cig1: Vec<f64>,
    /// `C^-1 S_l`, n x n row-major, 1/(kg m) (`M^-1` of a force along `du_l/dq`).
    cisl: Vec<f64>,
    /// S(x) along link 2, for its points ([`Model::point_position`]).
    pub(super) table: ShorteningTable,
}

impl Axial {
    pub(super) fn new(beam: &BeamModes, block: &Block) -> Self {
        let n = beam.len();
        let product = |m: &[f64]| {
            let mut out = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    out[i * n + j] = (0..n).map(|k| block.cinv[i * n + k] * m[k * n + j]).sum();
                }
            }
            out
        };
        Self { cig1: product(&beam.g1), cisl: product(&beam.s_l), table: ShorteningTable::new(beam) }
    }
}

/// The configuration scalars of M(a) with the shortening (rigid link 1).
struct AxConfig {
    s2: f64,
    c2: f64,
    /// `A.q`, kg m.
    aq: f64,
    /// `q^T (Cd - G) q`, kg m^2.
    qcq: f64,
    /// `sx - gamma/2`: link 2's first moment along its axis, kg m.
    sxe: f64,
    /// `(Cd - G) q` and `g = G1 q`, n each.
    crq: [f64; MAX_MODES],
    g: [f64; MAX_MODES],
}

/// The dispatch of the paths other than the paper's (see the module doc).
impl Model {
    #[cold]
    #[inline(never)]
    pub(super) fn slow_mass_matrix_into(&self, a: &[f64], out: &mut [f64]) {
        match &self.flex {
            Some(f) => self.flex_mass_matrix_into(f, a, out),
            None => self.axial_mass_matrix_into(a, out),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_mass_matrix_partial_into(&self, a: &[f64], k: usize, out: &mut [f64]) {
        match &self.flex {
            Some(f) => self.flex_mass_matrix_partial_into(f, a, k, out),
            None => self.axial_mass_matrix_partial_into(a, k, out),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_mass_matrix_rate_times_into(&self, a: &[f64], v: &[f64], out: &mut [f64]) {
        match &self.flex {
            Some(f) => self.flex_mass_matrix_rate_times_into(f, a, v, out),
            None => self.axial_mass_matrix_rate_times_into(a, v, out),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_solve_factored(&self, data: &Data, x: &mut [f64]) {
        match &self.flex {
            Some(_) => self.flex_solve_factored(data, x),
            None => self.axial_solve_factored(data, x),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_solve_elbow_tip_factored(&self, data: &Data, a: &[f64], g1: f64, g_de: f64, g_ul: f64, x: &mut [f64]) {
        match (&self.flex, &self.axial) {
            (Some(f), _) => self.flex_solve_elbow_tip_factored(f, data, a, g1, g_de, g_ul, x),
            (None, Some(ax)) => self.axial_solve_elbow_tip_factored(ax, data, a, g1, g_de, g_ul, x),
            (None, None) => unreachable!("the slow path needs a flexible link 1 or the shortening"),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_factor_mass_matrix(&self, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        match &self.flex {
            Some(f) => self.flex_factor_mass_matrix(f, data, a),
            None => self.axial_factor_mass_matrix(data, a),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        match &self.flex {
            Some(f) => self.flex_factor_and_solve(f, data, a, p),
            None => self.axial_factor_and_solve(data, a, p),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_potential_energy(&self, a: &[f64]) -> f64 {
        match &self.flex {
            Some(f) => self.flex_potential_energy(f, a),
            None => self.axial_potential_energy(a),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_potential_gradient_into(&self, a: &[f64], out: &mut [f64]) {
        match &self.flex {
            Some(f) => self.flex_potential_gradient_into(f, a, out),
            None => {
                let g = self.ax_g(&a[2..]);
                self.axial_potential_gradient_with(a, &g[..self.n], out)
            }
        }
    }

    /// `w_k = v^T (dM/da_k) v` at the factorisation in `data` (at `a`).
    pub(super) fn slow_quadratic_partials(&self, data: &Data, a: &[f64], v: &[f64], w: &mut [f64]) {
        match &self.flex {
            Some(f) => self.flex_quadratic_partials(f, a, v, w),
            None => {
                let n = self.n;
                let (crq, g) = (&data.cq[..n], &data.cq[n..2 * n]);
                let f = &data.factor;
                let sxe = self.sx - 0.5 * dot(&a[2..], g);
                self.axial_quadratic_partials(f.s2, f.c2, f.aq, sxe, crq, g, v, w)
            }
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_dynamics_into(&self, data: &mut Data, y: &[f64], tau: [f64; 2], extra: Option<&[f64]>, y_dot: &mut [f64]) -> Result<(), Error> {
        match &self.flex {
            Some(f) => self.flex_dynamics_into(f, data, y, tau, extra, y_dot),
            None => self.axial_dynamics_into(data, y, tau, extra, y_dot),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_joint_terms(&self, a: &[f64], v: &[f64], s2: f64, c2: f64) -> ([f64; 3], [f64; 2]) {
        match &self.flex {
            Some(f) => self.flex_joint_terms(f, a, v),
            None => self.axial_joint_terms(a, v, s2, c2),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_point_position(&self, a: &[f64], x: f64) -> [f64; 2] {
        match (&self.flex, &self.axial) {
            (Some(f), _) => self.flex_point_position(f, a, x),
            (None, Some(ax)) => self.axial_point_position(ax, a, x),
            (None, None) => unreachable!("the slow path needs a flexible link 1 or the shortening"),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_tip_position(&self, a: &[f64]) -> [f64; 2] {
        match &self.flex {
            Some(f) => self.flex_tip_position(f, a),
            None => self.axial_tip_position_trig(a, &Self::trig(a)),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_tip_jacobian(&self, a: &[f64], out: &mut [f64]) -> [f64; 2] {
        match &self.flex {
            Some(f) => self.flex_tip_jacobian(f, a, out),
            None => self.axial_tip_jacobian_trig(a, &Self::trig(a), out),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn slow_tip_bias(&self, a: &[f64], v: &[f64]) -> [f64; 2] {
        match &self.flex {
            Some(f) => self.flex_tip_bias(f, a, v),
            None => self.axial_tip_bias_trig(a, v, &Self::trig(a)),
        }
    }
}

/// The rigid link 1's bodies with link 2's shortening. Nothing here allocates.
impl Model {
    /// `g = G1 q` (n of MAX_MODES), kg.
    #[inline]
    fn ax_g(&self, q: &[f64]) -> [f64; MAX_MODES] {
        let n = self.n;
        let mut g = [0.0; MAX_MODES];
        mat_vec(&self.beam.g1, n, n, &q[..n], &mut g[..n]);
        g
    }

    fn ax_config(&self, a: &[f64]) -> AxConfig {
        let n = self.n;
        let q = &a[2..2 + n];
        let (s2, c2) = a[1].sin_cos();
        let mut crq = [0.0; MAX_MODES];
        mat_vec(&self.cr, n, n, q, &mut crq[..n]);
        let g = self.ax_g(q);
        let gamma = dot(q, &g[..n]);
        AxConfig { s2, c2, aq: dot(&self.beam.a, q), qcq: dot(q, &crq[..n]), sxe: self.sx - 0.5 * gamma, crq, g }
    }

    fn axial_mass_matrix_into(&self, a: &[f64], out: &mut [f64]) {
        let d = self.dof();
        let n = self.n;
        let l1 = self.params.link1.length;
        let cf = self.ax_config(a);
        let jq = self.j2 + cf.qcq;
        let h = l1 * (cf.sxe * cf.c2 - cf.aq * cf.s2);
        out[0] = self.j1 + jq + 2.0 * h;
        out[1] = jq + h;
        out[d] = jq + h;
        out[d + 1] = jq;
        for j in 0..n {
            let m1q = self.beam.b[j] + l1 * (cf.c2 * self.beam.a[j] - cf.s2 * cf.g[j]);
            let m2q = self.beam.b[j];
            out[2 + j] = m1q;
            out[(2 + j) * d] = m1q;
            out[d + 2 + j] = m2q;
            out[(2 + j) * d + 1] = m2q;
            out[(2 + j) * d + 2..(2 + j) * d + 2 + n].copy_from_slice(&self.beam.c[j * n..(j + 1) * n]);
        }
    }

    /// `dM/da_k`: theta2 through c2, s2; q_j through Jq, gamma, A.q and (new with
    /// the shortening) `M1q`'s `-l1 s2 G1 q`, which puts `-l1 s2 G1_kj` in row and
    /// column 1.
    fn axial_mass_matrix_partial_into(&self, a: &[f64], k: usize, out: &mut [f64]) {
        let d = self.dof();
        let n = self.n;
        let l1 = self.params.link1.length;
        out[..d * d].fill(0.0);
        if k == 0 {
            return;
        }
        let cf = self.ax_config(a);
        if k == 1 {
            let dh = -l1 * (cf.sxe * cf.s2 + cf.aq * cf.c2);
            out[0] = 2.0 * dh;
            out[1] = dh;
            out[d] = dh;
            for j in 0..n {
                let dm1q = -l1 * (cf.s2 * self.beam.a[j] + cf.c2 * cf.g[j]);
                out[2 + j] = dm1q;
                out[(2 + j) * d] = dm1q;
            }
        } else {
            let j = k - 2;
            let djq = 2.0 * cf.crq[j];
            let dh = -l1 * (cf.c2 * cf.g[j] + cf.s2 * self.beam.a[j]);
            out[0] = djq + 2.0 * dh;
            out[1] = djq + dh;
            out[d] = djq + dh;
            out[d + 1] = djq;
            for kk in 0..n {
                let dm1q = -l1 * cf.s2 * self.beam.g1[kk * n + j];
                out[2 + kk] = dm1q;
                out[(2 + kk) * d] = dm1q;
            }
        }
    }

    /// `M_dot v`, from `Jq_dot = 2 ((Cd - G) q).v_q`, `ht_dot = -l1 [(sxe s2 + A.q c2)
    /// w2 + c2 g.v_q + s2 A.v_q]` and `M1q_dot = -l1 [(s2 A + c2 g) w2 + s2 G1 v_q]`.
    fn axial_mass_matrix_rate_times_into(&self, a: &[f64], v: &[f64], out: &mut [f64]) {
        let n = self.n;
        let l1 = self.params.link1.length;
        let cf = self.ax_config(a);
        let vq = &v[2..2 + n];
        let gv = self.ax_g(vq);
        let (w1, w2) = (v[0], v[1]);
        let avq = dot(&self.beam.a, vq);
        let jq_dot = 2.0 * dot(&cf.crq[..n], vq);
        let h_dot = -l1 * ((cf.sxe * cf.s2 + cf.aq * cf.c2) * w2 + cf.c2 * dot(&cf.g[..n], vq) + cf.s2 * avq);
        let mut m1q_dot_v = 0.0;
        for j in 0..n {
            let m1q_dot = -l1 * ((cf.s2 * self.beam.a[j] + cf.c2 * cf.g[j]) * w2 + cf.s2 * gv[j]);
            out[2 + j] = m1q_dot * w1;
            m1q_dot_v += m1q_dot * vq[j];
        }
        out[0] = (jq_dot + 2.0 * h_dot) * w1 + (jq_dot + h_dot) * w2 + m1q_dot_v;
        out[1] = (jq_dot + h_dot) * w1 + jq_dot * w2;
    }

    /// `w_k = v^T (dM/da_k) v = 2 dT/da_k` at fixed v (docs/model.md):
    /// `w_theta2 = 2 l1 w1 [c2 (-g.v_q - Om A.q) - s2 (A.v_q + Om sxe)]`,
    /// `w_qj = 2 Om^2 ((Cd - G) q)_j - 2 l1 w1 [s2 (Om A_j + (G1 v_q)_j) + c2 Om g_j]`.
    #[allow(clippy::too_many_arguments)]
    fn axial_quadratic_partials(&self, s2: f64, c2: f64, aq: f64, sxe: f64, crq: &[f64], g: &[f64], v: &[f64], w: &mut [f64]) {
        let n = self.n;
        let l1 = self.params.link1.length;
        let vq = &v[2..2 + n];
        let gv = self.ax_g(vq);
        let (w1, om) = (v[0], v[0] + v[1]);
        w[0] = 0.0;
        w[1] = self.axial_quadratic_partial_theta2(s2, c2, aq, sxe, dot(&self.beam.a, vq), dot(&g[..n], vq), v);
        for j in 0..n {
            w[2 + j] = 2.0 * om * om * crq[j] - 2.0 * l1 * w1 * (s2 * (om * self.beam.a[j] + gv[j]) + c2 * om * g[j]);
        }
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn axial_quadratic_partial_theta2(&self, s2: f64, c2: f64, aq: f64, sxe: f64, avq: f64, gvq: f64, v: &[f64]) -> f64 {
        let l1 = self.params.link1.length;
        let (w1, om) = (v[0], v[0] + v[1]);
        2.0 * l1 * w1 * (c2 * (-gvq - om * aq) - s2 * (avq + om * sxe))
    }

    /// The block factorisation: `s22 = s0 + q^T (Cd - G) q`, `e = l1 (c2 x0 - c2
    /// gamma/2 - (A.q) s2 + s2 B.C^-1 g)`, `j1c = j1r + l1^2 (m2 s2^2 + r0 c2^2 + 2 s2
    /// c2 A.C^-1 g - s2^2 g.C^-1 g)`; `data.cq` holds `(Cd - G) q`, g and `C^-1 g`.
    fn axial_factor_mass_matrix(&self, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        let n = self.n;
        let l1 = self.params.link1.length;
        let bk = &self.block;
        let ax = self.axial.as_deref().expect("the rigid shortening path has its constants");
        let q = &a[2..2 + n];
        let (s2, c2) = a[1].sin_cos();
        let (crq, rest) = data.cq.split_at_mut(n);
        let (g, cig) = rest.split_at_mut(n);
        mat_vec(&self.cr, n, n, q, crq);
        mat_vec(&self.beam.g1, n, n, q, g);
        mat_vec(&ax.cig1, n, n, q, cig);
        let qcq = dot(q, crq);
        let aq = dot(&self.beam.a, q);
        let gamma = dot(q, g);
        let lc = l1 * c2;
        let s22 = bk.s0 + qcq;
        let e = l1 * (c2 * bk.x0 - c2 * 0.5 * gamma - aq * s2 + s2 * dot(&bk.cib, g));
        let j1c = bk.j1r + l1 * l1 * (bk.m2 * s2 * s2 + bk.r0 * c2 * c2 + 2.0 * s2 * c2 * dot(&bk.cia, g) - s2 * s2 * dot(g, cig));
        let det = j1c * s22 - e * e;
        if !(det > 0.0 && det.is_finite() && s22 > 0.0 && j1c > 0.0) {
            return Err(Error::SingularInertia);
        }
        data.factor = Factor { s2, c2, aq, lc, j1c, e, s22, inv_det: 1.0 / det };
        Ok(())
    }

    fn axial_factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        self.axial_factor_mass_matrix(data, a)?;
        let mut v = std::mem::take(&mut data.v);
        v.copy_from_slice(p);
        self.axial_solve_factored(data, &mut v);
        data.v = v;
        Ok(())
    }

    /// `M x = b` by the block elimination: `y = C^-1 b_q`, the joints in (theta1,
    /// theta12) from the Schur complement with the couplings `b1 = l1 (c2 A - s2 g)`
    /// and B, then `x_q = y - C^-1 B om - (lc C^-1 A - l1 s2 C^-1 g) v1`.
    fn axial_solve_factored(&self, data: &Data, x: &mut [f64]) {
        let n = self.n;
        let mut y = [0.0; MAX_MODES];
        mat_vec(&self.block.cinv, n, n, &x[2..2 + n], &mut y[..n]);
        let (b1, b2) = (x[0], x[1]);
        self.axial_back_substitute(data, b1, b2, &y[..n], x);
    }

    /// `x = M^-1 [0, g1, g_de phi(l2) + g_ul du_l/dq]` (`du_l/dq = -S_l q`), with the
    /// precomputed `C^-1 phi(l2)` and `C^-1 S_l`.
    #[allow(clippy::too_many_arguments)]
    fn axial_solve_elbow_tip_factored(&self, ax: &Axial, data: &Data, a: &[f64], g1: f64, g_de: f64, g_ul: f64, x: &mut [f64]) {
        let n = self.n;
        let mut y = [0.0; MAX_MODES];
        mat_vec(&ax.cisl, n, n, &a[2..2 + n], &mut y[..n]);
        for (yi, cp) in y[..n].iter_mut().zip(&self.block.cphi) {
            *yi = g_de * cp - g_ul * *yi;
        }
        self.axial_back_substitute(data, 0.0, g1, &y[..n], x);
    }

    /// The joints and `x_q` of `M x = [b1, b2, b_q]` from `y = C^-1 b_q`.
    #[inline]
    fn axial_back_substitute(&self, data: &Data, b1: f64, b2: f64, y: &[f64], x: &mut [f64]) {
        let n = self.n;
        let f = &data.factor;
        let bk = &self.block;
        let l1 = self.params.link1.length;
        let (g, cig) = (&data.cq[n..2 * n], &data.cq[2 * n..3 * n]);
        let ls = l1 * f.s2;
        // Right-hand side in (theta1, theta12): [b1 - b2 - b1v.y, b2 - B.y].
        let u = b1 - b2 - (f.lc * dot(&self.beam.a, y) - ls * dot(g, y));
        let r2 = b2 - dot(&self.beam.b, y);
        let v1 = (f.s22 * u - f.e * r2) * f.inv_det;
        let om = (f.j1c * r2 - f.e * u) * f.inv_det;
        for i in 0..n {
            x[2 + i] = y[i] - (bk.cib[i] * om + (f.lc * bk.cia[i] - ls * cig[i]) * v1);
        }
        x[0] = v1;
        x[1] = om - v1;
    }

    /// `V = 1/2 q^T K q + g [(m1 r1 + (m_h + m2) l1) sin theta1 + (sx - gamma/2) sin
    /// theta12 + (A.q) cos theta12]`: gravity on the shortened first moment.
    fn axial_potential_energy(&self, a: &[f64]) -> f64 {
        let n = self.n;
        let q = &a[2..2 + n];
        let mut v = 0.5 * quadratic_form(&self.beam.k, q);
        let g = self.params.gravity;
        if g != 0.0 {
            let t12 = a[0] + a[1];
            let sxe = self.sx - 0.5 * quadratic_form(&self.beam.g1, q);
            v += g * (self.g1 * a[0].sin() + sxe * t12.sin() + dot(&self.beam.a, q) * t12.cos());
        }
        v
    }

    /// `dV/da` with `g_vec = G1 q` given: `d12 = g (sxe c12 - (A.q) s12)` on both
    /// joints (plus joint 1's own), `g (A c12 - g_vec s12)` on the modes.
    fn axial_potential_gradient_with(&self, a: &[f64], gq: &[f64], out: &mut [f64]) {
        let n = self.n;
        let q = &a[2..2 + n];
        out[0] = 0.0;
        out[1] = 0.0;
        mat_vec(&self.beam.k, n, n, q, &mut out[2..2 + n]);
        let g = self.params.gravity;
        if g != 0.0 {
            let sxe = self.sx - 0.5 * dot(q, gq);
            let (s12, c12) = (a[0] + a[1]).sin_cos();
            let d12 = g * (sxe * c12 - dot(&self.beam.a, q) * s12);
            out[0] = g * self.g1 * a[0].cos() + d12;
            out[1] = d12;
            for j in 0..n {
                out[2 + j] += g * (self.beam.a[j] * c12 - gq[j] * s12);
            }
        }
    }

    fn axial_dynamics_into(&self, data: &mut Data, y: &[f64], tau: [f64; 2], extra: Option<&[f64]>, y_dot: &mut [f64]) -> Result<(), Error> {
        let n = self.n;
        let d = 2 + n;
        debug_assert!(y.len() == 2 * d && y_dot.len() == 2 * d);
        let (a, p) = y.split_at(d);
        let (a_dot, p_dot) = y_dot.split_at_mut(d);
        self.axial_factor_and_solve(data, a, p)?;
        self.slow_quadratic_partials(data, a, &data.v, p_dot);
        // a_dot doubles as scratch for dV/da before it receives the velocity.
        self.axial_potential_gradient_with(a, &data.cq[n..2 * n], a_dot);
        self.dynamics_forces(data, d, tau, extra, p_dot, a_dot);
        Ok(())
    }

    /// The joint block of M and the joint rows of `M_dot v + dH/da` (see
    /// [`Model::joint_terms`]).
    fn axial_joint_terms(&self, a: &[f64], v: &[f64], s2: f64, c2: f64) -> ([f64; 3], [f64; 2]) {
        let n = self.n;
        let l1 = self.params.link1.length;
        let mut cf = self.ax_config(a);
        // The caller's sine and cosine (the same angle).
        (cf.s2, cf.c2) = (s2, c2);
        let jq = self.j2 + cf.qcq;
        let h = l1 * (cf.sxe * c2 - cf.aq * s2);
        let mjj = [self.j1 + jq + 2.0 * h, jq + h, jq];
        let mut mdv = [0.0; 2 + MAX_MODES];
        self.axial_mass_matrix_rate_times_into(a, v, &mut mdv[..2 + n]);
        let vq = &v[2..2 + n];
        let w1 = self.axial_quadratic_partial_theta2(s2, c2, cf.aq, cf.sxe, dot(&self.beam.a, vq), dot(&cf.g[..n], vq), v);
        let mut dv = [0.0; 2 + MAX_MODES];
        self.axial_potential_gradient_with(a, &cf.g[..n], &mut dv[..2 + n]);
        (mjj, [mdv[0] + dv[0], mdv[1] - 0.5 * w1 + dv[1]])
    }

    /// The tip's axial coordinate in link 2's frame, `l2 + u_l`, m.
    #[inline]
    fn axial_tip_length(&self, q: &[f64]) -> f64 {
        self.params.link2.length - 0.5 * quadratic_form(&self.beam.s_l, &q[..self.n])
    }

    fn axial_tip_position_trig(&self, a: &[f64], t: &Trig) -> [f64; 2] {
        let l1 = self.params.link1.length;
        let ll = self.axial_tip_length(&a[2..]);
        let de = self.beam.tip_deflection(&a[2..]);
        [l1 * t.c1 + ll * t.c12 - de * t.s12, l1 * t.s1 + ll * t.s12 + de * t.c12]
    }

    /// The tip Jacobian: `z x tip`, `z x (tip - P)` and, per mode, `phi_j(l2)
    /// n(theta12) - (S_l q)_j e(theta12)`.
    fn axial_tip_jacobian_trig(&self, a: &[f64], t: &Trig, out: &mut [f64]) -> [f64; 2] {
        let n = self.n;
        let d = 2 + n;
        let [x, y] = self.axial_tip_position_trig(a, t);
        let l1 = self.params.link1.length;
        out[0] = -y;
        out[d] = x;
        out[1] = -(y - l1 * t.s1);
        out[d + 1] = x - l1 * t.c1;
        let mut sq = [0.0; MAX_MODES];
        mat_vec(&self.beam.s_l, n, n, &a[2..2 + n], &mut sq[..n]);
        for j in 0..n {
            let tj = self.beam.tip[j];
            out[2 + j] = -tj * t.s12 - sq[j] * t.c12;
            out[d + 2 + j] = tj * t.c12 - sq[j] * t.s12;
        }
        [x, y]
    }

    /// `J_dot v = -l1 w1^2 e(theta1) + Rot(theta12) [-v_q^T S_l v_q - 2 Om dE_dot -
    /// Om^2 (l2 + u_l), 2 Om u_l_dot - Om^2 dE]`, `u_l_dot = -(S_l q).v_q`.
    fn axial_tip_bias_trig(&self, a: &[f64], v: &[f64], t: &Trig) -> [f64; 2] {
        let n = self.n;
        let l1 = self.params.link1.length;
        let (q, vq) = (&a[2..2 + n], &v[2..2 + n]);
        let mut sq = [0.0; MAX_MODES];
        mat_vec(&self.beam.s_l, n, n, q, &mut sq[..n]);
        let ll = self.params.link2.length - 0.5 * dot(q, &sq[..n]);
        let ll_dot = -dot(&sq[..n], vq);
        let vsv = quadratic_form(&self.beam.s_l, vq);
        let de = self.beam.tip_deflection(q);
        let de_dot = self.beam.tip_deflection(vq);
        let (w1, om) = (v[0], v[0] + v[1]);
        let bx = -vsv - 2.0 * om * de_dot - om * om * ll;
        let by = 2.0 * om * ll_dot - om * om * de;
        [-l1 * w1 * w1 * t.c1 + t.c12 * bx - t.s12 * by, -l1 * w1 * w1 * t.s1 + t.s12 * bx + t.c12 * by]
    }

    fn axial_point_position(&self, ax: &Axial, a: &[f64], x: f64) -> [f64; 2] {
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        let l1 = self.params.link1.length;
        let q = &a[2..2 + self.n];
        let delta = self.beam.deflection(x, q);
        let xs = x + ax.table.shortening(&self.beam, x, q);
        [l1 * c1 + xs * c12 - delta * s12, l1 * s1 + xs * s12 + delta * c12]
    }
}
