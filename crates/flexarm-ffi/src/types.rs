//! The structs that cross the boundary: plain `#[repr(C)]` records of doubles
//! behind a small header (`size`, `version`) so that a later layout can grow at
//! the end without breaking a program compiled against this one.
//!
//! The caller sets `size` (to `sizeof` the struct as its header declares it) and
//! `version` (`FLEXARM_ABI_VERSION`) in every struct it passes, input or output
//! (`flexarm_sensors_init`, `flexarm_torques_init`, ... do it); the library
//! checks them before it reads or writes anything else, and writes only the
//! bytes of the layout it knows.

use flexarm_core::control::Sensors;
use flexarm_core::sim::SensorReading;

/// The layout version of every struct of this header. A library refuses a
/// struct whose `version` it does not know (`FLEXARM_ERROR_SIZE`).
pub const FLEXARM_ABI_VERSION: u32 = 1;

/// Room for the generalised coordinates in `FlexarmSensors` and
/// `FlexarmState`: d = 2 + n1 + n2 is at most 2 + 20 + 20 = 42 (20 modes per
/// flexible link); the rest of the arrays is unused.
pub const FLEXARM_MAX_DOF: usize = 64;

// The model's largest coordinate count fits.
const _: () = assert!(2 + 2 * flexarm_core::beam::MAX_MODES <= FLEXARM_MAX_DOF);

/// One sensor sample: what a law reads at the start of a control period.
///
/// From a plant (`flexarm_plant_sensors`, `flexarm_plant_step`) it is the
/// sample the simulator's own law would read. Without `[sensors]` (the ideal
/// loop): the true state. With `[sensors]`: `a` and `a_dot` hold the measured
/// joint angles and rates and the estimated modal coordinates and rates, the
/// gauges, the force and the contact flag are the measured ones, the tip and
/// its deflection those of the estimated coordinates.
///
/// To a controller (`flexarm_controller_step`) every field is input, passed to
/// the law unchanged. What the shipped laws read: `hamiltonian` and
/// `hamiltonian-literal` `t`, all of `a` and `a_dot`, `normal_force`,
/// `in_contact`; `hybrid`, `impedance`, `force-pi` and `pd` `t`, `a`, `a_dot`,
/// `in_contact` (and `normal_force`: `hybrid`, `force-pi`); `servo` `t` and the
/// joint angles and rates; `state-space` `t`, `a`, `a_dot` and the two gauges.
/// `tip_x`, `tip_y` and `tip_deflection` are read by none (the laws compute
/// them from `a`): they are there for the caller. Give the law the whole
/// sample the plant gave.
///
/// Layout (byte offsets, 8-byte aligned; 1096 bytes in version 1):
/// 0 `size`, 4 `version`, 8 `dof`, 12 `in_contact`, 16 `t`, 24 `tip_x`,
/// 32 `tip_y`, 40 `tip_deflection`, 48 `strain_gauge_angle`,
/// 56 `link1_strain_gauge_angle`, 64 `normal_force`, 72 `a[64]`, 584 `a_dot[64]`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FlexarmSensors {
    /// `sizeof(FlexarmSensors)`, set by the caller.
    pub size: u32,
    /// `FLEXARM_ABI_VERSION`, set by the caller.
    pub version: u32,
    /// The number d = 2 + n of coordinates in `a` and `a_dot` (the scenario's;
    /// `flexarm_scenario_info`).
    pub dof: u32,
    /// 1 when the tip touches the surface, else 0.
    pub in_contact: u32,
    /// Time, s.
    pub t: f64,
    /// Tip position in the base frame (joint 1 at the origin), m.
    pub tip_x: f64,
    /// Tip position in the base frame, m.
    pub tip_y: f64,
    /// Tip deflection of link 2 in its rotating frame, m.
    pub tip_deflection: f64,
    /// Link 2's strain-gauge deflection angle, rad.
    pub strain_gauge_angle: f64,
    /// A flexible link 1's strain-gauge deflection angle, rad (0 for a rigid link 1).
    pub link1_strain_gauge_angle: f64,
    /// Normal contact force on the tip, N (0 off the surface), under the torques
    /// held over the period that just ended.
    pub normal_force: f64,
    /// Coordinates `[theta_1, theta_2, q_1 .. q_n]` (rad, rad, m; link 1's modes
    /// first when it is flexible); the first `dof` are used.
    pub a: [f64; FLEXARM_MAX_DOF],
    /// Their rates (rad/s, rad/s, m/s); the first `dof` are used.
    pub a_dot: [f64; FLEXARM_MAX_DOF],
}

/// Two joint torques, N m: `tau[0]` at joint 1 (the shoulder), `tau[1]` at
/// joint 2 (the elbow), positive counter-clockwise.
///
/// Layout: 0 `size`, 4 `version`, 8 `tau[2]` (24 bytes in version 1).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FlexarmTorques {
    /// `sizeof(FlexarmTorques)`, set by the caller.
    pub size: u32,
    /// `FLEXARM_ABI_VERSION`, set by the caller.
    pub version: u32,
    /// `[tau_1, tau_2]`, N m.
    pub tau: [f64; 2],
}

/// What a scenario sets up (`flexarm_scenario_info`).
///
/// Layout: 0 `size`, 4 `version`, 8 `dof`, 12 `modes`, 16 `measures`,
/// 20 (padding), 24 `period`, 32 `duration`, 40 `rate_hz` (48 bytes in version 1).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FlexarmInfo {
    /// `sizeof(FlexarmInfo)`, set by the caller.
    pub size: u32,
    /// `FLEXARM_ABI_VERSION`, set by the caller.
    pub version: u32,
    /// Number of coordinates d = 2 + n.
    pub dof: u32,
    /// Number of modal coordinates n (both links).
    pub modes: u32,
    /// 1 when the scenario has `[sensors]` (the plant's sensors are measured), else 0.
    pub measures: u32,
    /// Unused, 0.
    pub reserved: u32,
    /// The control period, s (`1 / controller.rate_hz`; `sim.dt` at a rate of 0).
    pub period: f64,
    /// The run's duration, s (`sim.duration`).
    pub duration: f64,
    /// `controller.rate_hz`, Hz.
    pub rate_hz: f64,
}

/// The plant's state (`flexarm_plant_state`).
///
/// Layout: 0 `size`, 4 `version`, 8 `dof`, 12 `contact_mode`, 16 `finished`,
/// 20 `saturated`, 24 `t`, 32 `tau[2]`, 48 `tau_commanded[2]`, 64 `a[64]`,
/// 576 `a_dot[64]`, 1088 `p[64]` (1600 bytes in version 1).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FlexarmState {
    /// `sizeof(FlexarmState)`, set by the caller.
    pub size: u32,
    /// `FLEXARM_ABI_VERSION`, set by the caller.
    pub version: u32,
    /// Number of coordinates d used in the arrays.
    pub dof: u32,
    /// 0 off the surface, 1 on a rigid surface, 2 pressed into a compliant one.
    pub contact_mode: u32,
    /// 1 once the run has reached its duration, else 0.
    pub finished: u32,
    /// Bit 0 (joint 1) and bit 1 (joint 2): the last command was clipped by the
    /// actuator's current limit.
    pub saturated: u32,
    /// Simulated time, s.
    pub t: f64,
    /// The torques applied now, N m.
    pub tau: [f64; 2],
    /// The torques commanded for the current period, before the actuators, N m.
    pub tau_commanded: [f64; 2],
    /// True coordinates `[theta_1, theta_2, q_1 .. q_n]` (rad, rad, m).
    pub a: [f64; FLEXARM_MAX_DOF],
    /// True rates (rad/s, rad/s, m/s).
    pub a_dot: [f64; FLEXARM_MAX_DOF],
    /// Generalised momenta `p = M(a) a_dot` (the integrated state with `a`).
    pub p: [f64; FLEXARM_MAX_DOF],
}

impl FlexarmSensors {
    /// An empty sample with its header set.
    pub fn new() -> Self {
        Self {
            size: std::mem::size_of::<Self>() as u32,
            version: FLEXARM_ABI_VERSION,
            dof: 0,
            in_contact: 0,
            t: 0.0,
            tip_x: 0.0,
            tip_y: 0.0,
            tip_deflection: 0.0,
            strain_gauge_angle: 0.0,
            link1_strain_gauge_angle: 0.0,
            normal_force: 0.0,
            a: [0.0; FLEXARM_MAX_DOF],
            a_dot: [0.0; FLEXARM_MAX_DOF],
        }
    }

    /// The sample of a reading (d <= `FLEXARM_MAX_DOF`, checked when the
    /// plant is built), header set.
    pub(crate) fn from_reading(r: &SensorReading) -> Self {
        let mut s = Self::new();
        let d = r.a.len();
        s.dof = d as u32;
        s.in_contact = r.in_contact as u32;
        s.t = r.t;
        [s.tip_x, s.tip_y] = r.tip;
        s.tip_deflection = r.tip_deflection;
        s.strain_gauge_angle = r.strain_gauge_angle;
        s.link1_strain_gauge_angle = r.link1_strain_gauge_angle;
        s.normal_force = r.normal_force;
        s.a[..d].copy_from_slice(&r.a);
        s.a_dot[..d].copy_from_slice(&r.a_dot);
        s
    }

    /// The core's sample of these values (checked by the caller), as the
    /// simulator hands it to its law: every field as given, nothing recomputed.
    pub(crate) fn as_core(&self) -> Sensors<'_> {
        let d = self.dof as usize;
        Sensors {
            t: self.t,
            a: &self.a[..d],
            a_dot: &self.a_dot[..d],
            tip: [self.tip_x, self.tip_y],
            tip_deflection: self.tip_deflection,
            strain_gauge_angle: self.strain_gauge_angle,
            link1_strain_gauge_angle: self.link1_strain_gauge_angle,
            normal_force: self.normal_force,
            in_contact: self.in_contact != 0,
        }
    }
}

impl Default for FlexarmSensors {
    fn default() -> Self {
        Self::new()
    }
}

impl FlexarmTorques {
    /// Torques `tau` with the header set.
    pub fn new(tau: [f64; 2]) -> Self {
        Self { size: std::mem::size_of::<Self>() as u32, version: FLEXARM_ABI_VERSION, tau }
    }
}

impl Default for FlexarmTorques {
    fn default() -> Self {
        Self::new([0.0; 2])
    }
}

/// The structs with a `size`/`version` header.
pub(crate) trait Versioned {
    /// The C name, for messages.
    const NAME: &'static str;
}

impl Versioned for FlexarmSensors {
    const NAME: &'static str = "FlexarmSensors";
}
impl Versioned for FlexarmTorques {
    const NAME: &'static str = "FlexarmTorques";
}
impl Versioned for FlexarmInfo {
    const NAME: &'static str = "FlexarmInfo";
}
impl Versioned for FlexarmState {
    const NAME: &'static str = "FlexarmState";
}
