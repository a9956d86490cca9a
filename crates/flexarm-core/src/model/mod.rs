//! Stage `model`: the immutable arm model and its per-evaluation workspace, in the
//! stages parameters, kinematics, inertia, Hamiltonian and flexible link 1 (one
//! file each, listed below).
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
//! factorised by Cholesky (`flex_link1.rs`; docs/model.md, "Flexible link 1"). The
//! rigid path and its block elimination are unchanged.
//!
//! The files, one per stage:
//!
//! | file | stage | what it computes |
//! | --- | --- | --- |
//! | `params.rs` | parameters | [`ArmParams`], [`Link1Params`], [`Link1Beam`] (SI units), their validation, the paper's arm |
//! | `mod.rs` | model and data | [`Model`] (built once: the beam modes, the constants) and [`Data`] (the per-evaluation workspace) |
//! | `kinematics.rs` | kinematics | positions of the tip and of points on either link (base frame, m), the tip Jacobian and bias acceleration, deflections and strain-gauge angles |
//! | `inertia.rs` | inertia | M(a), its partials `dM/da_k` and rate products, its block factorisation and the solves `M^-1 b` |
//! | `hamiltonian.rs` | Hamiltonian | potential and kinetic energy, momentum and velocity, `dH/da`, the equations of motion, joint friction, linearised frequencies |
//! | `flex_link1.rs` | flexible link 1 | the dense path of a flexible link 1 behind each of the above |
//! | `axial.rs` | axial shortening | link 2's axial shortening on the rigid link 1 (`axial_shortening`): the same stages with its terms, and the dispatch of the paths other than the paper's |

mod axial;
mod flex_link1;
mod hamiltonian;
mod inertia;
mod kinematics;
mod params;

pub use params::{ArmParams, Link1Beam, Link1Params};

use crate::beam::BeamModes;
use crate::error::{check_len, Error};
use axial::Axial;
use flex_link1::Flex1;
use inertia::{Block, Factor};
use kinematics::gauge_factors;
use params::validate;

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
    /// Link 2's axial shortening (`ArmParams::axial_shortening`; None: off).
    axial: Option<Box<Axial>>,
    /// A flexible link 1 or the axial shortening: the hot functions take the path
    /// of `axial.rs` (one test of this flag, as the paper's path had one of `flex`).
    slow: bool,
    /// Any modal damping (either link's damping ratio > 0).
    modal_damping: bool,
    /// Any joint friction (viscous or Coulomb).
    joint_friction: bool,
    /// Link 1's modes n1 (0: rigid) and d = 2 + n1 + n2, kept so that the hot
    /// paths' index arithmetic does not branch on `flex`.
    n1: usize,
    d: usize,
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
    /// Cholesky factor of M, d x d, with the axial shortening on a rigid link 1 by
    /// `G1 q` and `C^-1 G1 q`, n each (one vector: `copy_from` copies all at the
    /// rigid link 1's cost).
    cq: Vec<f64>,
}

impl Data {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        let chol = if model.flex.is_some() { d * d } else { 0 };
        let axial = if model.axial.is_some() && model.flex.is_none() { 2 * model.n } else { 0 };
        Self { m: vec![0.0; d * d], factor: Factor::default(), v: vec![0.0; d], cq: vec![0.0; model.n + chol + axial] }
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

/// Width of the stack buffers of the flexible-link-1 path: the largest d.
const MAX_DOF: usize = 2 + 2 * crate::beam::MAX_MODES;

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
        // The Southwell term -1/2 Omega^2 q^T G q: geometric_stiffening alone, and
        // term (a) of the axial shortening.
        let cr = if params.geometric_stiffening || params.axial_shortening {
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
        let axial = if params.axial_shortening { Some(Box::new(Axial::new(&beam, &block))) } else { None };
        let slow = flex.is_some() || axial.is_some();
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
            axial,
            slow,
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
