//! Stage `hamiltonian`: energies and the equations of motion in Hamiltonian form
//! (paper eqs. 7-8). The stiffness and damping matrices, the potential V(a)
//! (strain energy `1/2 q^T K q` and gravity along -Y, J) and its gradient, the
//! momentum `p = M a_dot` and velocity `a_dot = M^-1 p`, `H = 1/2 p^T M^-1 p + V`
//! and its gradients, `y_dot = f(y, tau)` for `y = [a; p]` with modal damping and
//! joint friction (N m), the joint rows of the equations of motion for the
//! controllers, and the frequencies of the arm linearised about a pose (rad/s).

use super::{Data, Model};
use crate::error::{check_len, Error};
use crate::linalg::{dot, mat_vec};

impl Model {
    /// Strain-energy stiffness as a (2+n) x (2+n) row-major matrix, N m / N/m:
    /// zero in the joint rows and columns, K of [`crate::beam::BeamModes`] in the
    /// modal block, so that the strain energy is `1/2 a^T K a`.
    pub fn stiffness_matrix(&self) -> Vec<f64> {
        let d = self.dof();
        let n = self.n;
        let n1 = self.n1();
        let mut k = vec![0.0; d * d];
        if let Some(f) = &self.flex {
            for j in 0..n1 {
                for i in 0..n1 {
                    k[(2 + j) * d + 2 + i] = f.beam.k[j * n1 + i];
                }
            }
        }
        for j in 0..n {
            for i in 0..n {
                k[(2 + n1 + j) * d + 2 + n1 + i] = self.beam.k[j * n + i];
            }
        }
        k
    }

    /// Modal damping matrix over all modal coordinates `a[2..]`, (n1 + n2) x (n1 + n2)
    /// row-major (block-diagonal: link 1's, then link 2's), N s/m.
    pub fn damping_matrix(&self) -> &[f64] {
        &self.damping
    }

    /// Potential energy V(a) = 1/2 q^T K q + gravity, J. Unchecked.
    pub fn potential_energy(&self, a: &[f64]) -> f64 {
        if self.slow {
            return self.slow_potential_energy(a);
        }
        let n = self.n;
        let q = &a[2..];
        let mut v = 0.0;
        for j in 0..n {
            v += 0.5 * q[j] * dot(&self.beam.k[j * n..(j + 1) * n], q);
        }
        let g = self.params.gravity;
        if g != 0.0 {
            let t12 = a[0] + a[1];
            let aq = dot(&self.beam.a, q);
            v += g * (self.g1 * a[0].sin() + self.sx * t12.sin() + aq * t12.cos());
        }
        v
    }

    /// Writes `dV/da` (length d; N m for joints, N for modes) into `out`. Unchecked.
    #[inline]
    pub fn potential_gradient_into(&self, a: &[f64], out: &mut [f64]) {
        if self.slow {
            return self.slow_potential_gradient_into(a, out);
        }
        self.rigid_potential_gradient_into(a, out)
    }

    /// [`Model::potential_gradient_into`] of the rigid link 1.
    #[inline(always)]
    fn rigid_potential_gradient_into(&self, a: &[f64], out: &mut [f64]) {
        let n = self.n;
        let q = &a[2..];
        out[0] = 0.0;
        out[1] = 0.0;
        mat_vec(&self.beam.k, n, n, q, &mut out[2..2 + n]);
        if self.params.gravity != 0.0 {
            let (joints, c12) = self.gravity_joint_gradient(a, dot(&self.beam.a, q));
            out[..2].copy_from_slice(&joints);
            for j in 0..n {
                out[2 + j] += self.params.gravity * self.beam.a[j] * c12;
            }
        }
    }

    /// The joint rows of the gravity part of `dV/da` (zero without gravity) and
    /// `cos theta12`, from `aq = A.q`.
    #[inline]
    fn gravity_joint_gradient(&self, a: &[f64], aq: f64) -> ([f64; 2], f64) {
        let g = self.params.gravity;
        if g == 0.0 {
            return ([0.0; 2], 1.0);
        }
        let c1 = a[0].cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        let d12 = g * (self.sx * c12 - aq * s12);
        ([g * self.g1 * c1 + d12, d12], c12)
    }

    /// Velocity `a_dot = M(a)^-1 p` into `out` (length d).
    pub fn velocity_into(&self, data: &mut Data, a: &[f64], p: &[f64], out: &mut [f64]) -> Result<(), Error> {
        self.check_state(a, p)?;
        self.factor_and_solve(data, a, p)?;
        out.copy_from_slice(&data.v);
        Ok(())
    }

    /// Momentum `p = M(a) a_dot` into `out` (length d).
    pub fn momentum_into(&self, data: &mut Data, a: &[f64], a_dot: &[f64], out: &mut [f64]) -> Result<(), Error> {
        self.check_state(a, a_dot)?;
        let d = self.dof();
        self.mass_matrix_into(a, &mut data.m);
        mat_vec(&data.m, d, d, a_dot, out);
        Ok(())
    }

    /// Free Hamiltonian `H(a, p) = 1/2 p^T M^-1 p + V(a)`, J (paper eq. 8).
    pub fn hamiltonian(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<f64, Error> {
        self.check_state(a, p)?;
        self.factor_and_solve(data, a, p)?;
        Ok(0.5 * dot(p, &data.v) + self.potential_energy(a))
    }

    /// Kinetic energy from velocities, `1/2 a_dot^T M(a) a_dot`, J.
    pub fn kinetic_energy(&self, data: &mut Data, a: &[f64], a_dot: &[f64]) -> Result<f64, Error> {
        self.check_state(a, a_dot)?;
        let d = self.dof();
        self.mass_matrix_into(a, &mut data.m);
        let mut t = 0.0;
        for i in 0..d {
            t += a_dot[i] * dot(&data.m[i * d..(i + 1) * d], a_dot);
        }
        Ok(0.5 * t)
    }

    /// Gradients of the free Hamiltonian: `dH/da` and `dH/dp = M^-1 p`, each length d.
    pub fn hamiltonian_gradient_into(
        &self,
        data: &mut Data,
        a: &[f64],
        p: &[f64],
        dh_da: &mut [f64],
        dh_dp: &mut [f64],
    ) -> Result<(), Error> {
        self.check_state(a, p)?;
        check_len("dh_da", dh_da.len(), self.dof())?;
        check_len("dh_dp", dh_dp.len(), self.dof())?;
        self.factor_and_solve(data, a, p)?;
        if self.slow {
            self.slow_quadratic_partials(data, a, &data.v, dh_da);
        } else {
            let f = &data.factor;
            self.quadratic_partials(f.s2, f.c2, f.aq, &data.cq, &data.v, dh_da);
        }
        let d = self.dof();
        // dH/da = -1/2 v^T M_,a v + dV/da; reuse dh_dp as scratch for dV/da.
        self.potential_gradient_into(a, dh_dp);
        for i in 0..d {
            dh_da[i] = -0.5 * dh_da[i] + dh_dp[i];
        }
        dh_dp.copy_from_slice(&data.v);
        Ok(())
    }

    /// Equations of motion in Hamiltonian form, driven by joint torques `tau` (N m):
    ///
    /// `a_dot = dH/dp = M^-1 p`,
    /// `p_dot = -dH/da + [tau1 + tf1, tau2 + tf2, -D q_dot]`, `tf` the joint friction
    /// ([`Model::joint_friction_torques`])
    ///
    /// plus an optional generalised force `extra` (length d, e.g. a contact force
    /// `G^T lambda`). `y = [a; p]` and `y_dot = [a_dot; p_dot]` have length 2d.
    /// Allocates nothing; sizes are the caller's responsibility (`debug_assert`ed).
    #[inline]
    pub fn dynamics_into(
        &self,
        data: &mut Data,
        y: &[f64],
        tau: [f64; 2],
        extra: Option<&[f64]>,
        y_dot: &mut [f64],
    ) -> Result<(), Error> {
        if self.slow {
            return self.slow_dynamics_into(data, y, tau, extra, y_dot);
        }
        let d = 2 + self.n;
        debug_assert!(y.len() == 2 * d && y_dot.len() == 2 * d);
        let (a, p) = y.split_at(d);
        let (a_dot, p_dot) = y_dot.split_at_mut(d);
        self.rigid_factor_and_solve(data, a, p)?;
        let f = &data.factor;
        self.quadratic_partials(f.s2, f.c2, f.aq, &data.cq, &data.v, p_dot);
        // a_dot doubles as scratch for dV/da before it receives the velocity.
        self.rigid_potential_gradient_into(a, a_dot);
        self.dynamics_forces(data, d, tau, extra, p_dot, a_dot);
        Ok(())
    }

    /// The rest of [`Model::dynamics_into`] (either link 1), from `p_dot = -1/2 v^T M_,a v`
    /// and `a_dot = dV/da` (d each): `p_dot = -dH/da + tau - damping + extra`, `a_dot = v`.
    #[inline(always)]
    pub(super) fn dynamics_forces(
        &self,
        data: &Data,
        d: usize,
        tau: [f64; 2],
        extra: Option<&[f64]>,
        p_dot: &mut [f64],
        a_dot: &mut [f64],
    ) {
        let n = d - 2; // all modal coordinates (n1 + n2)
        for i in 0..d {
            p_dot[i] = 0.5 * p_dot[i] - a_dot[i];
        }
        p_dot[0] += tau[0];
        p_dot[1] += tau[1];
        if self.modal_damping {
            for j in 0..n {
                p_dot[2 + j] -= dot(&self.damping[j * n..(j + 1) * n], &data.v[2..]);
            }
        }
        // Joint friction: viscous, dissipating b_i theta_i_dot^2, and Coulomb,
        // c_i theta_i_dot tanh(theta_i_dot / v_s).
        if self.joint_friction {
            let [t1, t2] = self.joint_friction_torques(&data.v);
            p_dot[0] += t1;
            p_dot[1] += t2;
        }
        if let Some(f) = extra {
            for i in 0..d {
                p_dot[i] += f[i];
            }
        }
        a_dot.copy_from_slice(&data.v);
    }

    /// The joint block of M(a), `[M11, M12, M22]`, and the joint rows of the
    /// velocity terms `n = M_dot v + dH/da` at the velocity `v` (`dH/da` taken at
    /// `p = M v`: Coriolis, centrifugal and potential), so that the joint rows of
    /// the equations of motion read `M_jj theta_ddot + M_jq q_ddot + n = tau +
    /// (contact)`. From the same closed forms as [`Model::mass_matrix_into`],
    /// [`Model::mass_matrix_rate_times_into`] and the equations of motion, one
    /// `sin_cos` (two more with gravity), no solve. Checked.
    pub fn joint_terms(&self, a: &[f64], v: &[f64]) -> Result<([f64; 3], [f64; 2]), Error> {
        self.check_state(a, v)?;
        let (s2, c2) = a[1].sin_cos();
        Ok(self.joint_terms_trig(a, v, s2, c2))
    }

    /// [`Model::joint_terms`] with `(sin theta2, cos theta2)` given. Unchecked.
    pub fn joint_terms_trig(&self, a: &[f64], v: &[f64], s2: f64, c2: f64) -> ([f64; 3], [f64; 2]) {
        if self.slow {
            return self.slow_joint_terms(a, v, s2, c2);
        }
        let n = self.n;
        let l1 = self.params.link1.length;
        let (q, vq) = (&a[2..], &v[2..]);
        let mut cq = [0.0; crate::beam::MAX_MODES];
        mat_vec(&self.cr, n, n, q, &mut cq[..n]);
        let (cq, aq) = (&cq[..n], dot(&self.beam.a, q));
        let jq = self.j2 + dot(q, cq);
        let h = l1 * (self.sx * c2 - aq * s2);
        let mjj = [self.j1 + jq + 2.0 * h, jq + h, jq];
        // n = M_dot v - 1/2 v^T M_,a v + V_,a (v^T M_,theta1 v = 0).
        let avq = dot(&self.beam.a, vq);
        let (mdv, _) = self.mass_matrix_rate_joint_rows(s2, c2, aq, dot(cq, vq), avq, v);
        let w1 = self.quadratic_partial_theta2(s2, c2, aq, avq, v);
        let (dv, _) = self.gravity_joint_gradient(a, aq);
        (mjj, [mdv[0] + dv[0], mdv[1] - 0.5 * w1 + dv[1]])
    }

    /// Whether the joints have friction (`arm.joint_damping` or `arm.joint_coulomb`).
    pub fn has_joint_friction(&self) -> bool {
        self.joint_friction
    }

    /// The joint friction torques at the velocities `v` (length >= 2), N m:
    /// `-b_i v_i - c_i tanh(v_i / v_s)` (`arm.joint_damping`, `arm.joint_coulomb`).
    /// They take `-(t1 v1 + t2 v2) >= 0` watts out of the free Hamiltonian.
    pub fn joint_friction_torques(&self, v: &[f64]) -> [f64; 2] {
        let p = &self.params;
        let vs = p.joint_coulomb_speed;
        let t = |i: usize| -p.joint_damping[i] * v[i] - p.joint_coulomb[i] * (v[i] / vs).tanh();
        [t(0), t(1)]
    }

    /// Natural frequencies of the arm linearised about the pose `a` at rest, rad/s,
    /// lowest first: the roots of `det(K - omega^2 M(a)) = 0`.
    ///
    /// With `joints_locked` the joint rows are removed (joints held by stiff servos:
    /// the beam's own modes, equal to [`Model::natural_frequencies`] for clamped-mass
    /// shapes); otherwise the joints are free pins (zero torque), the two rigid-body
    /// zero frequencies are dropped, and the n returned values are the coupled
    /// arm's flexible modes. Not for the hot path (allocates).
    pub fn linearized_frequencies(&self, a: &[f64], joints_locked: bool) -> Result<Vec<f64>, Error> {
        check_len("a", a.len(), self.dof())?;
        let d = self.dof();
        let n = d - 2; // all modal coordinates
        let mfull = self.mass_matrix(a)?;
        let kfull = self.stiffness_matrix();
        // Free joints: the rigid-body rows carry no stiffness, so condense them out
        // statically in M (Schur complement): M_qq - M_qj M_jj^-1 M_jq.
        let (start, size) = if joints_locked { (2, n) } else { (0, d) };
        let mm = nalgebra::DMatrix::from_fn(size, size, |i, j| mfull[(start + i) * d + start + j]);
        let km = nalgebra::DMatrix::from_fn(size, size, |i, j| kfull[(start + i) * d + start + j]);
        let (m_red, k_red) = if joints_locked {
            (mm, km)
        } else {
            let mjj = mm.view((0, 0), (2, 2)).into_owned();
            let mjq = mm.view((0, 2), (2, n)).into_owned();
            let inv = mjj.try_inverse().ok_or(Error::SingularInertia)?;
            let schur = mm.view((2, 2), (n, n)) - mjq.transpose() * inv * &mjq;
            (schur, km.view((2, 2), (n, n)).into_owned())
        };
        let chol = nalgebra::Cholesky::new(m_red).ok_or(Error::SingularInertia)?;
        // L^-1 K L^-T is symmetric with eigenvalues omega^2.
        let l = chol.l();
        let linv = l.clone().try_inverse().ok_or(Error::SingularInertia)?;
        let sym = &linv * k_red * linv.transpose();
        let sym = (&sym + sym.transpose()) * 0.5;
        let mut w: Vec<f64> = sym.symmetric_eigenvalues().iter().map(|x| x.max(0.0).sqrt()).collect();
        w.sort_by(f64::total_cmp);
        Ok(w)
    }
}
