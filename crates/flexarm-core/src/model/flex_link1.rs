//! Stage `flexible link 1`: the path of an arm whose link 1 is a beam too
//! (`arm.link1.modes`; docs/model.md, "Flexible link 1"). Coordinates `a =
//! [theta1, theta2, q1 (n1), q2 (n2)]`; link 2's base moves with link 1's tip
//! deflection `u = psi(l1).q1` (m, along link 1's normal) and turns with its slope
//! `psi'(l1).q1` (rad). The `Flex1` constants (link 1's modes and integrals) and the
//! `flex_*` bodies behind each public function of the other stages: M(a) assembled
//! densely from the kinetic energy and factorised by Cholesky, its partials by
//! polarisation, the tip's kinematics.

use super::{ArmParams, Data, Link1Beam, Model, MAX_DOF};
use super::inertia::Factor;
use super::kinematics::{gauge_factors, Trig};
use crate::beam::{quadratic_form, BeamModes, BeamParams, ShorteningTable, MAX_MODES};
use crate::error::Error;
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, dot, mat_vec};

/// Constants of a flexible link 1 (see docs/model.md, "Flexible link 1").
#[derive(Clone, Debug)]
pub(super) struct Flex1 {
    /// Link 1's modes: `beam.tip` = psi(l1), `beam.tip_slope` = psi'(l1), `beam.k` = K1.
    pub(super) beam: BeamModes,
    /// n1.
    pub(super) n1: usize,
    /// `int_0^l1 rho1 A1 psi psi^T dx`, the bare beam's modal mass, n1 x n1, kg.
    c1: Vec<f64>,
    /// `int_0^l1 rho1 A1 x psi dx`, n1, kg m.
    b1: Vec<f64>,
    /// `rho1 A1 l1^3 / 3 + I1 + m1 r1^2`: the bare beam's and the root body's
    /// inertia about joint 1, kg m^2.
    j1: f64,
    /// The distal load's mass `m_h + m2`, kg.
    md: f64,
    /// `((l1 - x_g1) / 3) psi_j''(x_g1)`: link 1's strain-gauge angle per unit q1_j, rad/m.
    pub(super) gauge: Vec<f64>,
    /// Link 1's axial shortening (`Link1Beam::axial_shortening`): S1(x) along link 1
    /// for its points. Its integrals are `beam.s_l` (S1_l) and `beam.g`, which with
    /// the distal load `md` as the beam's tip mass is `G1h = int_0^l1 x S1(x) rho1 A1
    /// dx + md l1 S1_l` (docs/model.md, "With a flexible link 1").
    pub(super) axial: Option<ShorteningTable>,
}

impl Flex1 {
    /// Link 1's modes with the distal load (mass `md`, inertia `jd` about joint 2)
    /// in the clamped-mass eigenproblem, and the bare beam's integrals.
    pub(super) fn new(p: &ArmParams, fb: &Link1Beam, jd: f64, md: f64) -> Result<Self, Error> {
        let l = p.link1.length;
        let bp = BeamParams {
            length: l,
            density: fb.density,
            area: fb.area,
            area_moment: fb.area_moment,
            youngs_modulus: fb.youngs_modulus,
            tip_mass: md,
            tip_inertia: jd,
            modes: fb.modes,
            boundary: fb.boundary,
        };
        let beam = BeamModes::new(&bp)?;
        let n1 = beam.len();
        let rho_a = bp.mass_per_length();
        let quad = crate::beam::Quadrature::new(l, 64, 16);
        let mut c1 = vec![0.0; n1 * n1];
        let mut b1 = vec![0.0; n1];
        for i in 0..n1 {
            b1[i] = rho_a * quad.integrate(|x| x * beam.modes[i].phi(x));
            for k in i..n1 {
                let v = rho_a * quad.integrate(|x| beam.modes[i].phi(x) * beam.modes[k].phi(x));
                c1[i * n1 + k] = v;
                c1[k * n1 + i] = v;
            }
        }
        let l1 = &p.link1;
        let j1 = rho_a * l.powi(3) / 3.0 + l1.inertia + l1.mass * l1.com * l1.com;
        let gauge = gauge_factors(&beam, l, fb.gauge_position);
        let axial = fb.axial_shortening.then(|| ShorteningTable::new(&beam));
        Ok(Self { beam, n1, c1, b1, j1, md, gauge, axial })
    }
}

/// The configuration scalars of M(a) with a flexible link 1.
#[derive(Clone, Copy, Debug, Default)]
struct FlexConfig {
    /// sin and cos of `alpha = theta2 + psi'(l1).q1`, link 2's angle to link 1's root frame.
    sa: f64,
    ca: f64,
    /// Link 1's tip deflection `u = psi(l1).q1`, m.
    u: f64,
    /// `A.q2`, kg m.
    aq: f64,
    /// `Jq = J2 + J_h + q2^T Cd q2`, kg m^2.
    jq: f64,
    /// `j1 + q1^T C1 q1 + md (l1^2 + u^2)`, kg m^2.
    k11: f64,
    /// Link 1's axial shortening at its tip `U = -1/2 q1^T S1_l q1` (0 without its key), m.
    big_u: f64,
}

/// The flexible-link-1 path (docs/model.md, "Flexible link 1"): M(a) assembled
/// densely and factorised by Cholesky; `v^T (dM/da_k) v` from the kinetic energy's
/// scalars in closed form. Nothing here allocates.
impl Model {
    // The flexible bodies of the public functions, each out of line and `#[cold]`, so
    // that each public function is one test of `flex` and the rigid link 1's code and
    // inlining of 7327f7f (docs/performance.md, "Flexible link 1 (issue 16)"). For the
    // flexible arm `cold` only moves the branch out of line (measured: no slower).

    #[cold]
    #[inline(never)]
    pub(super) fn flex_joint_terms(&self, f: &Flex1, a: &[f64], v: &[f64]) -> ([f64; 3], [f64; 2]) {
        let d = self.dof();
        let mut m = [0.0; MAX_DOF * MAX_DOF];
        self.flex_mass_matrix_into(f, a, &mut m[..d * d]);
        let (mut mdv, mut w, mut dv) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
        self.flex_mass_matrix_rate_times_into(f, a, v, &mut mdv[..d]);
        self.flex_quadratic_partials(f, a, v, &mut w[..d]);
        self.flex_potential_gradient_into(f, a, &mut dv[..d]);
        ([m[0], m[1], m[d + 1]], [mdv[0] - 0.5 * w[0] + dv[0], mdv[1] - 0.5 * w[1] + dv[1]])
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_solve_factored(&self, data: &Data, x: &mut [f64]) {
        cholesky_solve_in_place(&data.cq[self.n..], self.dof(), x)
    }

    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn flex_solve_elbow_tip_factored(&self, f: &Flex1, data: &Data, a: &[f64], g1: f64, g_de: f64, g_ul: f64, x: &mut [f64]) {
        x.fill(0.0);
        x[1] = g1;
        for (xi, t) in x[2 + f.n1..].iter_mut().zip(&self.beam.tip) {
            *xi = g_de * t;
        }
        if self.axial.is_some() {
            // + g_ul du_l/dq2, du_l/dq2 = -S_l q2.
            let n = self.n;
            let mut sq = [0.0; MAX_MODES];
            mat_vec(&self.beam.s_l, n, n, &a[2 + f.n1..2 + f.n1 + n], &mut sq[..n]);
            for (xi, s) in x[2 + f.n1..].iter_mut().zip(&sq[..n]) {
                *xi -= g_ul * s;
            }
        }
        self.flex_solve_factored(data, x)
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_factor_mass_matrix(&self, f: &Flex1, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        self.flex_factor_mass_matrix_body(f, data, a)
    }

    // The bodies below are inlined into `flex_dynamics_into` (one function, as the
    // flexible right-hand side was before) and into their out-of-line wrappers.
    #[inline(always)]
    fn flex_factor_mass_matrix_body(&self, f: &Flex1, data: &mut Data, a: &[f64]) -> Result<(), Error> {
        let d = self.dof();
        let (cq, chol) = data.cq.split_at_mut(self.n);
        self.flex_mass_matrix_into(f, a, chol);
        if !cholesky_in_place(chol, d) {
            return Err(Error::SingularInertia);
        }
        let (s2, c2) = a[1].sin_cos();
        mat_vec(&self.cr, self.n, self.n, &a[2 + f.n1..], cq);
        data.factor = Factor::elbow_only(s2, c2);
        Ok(())
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_factor_and_solve(&self, f: &Flex1, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        self.flex_factor_and_solve_body(f, data, a, p)
    }

    #[inline(always)]
    fn flex_factor_and_solve_body(&self, f: &Flex1, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        self.flex_factor_mass_matrix_body(f, data, a)?;
        data.v.copy_from_slice(p);
        cholesky_solve_in_place(&data.cq[self.n..], self.dof(), &mut data.v);
        Ok(())
    }

    /// Both beams' strain energy (gravity is refused with a flexible link 1).
    #[cold]
    #[inline(never)]
    pub(super) fn flex_potential_energy(&self, f: &Flex1, a: &[f64]) -> f64 {
        let (n1, n) = (f.n1, self.n);
        let (q1, q2) = a[2..2 + n1 + n].split_at(n1);
        let mut v = 0.0;
        for i in 0..n1 {
            v += 0.5 * q1[i] * dot(&f.beam.k[i * n1..(i + 1) * n1], q1);
        }
        for j in 0..n {
            v += 0.5 * q2[j] * dot(&self.beam.k[j * n..(j + 1) * n], q2);
        }
        v
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_potential_gradient_into(&self, f: &Flex1, a: &[f64], out: &mut [f64]) {
        self.flex_potential_gradient_body(f, a, out)
    }

    #[inline(always)]
    fn flex_potential_gradient_body(&self, f: &Flex1, a: &[f64], out: &mut [f64]) {
        let (n1, n) = (f.n1, self.n);
        out[0] = 0.0;
        out[1] = 0.0;
        mat_vec(&f.beam.k, n1, n1, &a[2..2 + n1], &mut out[2..2 + n1]);
        mat_vec(&self.beam.k, n, n, &a[2 + n1..2 + n1 + n], &mut out[2 + n1..2 + n1 + n]);
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_dynamics_into(
        &self,
        f: &Flex1,
        data: &mut Data,
        y: &[f64],
        tau: [f64; 2],
        extra: Option<&[f64]>,
        y_dot: &mut [f64],
    ) -> Result<(), Error> {
        let d = self.dof();
        debug_assert!(y.len() == 2 * d && y_dot.len() == 2 * d);
        let (a, p) = y.split_at(d);
        let (a_dot, p_dot) = y_dot.split_at_mut(d);
        self.flex_factor_and_solve_body(f, data, a, p)?;
        self.flex_quadratic_partials(f, a, &data.v, p_dot);
        self.flex_potential_gradient_body(f, a, a_dot);
        self.dynamics_forces(data, d, tau, extra, p_dot, a_dot);
        Ok(())
    }

    #[cold]
    #[inline(never)]
    pub(super) fn flex_point_position(&self, f: &Flex1, a: &[f64], x: f64) -> [f64; 2] {
        let ([px, py], t) = self.flex_trig(f, a);
        let q2 = &a[2 + f.n1..];
        let delta = self.beam.deflection(x, q2);
        // With link 2's shortening the point sits at x + u(x) along link 2's axis.
        let xs = match &self.axial {
            Some(ax) => x + ax.table.shortening(&self.beam, x, &q2[..self.n]),
            None => x,
        };
        [px + xs * t.c12 - delta * t.s12, py + xs * t.s12 + delta * t.c12]
    }

    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_config(&self, f: &Flex1, a: &[f64]) -> FlexConfig {
        let (n1, n) = (f.n1, self.n);
        let (q1, q2) = a[2..2 + n1 + n].split_at(n1);
        let u = dot(&f.beam.tip, q1);
        let (sa, ca) = (a[1] + dot(&f.beam.tip_slope, q1)).sin_cos();
        let aq = dot(&self.beam.a, q2);
        let mut qcq = 0.0;
        for j in 0..n {
            qcq += q2[j] * dot(&self.cr[j * n..(j + 1) * n], q2);
        }
        let mut q1c = 0.0;
        for i in 0..n1 {
            q1c += q1[i] * dot(&f.c1[i * n1..(i + 1) * n1], q1);
        }
        let l1 = self.params.link1.length;
        let big_u = if f.axial.is_some() { -0.5 * quadratic_form(&f.beam.s_l, q1) } else { 0.0 };
        FlexConfig { sa, ca, u, aq, jq: self.j2 + qcq, k11: f.j1 + q1c + f.md * (l1 * l1 + u * u), big_u }
    }

    /// M(a) with a flexible link 1, from `T = 1/2 k11 w1^2 + w1 (B1.q1_dot + md l1 u_dot)
    /// + 1/2 q1_dot^T C1 q1_dot + 1/2 md u_dot^2 + (sx Om + A.q2_dot) Vn - (A.q2) Om Ve
    /// + 1/2 Jq Om^2 + Om B.q2_dot + 1/2 q2_dot^T C q2_dot` (docs/model.md), each
    /// product of two rates `x y` giving `x y^T + y x^T`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_mass_matrix_into(&self, f: &Flex1, a: &[f64], out: &mut [f64]) {
        let d = self.dof();
        let (n1, n) = (f.n1, self.n);
        let l1 = self.params.link1.length;
        let cf = self.flex_config(f, a);
        // Rows of the linear maps v -> w1, Om, u_dot, Vn, Ve, sx Om + A.q2_dot,
        // B1.q1_dot + md l1 u_dot, B.q2_dot.
        let mut eo = [0.0; MAX_DOF];
        let mut eom = [0.0; MAX_DOF];
        let mut eu = [0.0; MAX_DOF];
        let mut evn = [0.0; MAX_DOF];
        let mut eve = [0.0; MAX_DOF];
        let mut ep = [0.0; MAX_DOF];
        let mut eb1 = [0.0; MAX_DOF];
        let mut eb2 = [0.0; MAX_DOF];
        eo[0] = 1.0;
        eom[0] = 1.0;
        eom[1] = 1.0;
        evn[0] = cf.u * cf.sa + l1 * cf.ca;
        eve[0] = l1 * cf.sa - cf.u * cf.ca;
        for i in 0..n1 {
            let (psi, dpsi) = (f.beam.tip[i], f.beam.tip_slope[i]);
            eom[2 + i] = dpsi;
            eu[2 + i] = psi;
            evn[2 + i] = cf.ca * psi;
            eve[2 + i] = cf.sa * psi;
            eb1[2 + i] = f.b1[i] + f.md * l1 * psi;
        }
        for k in 0..2 + n1 {
            ep[k] = self.sx * eom[k];
        }
        for j in 0..n {
            ep[2 + n1 + j] = self.beam.a[j];
            eb2[2 + n1 + j] = self.beam.b[j];
        }
        // The lower triangle, mirrored: M exactly symmetric.
        for i in 0..d {
            for j in 0..=i {
                out[i * d + j] = cf.k11 * eo[i] * eo[j]
                    + (eo[i] * eb1[j] + eb1[i] * eo[j])
                    + f.md * eu[i] * eu[j]
                    + (ep[i] * evn[j] + evn[i] * ep[j])
                    - cf.aq * (eom[i] * eve[j] + eve[i] * eom[j])
                    + cf.jq * eom[i] * eom[j]
                    + (eom[i] * eb2[j] + eb2[i] * eom[j]);
                out[j * d + i] = out[i * d + j];
            }
        }
        for i in 0..n1 {
            for k in 0..n1 {
                out[(2 + i) * d + 2 + k] += f.c1[i * n1 + k];
            }
        }
        for j in 0..n {
            for k in 0..n {
                out[(2 + n1 + j) * d + 2 + n1 + k] += self.beam.c[j * n + k];
            }
        }
        if self.axial.is_some() || f.axial.is_some() {
            self.flex_axial_mass_terms(f, a, &cf, out);
        }
        // The housing at link 1's tip, 1/2 J_s (theta1_dot + psi'(l1).q1_dot)^2: a
        // constant block over [theta1, q1] (no share in dM/da).
        let js = self.params.link1_tip_inertia;
        if js != 0.0 {
            let mut es = [0.0; MAX_DOF];
            es[0] = 1.0;
            es[2..2 + n1].copy_from_slice(&f.beam.tip_slope);
            for i in 0..2 + n1 {
                for k in 0..2 + n1 {
                    out[i * d + k] += js * es[i] * es[k];
                }
            }
        }
    }

    /// `w_k = v^T (dM/da_k) v = 2 dT/da_k` at fixed velocity, all k, flexible link 1.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_quadratic_partials(&self, f: &Flex1, a: &[f64], v: &[f64], w: &mut [f64]) {
        let (n1, n) = (f.n1, self.n);
        let l1 = self.params.link1.length;
        let cf = self.flex_config(f, a);
        let (q1, q2) = a[2..2 + n1 + n].split_at(n1);
        let (v1q, v2q) = v[2..2 + n1 + n].split_at(n1);
        let w1 = v[0];
        let ud = dot(&f.beam.tip, v1q);
        let om = v[0] + v[1] + dot(&f.beam.tip_slope, v1q);
        let vn = w1 * (cf.u * cf.sa + l1 * cf.ca) + cf.ca * ud;
        let ve = w1 * (l1 * cf.sa - cf.u * cf.ca) + cf.sa * ud;
        let pq = self.sx * om + dot(&self.beam.a, v2q);
        // dT/dalpha (dVn/dalpha = -Ve, dVe/dalpha = Vn) and dT/du.
        let dta = -pq * ve - cf.aq * om * vn;
        let dtu = w1 * w1 * f.md * cf.u + pq * w1 * cf.sa + cf.aq * om * w1 * cf.ca;
        w[0] = 0.0;
        w[1] = 2.0 * dta;
        for i in 0..n1 {
            let c1q = dot(&f.c1[i * n1..(i + 1) * n1], q1);
            w[2 + i] = 2.0 * (dta * f.beam.tip_slope[i] + dtu * f.beam.tip[i] + w1 * w1 * c1q);
        }
        for j in 0..n {
            let cq = dot(&self.cr[j * n..(j + 1) * n], q2);
            w[2 + n1 + j] = -2.0 * om * ve * self.beam.a[j] + 2.0 * om * om * cq;
        }
        if self.axial.is_some() || f.axial.is_some() {
            // After the terms without the shortening, so that their path is as
            // without the keys: its dT/dalpha (through theta2 and, by psi'(l1), link
            // 1's modes) and its dT/dq beyond that, per mode (zero for a link
            // without its key).
            let (mut dt1, mut dt2) = ([0.0; MAX_MODES], [0.0; MAX_MODES]);
            let dta = self.flex_axial_partials(f, &cf, q1, q2, v, &mut dt1[..n1], &mut dt2[..n]);
            w[1] += 2.0 * dta;
            for i in 0..n1 {
                w[2 + i] += 2.0 * (dta * f.beam.tip_slope[i] + dt1[i]);
            }
            for j in 0..n {
                w[2 + n1 + j] += 2.0 * dt2[j];
            }
        }
    }

    /// The second-order shortening's products of rates (docs/model.md, "With a
    /// flexible link 1"), added to M:
    /// `dM = -(q1^T G1h q1) e1 e1^T + sx U ca (e_Om e1^T + e1 e_Om^T) - sx sa (e_Om e_U^T +
    /// e_U e_Om^T) - l1 sa (e1 e_g^T + e_g e1^T) - l1 ca gamma2/2 (e1 e_Om^T + e_Om e1^T)`
    /// (link 1's key the first three, link 2's the last two; link 2's `-(q2^T G q2)
    /// e_Om e_Om^T` is in `Jq` through `cr`), `e_U = [0, 0, -S1_l q1, 0]`, `e_g = [0,
    /// 0, 0, G1 q2]`.
    #[inline(never)]
    fn flex_axial_mass_terms(&self, f: &Flex1, a: &[f64], cf: &FlexConfig, out: &mut [f64]) {
        let d = self.dof();
        let (n1, n) = (f.n1, self.n);
        let l1 = self.params.link1.length;
        let (q1, q2) = a[2..2 + n1 + n].split_at(n1);
        let mut eom = [0.0; MAX_DOF];
        let mut eu = [0.0; MAX_DOF];
        let mut eg = [0.0; MAX_DOF];
        eom[0] = 1.0;
        eom[1] = 1.0;
        eom[2..2 + n1].copy_from_slice(&f.beam.tip_slope);
        let (mut k00, mut c_om, mut c_u, mut c_g) = (0.0, 0.0, 0.0, 0.0);
        if f.axial.is_some() {
            k00 = -quadratic_form(&f.beam.g, q1);
            c_om += self.sx * cf.big_u * cf.ca;
            c_u = -self.sx * cf.sa;
            mat_vec(&f.beam.s_l, n1, n1, q1, &mut eu[2..2 + n1]);
            for x in &mut eu[2..2 + n1] {
                *x = -*x;
            }
        }
        if self.axial.is_some() {
            mat_vec(&self.beam.g1, n, n, q2, &mut eg[2 + n1..2 + n1 + n]);
            let gamma = dot(q2, &eg[2 + n1..2 + n1 + n]);
            c_om -= l1 * cf.ca * 0.5 * gamma;
            c_g = -l1 * cf.sa;
        }
        out[0] += k00;
        for i in 0..d {
            let e0i = if i == 0 { 1.0 } else { 0.0 };
            for j in 0..d {
                let e0j = if j == 0 { 1.0 } else { 0.0 };
                out[i * d + j] += c_om * (e0i * eom[j] + eom[i] * e0j)
                    + c_u * (eom[i] * eu[j] + eu[i] * eom[j])
                    + c_g * (e0i * eg[j] + eg[i] * e0j);
            }
        }
    }

    /// The shortening's part of `dT/da` at fixed v (docs/model.md, "With a flexible
    /// link 1"): returns its `dT/dalpha`, writes `dT/dq1` (less its `dT/dalpha psi'`)
    /// into `dt1` and `dT/dq2` (less link 2's `-Om^2 G q2`, which is in `cr`) into `dt2`.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn flex_axial_partials(&self, f: &Flex1, cf: &FlexConfig, q1: &[f64], q2: &[f64], v: &[f64], dt1: &mut [f64], dt2: &mut [f64]) -> f64 {
        let (n1, n) = (f.n1, self.n);
        let l1 = self.params.link1.length;
        let (v1q, v2q) = v[2..2 + n1 + n].split_at(n1);
        let w1 = v[0];
        let om = v[0] + v[1] + dot(&f.beam.tip_slope, v1q);
        let mut dta = 0.0;
        if f.axial.is_some() {
            // sx Om (w1 U ca - U_dot sa) - 1/2 w1^2 q1^T G1h q1.
            let (mut sq, mut sv, mut gq) = ([0.0; MAX_MODES], [0.0; MAX_MODES], [0.0; MAX_MODES]);
            mat_vec(&f.beam.s_l, n1, n1, q1, &mut sq[..n1]);
            mat_vec(&f.beam.s_l, n1, n1, v1q, &mut sv[..n1]);
            mat_vec(&f.beam.g, n1, n1, q1, &mut gq[..n1]);
            let u_dot = -dot(&sq[..n1], v1q);
            dta += self.sx * om * (-w1 * cf.big_u * cf.sa - u_dot * cf.ca);
            for i in 0..n1 {
                dt1[i] = -w1 * w1 * gq[i] - self.sx * om * (w1 * cf.ca * sq[i] - cf.sa * sv[i]);
            }
        }
        if self.axial.is_some() {
            // -l1 w1 [sa (G1 q2).q2_dot + ca Om gamma2/2].
            let (mut g, mut gd) = ([0.0; MAX_MODES], [0.0; MAX_MODES]);
            mat_vec(&self.beam.g1, n, n, q2, &mut g[..n]);
            mat_vec(&self.beam.g1, n, n, v2q, &mut gd[..n]);
            let gamma = dot(q2, &g[..n]);
            dta += -l1 * w1 * (cf.ca * dot(&g[..n], v2q) - cf.sa * om * 0.5 * gamma);
            for j in 0..n {
                dt2[j] = -l1 * w1 * (cf.sa * gd[j] + cf.ca * om * g[j]);
            }
        }
        dta
    }

    /// dM/da_k by polarisation of the exact quadratic forms `w_k(v)`:
    /// `(dM/da_k)_ij = (w_k(e_i + e_j) - w_k(e_i) - w_k(e_j)) / 2`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_mass_matrix_partial_into(&self, f: &Flex1, a: &[f64], k: usize, out: &mut [f64]) {
        let d = self.dof();
        let mut e = [0.0; MAX_DOF];
        let mut w = [0.0; MAX_DOF];
        let mut diag = [0.0; MAX_DOF];
        for i in 0..d {
            e[i] = 1.0;
            self.flex_quadratic_partials(f, a, &e[..d], &mut w[..d]);
            diag[i] = w[k];
            e[i] = 0.0;
        }
        for i in 0..d {
            out[i * d + i] = diag[i];
            for j in 0..i {
                e[i] = 1.0;
                e[j] = 1.0;
                self.flex_quadratic_partials(f, a, &e[..d], &mut w[..d]);
                e[i] = 0.0;
                e[j] = 0.0;
                let m = 0.5 * (w[k] - diag[i] - diag[j]);
                out[i * d + j] = m;
                out[j * d + i] = m;
            }
        }
    }

    /// `M_dot v = sum_k v_k (dM/da_k) v` by polarisation:
    /// `((dM/da_k) v)_i = (w_k(v + e_i) - w_k(v) - w_k(e_i)) / 2`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_mass_matrix_rate_times_into(&self, f: &Flex1, a: &[f64], v: &[f64], out: &mut [f64]) {
        let d = self.dof();
        let mut x = [0.0; MAX_DOF];
        let mut wv = [0.0; MAX_DOF];
        let mut wx = [0.0; MAX_DOF];
        let mut we = [0.0; MAX_DOF];
        self.flex_quadratic_partials(f, a, v, &mut wv[..d]);
        for i in 0..d {
            x[..d].copy_from_slice(v);
            x[i] += 1.0;
            self.flex_quadratic_partials(f, a, &x[..d], &mut wx[..d]);
            x[..d].fill(0.0);
            x[i] = 1.0;
            self.flex_quadratic_partials(f, a, &x[..d], &mut we[..d]);
            out[i] = (0..d).map(|k| 0.5 * v[k] * (wx[k] - wv[k] - we[k])).sum();
        }
    }

    /// Link 1's tip `P = (l1 + U) e(theta1) + u n(theta1)` (U = link 1's axial
    /// shortening, 0 without its key) and the trigonometry of theta1 and of link 2's
    /// absolute angle `theta1 + theta2 + psi'(l1).q1` (in `Trig`'s `s12`, `c12`).
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_trig(&self, f: &Flex1, a: &[f64]) -> ([f64; 2], Trig) {
        let q1 = &a[2..2 + f.n1];
        let u = dot(&f.beam.tip, q1);
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1] + dot(&f.beam.tip_slope, q1)).sin_cos();
        let mut l1 = self.params.link1.length;
        if f.axial.is_some() {
            l1 -= 0.5 * quadratic_form(&f.beam.s_l, q1);
        }
        ([l1 * c1 - u * s1, l1 * s1 + u * c1], Trig { s1, c1, s12, c12 })
    }

    /// The tip relative to joint 2 in link 2's frame, `(l2 + u_l, dE)` (u_l = 0
    /// without link 2's key), m.
    #[inline]
    fn flex_link2_tip(&self, f: &Flex1, a: &[f64]) -> (f64, f64) {
        let q2 = &a[2 + f.n1..2 + f.n1 + self.n];
        let mut l2 = self.params.link2.length;
        if self.axial.is_some() {
            l2 -= 0.5 * quadratic_form(&self.beam.s_l, q2);
        }
        (l2, self.beam.tip_deflection(q2))
    }

    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_tip_jacobian(&self, f: &Flex1, a: &[f64], out: &mut [f64]) -> [f64; 2] {
        let d = self.dof();
        let (n1, n) = (f.n1, self.n);
        let ([px, py], t) = self.flex_trig(f, a);
        let (l2, de) = self.flex_link2_tip(f, a);
        let (rx, ry) = (l2 * t.c12 - de * t.s12, l2 * t.s12 + de * t.c12);
        let (x, y) = (px + rx, py + ry);
        out[0] = -y;
        out[d] = x;
        out[1] = -ry;
        out[d + 1] = rx;
        // A link-1 mode moves joint 2 along n(theta1) (and with link 1's shortening
        // along e(theta1) by -(S1_l q1)_i) and turns link 2 about it.
        let (mut s1q, mut s2q) = ([0.0; MAX_MODES], [0.0; MAX_MODES]);
        if f.axial.is_some() {
            mat_vec(&f.beam.s_l, n1, n1, &a[2..2 + n1], &mut s1q[..n1]);
        }
        if self.axial.is_some() {
            mat_vec(&self.beam.s_l, n, n, &a[2 + n1..2 + n1 + n], &mut s2q[..n]);
        }
        for i in 0..n1 {
            let (psi, dpsi) = (f.beam.tip[i], f.beam.tip_slope[i]);
            out[2 + i] = -psi * t.s1 - dpsi * ry;
            out[d + 2 + i] = psi * t.c1 + dpsi * rx;
            if f.axial.is_some() {
                out[2 + i] -= s1q[i] * t.c1;
                out[d + 2 + i] -= s1q[i] * t.s1;
            }
        }
        for j in 0..n {
            let tj = self.beam.tip[j];
            out[2 + n1 + j] = -tj * t.s12;
            out[d + 2 + n1 + j] = tj * t.c12;
            if self.axial.is_some() {
                out[2 + n1 + j] -= s2q[j] * t.c12;
                out[d + 2 + n1 + j] -= s2q[j] * t.s12;
            }
        }
        [x, y]
    }

    /// `J_dot v`: `-w1^2 P - 2 w1 u_dot e(theta1) - Om^2 rho - 2 Om dE_dot e(phi)`,
    /// `rho` the tip relative to joint 2, `phi` link 2's absolute angle; with link 1's
    /// shortening `- (q1_dot^T S1_l q1_dot) e(theta1) + 2 w1 U_dot n(theta1)`, with
    /// link 2's `- (q2_dot^T S_l q2_dot) e(phi) + 2 Om u_l_dot n(phi)`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    pub(super) fn flex_tip_bias(&self, f: &Flex1, a: &[f64], v: &[f64]) -> [f64; 2] {
        let (n1, n) = (f.n1, self.n);
        let ([px, py], t) = self.flex_trig(f, a);
        let (l2, de) = self.flex_link2_tip(f, a);
        let de_dot = self.beam.tip_deflection(&v[2 + n1..]);
        let ud = dot(&f.beam.tip, &v[2..2 + n1]);
        let w1 = v[0];
        let om = v[0] + v[1] + dot(&f.beam.tip_slope, &v[2..2 + n1]);
        let (rx, ry) = (l2 * t.c12 - de * t.s12, l2 * t.s12 + de * t.c12);
        let mut b = [
            -w1 * w1 * px - 2.0 * w1 * ud * t.c1 - om * om * rx - 2.0 * om * de_dot * t.c12,
            -w1 * w1 * py - 2.0 * w1 * ud * t.s1 - om * om * ry - 2.0 * om * de_dot * t.s12,
        ];
        // In the link's own frame (e, n): (-v^T S v, 2 rate (-(S q).v)).
        let mut add = |s: &[f64], m: usize, q: &[f64], vq: &[f64], rate: f64, (sn, cs): (f64, f64)| {
            let mut sq = [0.0; MAX_MODES];
            mat_vec(s, m, m, q, &mut sq[..m]);
            let (ax, an) = (-quadratic_form(s, vq), -2.0 * rate * dot(&sq[..m], vq));
            b[0] += ax * cs - an * sn;
            b[1] += ax * sn + an * cs;
        };
        if f.axial.is_some() {
            add(&f.beam.s_l, n1, &a[2..2 + n1], &v[2..2 + n1], w1, (t.s1, t.c1));
        }
        if self.axial.is_some() {
            add(&self.beam.s_l, n, &a[2 + n1..2 + n1 + n], &v[2 + n1..2 + n1 + n], om, (t.s12, t.c12));
        }
        b
    }

    /// The tip (link 2 at `x = l2`, its shortening included).
    #[cold]
    #[inline(never)]
    pub(super) fn flex_tip_position(&self, f: &Flex1, a: &[f64]) -> [f64; 2] {
        self.flex_point_position(f, a, self.params.link2.length)
    }
}
