//! Stage `inertia`: the inertia matrix M(a) (d x d row-major; kg m^2 in the joint
//! block, kg m in the joint-mode coupling, kg in the modal block, the blocks of the
//! module doc of [`crate::model`]), its partials `dM/da_k` and the velocity
//! products `v^T (dM/da_k) v` and `M_dot v` in closed form, and M's factorisation:
//! block elimination by the constant modal block C with a 2 x 2 Schur complement
//! in the coordinates (theta1, theta12) (`Block`, `Factor`; docs/model.md,
//! "Inertia matrix, stiffness and Hamiltonian"), and the solves `M^-1 b` with it.

use super::{Data, Model};
use crate::beam::BeamModes;
use crate::error::{check_len, Error};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, dot, dot2, mat_vec};

/// Constants of the block elimination of M by its constant modal block C, built
/// once in [`Model::new`]. With `lc = l1 cos theta2`, the joint rows couple to the
/// modes through `M1q = B + lc A`, `M2q = B`; in the coordinates
/// `(theta1, theta12 = theta1 + theta2)` the Schur complement
/// `S = M_jj - M_jq C^-1 M_qj` is `[[j1c, e], [e, s22]]` with
///
/// `s22 = s0 + q^T C q`, `e = lc x0 - l1 (A.q) sin theta2`,
/// `j1c = j1r + l1^2 (m2 sin^2 theta2 + r0 cos^2 theta2)`,
///
/// and the constants `s0 = J2 + J_h - B^T C^-1 B`, `x0 = sx - A^T C^-1 B`,
/// `r0 = m2 - A^T C^-1 A` (residuals of projecting x and 1 on the mode shapes:
/// small when many modes are kept, so they are computed with compensated sums
/// instead of as differences of nearly equal numbers).
#[derive(Clone, Debug)]
pub(super) struct Block {
    /// C^-1, n x n row-major, 1/kg.
    pub(super) cinv: Vec<f64>,
    /// C^-1 A, n.
    pub(super) cia: Vec<f64>,
    /// C^-1 B, n, m.
    pub(super) cib: Vec<f64>,
    /// C^-1 phi(l2) (the tip's mode values), n, 1/kg.
    pub(super) cphi: Vec<f64>,
    /// `A.C^-1 phi(l2)` and `B.C^-1 phi(l2)`.
    pub(super) a_cphi: f64,
    pub(super) b_cphi: f64,
    /// `J2 + J_h - B^T C^-1 B`, kg m^2.
    pub(super) s0: f64,
    /// `sx - A^T C^-1 B`, kg m.
    pub(super) x0: f64,
    /// `m2 - A^T C^-1 A`, kg.
    pub(super) r0: f64,
    /// Link 2's mass m2, kg.
    pub(super) m2: f64,
    /// `J1 - m2 l1^2 = I1 + m1 r1^2 + m_h l1^2`, kg m^2.
    pub(super) j1r: f64,
}

impl Block {
    pub(super) fn new(beam: &BeamModes, j2: f64, sx: f64, m2: f64, j1r: f64) -> Result<Self, Error> {
        let n = beam.len();
        let c = &beam.c;
        let mut l = c.clone();
        if !cholesky_in_place(&mut l, n) {
            return Err(Error::SingularInertia);
        }
        let mut cinv = vec![0.0; n * n];
        let mut col = vec![0.0; n];
        for j in 0..n {
            col.fill(0.0);
            col[j] = 1.0;
            cholesky_solve_in_place(&l, n, &mut col);
            for i in 0..n {
                cinv[i * n + j] = col[i];
            }
        }
        for i in 0..n {
            for j in 0..i {
                let m = 0.5 * (cinv[i * n + j] + cinv[j * n + i]);
                cinv[i * n + j] = m;
                cinv[j * n + i] = m;
            }
        }
        let solve = |b: &[f64]| {
            let mut y = b.to_vec();
            cholesky_solve_in_place(&l, n, &mut y);
            y
        };
        let (cia, cib) = (solve(&beam.a), solve(&beam.b));
        let cphi = solve(&beam.tip);
        let (a_cphi, b_cphi) = (dot(&beam.a, &cphi), dot(&beam.b, &cphi));
        // Residuals r = b - C y, compensated (they are small).
        let residual = |b: &[f64], y: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| dot2(std::iter::once((1.0, b[i])).chain((0..n).map(|k| (-c[i * n + k], y[k])))))
                .collect()
        };
        let (ra, rb) = (residual(&beam.a, &cia), residual(&beam.b, &cib));
        // g - u^T C^-1 w, evaluated as g - u^T y_w - y_u^T (w - C y_w): stationary in
        // the errors of y_u and y_w, and summed without cancellation error.
        let schur = |g: f64, u: &[f64], yu: &[f64], yw: &[f64], rw: &[f64]| {
            dot2(std::iter::once((1.0, g)).chain((0..n).map(|k| (-u[k], yw[k]))).chain((0..n).map(|k| (-yu[k], rw[k]))))
        };
        let s0 = schur(j2, &beam.b, &cib, &cib, &rb);
        let x0 = schur(sx, &beam.a, &cia, &cib, &rb);
        let r0 = schur(m2, &beam.a, &cia, &cia, &ra);
        Ok(Self { cinv, cia, cib, cphi, a_cphi, b_cphi, s0, x0, r0, m2, j1r })
    }
}

/// The configuration-dependent part of the block factorisation of M(a).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Factor {
    pub(super) s2: f64,
    pub(super) c2: f64,
    /// `A.q`, m kg.
    pub(super) aq: f64,
    /// `l1 cos theta2`, m.
    pub(super) lc: f64,
    /// Schur complement in (theta1, theta12): [[j1c, e], [e, s22]] and the inverse of its determinant.
    pub(super) j1c: f64,
    pub(super) e: f64,
    pub(super) s22: f64,
    /// `1 / (j1c s22 - e^2)`.
    pub(super) inv_det: f64,
}

impl Factor {
    /// The factorisation scalars of the dense (flexible-link-1) path: only the
    /// elbow's sine and cosine, which [`Data::elbow_sin_cos`] reports (the Cholesky
    /// factor itself is in `Data::cq`).
    #[inline]
    pub(super) fn elbow_only(s2: f64, c2: f64) -> Self {
        Self { s2, c2, ..Self::default() }
    }
}

/// Shorthand for the configuration-dependent scalars of M.
struct Config {
    c2: f64,
    s2: f64,
    aq: f64,
    qcq: f64,
}

impl Model {
    fn config(&self, a: &[f64]) -> Config {
        let q = &a[2..];
        let (s2, c2) = a[1].sin_cos();
        let aq = dot(&self.beam.a, q);
        let n = self.n;
        let mut qcq = 0.0;
        for j in 0..n {
            qcq += q[j] * dot(&self.cr[j * n..(j + 1) * n], q);
        }
        Config { c2, s2, aq, qcq }
    }

    /// Writes the inertia matrix M(a) ((2+n) x (2+n), row-major, kg m^2 / kg m / kg
    /// blocks) into `out`. `a` has length d, `out` d*d; unchecked (hot path).
    pub fn mass_matrix_into(&self, a: &[f64], out: &mut [f64]) {
        if self.slow {
            return self.slow_mass_matrix_into(a, out);
        }
        let d = self.dof();
        let n = self.n;
        let l1 = self.params.link1.length;
        let cf = self.config(a);
        let jq = self.j2 + cf.qcq;
        let h = l1 * (self.sx * cf.c2 - cf.aq * cf.s2);
        out[0] = self.j1 + jq + 2.0 * h;
        out[1] = jq + h;
        out[d] = jq + h;
        out[d + 1] = jq;
        for j in 0..n {
            let m1q = self.beam.b[j] + l1 * cf.c2 * self.beam.a[j];
            let m2q = self.beam.b[j];
            out[2 + j] = m1q;
            out[(2 + j) * d] = m1q;
            out[d + 2 + j] = m2q;
            out[(2 + j) * d + 1] = m2q;
            for k in 0..n {
                out[(2 + j) * d + 2 + k] = self.beam.c[j * n + k];
            }
        }
    }

    /// Inertia matrix M(a), (2+n) x (2+n) row-major. Checked convenience.
    pub fn mass_matrix(&self, a: &[f64]) -> Result<Vec<f64>, Error> {
        check_len("a", a.len(), self.dof())?;
        let d = self.dof();
        let mut m = vec![0.0; d * d];
        self.mass_matrix_into(a, &mut m);
        Ok(m)
    }

    /// Writes `dM/da_k` at `a` ((2+n) x (2+n) row-major) into `out`, in closed form.
    /// M does not depend on theta1, so `k = 0` gives zeros. Unchecked (hot path).
    pub fn mass_matrix_partial_into(&self, a: &[f64], k: usize, out: &mut [f64]) {
        if self.slow {
            return self.slow_mass_matrix_partial_into(a, k, out);
        }
        let d = self.dof();
        let n = self.n;
        let l1 = self.params.link1.length;
        out[..d * d].fill(0.0);
        let cf = self.config(a);
        if k == 1 {
            let dh = -l1 * (self.sx * cf.s2 + cf.aq * cf.c2);
            out[0] = 2.0 * dh;
            out[1] = dh;
            out[d] = dh;
            for j in 0..n {
                let dm1q = -l1 * cf.s2 * self.beam.a[j];
                out[2 + j] = dm1q;
                out[(2 + j) * d] = dm1q;
            }
        } else if k >= 2 {
            let j = k - 2;
            let q = &a[2..];
            let djq = 2.0 * dot(&self.cr[j * n..(j + 1) * n], q);
            let dh = -l1 * cf.s2 * self.beam.a[j];
            out[0] = djq + 2.0 * dh;
            out[1] = djq + dh;
            out[d] = djq + dh;
            out[d + 1] = djq;
        }
    }

    /// Writes `M_dot(a, a_dot) a_dot = sum_k (dM/da_k) a_dot_k a_dot` (length d,
    /// N m and N) into `out`, in closed form: the velocity-product term of
    /// `d/dt (M a_dot)`. Unchecked (hot path of the contact stage).
    pub fn mass_matrix_rate_times_into(&self, a: &[f64], v: &[f64], out: &mut [f64]) {
        if self.slow {
            return self.slow_mass_matrix_rate_times_into(a, v, out);
        }
        let (s2, c2) = a[1].sin_cos();
        let n = self.n;
        let (q, vq) = (&a[2..], &v[2..]);
        let aq = dot(&self.beam.a, q);
        // (C q).v_q, as the factored form computes it.
        let mut cq = [0.0; crate::beam::MAX_MODES];
        mat_vec(&self.cr, n, n, q, &mut cq[..n]);
        let qcv = dot(&cq[..n], vq);
        self.mass_matrix_rate_times_with(s2, c2, aq, qcv, v, out);
    }

    /// [`Model::mass_matrix_rate_times_into`] (bit for bit) with the sine and
    /// cosine of theta2, `A.q` and `C q` of the factorisation in `data`, which must be at
    /// the same `a` (the last [`Model::dynamics_into`] or
    /// [`Model::factor_mass_matrix`]). Unchecked (hot path of the contact stage).
    #[inline]
    pub fn mass_matrix_rate_times_factored_into(&self, data: &Data, a: &[f64], v: &[f64], out: &mut [f64]) {
        if self.slow {
            // The other paths compute it from `a` (the same result).
            return self.slow_mass_matrix_rate_times_into(a, v, out);
        }
        let f = &data.factor;
        // q^T C v_q = (C q).v_q, C symmetric.
        let qcv = dot(&data.cq, &v[2..]);
        self.mass_matrix_rate_times_with(f.s2, f.c2, f.aq, qcv, v, out);
    }

    #[inline]
    fn mass_matrix_rate_times_with(&self, s2: f64, c2: f64, aq: f64, qcv: f64, v: &[f64], out: &mut [f64]) {
        let avq = dot(&self.beam.a, &v[2..]);
        let (joints, m1q_dot) = self.mass_matrix_rate_joint_rows(s2, c2, aq, qcv, avq, v);
        out[..2].copy_from_slice(&joints);
        for (o, aj) in out[2..].iter_mut().zip(&self.beam.a) {
            *o = m1q_dot * aj * v[0];
        }
    }

    /// The joint rows of `M_dot v` (and the rate of `M_1q / A_j`, which the modal
    /// rows take) from the configuration scalars, `qcv = q^T C v_q` and
    /// `avq = A.v_q`.
    #[inline]
    pub(super) fn mass_matrix_rate_joint_rows(&self, s2: f64, c2: f64, aq: f64, qcv: f64, avq: f64, v: &[f64]) -> ([f64; 2], f64) {
        let l1 = self.params.link1.length;
        // d/dt of the configuration scalars: Jq = J2 + q^T C q, h = l1 (sx c2 - A.q s2).
        let jq_dot = 2.0 * qcv;
        let h_dot = -l1 * (self.sx * s2 * v[1] + avq * s2 + aq * c2 * v[1]);
        let m1q_dot = -l1 * s2 * v[1]; // times A_j
        (
            [(jq_dot + 2.0 * h_dot) * v[0] + (jq_dot + h_dot) * v[1] + m1q_dot * avq, (jq_dot + h_dot) * v[0] + jq_dot * v[1]],
            m1q_dot,
        )
    }

    /// `w_k = v^T (dM/da_k) v` for all k (length d), in closed form, from sin and
    /// cos of theta2, `A.q` and `C q` at the same `a`. This is
    /// the velocity term of `dH/da = -1/2 w + dV/da`.
    #[inline]
    pub(super) fn quadratic_partials(&self, s2: f64, c2: f64, aq: f64, cq: &[f64], v: &[f64], w: &mut [f64]) {
        let n = self.n;
        let l1 = self.params.link1.length;
        let v1 = v[0];
        let om = v[0] + v[1]; // absolute rate of link 2's frame
        w[0] = 0.0;
        w[1] = self.quadratic_partial_theta2(s2, c2, aq, dot(&self.beam.a, &v[2..]), v);
        for j in 0..n {
            w[2 + j] = 2.0 * cq[j] * om * om - 2.0 * l1 * s2 * self.beam.a[j] * v1 * om;
        }
    }

    /// `v^T (dM/dtheta2) v` of [`Model::quadratic_partials`], with `avq = A.v_q`.
    #[inline]
    pub(super) fn quadratic_partial_theta2(&self, s2: f64, c2: f64, aq: f64, avq: f64, v: &[f64]) -> f64 {
        let l1 = self.params.link1.length;
        let (v1, om) = (v[0], v[0] + v[1]);
        let dh = -l1 * (self.sx * s2 + aq * c2);
        2.0 * dh * v1 * om - 2.0 * l1 * s2 * v1 * avq
    }

    /// Solves `M x = b` in place (`x` holds b on entry, length d) with the
    /// factorisation left in `data` by the last [`Model::dynamics_into`],
    /// [`Model::velocity_into`], [`Model::hamiltonian`] or
    /// [`Model::factor_mass_matrix`] call at the same `a`.
    ///
    /// Block elimination by the constant modal block C: `y = C^-1 b_q`,
    /// `x_j = S^-1 (b_j - M_jq y)`, `x_q = y - C^-1 M_qj x_j`, with the 2 x 2 Schur
    /// complement `S = M_jj - M_jq C^-1 M_qj` (see `Block`).
    #[inline]
    pub fn solve_factored(&self, data: &Data, x: &mut [f64]) {
        if self.slow {
            return self.slow_solve_factored(data, x);
        }
        self.rigid_solve_factored(data, x)
    }

    /// [`Model::solve_factored`] of the rigid link 1.
    #[inline]
    fn rigid_solve_factored(&self, data: &Data, x: &mut [f64]) {
        let n = self.n;
        let f = &data.factor;
        let bk = &self.block;
        let mut y = [0.0; crate::beam::MAX_MODES];
        let y = &mut y[..n];
        let (xj, xq) = x.split_at_mut(2);
        mat_vec(&bk.cinv, n, n, xq, y);
        let by = dot(&self.beam.b, y);
        let ay = dot(&self.beam.a, y);
        // Right-hand side in (theta1, theta12): [b1 - b2 - lc A.y, b2 - B.y].
        let u = xj[0] - xj[1] - f.lc * ay;
        let r2 = xj[1] - by;
        let v1 = (f.s22 * u - f.e * r2) * f.inv_det;
        let om = (f.j1c * r2 - f.e * u) * f.inv_det;
        for i in 0..n {
            xq[i] = y[i] - (bk.cib[i] * om + f.lc * bk.cia[i] * v1);
        }
        xj[0] = v1;
        xj[1] = om - v1;
    }

    /// `x = M^-1 [0, g1, g_de phi(l2) + g_ul du_l/dq]` (length d) with the
    /// factorisation in `data` at `a`: [`Model::solve_factored`] of a generalised
    /// force that acts on the elbow, on the tip's deflection dE and on its axial
    /// shortening u_l only (the gradient of anything that depends on theta2, dE and
    /// u_l, such as the gap of the circle about joint 1), in O(n) with the
    /// precomputed `C^-1 phi(l2)` (O(n^2) with the shortening, whose `du_l/dq =
    /// -S_l q` uses a precomputed `C^-1 S_l`). Without `axial_shortening` u_l is 0
    /// and `g_ul` has no effect. Equal to `solve_factored` to rounding.
    #[inline]
    pub fn solve_elbow_tip_factored(&self, data: &Data, a: &[f64], g1: f64, g_de: f64, g_ul: f64, x: &mut [f64]) {
        if self.slow {
            return self.slow_solve_elbow_tip_factored(data, a, g1, g_de, g_ul, x);
        }
        let f = &data.factor;
        let bk = &self.block;
        // y = C^-1 (g_de phi) = g_de C^-1 phi; right-hand side in (theta1, theta12).
        let u = -g1 - f.lc * g_de * bk.a_cphi;
        let r2 = g1 - g_de * bk.b_cphi;
        let v1 = (f.s22 * u - f.e * r2) * f.inv_det;
        let om = (f.j1c * r2 - f.e * u) * f.inv_det;
        let (xj, xq) = x.split_at_mut(2);
        for ((xi, cp), (cb, ca)) in xq.iter_mut().zip(&bk.cphi).zip(bk.cib.iter().zip(&bk.cia)) {
            *xi = g_de * cp - (cb * om + f.lc * ca * v1);
        }
        xj[0] = v1;
        xj[1] = om - v1;
    }

    /// Factorises M(a) into `data` (for [`Model::solve_factored`]).
    #[inline]
    pub fn factor_mass_matrix(&self, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        if self.slow {
            return self.slow_factor_mass_matrix(data, a);
        }
        self.rigid_factor_mass_matrix(data, a)
    }

    /// [`Model::factor_mass_matrix`] of the rigid link 1: the block elimination's scalars.
    #[inline]
    fn rigid_factor_mass_matrix(&self, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        let n = self.n;
        let l1 = self.params.link1.length;
        let bk = &self.block;
        let q = &a[2..];
        let (s2, c2) = a[1].sin_cos();
        mat_vec(&self.cr, n, n, q, &mut data.cq);
        let qcq = dot(q, &data.cq);
        let aq = dot(&self.beam.a, q);
        let lc = l1 * c2;
        let s22 = bk.s0 + qcq;
        let e = lc * bk.x0 - l1 * aq * s2;
        let j1c = bk.j1r + l1 * l1 * (bk.m2 * s2 * s2 + bk.r0 * c2 * c2);
        let det = j1c * s22 - e * e;
        if !(det > 0.0 && det.is_finite() && s22 > 0.0 && j1c > 0.0) {
            return Err(Error::SingularInertia);
        }
        data.factor = Factor { s2, c2, aq, lc, j1c, e, s22, inv_det: 1.0 / det };
        Ok(())
    }

    /// Factorises M(a) into `data` and solves `a_dot = M^-1 p` into `data.v`.
    #[inline]
    pub(super) fn factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        if self.slow {
            return self.slow_factor_and_solve(data, a, p);
        }
        self.rigid_factor_and_solve(data, a, p)
    }

    /// [`Model::factor_and_solve`] of the rigid link 1.
    #[inline(always)]
    pub(super) fn rigid_factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        self.rigid_factor_mass_matrix(data, a)?;
        let mut v = std::mem::take(&mut data.v);
        v.copy_from_slice(p);
        self.rigid_solve_factored(data, &mut v);
        data.v = v;
        Ok(())
    }
}
