//! Stages `kinematics`, `inertia` and `hamiltonian`: the immutable arm model.
//!
//! Generalised coordinates `a = [theta1, theta2, q1..qn]` (d = 2 + n): theta1 is
//! link 1's angle from the X axis, theta2 link 2's angle relative to link 1 (its
//! undeformed axis), q the modal amplitudes of link 2 (m, see [`crate::beam`]).
//! A point at distance x along link 2 is, in the base frame,
//!
//! `r(x) = l1 e(theta1) + x e(theta12) + delta(x) n(theta12)`,
//! `e(t) = [cos t, sin t]`, `n(t) = [-sin t, cos t]`, `theta12 = theta1 + theta2`,
//!
//! which at `x = l2` is the paper's tip position, eq. 12. The kinetic energy is
//! `T = 1/2 a_dot^T M(a) a_dot` with (all integrals over the dynamic mass
//! `dm = rho A dx + m_t delta(x - l2)`, [`crate::beam::BeamModes`]; the tip body's
//! rotary inertia J_t, turning at `theta12_dot + delta_dot'(l2)`, adds `J_t` to J2,
//! `J_t phi'(l2)` to B and `J_t phi'(l2) phi'(l2)^T` to C, not to `Cd = int phi phi^T dm`):
//!
//! ```text
//! J1 = I1 + m1 r1^2 + (m_h + m2) l1^2            m2 = int dm, sx = int x dm
//! Jq = J2 + J_h + q^T Cd q                        J2 = int x^2 dm + J_t
//! h  = l1 (sx cos theta2 - (A.q) sin theta2)
//! M11 = J1 + Jq + 2 h     M12 = Jq + h     M22 = Jq
//! M1q = B + l1 cos theta2 A     M2q = B     Mqq = C
//! ```
//!
//! The terms quadratic in q (`q^T C q` in the rotary inertia) are kept; axial
//! shortening of the beam (geometric stiffening) is neglected, as in the paper,
//! unless `geometric_stiffening` is set: then `Jq = J2 + J_h + q^T (Cd - G) q`, the
//! foreshortening term `-1/2 Omega^2 q^T G q` of link 2 turning at `Omega =
//! theta1_dot + theta2_dot` (docs/model.md, "Geometric stiffening"; the terms
//! from joint 2's own motion are not kept).
//! The potential is the strain energy `1/2 q^T K q` (paper eq. 7), plus gravity along
//! -Y when the arm moves in a vertical plane (`gravity > 0`; the paper has none).
//! The free Hamiltonian is `H(a, p) = 1/2 p^T M(a)^-1 p + V(a)` (paper eq. 8).
//!
//! All of the above is the rigid link 1. With [`ArmParams::link1_beam`] link 1 is a
//! beam too: `a = [theta1, theta2, q1 (n1), q2 (n2)]`, link 2's base moves and turns
//! with link 1's tip deflection and slope, and M(a) is assembled densely and
//! factorised by Cholesky (the `Flex1` path at the end of this file; docs/model.md,
//! "Flexible link 1"). The rigid path and its block elimination are unchanged.

use crate::beam::{BeamModes, BeamParams};
use crate::error::{check_len, Error};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, dot, dot2, mat_vec};

/// Rigid link 1, SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Link1Params {
    /// Mass m1, kg.
    pub mass: f64,
    /// Length l1 (joint 1 to joint 2), m.
    pub length: f64,
    /// Inertia about the link's centre of mass I1, kg m^2.
    pub inertia: f64,
    /// Distance r1 from joint 1 to the centre of mass, m.
    pub com: f64,
}

/// Everything that defines the arm, SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmParams {
    /// Rigid link 1.
    pub link1: Link1Params,
    /// Flexible link 2.
    pub link2: BeamParams,
    /// Modal damping ratio zeta of every mode, dimensionless.
    pub damping_ratio: f64,
    /// Hub inertia at joint 2, turning with link 2, J_h, kg m^2.
    pub hub_inertia: f64,
    /// Point mass at joint 2 (motor), carried by link 1, m_h, kg.
    pub hub_mass: f64,
    /// Rotary inertia J_s about joint 2 of the body fixed to link 1's tip (motor
    /// 2's housing, stator and drive case), turning with link 1's tip: at rate
    /// `theta1_dot` with a rigid link 1, `theta1_dot + psi'(l1).q1_dot` with a
    /// flexible one, kg m^2 (`arm.link1.tip_inertia`; 0: none, the paper).
    /// [`ArmParams::hub_inertia`] is the part turning with link 2 (the rotor).
    pub link1_tip_inertia: f64,
    /// Gravitational acceleration along -Y, m/s^2 (0: horizontal plane, the paper).
    pub gravity: f64,
    /// Viscous friction `[b1, b2]` at joints 1 and 2, N m s/rad: the joint torques
    /// `-b_i theta_i_dot` (relative rates; 0: none, the paper).
    pub joint_damping: [f64; 2],
    /// Coulomb (dry) friction `[c1, c2]` at joints 1 and 2, N m: the joint torques
    /// `-c_i tanh(theta_i_dot / v_s)`, regularised over `joint_coulomb_speed` v_s
    /// (0: none, the paper).
    pub joint_coulomb: [f64; 2],
    /// The regularisation speed v_s of [`ArmParams::joint_coulomb`], rad/s (> 0).
    pub joint_coulomb_speed: f64,
    /// Geometric stiffening of link 2 (foreshortening, Kane, Ryan and Banerjee
    /// 1987): the kinetic energy gains `-1/2 Omega^2 q^T G q`, `Omega =
    /// theta1_dot + theta2_dot` (docs/model.md, "Geometric stiffening"). false: the
    /// paper's model, bit for bit.
    pub geometric_stiffening: bool,
    /// Position of link 2's strain gauge, m from the clamp (0 <= x_g < l2): where
    /// [`Model::strain_gauge_angle`] reads the curvature (0: at the clamp).
    pub gauge_position: f64,
    /// Link 1 as a flexible beam (`[arm.link1]` with `modes`): `None` is the rigid
    /// link 1 of the paper, bit for bit. With `Some`, the coordinates are
    /// `a = [theta1, theta2, q1 (link 1's modes), q2 (link 2's modes)]`, link 2's
    /// base moves and turns with link 1's tip deflection and slope, and
    /// [`ArmParams::link1`]'s `mass`, `inertia` and `com` describe an extra rigid
    /// body fixed to link 1's root frame (e.g. joint 1's clamp; all 0 for a bare
    /// beam). docs/model.md, "Flexible link 1".
    pub link1_beam: Option<Link1Beam>,
}

/// Link 1 as a uniform Euler-Bernoulli beam clamped at joint 1, SI units. Its
/// length is [`Link1Params::length`]; its tip body, in the clamped-mass
/// eigenproblem, is the whole distal load lumped at joint 2 (mass `m_h + m2`,
/// rotary inertia `J_h + J2` about joint 2, see docs/model.md).
#[derive(Clone, Debug, PartialEq)]
pub struct Link1Beam {
    /// Density rho, kg/m^3.
    pub density: f64,
    /// Cross-section area A, m^2.
    pub area: f64,
    /// Second moment of area I, m^4.
    pub area_moment: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Number of assumed modes n1 (1..=MAX_MODES).
    pub modes: usize,
    /// Boundary condition of link 1's eigenproblem (clamped-mass: the distal load
    /// at the tip; clamped-free: none).
    pub boundary: crate::beam::Boundary,
    /// Modal damping ratio of link 1's modes, dimensionless.
    pub damping_ratio: f64,
    /// Position of link 1's strain gauge, m from its clamp (0 <= x_g1 < l1): where
    /// [`Model::link1_strain_gauge_angle`] reads the curvature (0: at the clamp).
    pub gauge_position: f64,
}

impl ArmParams {
    /// The paper's arm (Choi, Lee and Thompson 1998, Table 1) with `modes` modes and
    /// the tip mass in the boundary condition.
    pub fn choi1998(modes: usize) -> Self {
        Self {
            link1: Link1Params { mass: 10.0, length: 0.5, inertia: 1.6, com: 0.25 },
            link2: BeamParams {
                length: 0.5,
                density: 2800.0,
                area: 1.43e-4,
                area_moment: 4.77e-11,
                youngs_modulus: 70.0e9,
                tip_mass: 0.02,
                tip_inertia: 0.0,
                modes,
                boundary: crate::beam::Boundary::ClampedMass,
            },
            damping_ratio: 0.0,
            hub_inertia: 0.0,
            hub_mass: 0.0,
            link1_tip_inertia: 0.0,
            gravity: 0.0,
            joint_damping: [0.0; 2],
            joint_coulomb: [0.0; 2],
            joint_coulomb_speed: 1e-3,
            geometric_stiffening: false,
            gauge_position: 0.0,
            link1_beam: None,
        }
    }
}

/// The validated, immutable model: geometry, mode-shape integrals and the constant
/// matrices. Everything that changes per step lives in [`Data`].
#[derive(Clone, Debug)]
pub struct Model {
    /// The parameters it was built from.
    pub params: ArmParams,
    /// Modes of link 2 and their integrals.
    pub beam: BeamModes,
    n: usize,
    /// `I1 + m1 r1^2 + (m_h + m2) l1^2`, kg m^2.
    j1: f64,
    /// `J2 + J_h`: link 2's inertia about joint 2, undeformed, kg m^2.
    j2: f64,
    /// Static moment of link 2 about joint 2, `sx = int x dm`, kg m.
    sx: f64,
    /// `m1 r1 + (m_h + m2) l1`: first moment of everything about joint 1, kg m.
    g1: f64,
    /// Modal damping matrix, n x n row-major, N s/m.
    damping: Vec<f64>,
    /// The matrix of the deflection's share of link 2's inertia about joint 2,
    /// `Jq = J2 + J_h + q^T Cr q`, n x n row-major, kg: `Cr = Cd`, or `Cd - G` with
    /// geometric stiffening (the foreshortening term `-1/2 Omega^2 q^T G q`).
    cr: Vec<f64>,
    /// The constant part of the block elimination of M (see [`Model::solve_factored`]).
    block: Block,
    /// `(l2 / 3) phi_j''(x_g)`: the strain-gauge angle per unit q_j, n, rad/m.
    gauge: Vec<f64>,
    /// Flexible link 1 (None: rigid, the paper's model and its fast paths).
    flex: Option<Box<Flex1>>,
    /// Any modal damping (either link's damping ratio > 0).
    modal_damping: bool,
    /// Any joint friction (viscous or Coulomb).
    joint_friction: bool,
    /// Link 1's modes n1 (0: rigid) and d = 2 + n1 + n2, kept so that the hot
    /// paths' index arithmetic does not branch on `flex`.
    n1: usize,
    d: usize,
}

/// Constants of a flexible link 1 (see docs/model.md, "Flexible link 1").
#[derive(Clone, Debug)]
struct Flex1 {
    /// Link 1's modes: `beam.tip` = psi(l1), `beam.tip_slope` = psi'(l1), `beam.k` = K1.
    beam: BeamModes,
    /// n1.
    n1: usize,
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
    gauge: Vec<f64>,
}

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
struct Block {
    /// C^-1, n x n row-major, 1/kg.
    cinv: Vec<f64>,
    /// C^-1 A, n.
    cia: Vec<f64>,
    /// C^-1 B, n, m.
    cib: Vec<f64>,
    /// C^-1 phi(l2) (the tip's mode values), n, 1/kg.
    cphi: Vec<f64>,
    /// `A.C^-1 phi(l2)` and `B.C^-1 phi(l2)`.
    a_cphi: f64,
    b_cphi: f64,
    /// `J2 + J_h - B^T C^-1 B`, kg m^2.
    s0: f64,
    /// `sx - A^T C^-1 B`, kg m.
    x0: f64,
    /// `m2 - A^T C^-1 A`, kg.
    r0: f64,
    /// Link 2's mass m2, kg.
    m2: f64,
    /// `J1 - m2 l1^2 = I1 + m1 r1^2 + m_h l1^2`, kg m^2.
    j1r: f64,
}

impl Block {
    fn new(beam: &BeamModes, j2: f64, sx: f64, m2: f64, j1r: f64) -> Result<Self, Error> {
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

impl Flex1 {
    /// Link 1's modes with the distal load (mass `md`, inertia `jd` about joint 2)
    /// in the clamped-mass eigenproblem, and the bare beam's integrals.
    fn new(p: &ArmParams, fb: &Link1Beam, jd: f64, md: f64) -> Result<Self, Error> {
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
        Ok(Self { beam, n1, c1, b1, j1, md, gauge })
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
}

/// sin and cos of theta1 and of theta12 = theta1 + theta2.
#[derive(Clone, Copy, Debug)]
struct Trig {
    s1: f64,
    c1: f64,
    s12: f64,
    c12: f64,
}

/// The configuration-dependent part of the block factorisation of M(a).
#[derive(Clone, Copy, Debug, Default)]
struct Factor {
    s2: f64,
    c2: f64,
    /// `A.q`, m kg.
    aq: f64,
    /// `l1 cos theta2`, m.
    lc: f64,
    /// Schur complement in (theta1, theta12): [[j1c, e], [e, s22]] and the inverse of its determinant.
    j1c: f64,
    e: f64,
    s22: f64,
    /// `1 / (j1c s22 - e^2)`.
    inv_det: f64,
}

/// Per-evaluation workspace of a [`Model`], sized from it: nothing is allocated
/// while the equations of motion are evaluated.
#[derive(Clone, Debug)]
pub struct Data {
    /// Scratch for the inertia matrix, d x d row-major.
    m: Vec<f64>,
    /// Block factorisation of M at the last factorised `a`.
    factor: Factor,
    /// Velocity `a_dot = M^-1 p`, d.
    v: Vec<f64>,
    /// `C q` at the last factorised `a`, n; with a flexible link 1 followed by the
    /// Cholesky factor of M, d x d (one vector: `copy_from` copies both at the rigid
    /// link 1's cost).
    cq: Vec<f64>,
}

impl Data {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        let chol = if model.flex.is_some() { d * d } else { 0 };
        Self { m: vec![0.0; d * d], factor: Factor::default(), v: vec![0.0; d], cq: vec![0.0; model.n + chol] }
    }

    /// The velocity `a_dot = M^-1 p` of the last [`Model::dynamics_into`] or
    /// [`Model::velocity_into`] call, length d.
    pub fn velocity(&self) -> &[f64] {
        &self.v
    }

    /// Copies `src` (of the same model) into `self` without allocating: the
    /// factorisation, the velocity and `C q` (not the scratch matrix).
    pub fn copy_from(&mut self, src: &Data) {
        self.factor = src.factor;
        self.v.copy_from_slice(&src.v);
        self.cq.copy_from_slice(&src.cq);
    }

    /// `(sin theta2, cos theta2)` of the last factorised `a`.
    pub fn elbow_sin_cos(&self) -> (f64, f64) {
        (self.factor.s2, self.factor.c2)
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
    /// Validates `params` (positive lengths, masses, stiffness; 1..=MAX_MODES modes)
    /// and builds the model: solves the beam eigenproblem and computes the integrals.
    ///
    /// ```
    /// use flexarm_core::model::{ArmParams, Model};
    /// let model = Model::new(ArmParams::choi1998(2)).unwrap();
    /// assert_eq!(model.dof(), 4);
    /// // Clamped-mass eigenproblem of the paper's beam: 34.29 and 223.60 rad/s.
    /// let w = model.natural_frequencies();
    /// assert!((w[0] - 34.29).abs() < 0.01 && (w[1] - 223.60).abs() < 0.01);
    /// let m = model.mass_matrix(&[1.5, 0.0, 0.0, 0.0]).unwrap();
    /// assert_eq!(m[1], m[4]); // symmetric, row-major 4 x 4
    /// ```
    pub fn new(params: ArmParams) -> Result<Self, Error> {
        validate(&params)?;
        let beam = BeamModes::new(&params.link2)?;
        let n = beam.len();
        let l1 = &params.link1;
        let b = &params.link2;
        let rho_a = b.mass_per_length();
        let l2 = b.length;
        let m2 = rho_a * l2 + b.tip_mass;
        let sx = rho_a * l2 * l2 / 2.0 + b.tip_mass * l2;
        let mut j2 = rho_a * l2.powi(3) / 3.0 + b.tip_mass * l2 * l2 + params.hub_inertia;
        if b.tip_inertia != 0.0 {
            j2 += b.tip_inertia;
        }
        let mut j1 = l1.inertia + l1.mass * l1.com * l1.com + (params.hub_mass + m2) * l1.length.powi(2);
        let mut j1r = l1.inertia + l1.mass * l1.com * l1.com + params.hub_mass * l1.length.powi(2);
        if params.link1_tip_inertia != 0.0 {
            // With a rigid link 1 the housing turns at theta1_dot: joint 1's inertia.
            j1 += params.link1_tip_inertia;
            j1r += params.link1_tip_inertia;
        }
        let g1 = l1.mass * l1.com + (params.hub_mass + m2) * l1.length;
        // Modal damping: 2 zeta omega_j times the modal mass rho A l of the
        // eigenproblem's normalisation, so that each exact mode has ratio zeta.
        let mut damping = vec![0.0; n * n];
        for (j, m) in beam.modes.iter().enumerate() {
            damping[j * n + j] = 2.0 * params.damping_ratio * m.omega * b.beam_mass();
        }
        let block = Block::new(&beam, j2, sx, m2, j1r)?;
        let cr = if params.geometric_stiffening {
            beam.cd.iter().zip(&beam.g).map(|(c, g)| c - g).collect()
        } else {
            beam.cd.clone()
        };
        let gauge = gauge_factors(&beam, params.link2.length, params.gauge_position);
        let mut modal_damping = params.damping_ratio != 0.0;
        let flex = match &params.link1_beam {
            None => None,
            Some(fb) => {
                // The distal load's rotary inertia at link 1's tip: link 2's (with
                // the rotor) and the housing's.
                let f = Flex1::new(&params, fb, j2 + params.link1_tip_inertia, params.hub_mass + m2)?;
                // Block-diagonal modal damping over [q1, q2].
                let (n1, nm) = (f.n1, f.n1 + n);
                let mut dm = vec![0.0; nm * nm];
                for (i, m) in f.beam.modes.iter().enumerate() {
                    dm[i * nm + i] = 2.0 * fb.damping_ratio * m.omega * f.beam.params.beam_mass();
                }
                for j in 0..n {
                    for k in 0..n {
                        dm[(n1 + j) * nm + n1 + k] = damping[j * n + k];
                    }
                }
                damping = dm;
                modal_damping |= fb.damping_ratio != 0.0;
                Some(Box::new(f))
            }
        };
        let n1 = flex.as_ref().map_or(0, |f| f.n1);
        let joint_friction = params.joint_damping != [0.0; 2] || params.joint_coulomb != [0.0; 2];
        Ok(Self {
            params,
            beam,
            n,
            j1,
            j2,
            sx,
            g1,
            damping,
            cr,
            block,
            gauge,
            flex,
            modal_damping,
            joint_friction,
            n1,
            d: 2 + n1 + n,
        })
    }

    /// Number of modal coordinates, `n1 + n2` (n2 = link 2's modes, n1 = link 1's,
    /// 0 for a rigid link 1): the length of `a[2..]`.
    #[inline]
    pub fn modes(&self) -> usize {
        self.n1 + self.n
    }

    /// Number of link 2's modes n2; its modal coordinates are `a[2 + n1..]`.
    pub fn link2_modes(&self) -> usize {
        self.n
    }

    /// Number of link 1's modes n1 (0: rigid link 1); its modal coordinates are `a[2..2 + n1]`.
    pub fn link1_modes(&self) -> usize {
        self.n1()
    }

    #[inline]
    fn n1(&self) -> usize {
        self.n1
    }

    /// True when either link has modal damping (a damping ratio > 0).
    pub fn has_modal_damping(&self) -> bool {
        self.modal_damping
    }

    /// Link 1's modes when it is flexible.
    pub fn link1_beam(&self) -> Option<&BeamModes> {
        self.flex.as_ref().map(|f| &f.beam)
    }

    /// Number of generalised coordinates d = 2 + n1 + n2.
    #[inline]
    pub fn dof(&self) -> usize {
        self.d
    }

    /// Natural frequencies of link 2's eigenproblem, rad/s (n).
    pub fn natural_frequencies(&self) -> Vec<f64> {
        self.beam.natural_frequencies()
    }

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
        if let Some(f) = &self.flex {
            return self.flex_mass_matrix_into(f, a, out);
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
        if let Some(f) = &self.flex {
            return self.flex_joint_terms(f, a, v);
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
        if let Some(f) = &self.flex {
            return self.flex_mass_matrix_partial_into(f, a, k, out);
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
        if let Some(f) = &self.flex {
            return self.flex_mass_matrix_rate_times_into(f, a, v, out);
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
        if let Some(f) = &self.flex {
            // The dense path keeps no configuration scalars: from `a` (same result).
            return self.flex_mass_matrix_rate_times_into(f, a, v, out);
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
    fn mass_matrix_rate_joint_rows(&self, s2: f64, c2: f64, aq: f64, qcv: f64, avq: f64, v: &[f64]) -> ([f64; 2], f64) {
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
        if self.flex.is_some() {
            return self.flex_solve_factored(data, x);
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

    /// `x = M^-1 [0, g1, g_de phi(l2)]` (length d) with the factorisation in
    /// `data`: [`Model::solve_factored`] of a generalised force that acts on the
    /// elbow and on the tip's deflection only (the gradient of anything that
    /// depends on theta2 and dE, such as the surface gap), in O(n) with the
    /// precomputed `C^-1 phi(l2)`. Equal to `solve_factored` to rounding.
    #[inline]
    pub fn solve_elbow_tip_factored(&self, data: &Data, g1: f64, g_de: f64, x: &mut [f64]) {
        if let Some(fl) = &self.flex {
            return self.flex_solve_elbow_tip_factored(fl, data, g1, g_de, x);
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
        if let Some(f) = &self.flex {
            return self.flex_factor_mass_matrix(f, data, a);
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
        if let Some(f) = &self.flex {
            return self.flex_potential_energy(f, a);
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
        if let Some(f) = &self.flex {
            return self.flex_potential_gradient_into(f, a, out);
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

    /// Factorises M(a) into `data` and solves `a_dot = M^-1 p` into `data.v`.
    #[inline]
    fn factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        if let Some(f) = &self.flex {
            return self.flex_factor_and_solve(f, data, a, p);
        }
        self.rigid_factor_and_solve(data, a, p)
    }

    /// [`Model::factor_and_solve`] of the rigid link 1.
    #[inline(always)]
    fn rigid_factor_and_solve(&self, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
        self.rigid_factor_mass_matrix(data, a)?;
        let mut v = std::mem::take(&mut data.v);
        v.copy_from_slice(p);
        self.rigid_solve_factored(data, &mut v);
        data.v = v;
        Ok(())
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

    /// `w_k = v^T (dM/da_k) v` for all k (length d), in closed form, from sin and
    /// cos of theta2, `A.q` and `C q` at the same `a`. This is
    /// the velocity term of `dH/da = -1/2 w + dV/da`.
    #[inline]
    fn quadratic_partials(&self, s2: f64, c2: f64, aq: f64, cq: &[f64], v: &[f64], w: &mut [f64]) {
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
    fn quadratic_partial_theta2(&self, s2: f64, c2: f64, aq: f64, avq: f64, v: &[f64]) -> f64 {
        let l1 = self.params.link1.length;
        let (v1, om) = (v[0], v[0] + v[1]);
        let dh = -l1 * (self.sx * s2 + aq * c2);
        2.0 * dh * v1 * om - 2.0 * l1 * s2 * v1 * avq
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
        if let Some(fl) = &self.flex {
            self.flex_quadratic_partials(fl, a, &data.v, dh_da);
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
        if let Some(fl) = &self.flex {
            return self.flex_dynamics_into(fl, data, y, tau, extra, y_dot);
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
    fn dynamics_forces(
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

    /// Position in the base frame of the point at distance `x` (m) along link 2,
    /// deflection included, m.
    pub fn point_position(&self, a: &[f64], x: f64) -> [f64; 2] {
        if let Some(f) = &self.flex {
            return self.flex_point_position(f, a, x);
        }
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        let l1 = self.params.link1.length;
        let delta = self.beam.deflection(x, &a[2..]);
        [l1 * c1 + x * c12 - delta * s12, l1 * s1 + x * s12 + delta * c12]
    }

    /// sin and cos of theta1 and theta12, computed once for the tip functions.
    fn trig(a: &[f64]) -> Trig {
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        Trig { s1, c1, s12, c12 }
    }

    fn tip_position_trig(&self, a: &[f64], t: &Trig) -> [f64; 2] {
        let l1 = self.params.link1.length;
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2..]);
        [l1 * t.c1 + l2 * t.c12 - de * t.s12, l1 * t.s1 + l2 * t.s12 + de * t.c12]
    }

    /// Tip position [X, Y] in the base frame, m (paper eq. 12). Unchecked.
    #[inline]
    pub fn tip_position(&self, a: &[f64]) -> [f64; 2] {
        if let Some(f) = &self.flex {
            return self.flex_point_position(f, a, self.params.link2.length);
        }
        self.tip_position_trig(a, &Self::trig(a))
    }

    /// Tip deflection `dE = delta(l2)` in link 2's rotating frame, m. Unchecked.
    #[inline]
    pub fn tip_deflection(&self, a: &[f64]) -> f64 {
        self.beam.tip_deflection(&a[2 + self.n1()..])
    }

    /// The strain-gauge deflection angle `theta_sg = ((l2 - x_g) / 3) delta''(x_g)`
    /// of link 2, rad, at `arm.link2.gauge_position` x_g: what a gauge calibrated on
    /// a static cantilever with a tip force reports, `L = l2 - x_g` being the
    /// distance from the gauge to the tip load (for that load, `delta''(x_g) = F L /
    /// EI`, so the gauge reads `F L^2 / (3 EI)`: the deflection of the beam beyond
    /// the gauge, seen as an angle from the gauge; at the clamp `delta(l2) / l2`).
    /// Unchecked.
    #[inline]
    pub fn strain_gauge_angle(&self, a: &[f64]) -> f64 {
        self.gauge.iter().zip(&a[2 + self.n1()..]).map(|(g, qj)| g * qj).sum()
    }

    /// Link 1's strain-gauge deflection angle `((l1 - x_g1) / 3) w1''(x_g1)`, rad, at
    /// `arm.link1.gauge_position` x_g1: the same calibration as
    /// [`Model::strain_gauge_angle`], on link 1 (0 for a rigid link 1). Unchecked.
    pub fn link1_strain_gauge_angle(&self, a: &[f64]) -> f64 {
        match &self.flex {
            None => 0.0,
            Some(f) => dot(&f.gauge, &a[2..2 + f.n1]),
        }
    }

    /// Tip Jacobian `d[X, Y]/da`, 2 x d row-major (m/rad, dimensionless per mode),
    /// into `out` (length 2d). Unchecked.
    pub fn tip_jacobian_into(&self, a: &[f64], out: &mut [f64]) {
        self.tip_jacobian_position_into(a, out);
    }

    /// [`Model::tip_jacobian_into`] that also returns [`Model::tip_position`]
    /// (equal to it bit for bit), evaluating the trigonometry once. Unchecked.
    pub fn tip_jacobian_position_into(&self, a: &[f64], out: &mut [f64]) -> [f64; 2] {
        if let Some(f) = &self.flex {
            return self.flex_tip_jacobian(f, a, out);
        }
        self.tip_jacobian_trig(a, &Self::trig(a), out)
    }

    fn tip_jacobian_trig(&self, a: &[f64], t: &Trig, out: &mut [f64]) -> [f64; 2] {
        let d = 2 + self.n;
        let [x, y] = self.tip_position_trig(a, t);
        let l1 = self.params.link1.length;
        // Rotations about joint 1 and joint 2 move the tip perpendicular to the arm.
        out[0] = -y;
        out[d] = x;
        out[1] = -(y - l1 * t.s1);
        out[d + 1] = x - l1 * t.c1;
        for j in 0..self.n {
            let tj = self.beam.tip[j];
            out[2 + j] = -tj * t.s12;
            out[d + 2 + j] = tj * t.c12;
        }
        [x, y]
    }

    /// Velocity-product part of the tip acceleration, `J_dot(a, a_dot) a_dot`, m/s^2
    /// (the tip acceleration when `a_ddot = 0`), base frame. Unchecked.
    ///
    /// With `r = l1 e(theta1) + Rot(theta12) [l2, dE]`: `-l1 w1^2 e(theta1)
    /// - w12^2 Rot(theta12) [l2, dE] - 2 w12 dE_dot e(theta12)`, where w1 and
    /// w12 are the absolute rates of link 1 and of link 2's frame.
    pub fn tip_bias_acceleration(&self, a: &[f64], v: &[f64]) -> [f64; 2] {
        if let Some(f) = &self.flex {
            return self.flex_tip_bias(f, a, v);
        }
        self.tip_bias_trig(a, v, &Self::trig(a))
    }

    /// The tip's position, Jacobian (into `jac`, 2 x d) and velocity-product
    /// acceleration at once: [`Model::tip_position`], [`Model::tip_jacobian_into`]
    /// and [`Model::tip_bias_acceleration`] (bit for bit), with one evaluation of
    /// the trigonometry. Unchecked (hot path of the contact stage).
    pub fn tip_terms_into(&self, a: &[f64], v: &[f64], jac: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        if let Some(f) = &self.flex {
            return (self.flex_tip_jacobian(f, a, jac), self.flex_tip_bias(f, a, v));
        }
        let t = Self::trig(a);
        let tip = self.tip_jacobian_trig(a, &t, jac);
        (tip, self.tip_bias_trig(a, v, &t))
    }

    fn tip_bias_trig(&self, a: &[f64], v: &[f64], t: &Trig) -> [f64; 2] {
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        let l1 = self.params.link1.length;
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2..]);
        let de_dot = self.beam.tip_deflection(&v[2..]);
        let w1 = v[0];
        let w12 = v[0] + v[1];
        let rx = l2 * c12 - de * s12;
        let ry = l2 * s12 + de * c12;
        [
            -l1 * w1 * w1 * c1 - w12 * w12 * rx - 2.0 * w12 * de_dot * c12,
            -l1 * w1 * w1 * s1 - w12 * w12 * ry - 2.0 * w12 * de_dot * s12,
        ]
    }

    /// Tip velocity `J(a) a_dot`, m/s. Unchecked.
    pub fn tip_velocity(&self, a: &[f64], a_dot: &[f64]) -> [f64; 2] {
        let d = self.dof();
        let mut j = [0.0; 2 * MAX_DOF];
        self.tip_jacobian_into(a, &mut j[..2 * d]);
        [dot(&j[..d], a_dot), dot(&j[d..2 * d], a_dot)]
    }

    /// Checks a state pair's lengths and finiteness.
    pub fn check_state(&self, a: &[f64], b: &[f64]) -> Result<(), Error> {
        check_len("a", a.len(), self.dof())?;
        check_len("second state vector", b.len(), self.dof())?;
        if a.iter().chain(b).any(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument("state contains NaN or infinity".into()));
        }
        Ok(())
    }
}

fn validate(p: &ArmParams) -> Result<(), Error> {
    if let Some(fb) = &p.link1_beam {
        validate_link1_beam(p, fb)?;
    }
    // A flexible link 1's own mass is its beam's; `mass` is then an extra root body (>= 0).
    let mass_floor = if p.link1_beam.is_some() { 0.0 } else { f64::MIN_POSITIVE };
    if !(p.link1.mass.is_finite() && p.link1.mass >= mass_floor) {
        let bound = if p.link1_beam.is_some() { ">= 0" } else { "> 0" };
        return Err(Error::Model(format!("arm.link1.mass must be finite and {bound}, got {}", p.link1.mass)));
    }
    let positive = [
        ("arm.link1.length", p.link1.length),
        ("arm.link2.length", p.link2.length),
        ("arm.link2.density", p.link2.density),
        ("arm.link2.area", p.link2.area),
        ("arm.link2.area_moment", p.link2.area_moment),
        ("arm.link2.youngs_modulus", p.link2.youngs_modulus),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Model(format!("{name} must be finite and > 0, got {v}")));
        }
    }
    let non_negative = [
        ("arm.link1.inertia", p.link1.inertia),
        ("arm.link1.com", p.link1.com),
        ("arm.link2.tip_mass", p.link2.tip_mass),
        ("arm.link2.damping_ratio", p.damping_ratio),
        ("arm.link2.hub_inertia", p.hub_inertia),
        ("arm.link2.hub_mass", p.hub_mass),
        ("arm.link1.tip_inertia", p.link1_tip_inertia),
        ("arm.link2.tip_inertia", p.link2.tip_inertia),
        ("arm.gravity", p.gravity),
        ("arm.joint_damping[0]", p.joint_damping[0]),
        ("arm.joint_damping[1]", p.joint_damping[1]),
        ("arm.joint_coulomb[0]", p.joint_coulomb[0]),
        ("arm.joint_coulomb[1]", p.joint_coulomb[1]),
        ("arm.link2.gauge_position", p.gauge_position),
    ];
    for (name, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::Model(format!("{name} must be finite and >= 0, got {v}")));
        }
    }
    if p.geometric_stiffening && p.gravity != 0.0 {
        return Err(Error::Model(format!(
            "arm.link2.geometric_stiffening = true needs arm.gravity = 0 (gravity's potential omits the axial shortening), got {}",
            p.gravity
        )));
    }
    if p.gauge_position >= p.link2.length {
        return Err(Error::Model(format!(
            "arm.link2.gauge_position must be in [0, arm.link2.length = {}) m, got {}",
            p.link2.length, p.gauge_position
        )));
    }
    if p.link2.modes == 0 || p.link2.modes > crate::beam::MAX_MODES {
        return Err(Error::Model(format!(
            "arm.link2.modes must be in 1..={}, got {}",
            crate::beam::MAX_MODES,
            p.link2.modes
        )));
    }
    Ok(())
}

/// Width of the stack buffers of the flexible-link-1 path: the largest d.
const MAX_DOF: usize = 2 + 2 * crate::beam::MAX_MODES;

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
    fn flex_joint_terms(&self, f: &Flex1, a: &[f64], v: &[f64]) -> ([f64; 3], [f64; 2]) {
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
    fn flex_solve_factored(&self, data: &Data, x: &mut [f64]) {
        cholesky_solve_in_place(&data.cq[self.n..], self.dof(), x)
    }

    #[cold]
    #[inline(never)]
    fn flex_solve_elbow_tip_factored(&self, f: &Flex1, data: &Data, g1: f64, g_de: f64, x: &mut [f64]) {
        x.fill(0.0);
        x[1] = g1;
        for (xi, t) in x[2 + f.n1..].iter_mut().zip(&self.beam.tip) {
            *xi = g_de * t;
        }
        self.flex_solve_factored(data, x)
    }

    #[cold]
    #[inline(never)]
    fn flex_factor_mass_matrix(&self, f: &Flex1, data: &mut Data, a: &[f64]) -> Result<(), Error> {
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
        data.factor = Factor { s2, c2, ..Factor::default() };
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn flex_factor_and_solve(&self, f: &Flex1, data: &mut Data, a: &[f64], p: &[f64]) -> Result<(), Error> {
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
    fn flex_potential_energy(&self, f: &Flex1, a: &[f64]) -> f64 {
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
    fn flex_potential_gradient_into(&self, f: &Flex1, a: &[f64], out: &mut [f64]) {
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
    fn flex_dynamics_into(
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
    fn flex_point_position(&self, f: &Flex1, a: &[f64], x: f64) -> [f64; 2] {
        let ([px, py], t) = self.flex_trig(f, a);
        let delta = self.beam.deflection(x, &a[2 + f.n1..]);
        [px + x * t.c12 - delta * t.s12, py + x * t.s12 + delta * t.c12]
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
        FlexConfig { sa, ca, u, aq, jq: self.j2 + qcq, k11: f.j1 + q1c + f.md * (l1 * l1 + u * u) }
    }

    /// M(a) with a flexible link 1, from `T = 1/2 k11 w1^2 + w1 (B1.q1_dot + md l1 u_dot)
    /// + 1/2 q1_dot^T C1 q1_dot + 1/2 md u_dot^2 + (sx Om + A.q2_dot) Vn - (A.q2) Om Ve
    /// + 1/2 Jq Om^2 + Om B.q2_dot + 1/2 q2_dot^T C q2_dot` (docs/model.md), each
    /// product of two rates `x y` giving `x y^T + y x^T`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_mass_matrix_into(&self, f: &Flex1, a: &[f64], out: &mut [f64]) {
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
    fn flex_quadratic_partials(&self, f: &Flex1, a: &[f64], v: &[f64], w: &mut [f64]) {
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
    }

    /// dM/da_k by polarisation of the exact quadratic forms `w_k(v)`:
    /// `(dM/da_k)_ij = (w_k(e_i + e_j) - w_k(e_i) - w_k(e_j)) / 2`.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_mass_matrix_partial_into(&self, f: &Flex1, a: &[f64], k: usize, out: &mut [f64]) {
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
    fn flex_mass_matrix_rate_times_into(&self, f: &Flex1, a: &[f64], v: &[f64], out: &mut [f64]) {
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

    /// Link 1's tip `P = l1 e(theta1) + u n(theta1)` and the trigonometry of theta1
    /// and of link 2's absolute angle `theta1 + theta2 + psi'(l1).q1` (in `Trig`'s
    /// `s12`, `c12`).
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_trig(&self, f: &Flex1, a: &[f64]) -> ([f64; 2], Trig) {
        let q1 = &a[2..2 + f.n1];
        let u = dot(&f.beam.tip, q1);
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1] + dot(&f.beam.tip_slope, q1)).sin_cos();
        let l1 = self.params.link1.length;
        ([l1 * c1 - u * s1, l1 * s1 + u * c1], Trig { s1, c1, s12, c12 })
    }

    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_tip_jacobian(&self, f: &Flex1, a: &[f64], out: &mut [f64]) -> [f64; 2] {
        let d = self.dof();
        let n1 = f.n1;
        let ([px, py], t) = self.flex_trig(f, a);
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2 + n1..]);
        let (rx, ry) = (l2 * t.c12 - de * t.s12, l2 * t.s12 + de * t.c12);
        let (x, y) = (px + rx, py + ry);
        out[0] = -y;
        out[d] = x;
        out[1] = -ry;
        out[d + 1] = rx;
        // A link-1 mode moves joint 2 along n(theta1) and turns link 2 about it.
        for i in 0..n1 {
            let (psi, dpsi) = (f.beam.tip[i], f.beam.tip_slope[i]);
            out[2 + i] = -psi * t.s1 - dpsi * ry;
            out[d + 2 + i] = psi * t.c1 + dpsi * rx;
        }
        for j in 0..self.n {
            let tj = self.beam.tip[j];
            out[2 + n1 + j] = -tj * t.s12;
            out[d + 2 + n1 + j] = tj * t.c12;
        }
        [x, y]
    }

    /// `J_dot v`: `-w1^2 P - 2 w1 u_dot e(theta1) - Om^2 rho - 2 Om dE_dot e(phi)`,
    /// `rho` the tip relative to joint 2, `phi` link 2's absolute angle.
    // Out of line: keeps the rigid path's hot functions small (inlined as before).
    #[inline(never)]
    fn flex_tip_bias(&self, f: &Flex1, a: &[f64], v: &[f64]) -> [f64; 2] {
        let n1 = f.n1;
        let ([px, py], t) = self.flex_trig(f, a);
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2 + n1..]);
        let de_dot = self.beam.tip_deflection(&v[2 + n1..]);
        let ud = dot(&f.beam.tip, &v[2..2 + n1]);
        let w1 = v[0];
        let om = v[0] + v[1] + dot(&f.beam.tip_slope, &v[2..2 + n1]);
        let (rx, ry) = (l2 * t.c12 - de * t.s12, l2 * t.s12 + de * t.c12);
        [
            -w1 * w1 * px - 2.0 * w1 * ud * t.c1 - om * om * rx - 2.0 * om * de_dot * t.c12,
            -w1 * w1 * py - 2.0 * w1 * ud * t.s1 - om * om * ry - 2.0 * om * de_dot * t.s12,
        ]
    }

    /// Position in the base frame of the point at distance `x` (m) along link 1,
    /// deflection included (rigid link 1: on its axis), m.
    pub fn link1_point_position(&self, a: &[f64], x: f64) -> [f64; 2] {
        let (s1, c1) = a[0].sin_cos();
        let w = match &self.flex {
            None => 0.0,
            Some(f) => f.beam.deflection(x, &a[2..2 + f.n1]),
        };
        [x * c1 - w * s1, x * s1 + w * c1]
    }

    /// Link 1's tip deflection `u = w1(l1)` (m) and slope `w1'(l1)` (rad) in its
    /// root frame; zeros for a rigid link 1. Unchecked.
    pub fn link1_tip_deflection(&self, a: &[f64]) -> (f64, f64) {
        match &self.flex {
            None => (0.0, 0.0),
            Some(f) => (dot(&f.beam.tip, &a[2..2 + f.n1]), dot(&f.beam.tip_slope, &a[2..2 + f.n1])),
        }
    }
}

/// `((l - x_g) / 3) phi_j''(x_g)` per mode: the strain-gauge angle per unit modal
/// coordinate of a beam of length `l` with its gauge at `x_g` (rad/m).
fn gauge_factors(beam: &BeamModes, l: f64, x_g: f64) -> Vec<f64> {
    beam.modes.iter().map(|m| (l - x_g) / 3.0 * m.eval(x_g)[2]).collect()
}

fn validate_link1_beam(p: &ArmParams, fb: &Link1Beam) -> Result<(), Error> {
    let positive = [
        ("arm.link1.density", fb.density),
        ("arm.link1.area", fb.area),
        ("arm.link1.area_moment", fb.area_moment),
        ("arm.link1.youngs_modulus", fb.youngs_modulus),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Model(format!("{name} must be finite and > 0, got {v}")));
        }
    }
    if !(fb.damping_ratio.is_finite() && fb.damping_ratio >= 0.0) {
        return Err(Error::Model(format!("arm.link1.damping_ratio must be finite and >= 0, got {}", fb.damping_ratio)));
    }
    if !(fb.gauge_position.is_finite() && fb.gauge_position >= 0.0 && fb.gauge_position < p.link1.length) {
        return Err(Error::Model(format!(
            "arm.link1.gauge_position must be in [0, arm.link1.length = {}) m, got {}",
            p.link1.length, fb.gauge_position
        )));
    }
    if fb.modes == 0 || fb.modes > crate::beam::MAX_MODES {
        return Err(Error::Model(format!(
            "arm.link1.modes must be in 1..={}, got {}",
            crate::beam::MAX_MODES,
            fb.modes
        )));
    }
    if p.geometric_stiffening {
        return Err(Error::Model(
            "arm.link2.geometric_stiffening = true is not derived for a flexible link 1 (arm.link1.modes): \
             the foreshortening term of link 2 on a moving, turning base is not in the model"
                .into(),
        ));
    }
    if p.gravity != 0.0 {
        return Err(Error::Model(format!(
            "arm.gravity = {} is not derived for a flexible link 1 (arm.link1.modes): use arm.gravity = 0",
            p.gravity
        )));
    }
    Ok(())
}
