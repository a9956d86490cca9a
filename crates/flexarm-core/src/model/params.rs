//! Stage `parameters`: what defines the arm, in SI units (kg, m, kg m^2, Pa,
//! N m s/rad), and its validation ([`Model::new`](super::Model::new) refuses a bad set with an error
//! naming the scenario key and the valid range). [`ArmParams::choi1998`] is the
//! paper's arm (Choi, Lee and Thompson 1998, Table 1).

use crate::beam::BeamParams;
use crate::error::Error;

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
    /// The axial shortening of link 2 in full, to second order in its deflection
    /// (`arm.link2.axial_shortening`; docs/model.md, "Axial shortening"): every
    /// point of the beam, the tip body included, at `(x - 1/2 q^T S(x) q, w(x))` in
    /// link 2's frame, in the kinetic energy, gravity's potential, the tip and the
    /// contact's kinematics. It contains [`ArmParams::geometric_stiffening`] (both
    /// set: this alone). false: the paper's model, bit for bit.
    pub axial_shortening: bool,
    /// Position of link 2's strain gauge, m from the clamp (0 <= x_g < l2): where
    /// [`Model::strain_gauge_angle`](super::Model::strain_gauge_angle) reads the curvature (0: at the clamp).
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
    /// [`Model::link1_strain_gauge_angle`](super::Model::link1_strain_gauge_angle) reads the curvature (0: at the clamp).
    pub gauge_position: f64,
    /// Link 1's axial shortening to second order (`arm.link1.axial_shortening`;
    /// docs/model.md, "With a flexible link 1"): its points, joint 2 and the distal
    /// load at `(x - 1/2 q1^T S1(x) q1, w1(x))` in link 1's root frame. false: today's
    /// flexible link 1, bit for bit.
    pub axial_shortening: bool,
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
            axial_shortening: false,
            gauge_position: 0.0,
            link1_beam: None,
        }
    }
}

pub(super) fn validate(p: &ArmParams) -> Result<(), Error> {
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
    // geometric_stiffening alone is term (a) of the shortening: gravity's potential
    // would miss its first moment's change. With axial_shortening the model is whole.
    if p.geometric_stiffening && !p.axial_shortening && p.gravity != 0.0 {
        return Err(Error::Model(format!(
            "arm.link2.geometric_stiffening = true needs arm.gravity = 0 (gravity's potential omits the axial shortening; \
             arm.link2.axial_shortening = true has it), got {}",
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
    if p.geometric_stiffening && !p.axial_shortening {
        return Err(Error::Model(
            "arm.link2.geometric_stiffening = true is not derived for a flexible link 1 (arm.link1.modes): \
             the foreshortening term of link 2 on a moving, turning base is not in the model \
             (arm.link2.axial_shortening = true is)"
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
