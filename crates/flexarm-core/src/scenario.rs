//! Scenario files: one TOML file is one experiment (format in `docs/scenario.md`).
//!
//! Parsing is strict: unknown keys, wrong types and out-of-range values are errors
//! that name the file, the dotted key, its line and column and what would be valid.

use crate::beam::{Boundary, BeamParams, MAX_MODES};
use crate::constraint::{Shape, Side, Surface};
use crate::error::ScenarioError;
use crate::model::{ArmParams, Data, Link1Params, Model};
use crate::reach;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;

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
    pub boundary: Option<String>,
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
    pub boundary: String,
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
fn default_boundary() -> String {
    "clamped-mass".into()
}

/// The `[arm]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSection {
    /// Rigid link.
    pub link1: Link1Section,
    /// Flexible link.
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

/// The `[surface]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSection {
    /// `"circle"`, `"line"` or `"none"`.
    pub shape: String,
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
    pub side: String,
}

impl Default for SurfaceSection {
    fn default() -> Self {
        Self { shape: "none".into(), radius: 0.5, center: [0.0, 0.0], point: None, normal: None, side: "outside".into() }
    }
}

impl Scenario {
    /// The arc-length reference `(offset, rate)` of `controller.arc_length_desired`
    /// (m, m/s), its absent offset resolved to the arc length of the initial tip's
    /// foot on the surface; `None` without a surface.
    pub fn arc_length_reference(&self) -> Option<(f64, f64)> {
        let surface = self.file.surface.surface()?;
        let r = &self.file.controller.arc_length_desired;
        let offset = match r.offset {
            Some(o) => o,
            None => {
                let model = self.model().ok()?;
                let (a, _) = self.initial_state();
                surface.arc_length(model.tip_position(&a))
            }
        };
        Some((offset, r.rate))
    }
}

impl SurfaceSection {
    /// The surface these (validated) keys describe, or `None` for `shape = "none"`.
    pub fn surface(&self) -> Option<Surface> {
        let side = if self.side == "inside" { Side::Inside } else { Side::Outside };
        let shape = match self.shape.as_str() {
            "circle" => Shape::Circle { center: self.center, radius: self.radius },
            "line" => {
                let [nx, ny] = self.normal.unwrap_or([1.0, 0.0]);
                let n = nx.hypot(ny);
                Shape::Line { point: self.point.unwrap_or([0.0, 0.0]), normal: [nx / n, ny / n] }
            }
            _ => return None,
        };
        Some(Surface { shape, side })
    }
}

/// The `[contact]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// `"rigid"` or `"compliant"`.
    pub model: String,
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
            model: "rigid".into(),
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
}

/// `theta1*(t) = offset + rate t`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ramp {
    /// Value at t = 0, rad.
    pub offset: f64,
    /// Rate, rad/s.
    pub rate: f64,
}

impl Default for Ramp {
    fn default() -> Self {
        Self { offset: 0.0, rate: 0.5 }
    }
}

/// `s*(t) = offset + rate t`, the tangential reference as an arc length along a
/// surface other than the circle about joint 1.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArcRamp {
    /// Arc length at t = 0, m; absent: that of the initial tip's foot on the surface.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Rate, m/s.
    pub rate: f64,
}

impl Default for ArcRamp {
    fn default() -> Self {
        Self { offset: None, rate: 0.1 }
    }
}

/// The `[controller]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `"none"`, `"hamiltonian"`, `"hamiltonian-literal"`, `"external"`, or a
    /// baseline law: `"hybrid"`, `"impedance"`, `"force-pi"`, `"pd"`.
    pub kind: String,
    /// Sample rate of the zero-order hold, Hz (0: continuous).
    pub rate_hz: f64,
    /// Force-loop gains (paper k_i).
    pub ki: Vec<f64>,
    /// Position-loop gains (paper k_p).
    pub kp: Vec<f64>,
    /// Desired multipliers lambda*.
    pub lambda_desired: Vec<f64>,
    /// `"joint"` or `"cartesian"`.
    pub lambda_form: String,
    /// Reference of theta1 (the circle about joint 1).
    pub theta1_desired: Ramp,
    /// Tangential reference as an arc length (every other surface).
    pub arc_length_desired: ArcRamp,
    /// Elbow branch of the joint constraint: `"auto"` (the sign of the initial
    /// theta2, positive when it is 0), `"positive"` or `"negative"`.
    pub elbow: String,
    /// Approach phase (realisable controller): how far past the surface the
    /// approach aims the tip, m, so that it touches in finite time.
    pub approach_margin: f64,
    /// Gain of the slow integral of the contact-force error (realisable
    /// controller), 1/s: the integral state is in N m s.
    pub force_integral_gain: f64,
    /// Damping on joint 2 in contact (realisable controller), N m s/rad.
    pub joint2_damping: f64,
    /// Cut-off of the low-pass filter on the joint rates of the damping terms
    /// (realisable controller), Hz; 0 = no filter.
    pub velocity_filter_hz: f64,
    /// Set normal force of the baseline laws (`hybrid`, `impedance`, `force-pi`,
    /// `pd`), N (>= 0 presses the tip on the surface).
    pub force_desired: f64,
    /// Error of the surface the controllers know, m: they are given the plant's
    /// surface moved by this distance along its outward normal (a circle's radius
    /// plus it, a line's point plus it times the normal); the plant keeps the true
    /// one. 0: the controllers know the surface exactly.
    pub surface_error: f64,
    /// Settings of `kind = "hybrid"`.
    pub hybrid: HybridSection,
    /// Settings of `kind = "impedance"`.
    pub impedance: ImpedanceSection,
    /// Settings of `kind = "force-pi"`.
    pub force_pi: ForcePiSection,
    /// Settings of `kind = "pd"`.
    pub pd: PdSection,
    /// Settings of `kind = "servo"` (required by it; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoSection>,
    /// Settings of `kind = "state-space"` (required by it; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_space: Option<StateSpaceSection>,
}

/// The `[controller.state_space]` table: a discrete state-space controller
/// (`kind = "state-space"`, docs/scenario.md).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StateSpaceSection {
    /// n x n, as rows (n = 0: write `a = []`, a static gain `d`).
    pub a: Vec<Vec<f64>>,
    /// n x m.
    pub b: Vec<Vec<f64>>,
    /// p x n.
    pub c: Vec<Vec<f64>>,
    /// p x m.
    pub d: Vec<Vec<f64>>,
    /// The m input signals by name (`control::state_space::Signal::NAMES`).
    pub inputs: Vec<String>,
    /// The joint (1 or 2) each of the p outputs drives.
    pub joints: Vec<i64>,
    /// The controller's state at the first sample (n values; absent: zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<Vec<f64>>,
    /// Angle file of the `ref_*` inputs (as `controller.servo.reference`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// Corner of the deflection filters of `gauge_filtered` and
    /// `gauge_rate_filtered`, Hz (the rig's 2).
    #[serde(default = "default_filter_hz")]
    pub deflection_filter_hz: f64,
    /// Their damping ratio (the rig's 0.9).
    #[serde(default = "default_filter_damping")]
    pub deflection_filter_damping: f64,
    /// Corner of the rate filter of `theta1_dot_filtered` and
    /// `theta2_dot_filtered`, Hz (the rig's hub-rate filter: 40).
    #[serde(default = "default_rate_filter_hz")]
    pub rate_filter_hz: f64,
    /// Its damping ratio (the rig's 0.9).
    #[serde(default = "default_filter_damping")]
    pub rate_filter_damping: f64,
}

fn default_rate_filter_hz() -> f64 {
    40.0
}

fn default_filter_hz() -> f64 {
    2.0
}

fn default_filter_damping() -> f64 {
    0.9
}

/// The `[controller.servo]` table: a stiff joint servo along an angle history
/// (`kind = "servo"`, docs/scenario.md).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSection {
    /// The angle file (CSV `t, theta1, theta2`, s and rad); a relative path is
    /// taken from the scenario file's directory (the working directory for a
    /// scenario given as text).
    pub reference: String,
    /// `[kp1, kp2]`, N m/rad.
    pub stiffness: Vec<f64>,
    /// `[kd1, kd2]`, N m s/rad.
    pub damping: Vec<f64>,
}

/// The `[controller.hybrid]` table: dynamic hybrid position/force control
/// (docs/controller.md, "Baseline force controllers").
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridSection {
    /// Tangential position gain (operational-space acceleration per metre), 1/s^2.
    pub position_gain: f64,
    /// Tangential velocity gain, 1/s.
    pub velocity_gain: f64,
    /// Proportional gain on the normal-force error, N/N.
    pub force_gain: f64,
    /// Integral gain on the normal-force error, 1/s.
    pub force_integral_gain: f64,
    /// Damping along the normal in contact (active damping of the force
    /// direction), N s/m.
    pub normal_damping: f64,
    /// Gain on the tip-deflection rate fed back through joint 2, N s (0: off).
    pub modal_damping_gain: f64,
    /// Rise time of the force reference after the first touch, s (0: a step).
    pub force_ramp_time: f64,
}

impl Default for HybridSection {
    fn default() -> Self {
        Self {
            position_gain: 5.0,
            velocity_gain: 5.0,
            force_gain: 0.0,
            force_integral_gain: 2.0,
            normal_damping: 0.5,
            modal_damping_gain: 0.0,
            force_ramp_time: 0.5,
        }
    }
}

/// The `[controller.impedance]` table: Hogan's impedance control, stiffness form.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImpedanceSection {
    /// Tangential stiffness of the Cartesian spring, N/m.
    pub tangential_stiffness: f64,
    /// Normal stiffness of the Cartesian spring, N/m (> 0).
    pub normal_stiffness: f64,
    /// Damping rate: the damper is this times the rigid arm's Cartesian inertia, 1/s.
    pub damping: f64,
    /// Place the set point deeper by the beam's static compliance along the
    /// normal times the set force, so that the spring in series with the beam
    /// presses with `force_desired`.
    pub compensate_beam: bool,
}

impl Default for ImpedanceSection {
    fn default() -> Self {
        Self { tangential_stiffness: 45.0, normal_stiffness: 20.0, damping: 5.0, compensate_beam: true }
    }
}

/// The `[controller.force_pi]` table: explicit force control (PI plus
/// feed-forward) with a tangential PD.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForcePiSection {
    /// Proportional gain on the normal-force error, N/N.
    pub force_gain: f64,
    /// Integral gain on the normal-force error, 1/s.
    pub force_integral_gain: f64,
    /// Damping along the normal in contact, N s/m.
    pub normal_damping: f64,
    /// Tangential stiffness, as a joint-1 stiffness on the arc error over the
    /// radius, N m/rad.
    pub tangential_stiffness: f64,
    /// Tangential damping, as a joint-1 damping, N m s/rad.
    pub tangential_damping: f64,
}

impl Default for ForcePiSection {
    fn default() -> Self {
        Self { force_gain: 0.0, force_integral_gain: 2.0, normal_damping: 0.5, tangential_stiffness: 11.5, tangential_damping: 11.5 }
    }
}

/// The `[controller.pd]` table: joint PD with gravity compensation.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdSection {
    /// Joint stiffnesses `[kp1, kp2]`, N m/rad.
    pub stiffness: Vec<f64>,
    /// Joint dampings `[kd1, kd2]`, N m s/rad.
    pub damping: Vec<f64>,
    /// Place the elbow reference past the loaded elbow on the surface by
    /// `force_desired` times the lever over kp2, so that the PD presses with the
    /// set force at rest (false: aim `approach_margin` past the surface).
    pub press: bool,
}

impl Default for PdSection {
    fn default() -> Self {
        Self { stiffness: vec![11.5, 1.0], damping: vec![11.5, 0.1], press: true }
    }
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            kind: "none".into(),
            rate_hz: 1000.0,
            ki: vec![5.0; 4],
            kp: vec![5.0; 4],
            lambda_desired: vec![1.0, 0.0],
            lambda_form: "joint".into(),
            theta1_desired: Ramp::default(),
            arc_length_desired: ArcRamp::default(),
            elbow: "auto".into(),
            approach_margin: 0.01,
            force_integral_gain: 1.0,
            joint2_damping: 0.1,
            velocity_filter_hz: 50.0,
            force_desired: 1.0,
            surface_error: 0.0,
            hybrid: HybridSection::default(),
            impedance: ImpedanceSection::default(),
            force_pi: ForcePiSection::default(),
            pd: PdSection::default(),
            servo: None,
            state_space: None,
        }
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
    /// Integrator name.
    pub integrator: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Step of the fixed-step integrators (`rk4`, `symplectic`) and period of a
    /// continuous-time law (`controller.rate_hz = 0`), s; `None`: [`DEFAULT_DT`]
    /// ([`SimSection::dt`]). Set with an adaptive integrator and no `max_step`,
    /// it is also their largest step, as before `max_step` existed
    /// ([`Scenario::max_step`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Largest step of the adaptive integrators (`rk45`, `rk853`, `implicit`), s;
    /// `None`: the control period with a sampled law, unbounded otherwise
    /// ([`Scenario::max_step`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Log sample rate, Hz.
    pub log_rate_hz: f64,
}

/// `sim.dt` when the file sets none, s.
pub const DEFAULT_DT: f64 = 1e-4;

impl SimSection {
    /// `sim.dt`, or [`DEFAULT_DT`] when the file sets none, s.
    pub fn dt(&self) -> f64 {
        self.dt.unwrap_or(DEFAULT_DT)
    }
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            duration: 15.0,
            integrator: "rk45".into(),
            rtol: 1e-8,
            atol: 1e-10,
            dt: None,
            max_step: None,
            log_rate_hz: 500.0,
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
    pub arm: ArmSection,
    /// The surface.
    #[serde(default)]
    pub surface: SurfaceSection,
    /// The contact model.
    #[serde(default)]
    pub contact: ContactSection,
    /// The controller.
    #[serde(default)]
    pub controller: ControllerSection,
    /// The initial state.
    #[serde(default)]
    pub initial: InitialSection,
    /// Simulation settings.
    #[serde(default)]
    pub sim: SimSection,
    /// The joints' actuators (absent: the laws' torques are applied as they are).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<ActuatorSection>,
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
}

fn default_name() -> String {
    "unnamed".into()
}

/// A parsed and validated scenario: the file's contents, its text and where it came
/// from, and the arm parameters derived from it.
///
/// The derived `PartialEq` compares every field (text and provenance included);
/// [`Scenario::same_experiment`] compares the contents alone.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The sections as written (defaults filled in).
    pub file: ScenarioFile,
    /// The TOML text it was parsed from: the file's text, or after
    /// [`Scenario::replace`] the text that replace wrote.
    pub text: String,
    /// The path it was read from, if any; kept by [`Scenario::replace`].
    pub path: Option<String>,
    /// The dotted keys set by [`Scenario::replace`] since the text was read, in the
    /// order first set (empty for [`Scenario::load`] and [`Scenario::parse`]). When
    /// not empty, `text` is generated, so errors name the source as
    /// [`replaced_source`] does and carry no line or column.
    pub replaced: Vec<String>,
    /// The arm parameters.
    pub arm: ArmParams,
}

/// Why serialising the sections cannot fail.
const PLAIN_VALUES: &str = "the sections hold strings, integers, floats and arrays only";

/// How errors name a scenario edited by [`Scenario::replace`]: its path (or
/// `<scenario>`) and the replaced keys, e.g.
/// `examples/choi1998.toml (replaced: surface.radius, controller.kind)`.
pub fn replaced_source(path: Option<&str>, keys: &[String]) -> String {
    format!("{} (replaced: {})", path.unwrap_or("<scenario>"), keys.join(", "))
}

impl Scenario {
    /// True when the run has no control periods: `controller.kind = "none"`
    /// (zero torque, nothing to sample), so that the integrator's steps are not cut
    /// at period boundaries and `Simulator::step` advances one integrator step.
    pub fn free_running(&self) -> bool {
        self.file.controller.kind == "none"
    }

    /// The largest step of the adaptive integrators, s (infinite: unbounded):
    /// `sim.max_step` if set; else `sim.dt` if the file sets it (its meaning
    /// before `max_step` existed, kept so that old files run as they did); else
    /// the control period `1 / controller.rate_hz` with a sampled law, and
    /// unbounded without periods (`controller.kind = "none"`) or with a
    /// continuous-time law (whose periods of `sim.dt` cut the steps anyway).
    pub fn max_step(&self) -> f64 {
        let f = &self.file;
        if let Some(m) = f.sim.max_step {
            m
        } else if let Some(dt) = f.sim.dt {
            dt
        } else if !self.free_running() && f.controller.rate_hz > 0.0 {
            1.0 / f.controller.rate_hz
        } else {
            f64::INFINITY
        }
    }

    /// Reads and validates a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: Some(name.clone()),
            key: None,
            line: None,
            column: None,
            message: format!("cannot read the file: {e}"),
        })?;
        Self::parse(&text, Some(name))
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(text: &str, file: Option<String>) -> Result<Self, ScenarioError> {
        Self::from_parts(text, file, Vec::new())
    }

    /// Rebuilds a scenario from its `text`, `path` and `replaced` keys (the fields
    /// that [`Scenario::parse`] and [`Scenario::replace`] set), without reading any
    /// file: what unpickling does. With `replaced` empty this is
    /// `Scenario::parse(text, path)`; otherwise errors are named as replace names
    /// them.
    pub fn from_parts(text: &str, path: Option<String>, replaced: Vec<String>) -> Result<Self, ScenarioError> {
        if replaced.is_empty() {
            return Self::parse_text(text, path);
        }
        let source = replaced_source(path.as_deref(), &replaced);
        let mut s = Self::parse_text(text, Some(source.clone())).map_err(|e| unlocated(e, &source))?;
        s.path = path;
        s.replaced = replaced;
        Ok(s)
    }

    /// A new scenario with the values at dotted keys replaced, validated as a file
    /// would be; `self` is unchanged.
    ///
    /// Each edit `(key, value)` sets the key to the value: `"surface.radius"` to a
    /// number, `"controller.theta1_desired"` to a whole table (which replaces the
    /// table: keys not in it take their defaults), creating the tables on the way.
    /// Edits apply in order. The keys are dotted names as in `docs/scenario.md`
    /// (no quoted parts). The new scenario's `text` is the current text with the
    /// edits applied, written anew (comments dropped, keys sorted); `path` stays.
    /// With no edits, a clone.
    ///
    /// Errors (an unknown key, a wrong type, an out-of-range or non-finite value, a
    /// key inside a value that is not a table) carry the message a file would get,
    /// with `file` = [`replaced_source`] and no line or column.
    ///
    /// ```
    /// # use flexarm_core::Scenario;
    /// let sc = Scenario::load("../../examples/choi1998.toml").unwrap();
    /// let edited = sc.replace(&[("sim.duration".into(), toml::Value::Float(0.5))]).unwrap();
    /// assert_eq!(edited.file.sim.duration, 0.5);
    /// assert_eq!(sc.file.sim.duration, 15.0);
    /// let e = sc.replace(&[("surface.radius".into(), toml::Value::Integer(-1))]).unwrap_err();
    /// assert_eq!(
    ///     e.to_string(),
    ///     "../../examples/choi1998.toml (replaced: surface.radius): key `surface.radius`: \
    ///      must be a finite number > 0, found -1"
    /// );
    /// ```
    pub fn replace(&self, edits: &[(String, toml::Value)]) -> Result<Scenario, ScenarioError> {
        if edits.is_empty() {
            return Ok(self.clone());
        }
        let mut replaced = self.replaced.clone();
        for (key, _) in edits {
            if !replaced.contains(key) {
                replaced.push(key.clone());
            }
        }
        let source = replaced_source(self.path.as_deref(), &replaced);
        // The text parsed before, so a table; the error is for form's sake.
        let mut root: toml::Table = self.text.parse().map_err(|e: toml::de::Error| ScenarioError {
            file: Some(source.clone()),
            key: None,
            line: None,
            column: None,
            message: format!("cannot re-read the scenario text: {}", e.message()),
        })?;
        for (key, value) in edits {
            set_dotted(&mut root, key, value.clone()).map_err(|message| ScenarioError {
                file: Some(source.clone()),
                key: Some(key.clone()),
                line: None,
                column: None,
                message,
            })?;
        }
        let text = toml::to_string(&root).map_err(|e| ScenarioError {
            file: Some(source.clone()),
            key: None,
            line: None,
            column: None,
            message: format!("cannot write the edited scenario as TOML: {e}"),
        })?;
        Self::from_parts(&text, self.path.clone(), replaced)
    }

    /// The error [`Scenario::replace`] gives for edit `key` when its value is
    /// refused before any parsing (a value with no TOML form): named after `self`
    /// and all the edit `keys`, as replace names it.
    pub fn replace_error(&self, keys: &[String], key: &str, message: impl Into<String>) -> ScenarioError {
        let mut replaced = self.replaced.clone();
        for k in keys {
            if !replaced.contains(k) {
                replaced.push(k.clone());
            }
        }
        ScenarioError {
            file: Some(replaced_source(self.path.as_deref(), &replaced)),
            key: Some(key.to_string()),
            line: None,
            column: None,
            message: message.into(),
        }
    }

    /// The sections with every optional key filled in with the value the model
    /// uses: `arm.link1.com` = length / 2, `initial.theta` and `initial.theta_dot`
    /// = [0, 0], `initial.q` and `initial.q_dot` = n zeros.
    pub fn resolved_file(&self) -> ScenarioFile {
        let mut f = self.file.clone();
        let n = self.modes();
        f.arm.link1.com = Some(self.arm.link1.com);
        if let Some(fb) = &self.arm.link1_beam {
            f.arm.link1.boundary = Some(fb.boundary.name().to_string());
            f.arm.link1.damping_ratio = Some(fb.damping_ratio);
            f.arm.link1.gauge_position = Some(fb.gauge_position);
            f.arm.link1.axial_shortening = Some(fb.axial_shortening);
        }
        let init = &mut f.initial;
        init.theta.get_or_insert_with(|| vec![0.0; 2]);
        init.theta_dot.get_or_insert_with(|| vec![0.0; 2]);
        init.q.get_or_insert_with(|| vec![0.0; n]);
        init.q_dot.get_or_insert_with(|| vec![0.0; n]);
        f
    }

    /// True when both describe the same experiment: equal [`Scenario::resolved_file`]s
    /// (so `com` left out equals `com = length / 2`). Text, path and `replaced` are
    /// not compared.
    pub fn same_experiment(&self, other: &Scenario) -> bool {
        self.resolved_file() == other.resolved_file()
    }

    /// [`Scenario::resolved_file`] as TOML text: every section and key, defaults
    /// filled in. [`Scenario::parse`] reads it back into the same experiment, float
    /// for float.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.resolved_file()).expect(PLAIN_VALUES)
    }

    /// [`Scenario::resolved_file`] as a TOML table (keys sorted).
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self.resolved_file()).expect(PLAIN_VALUES)
    }

    /// [`Scenario::parse`]'s work, `file` naming the text in errors and stored as
    /// the path.
    fn parse_text(text: &str, file: Option<String>) -> Result<Self, ScenarioError> {
        check_tables(text, &file)?;
        let raw: ScenarioFile = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unzip();
            // serde's type names in plain words.
            let mut message = e
                .message()
                .trim()
                .replace("expected f64", "expected a number")
                .replace("expected i64", "expected an integer");
            let mut key = e.span().and_then(|s| key_at(text, s.start));
            // A missing key is reported at its table: name the key itself.
            if let Some(missing) = missing_field(&message) {
                // The root table's span is empty; another table's is its header.
                let root = e.span().is_none_or(|s| s.is_empty());
                let table = match key.as_deref() {
                    Some(k) if !root => table_prefix(text, k),
                    _ => String::new(),
                };
                key = Some(if table.is_empty() { missing.to_string() } else { format!("{table}.{missing}") });
                let place = if table.is_empty() { "at the top of the file".to_string() } else { format!("in [{table}]") };
                message = format!("{message}: a required key, write it {place}");
            }
            ScenarioError { file: file.clone(), key, line, column, message }
        })?;
        let ctx = Ctx { text, file: &file };
        let arm = validate(&raw, &ctx)?;
        check_physics(&raw, &arm, &ctx)?;
        Ok(Self { file: raw, text: text.to_string(), path: file, replaced: Vec::new(), arm })
    }

    /// Builds the model of the arm.
    pub fn model(&self) -> Result<Model, ScenarioError> {
        Model::new(self.arm.clone()).map_err(|e| ScenarioError {
            file: self.path.clone(),
            key: None,
            line: None,
            column: None,
            message: e.to_string(),
        })
    }

    /// Checks that the whole log of a run fits the in-memory limit,
    /// `sim.duration * sim.log_rate_hz` at most [`MAX_LOG_SAMPLES`]: for the callers
    /// that keep every row (Python's `Simulator`, `flexarm compare`). `flexarm run`
    /// streams its log to the file and has no such limit.
    pub fn check_log_fits_in_memory(&self) -> Result<(), ScenarioError> {
        let sim = &self.file.sim;
        let samples = sim.log_rate_hz * sim.duration;
        if samples > MAX_LOG_SAMPLES {
            return Err(self.error_at(
                "sim.log_rate_hz",
                format!(
                    "sim.duration * sim.log_rate_hz = {samples:e} log samples, more than the {MAX_LOG_SAMPLES:e} \
                     an in-memory log may hold (each sample is kept in memory; `flexarm run` streams its log \
                     and has no such limit): use a log rate <= {} Hz or a shorter duration",
                    MAX_LOG_SAMPLES / sim.duration
                ),
            ));
        }
        Ok(())
    }

    /// Number of modal coordinates n: link 1's modes (0 when rigid) plus link 2's,
    /// the length of `initial.q`.
    pub fn modes(&self) -> usize {
        self.arm.link2.modes + self.arm.link1_beam.as_ref().map_or(0, |f| f.modes)
    }

    /// Initial state `(a, a_dot)`, each of length 2 + n.
    pub fn initial_state(&self) -> (Vec<f64>, Vec<f64>) {
        initial_state(&self.file.initial, self.modes())
    }

    /// The error for `key`, located in the text; after [`Scenario::replace`] named
    /// as replace names its errors, with no line or column (the text is generated).
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let e = Ctx { text: &self.text, file: &self.path }.err(key, message);
        if self.replaced.is_empty() {
            e
        } else {
            unlocated(e, &replaced_source(self.path.as_deref(), &self.replaced))
        }
    }
}

/// `e` named after `source`, without a line or column: for errors in generated text.
fn unlocated(e: ScenarioError, source: &str) -> ScenarioError {
    ScenarioError { file: Some(source.to_string()), line: None, column: None, ..e }
}

/// Sets dotted `key` of `root` to `value`, creating the tables on the way. The
/// error says why the key cannot be set.
fn set_dotted(root: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("is not a dotted key: write names joined by single dots, e.g. `surface.radius`".into());
    }
    let (last, parents) = parts.split_last().expect("split gives at least one part");
    let mut table = root;
    for (i, part) in parents.iter().enumerate() {
        match table.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())) {
            toml::Value::Table(t) => table = t,
            other => {
                let parent = parts[..=i].join(".");
                return Err(format!(
                    "`{parent}` holds {}, not a table, so no key can be set inside it; replace `{parent}` itself",
                    article(other.type_str())
                ));
            }
        }
    }
    table.insert(last.to_string(), value);
    Ok(())
}

/// "a string", "an integer": a TOML type name with its article.
fn article(type_name: &str) -> String {
    let an = type_name.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {type_name}", if an { "an" } else { "a" })
}

struct Ctx<'a> {
    text: &'a str,
    file: &'a Option<String>,
}

impl Ctx<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let (line, column) = locate(self.text, key).map(|s| line_col(self.text, s.start)).unzip();
        ScenarioError {
            file: self.file.clone(),
            key: Some(key.to_string()),
            line,
            column,
            message: message.into(),
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number > 0, found {v}")))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number >= 0, found {v}")))
        }
    }

    fn finite(&self, key: &str, v: &[f64]) -> Result<(), ScenarioError> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.err(key, format!("must hold finite numbers, found {x}"))),
            None => Ok(()),
        }
    }

    fn one_of(&self, key: &str, v: &str, valid: &[&str]) -> Result<(), ScenarioError> {
        if valid.contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be one of {}, found \"{v}\"", quoted(valid))))
        }
    }

    fn length(&self, key: &str, v: &[f64], want: usize, why: &str) -> Result<(), ScenarioError> {
        if v.len() == want {
            self.finite(key, v)
        } else {
            Err(self.err(key, format!("must have {want} values ({why}), found {}", v.len())))
        }
    }
}

fn quoted(v: &[&str]) -> String {
    v.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ")
}

/// The integrator names a scenario may use.
pub const INTEGRATORS: &[&str] = &["rk45", "rk853", "rk4", "implicit", "symplectic"];
/// The controller kinds a scenario may use.
pub const CONTROLLERS: &[&str] =
    &["none", "hamiltonian", "hamiltonian-literal", "external", "hybrid", "impedance", "force-pi", "pd", "servo", "state-space"];

/// Why `controller.kind = "external"` refuses `controller.rate_hz = 0`.
pub const EXTERNAL_NEEDS_RATE: &str = "must be > 0 for controller.kind = \"external\": the caller's torques are \
     held one control period each (zero-order hold), and a rate of 0 (continuous time) has no periods";

/// Smallest `sim.dt`, s: the resolution of MCAP log time (integer nanoseconds).
pub const MIN_DT: f64 = 1e-9;
/// Largest `sim.log_rate_hz`, Hz.
pub const MAX_LOG_RATE_HZ: f64 = 1e6;
/// Largest number of log samples, `sim.duration * sim.log_rate_hz`, of a log kept
/// whole in memory (about 250 bytes a sample with 2 modes): Python's `Simulator`
/// and `flexarm compare` ([`Scenario::check_log_fits_in_memory`]); `flexarm run`
/// streams its log and has no limit.
pub const MAX_LOG_SAMPLES: f64 = 1e7;
/// Largest |theta1_desired.offset| (rad) and |theta1_desired.rate| (rad/s).
pub const MAX_REFERENCE: f64 = 1e3;

/// Bound on |controller.surface_error|, m (exclusive).
pub const MAX_SURFACE_ERROR: f64 = 0.1;
/// Largest Coulomb coefficient `contact.friction_static` / `friction_kinetic` accepts.
pub const MAX_FRICTION: f64 = 10.0;
/// Distance of the initial tip from the surface within which it counts as on the
/// surface (in contact) rather than penetrating it, m.
pub const ON_SURFACE_TOL: f64 = 1e-9;

fn validate(s: &ScenarioFile, c: &Ctx) -> Result<ArmParams, ScenarioError> {
    if s.name.trim().is_empty() {
        return Err(c.err("name", "must be a non-empty string (it names the default log, `<name>.mcap`)"));
    }
    let l1 = &s.arm.link1;
    let l2 = &s.arm.link2;
    let link1_beam = link1_beam(s, c)?;
    if link1_beam.is_some() {
        c.non_negative("arm.link1.mass", l1.mass)?;
    } else {
        c.positive("arm.link1.mass", l1.mass)?;
    }
    c.positive("arm.link1.length", l1.length)?;
    c.non_negative("arm.link1.inertia", l1.inertia)?;
    c.non_negative("arm.link1.tip_inertia", l1.tip_inertia)?;
    let com = l1.com.unwrap_or(0.5 * l1.length);
    c.non_negative("arm.link1.com", com)?;
    c.positive("arm.link2.length", l2.length)?;
    c.positive("arm.link2.density", l2.density)?;
    c.positive("arm.link2.area", l2.area)?;
    c.positive("arm.link2.area_moment", l2.area_moment)?;
    c.positive("arm.link2.youngs_modulus", l2.youngs_modulus)?;
    c.non_negative("arm.link2.tip_mass", l2.tip_mass)?;
    c.non_negative("arm.link2.tip_inertia", l2.tip_inertia)?;
    c.non_negative("arm.link2.damping_ratio", l2.damping_ratio)?;
    c.non_negative("arm.link2.hub_inertia", l2.hub_inertia)?;
    c.non_negative("arm.link2.hub_mass", l2.hub_mass)?;
    c.non_negative("arm.link2.gauge_position", l2.gauge_position)?;
    if l2.gauge_position >= l2.length {
        return Err(c.err(
            "arm.link2.gauge_position",
            format!("must be in [0, arm.link2.length = {}) m (from the clamp), found {}", l2.length, l2.gauge_position),
        ));
    }
    c.non_negative("arm.gravity", s.arm.gravity)?;
    for (i, &b) in s.arm.joint_damping.iter().enumerate() {
        if !(b.is_finite() && b >= 0.0) {
            return Err(c.err(
                "arm.joint_damping",
                format!("must be two finite values >= 0 (N m s/rad, viscous friction at joints 1 and 2), found {b} at joint {}", i + 1),
            ));
        }
    }
    for (i, &v) in s.arm.joint_coulomb.iter().enumerate() {
        if !(v.is_finite() && v >= 0.0) {
            return Err(c.err(
                "arm.joint_coulomb",
                format!("must be two finite values >= 0 (N m, Coulomb friction at joints 1 and 2), found {v} at joint {}", i + 1),
            ));
        }
    }
    c.positive("arm.joint_coulomb_speed", s.arm.joint_coulomb_speed)?;
    if l2.modes < 1 || l2.modes > MAX_MODES as i64 {
        return Err(c.err("arm.link2.modes", format!("must be an integer in 1..={MAX_MODES}, found {}", l2.modes)));
    }
    let n = l2.modes as usize;
    c.one_of("arm.link2.boundary", &l2.boundary, &["clamped-mass", "clamped-free"])?;
    let boundary = if l2.boundary == "clamped-free" { Boundary::ClampedFree } else { Boundary::ClampedMass };

    if l2.geometric_stiffening && !l2.axial_shortening {
        // The tip kinematics (contact gap, its Jacobian) and gravity's potential
        // omit the axial shortening that the stiffened kinetic energy keeps: refuse
        // them rather than mix orders (docs/model.md, "Geometric stiffening").
        // With axial_shortening (which contains it) the model is whole.
        if s.surface.shape != "none" {
            return Err(c.err(
                "arm.link2.geometric_stiffening",
                format!("= true needs surface.shape = \"none\" (free motion only: the contact kinematics omit the beam's axial shortening), found surface.shape = \"{}\"", s.surface.shape),
            ));
        }
        if s.arm.gravity != 0.0 {
            return Err(c.err(
                "arm.link2.geometric_stiffening",
                format!("= true needs arm.gravity = 0 (gravity's potential omits the beam's axial shortening), found arm.gravity = {}", s.arm.gravity),
            ));
        }
    }
    let sf = &s.surface;
    c.one_of("surface.shape", &sf.shape, &["circle", "line", "none"])?;
    c.one_of("surface.side", &sf.side, &["outside", "inside"])?;
    c.positive("surface.radius", sf.radius)?;
    c.finite("surface.center", &sf.center)?;
    if sf.shape == "line" {
        let point = sf.point.ok_or_else(|| {
            c.err("surface", "shape = \"line\" needs `point = [x, y]` (m, a point of the line) and `normal = [nx, ny]` (its outward normal)")
        })?;
        c.finite("surface.point", &point)?;
        let normal = sf.normal.ok_or_else(|| c.err("surface", "shape = \"line\" needs `normal = [nx, ny]`, the line's outward normal"))?;
        c.finite("surface.normal", &normal)?;
        let n = normal[0].hypot(normal[1]);
        if !(n.is_finite() && n > 1e-12) {
            return Err(c.err("surface.normal", format!("must be a non-zero vector (any length; it is normalised), found {normal:?}")));
        }
        if point.iter().any(|x| x.abs() > 1e3) {
            return Err(c.err("surface.point", format!("must lie within 1e3 m of joint 1, found {point:?}")));
        }
    } else {
        for (key, given) in [("surface.point", sf.point.is_some()), ("surface.normal", sf.normal.is_some())] {
            if given {
                return Err(c.err(key, format!("is a key of shape = \"line\" (this surface is shape = \"{}\")", sf.shape)));
            }
        }
        if sf.center.iter().any(|x| x.abs() > 1e3) {
            return Err(c.err("surface.center", format!("must lie within 1e3 m of joint 1, found {:?}", sf.center)));
        }
    }
    if let Some(surface) = sf.surface() {
        // Reachable by the undeformed tip, away from the straight and folded elbow.
        let key = match sf.shape.as_str() {
            "line" => "surface.point",
            _ if sf.center == [0.0, 0.0] => "surface.radius",
            _ => "surface",
        };
        reach::surface_reach(l1.length, l2.length, &surface).map_err(|e| c.err(key, e.to_string()))?;
    }

    let ct = &s.contact;
    c.one_of("contact.model", &ct.model, &["rigid", "compliant"])?;
    c.positive("contact.stiffness", ct.stiffness)?;
    c.non_negative("contact.damping", ct.damping)?;
    if !(0.0..=1.0).contains(&ct.restitution) {
        return Err(c.err("contact.restitution", format!("must be in 0..=1, found {}", ct.restitution)));
    }
    for (key, v) in [("contact.friction_static", ct.friction_static), ("contact.friction_kinetic", ct.friction_kinetic)] {
        if let Some(v) = v {
            if !(v.is_finite() && (0.0..=MAX_FRICTION).contains(&v)) {
                return Err(c.err(key, format!("must be a Coulomb coefficient in 0..={MAX_FRICTION}, found {v}")));
            }
        }
    }
    let (mu_s, mu_k) = ct.friction();
    if mu_k > mu_s {
        return Err(c.err(
            "contact.friction_kinetic",
            format!("must not exceed contact.friction_static ({mu_s}): kinetic friction is at most static friction, found {mu_k}"),
        ));
    }
    c.positive("contact.friction_speed", ct.friction_speed)?;

    let k = &s.controller;
    c.one_of("controller.kind", &k.kind, CONTROLLERS)?;
    c.non_negative("controller.rate_hz", k.rate_hz)?;
    if k.kind == "external" && k.rate_hz == 0.0 {
        return Err(c.err("controller.rate_hz", EXTERNAL_NEEDS_RATE));
    }
    c.length("controller.ki", &k.ki, 4, "one gain per constraint function")?;
    c.length("controller.kp", &k.kp, 4, "one gain per constraint function")?;
    for (key, gains) in [("controller.ki", &k.ki), ("controller.kp", &k.kp)] {
        if gains.iter().any(|g| *g < 0.0) {
            return Err(c.err(key, "gains must be >= 0"));
        }
    }
    c.length("controller.lambda_desired", &k.lambda_desired, 2, "lambda1*, lambda2*")?;
    c.one_of("controller.lambda_form", &k.lambda_form, &["joint", "cartesian"])?;
    // The reference: beyond 1e3 rad (160 turns) or 1e3 rad/s it is a units mistake,
    // and the controller's torques make the closed loop too stiff to integrate in
    // any useful time (found by the property test: 2^40 rad took 20 s a period).
    for (key, v, unit) in [
        ("controller.theta1_desired.offset", k.theta1_desired.offset, "rad"),
        ("controller.theta1_desired.rate", k.theta1_desired.rate, "rad/s"),
        ("controller.arc_length_desired.offset", k.arc_length_desired.offset.unwrap_or(0.0), "m"),
        ("controller.arc_length_desired.rate", k.arc_length_desired.rate, "m/s"),
    ] {
        if !(v.is_finite() && v.abs() <= MAX_REFERENCE) {
            return Err(c.err(key, format!("must be a finite number in -{MAX_REFERENCE:e}..={MAX_REFERENCE:e} {unit}, found {v}")));
        }
    }
    c.one_of("controller.elbow", &k.elbow, &["auto", "positive", "negative"])?;
    c.non_negative("controller.approach_margin", k.approach_margin)?;
    c.non_negative("controller.force_integral_gain", k.force_integral_gain)?;
    c.non_negative("controller.joint2_damping", k.joint2_damping)?;
    c.non_negative("controller.velocity_filter_hz", k.velocity_filter_hz)?;
    c.non_negative("controller.force_desired", k.force_desired)?;
    // A believed-surface error of a tenth of a metre or more is not an error of
    // the surface's position but another surface.
    if !(k.surface_error.is_finite() && k.surface_error.abs() < MAX_SURFACE_ERROR) {
        return Err(c.err(
            "controller.surface_error",
            format!("must be a finite distance with |e| < {MAX_SURFACE_ERROR} m, found {}", k.surface_error),
        ));
    }
    if sf.shape == "circle" && sf.radius + k.surface_error <= 0.0 {
        return Err(c.err(
            "controller.surface_error",
            format!("the believed circle's radius surface.radius + surface_error must be > 0, found {} m", sf.radius + k.surface_error),
        ));
    }
    let h = &k.hybrid;
    for (key, v) in [
        ("controller.hybrid.position_gain", h.position_gain),
        ("controller.hybrid.velocity_gain", h.velocity_gain),
        ("controller.hybrid.force_gain", h.force_gain),
        ("controller.hybrid.force_integral_gain", h.force_integral_gain),
        ("controller.hybrid.normal_damping", h.normal_damping),
        ("controller.hybrid.modal_damping_gain", h.modal_damping_gain),
        ("controller.hybrid.force_ramp_time", h.force_ramp_time),
        ("controller.impedance.tangential_stiffness", k.impedance.tangential_stiffness),
        ("controller.impedance.damping", k.impedance.damping),
        ("controller.force_pi.force_gain", k.force_pi.force_gain),
        ("controller.force_pi.force_integral_gain", k.force_pi.force_integral_gain),
        ("controller.force_pi.normal_damping", k.force_pi.normal_damping),
        ("controller.force_pi.tangential_stiffness", k.force_pi.tangential_stiffness),
        ("controller.force_pi.tangential_damping", k.force_pi.tangential_damping),
    ] {
        c.non_negative(key, v)?;
    }
    // The set point lies force_desired / normal_stiffness behind the surface.
    c.positive("controller.impedance.normal_stiffness", k.impedance.normal_stiffness)?;
    for (key, v, what) in [("controller.pd.stiffness", &k.pd.stiffness, "kp1, kp2"), ("controller.pd.damping", &k.pd.damping, "kd1, kd2")] {
        c.length(key, v, 2, what)?;
        if v.iter().any(|g| *g < 0.0) {
            return Err(c.err(key, format!("gains must be >= 0, found {v:?}")));
        }
    }
    if let Some(sv) = &k.servo {
        if sv.reference.trim().is_empty() {
            return Err(c.err("controller.servo.reference", "must name an angle file (CSV with the columns t, theta1, theta2)"));
        }
        for (key, v, what) in
            [("controller.servo.stiffness", &sv.stiffness, "kp1, kp2"), ("controller.servo.damping", &sv.damping, "kd1, kd2")]
        {
            c.length(key, v, 2, what)?;
            if v.iter().any(|g| !(g.is_finite() && *g >= 0.0)) {
                return Err(c.err(key, format!("gains must be finite and >= 0, found {v:?}")));
            }
        }
    } else if k.kind == "servo" {
        return Err(c.err(
            "controller.kind",
            "\"servo\" needs a [controller.servo] table with reference (an angle file), stiffness and damping",
        ));
    }
    if let Some(ss) = &k.state_space {
        let n = ss.a.len();
        let (m, p) = (ss.inputs.len(), ss.joints.len());
        for (key, rows, nr, nc, what) in [
            ("controller.state_space.a", &ss.a, n, n, "n x n"),
            ("controller.state_space.b", &ss.b, n, m, "n x m"),
            ("controller.state_space.c", &ss.c, p, n, "p x n"),
            ("controller.state_space.d", &ss.d, p, m, "p x m"),
        ] {
            let bad_row = rows.iter().position(|r| r.len() != nc);
            if rows.len() != nr || bad_row.is_some() {
                return Err(c.err(
                    key,
                    format!(
                        "must be {what} = {nr} x {nc} (n = {n} states from a, m = {m} inputs, p = {p} joints); found {} rows{}",
                        rows.len(),
                        bad_row.map(|i| format!(", row {} with {} values", i + 1, rows[i].len())).unwrap_or_default()
                    ),
                ));
            }
            if rows.iter().flatten().any(|v| !v.is_finite()) {
                return Err(c.err(key, "must hold finite numbers"));
            }
        }
        if let Some(x0) = &ss.initial_state {
            c.length("controller.state_space.initial_state", x0, n, "one value per state (the rows of a)")?;
            if x0.iter().any(|v| !v.is_finite()) {
                return Err(c.err("controller.state_space.initial_state", "must hold finite numbers"));
            }
        }
        if n > 32 {
            return Err(c.err("controller.state_space.a", format!("at most 32 states, found {n}")));
        }
        if p == 0 || m == 0 {
            return Err(c.err("controller.state_space.joints", "needs at least one input and one output"));
        }
        for name in &ss.inputs {
            if crate::control::state_space::Signal::parse(name).is_none() {
                return Err(c.err(
                    "controller.state_space.inputs",
                    format!("unknown signal \"{name}\": one of {}", crate::control::state_space::Signal::NAMES.join(", ")),
                ));
            }
        }
        if let Some(name) = ss.inputs.iter().find(|s| s.starts_with("gauge1")) {
            if s.arm.link1.modes.is_none() {
                return Err(c.err(
                    "controller.state_space.inputs",
                    format!("\"{name}\" is link 1's strain gauge: it needs a flexible link 1 (arm.link1.modes)"),
                ));
            }
        }
        if ss.inputs.iter().any(|s| s.starts_with("ref_")) && ss.reference.is_none() {
            return Err(c.err("controller.state_space.reference", "the ref_* inputs need an angle file here"));
        }
        if let Some(j) = ss.joints.iter().find(|j| !(1..=2).contains(*j)) {
            return Err(c.err("controller.state_space.joints", format!("each output drives joint 1 or 2, found {j}")));
        }
        c.positive("controller.state_space.deflection_filter_hz", ss.deflection_filter_hz)?;
        c.positive("controller.state_space.deflection_filter_damping", ss.deflection_filter_damping)?;
        c.positive("controller.state_space.rate_filter_hz", ss.rate_filter_hz)?;
        c.positive("controller.state_space.rate_filter_damping", ss.rate_filter_damping)?;
    } else if k.kind == "state-space" {
        return Err(c.err("controller.kind", "\"state-space\" needs a [controller.state_space] table with a, b, c, d, inputs, joints"));
    }
    if k.kind == "state-space" && k.rate_hz == 0.0 {
        return Err(c.err("controller.rate_hz", "must be > 0 for controller.kind = \"state-space\": the matrices are discrete, sampled at this rate"));
    }
    if k.kind == "pd" && k.pd.press && k.pd.stiffness[1] == 0.0 {
        return Err(c.err("controller.pd.stiffness", "kp2 must be > 0 with controller.pd.press = true: the set force is kp2 times the elbow offset"));
    }

    if let Some(act) = &s.actuator {
        for (key, v, what) in [("actuator.torque_constant", &act.torque_constant, "Kt1, Kt2 (N m/A)"), ("actuator.current_limit", &act.current_limit, "I1, I2 (A)")] {
            c.length(key, v, 2, what)?;
            if v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(c.err(key, format!("must be finite and > 0, found {v:?}")));
            }
        }
    }

    let init = &s.initial;
    let joint_why = "theta1, theta2";
    let n_all = n + link1_beam.as_ref().map_or(0, |f| f.modes);
    let mode_why = match &link1_beam {
        None => format!("one per mode: arm.link2.modes = {n}"),
        Some(f) => format!("one per mode, link 1's then link 2's: arm.link1.modes + arm.link2.modes = {} + {n}", f.modes),
    };
    if let Some(v) = &init.theta {
        c.length("initial.theta", v, 2, joint_why)?;
    }
    if let Some(v) = &init.theta_dot {
        c.length("initial.theta_dot", v, 2, joint_why)?;
    }
    if let Some(v) = &init.q {
        c.length("initial.q", v, n_all, &mode_why)?;
    }
    if let Some(v) = &init.q_dot {
        c.length("initial.q_dot", v, n_all, &mode_why)?;
    }

    let sim = &s.sim;
    c.positive("sim.duration", sim.duration)?;
    c.one_of("sim.integrator", &sim.integrator, INTEGRATORS)?;
    for (key, v, lo, hi) in [("sim.rtol", sim.rtol, 1e-14, 1e-1), ("sim.atol", sim.atol, 1e-18, 1.0)] {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(c.err(key, format!("must be in {lo:e}..={hi:e}, found {v}")));
        }
    }
    // The step: at least the log's time resolution (1 ns), at most the control
    // period (the torques change at period boundaries; a longer fixed step would be
    // cut there anyway) and the duration.
    let (dt_max, dt_limit) = if k.rate_hz > 0.0 && 1.0 / k.rate_hz < sim.duration {
        (1.0 / k.rate_hz, format!("the control period 1 / controller.rate_hz = {} s", 1.0 / k.rate_hz))
    } else {
        (sim.duration, format!("sim.duration = {} s", sim.duration))
    };
    let dt = sim.dt();
    if !(dt.is_finite() && dt >= MIN_DT && dt <= dt_max) {
        return Err(c.err("sim.dt", format!("must be in {MIN_DT:e} s ..= {dt_limit}, found {dt}")));
    }
    // The largest adaptive step: any length the log's time resolution can tell
    // (a step longer than a control period is cut at the period's end anyway).
    if let Some(m) = sim.max_step {
        if !(m.is_finite() && m >= MIN_DT) {
            return Err(c.err(
                "sim.max_step",
                format!("must be a finite step >= {MIN_DT:e} s (the largest step of the adaptive integrators; leave it out for the default), found {m}"),
            ));
        }
    }
    if !(sim.log_rate_hz.is_finite() && sim.log_rate_hz > 0.0 && sim.log_rate_hz <= MAX_LOG_RATE_HZ) {
        return Err(c.err("sim.log_rate_hz", format!("must be in (0, {MAX_LOG_RATE_HZ:e}] Hz, found {}", sim.log_rate_hz)));
    }
    if sim.log_rate_hz * sim.duration < 1.0 {
        return Err(c.err(
            "sim.log_rate_hz",
            format!(
                "must be >= 1 / sim.duration = {} Hz, so that the log has a sample after t = 0, found {}",
                1.0 / sim.duration,
                sim.log_rate_hz
            ),
        ));
    }

    Ok(ArmParams {
        link1: Link1Params { mass: l1.mass, length: l1.length, inertia: l1.inertia, com },
        link2: BeamParams {
            length: l2.length,
            density: l2.density,
            area: l2.area,
            area_moment: l2.area_moment,
            youngs_modulus: l2.youngs_modulus,
            tip_mass: l2.tip_mass,
            tip_inertia: l2.tip_inertia,
            modes: n,
            boundary,
        },
        damping_ratio: l2.damping_ratio,
        hub_inertia: l2.hub_inertia,
        hub_mass: l2.hub_mass,
        link1_tip_inertia: s.arm.link1.tip_inertia,
        gravity: s.arm.gravity,
        joint_damping: s.arm.joint_damping,
        joint_coulomb: s.arm.joint_coulomb,
        joint_coulomb_speed: s.arm.joint_coulomb_speed,
        geometric_stiffening: l2.geometric_stiffening,
        axial_shortening: l2.axial_shortening,
        gauge_position: l2.gauge_position,
        link1_beam,
    })
}

/// The beam of a flexible link 1 (`arm.link1.modes` given), or None for the rigid
/// link; refuses beam keys without `modes` and what is not derived with it.
fn link1_beam(s: &ScenarioFile, c: &Ctx) -> Result<Option<crate::model::Link1Beam>, ScenarioError> {
    let l1 = &s.arm.link1;
    let beam_keys = [
        ("arm.link1.density", l1.density.is_some()),
        ("arm.link1.area", l1.area.is_some()),
        ("arm.link1.area_moment", l1.area_moment.is_some()),
        ("arm.link1.youngs_modulus", l1.youngs_modulus.is_some()),
        ("arm.link1.boundary", l1.boundary.is_some()),
        ("arm.link1.damping_ratio", l1.damping_ratio.is_some()),
        ("arm.link1.gauge_position", l1.gauge_position.is_some()),
        ("arm.link1.axial_shortening", l1.axial_shortening.is_some()),
    ];
    let Some(modes) = l1.modes else {
        if let Some((key, _)) = beam_keys.iter().find(|(_, given)| *given) {
            return Err(c.err(key, "is a key of a flexible link 1: give arm.link1.modes too (without it link 1 is rigid)"));
        }
        return Ok(None);
    };
    if modes < 1 || modes > MAX_MODES as i64 {
        return Err(c.err("arm.link1.modes", format!("must be an integer in 1..={MAX_MODES}, found {modes}")));
    }
    let need = |key: &str, v: Option<f64>| -> Result<f64, ScenarioError> {
        let v = v.ok_or_else(|| c.err(key, format!("is required with arm.link1.modes (link 1 is a beam): write {key} in [arm.link1]")))?;
        c.positive(key, v)?;
        Ok(v)
    };
    let density = need("arm.link1.density", l1.density)?;
    let area = need("arm.link1.area", l1.area)?;
    let area_moment = need("arm.link1.area_moment", l1.area_moment)?;
    let youngs_modulus = need("arm.link1.youngs_modulus", l1.youngs_modulus)?;
    let boundary = l1.boundary.clone().unwrap_or_else(default_boundary);
    c.one_of("arm.link1.boundary", &boundary, &["clamped-mass", "clamped-free"])?;
    let damping_ratio = l1.damping_ratio.unwrap_or(0.0);
    c.non_negative("arm.link1.damping_ratio", damping_ratio)?;
    let gauge_position = l1.gauge_position.unwrap_or(0.0);
    c.non_negative("arm.link1.gauge_position", gauge_position)?;
    if gauge_position >= l1.length {
        return Err(c.err(
            "arm.link1.gauge_position",
            format!("must be in [0, arm.link1.length = {}) m (from the clamp), found {gauge_position}", l1.length),
        ));
    }
    let not_derived = |what: &str| c.err("arm.link1.modes", format!("a flexible link 1 is not derived with {what}; leave arm.link1.modes out (rigid link 1) or change that key"));
    if s.arm.link2.geometric_stiffening && !s.arm.link2.axial_shortening {
        return Err(not_derived(
            "arm.link2.geometric_stiffening = true alone (link 2's Southwell term without the rest of its shortening on a moving, turning base; \
             arm.link2.axial_shortening = true has it all)",
        ));
    }
    if s.arm.gravity != 0.0 {
        return Err(not_derived("arm.gravity > 0 (the beams' gravity potential)"));
    }
    if s.surface.shape != "none" {
        return Err(not_derived(&format!(
            "a surface (surface.shape = \"{}\"; the contact stage's gap and constraint terms assume link 2's modes at a[2..]): use surface.shape = \"none\"",
            s.surface.shape
        )));
    }
    if s.controller.kind == "hamiltonian" || s.controller.kind == "hamiltonian-literal" {
        return Err(not_derived(&format!(
            "controller.kind = \"{}\" (the paper's law is written for a rigid link 1): use \"none\" or \"external\" (the other laws need a surface)",
            s.controller.kind
        )));
    }
    let boundary = if boundary == "clamped-free" { Boundary::ClampedFree } else { Boundary::ClampedMass };
    let axial_shortening = l1.axial_shortening.unwrap_or(false);
    Ok(Some(crate::model::Link1Beam {
        density,
        area,
        area_moment,
        youngs_modulus,
        modes: modes as usize,
        boundary,
        damping_ratio,
        gauge_position,
        axial_shortening,
    }))
}

/// `(a, a_dot)` of `[initial]` (lengths already validated), omitted values zero.
fn initial_state(init: &InitialSection, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = vec![0.0; 2 + n];
    let mut a_dot = vec![0.0; 2 + n];
    let fill = |dst: &mut [f64], src: &Option<Vec<f64>>| {
        if let Some(v) = src {
            dst.copy_from_slice(v);
        }
    };
    fill(&mut a[..2], &init.theta);
    fill(&mut a_dot[..2], &init.theta_dot);
    fill(&mut a[2..], &init.q);
    fill(&mut a_dot[2..], &init.q_dot);
    (a, a_dot)
}

/// The physics a run would trip over at t = 0, once every key is valid on its own:
/// the model builds with finite constants, the initial inertia matrix is positive
/// definite and the initial energy finite, and the initial tip is on the free side
/// of the surface (within [`ON_SURFACE_TOL`]).
fn check_physics(s: &ScenarioFile, arm: &ArmParams, c: &Ctx) -> Result<(), ScenarioError> {
    let model = Model::new(arm.clone()).map_err(|e| c.err("arm", e.to_string()))?;
    if let Some(w) = model.natural_frequencies().iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return Err(c.err(
            "arm.link2",
            format!(
                "the beam's eigenproblem gives a natural frequency of {w} rad/s: density, area, area_moment, \
                 youngs_modulus and tip_mass must give finite, positive frequencies"
            ),
        ));
    }
    let d = model.dof();
    let m0 = model.mass_matrix(&vec![0.0; d]).map_err(|e| c.err("arm", e.to_string()))?;
    if m0.iter().any(|x| !x.is_finite()) {
        return Err(c.err("arm", "the arm's parameters give a non-finite inertia matrix: masses, inertias or lengths too large"));
    }

    // Initial state: inertia positive definite and energy finite there.
    let (a, a_dot) = initial_state(&s.initial, model.modes());
    // The assumed modes describe small deflections: a tip deflection beyond the
    // link's length is no state of this model.
    let deflection = model.tip_deflection(&a);
    if !deflection.is_finite() || deflection.abs() > arm.link2.length {
        return Err(c.err(
            "initial.q",
            format!(
                "the initial tip deflection is {deflection:e} m, more than the length of link 2 ({} m): the \
                 assumed-modes beam holds for small deflections; use modal amplitudes of millimetres",
                arm.link2.length
            ),
        ));
    }
    let mut data = Data::new(&model);
    let mut p = vec![0.0; d];
    let energy = model
        .momentum_into(&mut data, &a, &a_dot, &mut p)
        .and_then(|()| model.hamiltonian(&mut data, &a, &p));
    match energy {
        Ok(h) if h.is_finite() => {}
        Ok(h) => {
            return Err(c.err(
                "initial",
                format!(
                    "the initial state has a non-finite energy ({h} J): initial.theta_dot or initial.q_dot too large"
                ),
            ))
        }
        Err(e) => {
            return Err(c.err(
                "initial",
                format!(
                    "the initial state has no finite momentum ({e}): initial.theta_dot, initial.q_dot or initial.q \
                     too large"
                ),
            ))
        }
    }

    // The tip (deflection included) on the free side of the surface.
    if let Some(surface) = s.surface.surface() {
        let tip = model.tip_position(&a);
        let clearance = surface.distance(tip);
        if !clearance.is_finite() || clearance < -ON_SURFACE_TOL {
            return Err(c.err(
                "initial.theta",
                format!(
                    "the initial tip at ({:.6}, {:.6}) m is on the wrong side of the surface ({}): surface.side = \
                     \"{}\" makes {} the free side, and the tip penetrates it by {:.3e} m; choose initial.theta (and \
                     initial.q) with the tip on the free side",
                    tip[0],
                    tip[1],
                    surface.describe(),
                    s.surface.side,
                    surface.free_side(),
                    -clearance
                ),
            ));
        }
    }
    Ok(())
}

/// The key named by serde's "missing field `x`" message.
fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split('`').next().filter(|k| !k.is_empty())
}

/// The keys that must be tables, if written.
const TABLES: &[&str] =
    &[
    "arm",
    "arm.link1",
    "arm.link2",
    "surface",
    "contact",
    "controller",
    "controller.theta1_desired",
    "controller.arc_length_desired",
    "controller.hybrid",
    "controller.impedance",
    "controller.force_pi",
    "controller.pd",
    "controller.servo",
    "controller.state_space",
    "initial",
    "sim",
    "actuator",
];

/// Refuses a section written as anything but a table. serde would accept an array
/// for a table, its values taken positionally (`sim = [0.001]` as
/// `sim.duration = 0.001`): found by the property test. Syntax errors are left to
/// the deserializer, which reports them.
fn check_tables(text: &str, file: &Option<String>) -> Result<(), ScenarioError> {
    let Ok(root) = toml::de::DeTable::parse(text) else { return Ok(()) };
    for key in TABLES {
        let mut table = root.get_ref();
        let mut parts = key.split('.').peekable();
        while let Some(part) = parts.next() {
            let Some((_, v)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == part) else { break };
            match v.get_ref() {
                toml::de::DeValue::Table(t) => table = t,
                other if parts.peek().is_none() => {
                    let (line, column) = line_col(text, v.span().start);
                    return Err(ScenarioError {
                        file: file.clone(),
                        key: Some(key.to_string()),
                        line: Some(line),
                        column: Some(column),
                        message: format!("must be a table ([{key}] or {{ ... }}), found {}", other.type_str()),
                    });
                }
                // A parent that is not a table is reported at its own turn.
                _ => break,
            }
        }
    }
    Ok(())
}

/// One part of a dotted key as TOML writes it: bare when it may be, else quoted
/// (an empty key `""`, a key with a dot or a space in it).
fn key_part(k: &str) -> String {
    if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        k.to_string()
    } else {
        format!("{k:?}")
    }
}

/// The longest leading part of dotted `key` that names a table in `text` ("" for
/// the root): where a missing key belongs.
fn table_prefix(text: &str, key: &str) -> String {
    let Ok(root) = toml::de::DeTable::parse(text) else { return String::new() };
    let mut table = root.get_ref();
    let mut parts = Vec::new();
    for part in key.split('.') {
        match table.iter().find(|(k, _)| k.get_ref().as_ref() == part).map(|(_, v)| v.get_ref()) {
            Some(toml::de::DeValue::Table(t)) => {
                parts.push(part);
                table = t;
            }
            _ => break,
        }
    }
    parts.join(".")
}

/// 1-based line and column of byte offset `pos` in `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text[..pos.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte span of the value at dotted `key` in `text`, if the key is written there;
/// otherwise the span of its nearest written parent table.
fn locate(text: &str, key: &str) -> Option<Range<usize>> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let mut best: Option<Range<usize>> = None;
    for part in key.split('.') {
        let Some((_, value)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == part) else {
            break;
        };
        best = Some(value.span());
        match value.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    best
}

/// Dotted path of the key written at byte offset `pos` (its name or its value), so
/// that a type error or an unknown key is reported as `contact.stiffnes`, not
/// `stiffnes`. None for text outside any key (syntax errors).
fn key_at(text: &str, pos: usize) -> Option<String> {
    fn search(table: &toml::de::DeTable, pos: usize, path: &mut Vec<String>) -> bool {
        for (k, v) in table.iter() {
            path.push(key_part(k.get_ref()));
            if k.span().contains(&pos) {
                return true;
            }
            match v.get_ref() {
                // A table's own span may be only its header: look inside it always,
                // then at the table itself (a missing key is reported there).
                toml::de::DeValue::Table(t) if search(t, pos, path) => return true,
                toml::de::DeValue::Table(_) if v.span().contains(&pos) => return true,
                toml::de::DeValue::Table(_) => {}
                _ if v.span().contains(&pos) => return true,
                _ => {}
            }
            path.pop();
        }
        false
    }
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    search(root.get_ref(), pos, &mut path).then(|| path.join("."))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the fuzzer (docs/reliability.md): an empty key was reported as
    /// key `` (nothing between the backticks).
    #[test]
    fn fuzz_empty_key_is_quoted_in_the_error() {
        let e = Scenario::parse("''=''", Some("f.toml".into())).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("\"\""));
        assert!(e.to_string().starts_with("f.toml:1:1: key `\"\"`: unknown field"), "{e}");
        // A quoted key with a dot stays one part.
        let e = Scenario::parse("[arm]\n\"link.1\" = 1\n", None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("arm.\"link.1\""), "{e}");
    }

    /// Found by the property test: `sim = [0.001]` was read as sim.duration = 0.001
    /// (serde takes a struct's fields from an array by position).
    #[test]
    fn proptest_a_section_written_as_an_array_is_refused() {
        let e = Scenario::parse("name = \"x\"\nsim = [0.001]\n", Some("f.toml".into())).unwrap_err();
        assert_eq!(e.to_string(), "f.toml:2:7: key `sim`: must be a table ([sim] or { ... }), found array");
        let e = Scenario::parse("[controller]\ntheta1_desired = [0.0, 0.5]\n", None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("controller.theta1_desired"), "{e}");
        let e = Scenario::parse("arm = 3\n", None).unwrap_err();
        assert!(e.to_string().contains("key `arm`: must be a table"), "{e}");
    }

    /// Found by the property test: a key missing at the top of a file that starts
    /// with a table header was reported in that table (`controller.arm`).
    #[test]
    fn proptest_missing_top_level_key_is_not_put_in_the_first_table() {
        let e = Scenario::parse("[controller]\nkind = \"none\"\n\n[sim]\ndt = 0.001\n", None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("arm"), "{e}");
        assert!(e.message.contains("write it at the top of the file"), "{e}");
        // And one missing in a table is still named in it.
        let e = Scenario::parse("[arm.link1]\nmass = 1.0\n", None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("arm.link1.length"), "{e}");
    }

    /// `sim.max_step` (issue 14): the default is the control period with a sampled
    /// law and unbounded without one; an explicit `sim.dt` of an old file stays the
    /// largest step; `max_step` wins over both; bad values name the key.
    #[test]
    fn max_step_defaults_and_the_old_meaning_of_dt() {
        let choi = example("choi1998.toml");
        let free = example("free-vibration.toml");
        let edit = |sc: &Scenario, k: &str, v: toml::Value| sc.replace(&[(k.into(), v)]).unwrap();
        // Both examples set dt = 1e-3: as before, the adaptive largest step.
        assert_eq!((choi.max_step(), free.max_step()), (1e-3, 1e-3));
        assert!(!choi.free_running() && free.free_running());
        // Without dt: the control period, or unbounded without a law.
        let mut c = choi.clone();
        c.file.sim.dt = None;
        assert_eq!(c.max_step(), 1e-3);
        let mut f = free.clone();
        f.file.sim.dt = None;
        assert_eq!(f.max_step(), f64::INFINITY);
        assert_eq!(f.file.sim.dt(), DEFAULT_DT);
        // max_step wins.
        assert_eq!(edit(&choi, "sim.max_step", toml::Value::Float(2e-4)).max_step(), 2e-4);
        assert_eq!(edit(&free, "sim.max_step", toml::Value::Float(0.5)).max_step(), 0.5);
        // A continuous-time law: unbounded (its periods of dt cut the steps).
        let mut k = c.clone();
        k.file.controller.rate_hz = 0.0;
        assert_eq!(k.max_step(), f64::INFINITY);
        for bad in [0.0, -1e-3, 1e-10, f64::NAN, f64::INFINITY] {
            let e = free.replace(&[("sim.max_step".into(), toml::Value::Float(bad))]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some("sim.max_step"), "{bad}: {e}");
            assert!(e.message.contains(">= 1e-9 s"), "{e}");
        }
        // Absent keys stay absent through to_toml (so that an edit keeps the defaults).
        assert!(!f.to_toml().contains("max_step") && !f.to_toml().contains("dt ="));
    }

    fn example(name: &str) -> Scenario {
        Scenario::load(format!("../../examples/{name}")).unwrap()
    }

    fn edit(key: &str, value: impl Into<toml::Value>) -> (String, toml::Value) {
        (key.to_string(), value.into())
    }

    #[test]
    fn replace_sets_the_keys_and_leaves_the_original() {
        let sc = example("choi1998.toml");
        let before = sc.clone();
        let new = sc.replace(&[edit("surface.radius", 0.6), edit("controller.kind", "hamiltonian-literal")]).unwrap();
        assert_eq!(sc, before);
        assert_eq!(new.file.surface.radius, 0.6);
        assert_eq!(new.file.controller.kind, "hamiltonian-literal");
        assert_eq!(new.path, sc.path);
        assert_eq!(new.replaced, ["surface.radius", "controller.kind"]);
        // Everything else as before.
        let mut expected = sc.file.clone();
        expected.surface.radius = 0.6;
        expected.controller.kind = "hamiltonian-literal".into();
        assert_eq!(new.file, expected);
        // The new text is the new scenario.
        assert!(Scenario::parse(&new.text, None).unwrap().same_experiment(&new));
        // Chained edits add to the replaced keys; an edited key is listed once.
        let again = new.replace(&[edit("sim.duration", 0.5), edit("surface.radius", 0.7)]).unwrap();
        assert_eq!(again.replaced, ["surface.radius", "controller.kind", "sim.duration"]);
        assert_eq!((again.file.surface.radius, again.file.sim.duration), (0.7, 0.5));
        // No edits: the same scenario.
        assert_eq!(sc.replace(&[]).unwrap(), sc);
    }

    #[test]
    fn surface_error_defaults_to_zero_and_must_be_below_a_tenth_of_a_metre() {
        let sc = example("choi1998.toml");
        assert_eq!(sc.file.controller.surface_error, 0.0);
        assert_eq!(sc.replace(&[edit("controller.surface_error", -0.005)]).unwrap().file.controller.surface_error, -0.005);
        for bad in [0.1, -0.2, f64::NAN] {
            let e = sc.replace(&[edit("controller.surface_error", bad)]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some("controller.surface_error"), "{e}");
        }
    }

    /// A TOML integer is a float key's value as in a file (`radius = 1`).
    #[test]
    fn force_desired_defaults_to_one_newton_and_must_be_finite_and_non_negative() {
        let sc = example("choi1998.toml");
        assert_eq!(sc.file.controller.force_desired, 1.0);
        assert_eq!(sc.replace(&[edit("controller.force_desired", 2.31)]).unwrap().file.controller.force_desired, 2.31);
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = sc.replace(&[edit("controller.force_desired", bad)]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some("controller.force_desired"), "{e}");
            assert!(e.message.starts_with("must be a finite number >= 0"), "{e}");
        }
    }

    #[test]
    fn replace_takes_an_integer_for_a_float_key() {
        let sc = example("free-vibration.toml");
        let new = sc.replace(&[edit("surface.radius", 1), edit("sim.duration", 2)]).unwrap();
        assert_eq!((new.file.surface.radius, new.file.sim.duration), (1.0, 2.0));
        // Three modes: the initial q of two values no longer fits.
        let e = sc.replace(&[edit("arm.link2.modes", 3)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("initial.q"));
        assert_eq!(e.message, "must have 3 values (one per mode: arm.link2.modes = 3), found 2");
        // Integers in a list of floats too.
        let zeros = toml::Value::Array(vec![0.into(); 3]);
        let new = sc
            .replace(&[edit("arm.link2.modes", 3), edit("initial.q", zeros.clone()), edit("initial.q_dot", zeros)])
            .unwrap();
        assert_eq!((new.modes(), new.file.initial.q.as_deref()), (3, Some(&[0.0; 3][..])));
    }

    #[test]
    fn replace_refuses_an_unknown_key_as_a_file_would() {
        let sc = example("choi1998.toml");
        let e = sc.replace(&[edit("surface.radus", 0.6)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("surface.radus"));
        assert_eq!(e.file.as_deref(), Some("../../examples/choi1998.toml (replaced: surface.radus)"));
        assert_eq!((e.line, e.column), (None, None));
        assert_eq!(e.message, "unknown field `radus`, expected one of `shape`, `radius`, `center`, `point`, `normal`, `side`");
        // The same typo in a file: the same message, located in it.
        let text = sc.text.replace("radius = 0.5", "radus = 0.5");
        let in_file = Scenario::parse(&text, Some("f.toml".into())).unwrap_err();
        assert_eq!((in_file.key, in_file.message), (e.key, e.message));
        assert!(in_file.line.is_some());

        let e = sc.replace(&[edit("arm.link9.mass", 1.0)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("arm.link9"));
        assert_eq!(e.message, "unknown field `link9`, expected one of `link1`, `link2`, `gravity`, `joint_damping`, `joint_coulomb`, `joint_coulomb_speed`");
        for key in ["", "surface..radius", ".x", "sim."] {
            let e = sc.replace(&[edit(key, 1.0)]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key));
            assert!(e.message.starts_with("is not a dotted key"), "{e}");
        }
    }

    #[test]
    fn replace_refuses_a_bad_value_as_a_file_would() {
        let sc = example("choi1998.toml");
        let e = sc.replace(&[edit("surface.radius", -1)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "../../examples/choi1998.toml (replaced: surface.radius): key `surface.radius`: \
             must be a finite number > 0, found -1"
        );
        let e = sc.replace(&[edit("surface.radius", "big")]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("surface.radius"));
        assert_eq!(e.message, "invalid type: string \"big\", expected a number");
        let e = sc.replace(&[edit("arm.link2.modes", 2.0)]).unwrap_err();
        assert_eq!(e.message, "invalid type: floating point `2.0`, expected an integer");
        let e = sc.replace(&[edit("controller.kind", "pid")]).unwrap_err();
        assert!(e.message.starts_with("must be one of \"none\", \"hamiltonian\""), "{e}");
        // An error of another key, caused by the edit: named, not located either.
        let e = sc.replace(&[edit("controller.rate_hz", 10.0), edit("sim.dt", 0.5)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sim.dt"));
        assert_eq!(e.file.as_deref(), Some("../../examples/choi1998.toml (replaced: controller.rate_hz, sim.dt)"));
        assert_eq!(e.line, None);
    }

    /// Every float key of the scenario refuses NaN and infinities, naming itself.
    #[test]
    fn replace_refuses_non_finite_values_at_every_float_key() {
        fn floats(table: &toml::Table, prefix: &str, out: &mut Vec<(String, usize)>) {
            for (k, v) in table {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    toml::Value::Table(t) => floats(t, &key, out),
                    toml::Value::Float(_) => out.push((key, 0)),
                    toml::Value::Array(a) => out.push((key, a.len())),
                    _ => {}
                }
            }
        }
        let sc = example("choi1998.toml");
        let mut keys = Vec::new();
        floats(&sc.to_table(), "", &mut keys);
        assert!(keys.len() >= 37, "{keys:?}");
        for (key, len) in keys {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                // A list is given its length, with the bad value first.
                let value = if len == 0 {
                    toml::Value::Float(bad)
                } else {
                    let mut v = vec![toml::Value::Float(0.0); len];
                    v[0] = toml::Value::Float(bad);
                    toml::Value::Array(v)
                };
                let e = sc.replace(&[(key.clone(), value)]).unwrap_err();
                assert_eq!(e.key.as_deref(), Some(key.as_str()), "{e}");
                assert!(e.message.contains(&bad.to_string()), "{e}");
            }
        }
    }

    #[test]
    fn replace_sets_a_whole_table_and_creates_missing_ones() {
        let sc = example("choi1998.toml");
        let mut ramp = toml::Table::new();
        ramp.insert("offset".into(), 0.0.into());
        ramp.insert("rate".into(), 0.2.into());
        let new = sc.replace(&[edit("controller.theta1_desired", ramp)]).unwrap();
        assert_eq!(new.file.controller.theta1_desired, Ramp { offset: 0.0, rate: 0.2 });
        // A table replaces the table: a key left out takes its default.
        let mut only_rate = toml::Table::new();
        only_rate.insert("rate".into(), 0.3.into());
        let new = new.replace(&[edit("controller.theta1_desired", only_rate.clone())]).unwrap();
        assert_eq!(new.file.controller.theta1_desired, Ramp { offset: 0.0, rate: 0.3 });
        // A key of a table the file does not write ([contact] in free-vibration).
        let free = example("free-vibration.toml");
        assert!(!free.text.contains("[contact]"));
        let new = free.replace(&[edit("contact.model", "compliant"), edit("arm.gravity", 9.81)]).unwrap();
        assert_eq!((new.file.contact.model.as_str(), new.file.arm.gravity), ("compliant", 9.81));
        // A key below a value that is not a table.
        let e = sc.replace(&[edit("name.x", 1.0)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("name.x"));
        assert_eq!(
            e.message,
            "`name` holds a string, not a table, so no key can be set inside it; replace `name` itself"
        );
        let e = sc.replace(&[edit("surface.radius.value", 1.0)]).unwrap_err();
        assert!(e.message.starts_with("`surface.radius` holds a float"), "{e}");
        // A section given as something else than a table, as in a file.
        let e = sc.replace(&[edit("controller.theta1_desired", 0.5)]).unwrap_err();
        assert_eq!(e.message, "must be a table ([controller.theta1_desired] or { ... }), found float");
    }

    /// After replace the text is generated: later errors name the source as replace
    /// does, without a line in text the user never saw.
    #[test]
    fn errors_after_replace_are_not_located_in_the_generated_text() {
        let sc = example("free-vibration.toml");
        let new = sc.replace(&[edit("sim.duration", 0.5)]).unwrap();
        let e = new.error_at("controller.kind", "some message");
        assert_eq!(e.file.as_deref(), Some("../../examples/free-vibration.toml (replaced: sim.duration)"));
        assert_eq!((e.line, e.column), (None, None));
        assert!(sc.error_at("controller.kind", "m").line.is_some());
    }

    #[test]
    fn from_parts_rebuilds_a_scenario_without_the_file() {
        let sc = example("choi1998.toml");
        let new = sc.replace(&[edit("sim.duration", 0.5)]).unwrap();
        for s in [&sc, &new] {
            let back = Scenario::from_parts(&s.text, s.path.clone(), s.replaced.clone()).unwrap();
            assert_eq!(&back, s);
        }
        let back = Scenario::from_parts(&sc.text, Some("/nonexistent/x.toml".into()), vec![]).unwrap();
        assert!(back.same_experiment(&sc));
        let e = Scenario::from_parts("name = 1", None, vec!["name".into()]).unwrap_err();
        assert_eq!(e.file.as_deref(), Some("<scenario> (replaced: name)"));
        assert_eq!(e.line, None);
    }

    /// `to_toml` writes every key, defaults filled in, and parses back into the same
    /// experiment, float for float.
    #[test]
    fn to_toml_round_trips_every_example() {
        let mut n = 0;
        for entry in std::fs::read_dir("../../examples").unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            n += 1;
            let sc = Scenario::load(&path).unwrap();
            let text = sc.to_toml();
            let back = Scenario::parse(&text, None).unwrap();
            assert!(back.same_experiment(&sc), "{}", path.display());
            assert_eq!(back.arm, sc.arm, "{}", path.display());
            assert_eq!(back.initial_state(), sc.initial_state());
            // Written in full: nothing left to default.
            assert_eq!(back.file, back.resolved_file());
            assert_eq!(back.to_toml(), text);
        }
        assert!(n >= 4);
        // Omitted optional keys are written with the values the model uses.
        let text = example("choi1998.toml").text;
        let start = text.find("[initial]").unwrap();
        let end = text.find("[sim]").unwrap();
        let bare = format!("{}{}", &text[..start], &text[end..]).replace("com = 0.25", "");
        let sc = Scenario::parse(&bare, None).unwrap();
        assert_eq!((sc.file.arm.link1.com, sc.file.initial.theta.as_ref()), (None, None));
        let full = sc.resolved_file();
        assert_eq!(full.arm.link1.com, Some(0.25));
        assert_eq!(full.initial.theta.as_deref(), Some(&[0.0, 0.0][..]));
        assert_eq!(full.initial.q.as_deref(), Some(&[0.0, 0.0][..]));
        assert!(Scenario::parse(&sc.to_toml(), None).unwrap().same_experiment(&sc));
    }
}
