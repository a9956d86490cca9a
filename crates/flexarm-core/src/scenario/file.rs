//! The scenario file as written: one type per table (`[arm]`, `[surface]`,
//! `[contact]`, `[initial]`, `[sim]`, `[actuator]`; `[controller]` is
//! [`ControllerSettings`], in `control`), deserialised strictly (unknown keys are
//! errors) with the kinds as enums ([`crate::names`]). The values are checked by
//! [`super::validate`].

use super::table;
use crate::beam::Boundary;
use crate::constraint::{Shape, Side, Surface};
use crate::contact::{ContactLaw, Friction};
use crate::control::ControllerSettings;
use crate::integrate::IntegratorKind;
use crate::metrics::DEFAULT_DEFLECTION_WARN;
use crate::names::named_enum;
use serde::{Deserialize, Serialize};

/// Link 1 table `[arm.link1]`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Link1Section {
    /// Mass, kg.
    pub mass: f64,
    /// Length, m.
    pub length: f64,
    /// Inertia about the centre of mass, kg m^2.
    pub inertia: f64,
    /// Joint 1 to centre of mass, m (default: length / 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub com: Option<f64>,
    /// Rotary inertia about joint 2 of the body on link 1's tip that turns with
    /// it (motor 2's housing), kg m^2 (default 0).
    #[serde(default)]
    pub tip_inertia: f64,
    /// Number of assumed modes of a flexible link 1 (absent: rigid link 1). With
    /// it, `mass`, `inertia` and `com` are an extra rigid body on link 1's root
    /// frame and the beam keys below are required (docs/scenario.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<i64>,
    /// Density of a flexible link 1, kg/m^3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// Cross-section area of a flexible link 1, m^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<f64>,
    /// Second moment of area of a flexible link 1, m^4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area_moment: Option<f64>,
    /// Young's modulus of a flexible link 1, Pa.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus: Option<f64>,
    /// `"clamped-mass"` (the distal load at link 1's tip, default) or `"clamped-free"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<Boundary>,
    /// Modal damping ratio of link 1's modes (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// Position of a flexible link 1's strain gauge, m from its clamp, in
    /// [0, length) (default 0): where `link1_strain_gauge_angle` reads the curvature.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gauge_position: Option<f64>,
    /// A flexible link 1's axial shortening to second order (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_shortening: Option<bool>,
}

/// Link 2 table `[arm.link2]`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Link2Section {
    /// Length, m.
    pub length: f64,
    /// Density, kg/m^3.
    pub density: f64,
    /// Cross-section area, m^2.
    pub area: f64,
    /// Second moment of area, m^4.
    pub area_moment: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Tip mass, kg.
    #[serde(default)]
    pub tip_mass: f64,
    /// Rotary inertia of the tip body about its centre of mass, kg m^2.
    #[serde(default)]
    pub tip_inertia: f64,
    /// Number of assumed modes.
    #[serde(default = "default_modes")]
    pub modes: i64,
    /// `"clamped-mass"` or `"clamped-free"`.
    #[serde(default = "default_boundary")]
    pub boundary: Boundary,
    /// Modal damping ratio.
    #[serde(default)]
    pub damping_ratio: f64,
    /// Hub inertia at joint 2, kg m^2.
    #[serde(default)]
    pub hub_inertia: f64,
    /// Point mass at joint 2 (motor), kg.
    #[serde(default)]
    pub hub_mass: f64,
    /// Geometric stiffening (foreshortening) of the rotating link (docs/model.md):
    /// the Southwell term alone.
    #[serde(default)]
    pub geometric_stiffening: bool,
    /// The axial shortening in full, to second order (docs/model.md, "Axial
    /// shortening"); contains `geometric_stiffening`.
    #[serde(default)]
    pub axial_shortening: bool,
    /// Strain-gauge position, m from the clamp, in [0, length): where the logged
    /// `strain_gauge_angle` reads the curvature (0: at the clamp).
    #[serde(default)]
    pub gauge_position: f64,
}

fn default_modes() -> i64 {
    2
}
fn default_boundary() -> Boundary {
    Boundary::ClampedMass
}

/// The `[arm]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSection {
    /// Rigid link.
    #[serde(deserialize_with = "table")]
    pub link1: Link1Section,
    /// Flexible link.
    #[serde(deserialize_with = "table")]
    pub link2: Link2Section,
    /// Gravity along -Y, m/s^2 (0: horizontal plane).
    #[serde(default)]
    pub gravity: f64,
    /// Viscous friction at joints 1 and 2, N m s/rad.
    #[serde(default)]
    pub joint_damping: [f64; 2],
    /// Coulomb friction at joints 1 and 2, N m.
    #[serde(default)]
    pub joint_coulomb: [f64; 2],
    /// Regularisation speed of the Coulomb friction, rad/s.
    #[serde(default = "default_joint_coulomb_speed")]
    pub joint_coulomb_speed: f64,
}

fn default_joint_coulomb_speed() -> f64 {
    1e-3
}

named_enum! {
    /// `surface.shape`.
    pub enum ShapeKind {
        /// A circle (`radius`, `center`).
        Circle = "circle",
        /// A straight line (`point`, `normal`).
        Line = "line",
        /// No surface: free motion.
        None = "none",
    }
}

/// The `[surface]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSection {
    /// `"circle"`, `"line"` or `"none"`.
    pub shape: ShapeKind,
    /// Circle radius, m.
    pub radius: f64,
    /// Circle centre `[x, y]`, m (default the origin, joint 1).
    pub center: [f64; 2],
    /// Line: a point `[x, y]` of the line, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point: Option<[f64; 2]>,
    /// Line: its outward normal `[nx, ny]` (any length > 0; normalised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 2]>,
    /// The free side: `"outside"` (the side the outward normal points to: |tip -
    /// c| >= R on a circle) or `"inside"`.
    pub side: Side,
}

impl Default for SurfaceSection {
    fn default() -> Self {
        Self { shape: ShapeKind::None, radius: 0.5, center: [0.0, 0.0], point: None, normal: None, side: Side::Outside }
    }
}

impl SurfaceSection {
    /// The surface these (validated) keys describe, or `None` for `shape = "none"`.
    pub fn surface(&self) -> Option<Surface> {
        let shape = match self.shape {
            ShapeKind::Circle => Shape::Circle { center: self.center, radius: self.radius },
            ShapeKind::Line => {
                let [nx, ny] = self.normal.unwrap_or([1.0, 0.0]);
                let n = nx.hypot(ny);
                Shape::Line { point: self.point.unwrap_or([0.0, 0.0]), normal: [nx / n, ny / n] }
            }
            ShapeKind::None => return None,
        };
        Some(Surface { shape, side: self.side })
    }
}

named_enum! {
    /// `contact.model`.
    pub enum ContactModel {
        /// A unilateral rigid constraint with an impact law.
        Rigid = "rigid",
        /// A spring-damper on the penetration.
        Compliant = "compliant",
    }
}

/// The `[contact]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// `"rigid"` or `"compliant"`.
    pub model: ContactModel,
    /// Normal stiffness of the compliant model, N/m.
    pub stiffness: f64,
    /// Normal damping of the compliant model, N s/m.
    pub damping: f64,
    /// Restitution coefficient of the rigid impact (0: plastic).
    pub restitution: f64,
    /// Coulomb coefficient of static friction mu_s (absent: `friction_kinetic`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_static: Option<f64>,
    /// Coulomb coefficient of kinetic friction mu_k (absent: `friction_static`;
    /// both absent: 0, frictionless).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_kinetic: Option<f64>,
    /// Regularisation speed of the compliant contact's Coulomb law, m/s: the
    /// friction force is `-mu_k F_n v / sqrt(v^2 + v_reg^2)`.
    pub friction_speed: f64,
}

impl Default for ContactSection {
    fn default() -> Self {
        Self {
            model: ContactModel::Rigid,
            stiffness: 1.0e5,
            damping: 100.0,
            restitution: 0.0,
            friction_static: None,
            friction_kinetic: None,
            friction_speed: DEFAULT_FRICTION_SPEED,
        }
    }
}

/// Default regularisation speed of compliant friction, m/s (`contact.friction_speed`).
pub const DEFAULT_FRICTION_SPEED: f64 = 1e-3;

impl ContactSection {
    /// The Coulomb coefficients `(mu_s, mu_k)`: an absent one equals the other, both
    /// absent are zero.
    pub fn friction(&self) -> (f64, f64) {
        match (self.friction_static, self.friction_kinetic) {
            (Some(s), Some(k)) => (s, k),
            (Some(s), None) => (s, s),
            (None, Some(k)) => (k, k),
            (None, None) => (0.0, 0.0),
        }
    }

    /// The contact law of these (validated) keys.
    pub fn law(&self) -> ContactLaw {
        match self.model {
            ContactModel::Compliant => ContactLaw::Compliant { stiffness: self.stiffness, damping: self.damping },
            ContactModel::Rigid => ContactLaw::Rigid { restitution: self.restitution },
        }
    }

    /// The Coulomb friction of these (validated) keys ([`ContactSection::friction`]
    /// and the regularisation speed).
    pub fn coulomb(&self) -> Friction {
        let (mu_s, mu_k) = self.friction();
        Friction { static_coefficient: mu_s, kinetic_coefficient: mu_k, regularisation_speed: self.friction_speed }
    }
}

/// The `[initial]` table.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSection {
    /// Joint angles, rad (2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta: Option<Vec<f64>>,
    /// Joint rates, rad/s (2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_dot: Option<Vec<f64>>,
    /// Modal amplitudes, m (n; omitted = zeros).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<f64>>,
    /// Modal rates, m/s (n; omitted = zeros).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q_dot: Option<Vec<f64>>,
}

/// The `[sim]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSection {
    /// Simulated time, s.
    pub duration: f64,
    /// The integrator (`"rk45"`, `"rk853"`, `"rk4"`, `"implicit"`, `"symplectic"`).
    pub integrator: IntegratorKind,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Step of the fixed-step integrators (`rk4`, `symplectic`) and period of a
    /// continuous-time law (`controller.rate_hz = 0`), s; `None`: [`DEFAULT_DT`]
    /// ([`SimSection::dt`]). Set with an adaptive integrator and no `max_step`,
    /// it is also their largest step, as before `max_step` existed
    /// ([`Scenario::max_step`](super::Scenario::max_step)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Largest step of the adaptive integrators (`rk45`, `rk853`, `implicit`), s;
    /// `None`: the control period with a sampled law, unbounded otherwise
    /// ([`Scenario::max_step`](super::Scenario::max_step)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Log sample rate, Hz.
    pub log_rate_hz: f64,
    /// The linear range's bound on the largest tip deflection over link length,
    /// |w(l)| / l (a ratio > 0); `None`: [`DEFAULT_DEFLECTION_WARN`]
    /// ([`SimSection::deflection_warn`]). A run past it says so in its summary and
    /// rows (`beyond_linear_range`); it is not stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deflection_warn: Option<f64>,
}

/// `sim.dt` when the file sets none, s.
pub const DEFAULT_DT: f64 = 1e-4;

impl SimSection {
    /// `sim.dt`, or [`DEFAULT_DT`] when the file sets none, s.
    pub fn dt(&self) -> f64 {
        self.dt.unwrap_or(DEFAULT_DT)
    }

    /// `sim.deflection_warn`, or [`DEFAULT_DEFLECTION_WARN`] when the file sets none.
    pub fn deflection_warn(&self) -> f64 {
        self.deflection_warn.unwrap_or(DEFAULT_DEFLECTION_WARN)
    }
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            duration: 15.0,
            integrator: IntegratorKind::Rk45,
            rtol: 1e-8,
            atol: 1e-10,
            dt: None,
            max_step: None,
            log_rate_hz: 500.0,
            deflection_warn: None,
        }
    }
}

/// The raw scenario file, as written.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name of the experiment.
    #[serde(default = "default_name")]
    pub name: String,
    /// The arm.
    #[serde(deserialize_with = "table")]
    pub arm: ArmSection,
    /// The surface.
    #[serde(default, deserialize_with = "table")]
    pub surface: SurfaceSection,
    /// The contact model.
    #[serde(default, deserialize_with = "table")]
    pub contact: ContactSection,
    /// The controller: the law and its settings (`control::settings`).
    #[serde(default, deserialize_with = "table")]
    pub controller: ControllerSettings,
    /// The initial state.
    #[serde(default, deserialize_with = "table")]
    pub initial: InitialSection,
    /// Simulation settings.
    #[serde(default, deserialize_with = "table")]
    pub sim: SimSection,
    /// The joints' actuators (absent: the laws' torques are applied as they are).
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "super::table_opt")]
    pub actuator: Option<ActuatorSection>,
    /// The sensors between the plant and the law (absent: ideal, the true state).
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "super::table_opt")]
    pub sensors: Option<crate::sensors::SensorSettings>,
}

/// The `[actuator]` table: torque = torque constant x current, the current
/// limited (docs/scenario.md). The laws' torques are clipped to
/// `torque_constant * current_limit`; `controller.kind = "state-space"` commands a
/// current, turned into torque with `torque_constant`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSection {
    /// `[Kt1, Kt2]`, N m/A, > 0 (the rig's Ktg: motor constant x gear ratio).
    pub torque_constant: Vec<f64>,
    /// `[I1, I2]`, A, > 0: the largest current magnitude the amplifier gives.
    pub current_limit: Vec<f64>,
    /// `[r1, r2]`, N m/s, >= 0: the slew limit on the applied torque (0: none).
    #[serde(default = "two_zeros", skip_serializing_if = "all_zero")]
    pub rate_limit: Vec<f64>,
    /// `[f1, f2]`, Hz, >= 0: the current loop's bandwidth, a first-order lag on
    /// the applied torque (0: none).
    #[serde(default = "two_zeros", skip_serializing_if = "all_zero")]
    pub bandwidth_hz: Vec<f64>,
    /// The computation delay, whole control periods: the command of sample k is
    /// applied from period k + d (zero before).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay_periods: i64,
}

fn two_zeros() -> Vec<f64> {
    vec![0.0; 2]
}

fn all_zero(v: &[f64]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

fn is_zero(d: &i64) -> bool {
    *d == 0
}

fn default_name() -> String {
    "unnamed".into()
}
