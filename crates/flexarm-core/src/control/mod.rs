//! Stage `control`: from a sensor sample to two joint torques.
//!
//! Every law implements one interface, [`Controller`]. The simulator and the plant
//! know only that interface: at the start of each control period the simulator
//! hands the law a [`Sensors`] sample and the model (read-only) and holds the two
//! torques it returns over the period (zero-order hold). A law reports, for the log,
//! its references, desired multipliers and phase ([`Report`]); a law without them
//! keeps the defaults.
//!
//! The laws shipped, one file each, built from a scenario by [`registry`]:
//!
//! - `none` ([`zero::ZeroTorque`]): zero torque.
//! - `hamiltonian` ([`realisable::Realisable`]), the default controller: the
//!   paper's references, gains, multiplier set point and error dynamics, realised
//!   with joint torques alone (docs/controller.md); on any other surface
//!   ([`realisable_surface::RealisableSurface`]) the same structure on the gap
//!   `g(tip(a))` with an arc-length reference.
//! - `hamiltonian-literal` ([`literal::Literal`]): eq. 22-49 rebuilt from their
//!   definitions over the whole phase space; kept to show that it does not
//!   stabilise the physical plant.
//! - `external` ([`external::External`]): torques from the caller, one pair per
//!   control period (a torque file on the command line, `step(tau)` in Python).
//! - the baseline force controllers, collocated, on one shared task ([`task`]):
//!   `hybrid` ([`hybrid::Hybrid`], hybrid position/force control in operational
//!   space), `composite` ([`composite::Composite`], the hybrid law plus
//!   deflection-rate feedback through the joints, Siciliano and Book 1988), `impedance` ([`impedance::Impedance`], Hogan's stiffness form, no
//!   force sensor), `force-pi` ([`force_pi::ForcePi`], explicit PI force control)
//!   and `pd` ([`pd::Pd`], joint PD with gravity compensation).
//!
//! - `servo` ([`servo::Servo`]): a stiff joint PD along a prescribed angle
//!   history (an angle file), to replay measured joint motion.
//! - `state-space` ([`state_space::StateSpace`]): a general discrete state-space
//!   controller on named sensor signals (the rig's LQR, LQG and H-infinity laws),
//!   its outputs currents through the `[actuator]` or torques.
//!
//! - a residual on any of these ([`residual::Residual`],
//!   [`Simulator::with_residual`](crate::sim::Simulator::with_residual)): the
//!   law's torques plus torques from the caller for the same period (residual
//!   reinforcement learning; the Gymnasium environment's default action).
//!
//! A law of the user's own plugs in through
//! [`Simulator::with_controller`](crate::sim::Simulator::with_controller)
//! (`examples/custom_controller.rs`). Adding a shipped law touches its own file
//! (the law, and its settings type with their defaults and checks,
//! [`crate::scenario::Settings`]), this file (`pub mod`), [`settings`] (the
//! variant of [`ControllerKind`] with its name, the field of
//! [`ControllerSettings`] that holds its table, and the line that checks it) and one
//! arm of [`registry`], nothing else: the scenario parser, the simulator and the
//! analysis know the laws through these.

pub mod composite;
pub mod external;
pub mod force_pi;
pub mod hybrid;
pub mod impedance;
pub mod literal;
pub mod pd;
pub mod realisable;
pub mod realisable_surface;
pub mod registry;
pub mod residual;
pub mod servo;
pub mod settings;
pub mod state_space;
pub mod task;
#[cfg(feature = "test-law")]
pub mod test_pd;
pub mod zero;

use crate::constraint::{CentredCircle, JointConstraint, Surface};
use crate::error::Error;
use crate::model::Model;
use crate::names::named_enum;
use std::any::Any;
use std::fmt::Debug;

pub use composite::Composite;
pub use external::External;
pub use force_pi::ForcePi;
pub use hybrid::Hybrid;
pub use impedance::Impedance;
pub use literal::Literal;
pub use pd::Pd;
pub use realisable::Realisable;
pub use realisable_surface::RealisableSurface;
pub use residual::Residual;
pub use servo::Servo;
pub use settings::{ArcRamp, ControllerKind, ControllerSettings, ElbowSetting, Ramp};
pub use state_space::StateSpace;
pub use zero::ZeroTorque;

/// One sensor sample: what a law sees at the start of a control period. Every
/// quantity is the plant's true value at the sample instant (no sensor noise).
#[derive(Clone, Copy, Debug)]
pub struct Sensors<'a> {
    /// Time, s.
    pub t: f64,
    /// Coordinates `a = [theta1, theta2, q1..qn]` (rad, rad, m), length d = 2 + n.
    pub a: &'a [f64],
    /// Velocities `a_dot` (rad/s, rad/s, m/s), length d.
    pub a_dot: &'a [f64],
    /// Tip position `[X, Y]` in the base frame (joint 1 at the origin), m.
    pub tip: [f64; 2],
    /// Tip deflection `dE = delta(l2)` in link 2's rotating frame, m.
    pub tip_deflection: f64,
    /// Strain-gauge deflection angle of link 2, `((l2 - x_g) / 3) delta''(x_g)`, rad
    /// ([`crate::Model::strain_gauge_angle`]; unfiltered).
    pub strain_gauge_angle: f64,
    /// Strain-gauge deflection angle of a flexible link 1, `((l1 - x_g1) / 3)
    /// w1''(x_g1)`, rad ([`crate::Model::link1_strain_gauge_angle`]; 0 for a rigid
    /// link 1; unfiltered).
    pub link1_strain_gauge_angle: f64,
    /// Normal contact force on the tip, N (>= 0 pushes the tip out of the surface;
    /// 0 off the surface), under the torques held over the period that just ended.
    pub normal_force: f64,
    /// The tip touches the surface.
    pub in_contact: bool,
}

impl<'a> Sensors<'a> {
    /// The sample at time `t` of the state `(a, a_dot)` of `model` (the tip, its
    /// deflection and the gauges computed from `a`), with the normal force and
    /// contact given.
    // Always inlined: the simulator's sample of every control period is built
    // here, and out of line it costs the paper case 0.3 % (callgrind).
    #[inline(always)]
    pub fn at(model: &Model, t: f64, a: &'a [f64], a_dot: &'a [f64], normal_force: f64, in_contact: bool) -> Self {
        Sensors {
            t,
            a,
            a_dot,
            tip: model.tip_position(a),
            tip_deflection: model.tip_deflection(a),
            strain_gauge_angle: model.strain_gauge_angle(a),
            link1_strain_gauge_angle: model.link1_strain_gauge_angle(a),
            normal_force,
            in_contact,
        }
    }

    /// Joint angles `[theta1, theta2]`, rad.
    #[inline]
    pub fn theta(&self) -> [f64; 2] {
        [self.a[0], self.a[1]]
    }

    /// Joint rates `[theta1_dot, theta2_dot]`, rad/s.
    #[inline]
    pub fn theta_dot(&self) -> [f64; 2] {
        [self.a_dot[0], self.a_dot[1]]
    }

    /// Modal coordinates, m, length n: link 1's (when flexible), then link 2's.
    #[inline]
    pub fn q(&self) -> &[f64] {
        &self.a[2..]
    }

    /// Modal rates, m/s, length n: link 1's (when flexible), then link 2's.
    #[inline]
    pub fn q_dot(&self) -> &[f64] {
        &self.a_dot[2..]
    }
}

/// The phase of a law at a logged instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phase {
    /// The law has no phases (zero torque, external torques, a user's law).
    #[default]
    Free,
    /// Steering the tip onto the surface (before first touch).
    Approach,
    /// Force and position control on the surface (after first touch).
    Contact,
}

impl Phase {
    /// The name written to logs: "free", "approach" or "contact".
    pub fn name(self) -> &'static str {
        match self {
            Phase::Free => "free",
            Phase::Approach => "approach",
            Phase::Contact => "contact",
        }
    }
}

/// What a law tells the log at an instant, beside its torques.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// Desired joint angles `[theta1*, theta2*]`, rad (zeros: no references).
    pub theta_desired: [f64; 2],
    /// Desired multipliers `[lambda1*, lambda2*]` in `lambda_form` (zeros: none).
    pub lambda_desired: [f64; 2],
    /// The form in which the log writes the measured and desired multipliers.
    pub lambda_form: LambdaForm,
    /// The law's phase.
    pub phase: Phase,
    /// The normal force the law is asked to press with at this instant, N: its
    /// set point (a ramped one as ramped); NaN for a law with none (zero torque,
    /// external torques, a servo, a state-space law, a user's law by default).
    /// The metrics judge the normal force against it.
    pub force_desired: f64,
}

impl Default for Report {
    fn default() -> Self {
        Self {
            theta_desired: [0.0; 2],
            lambda_desired: [0.0; 2],
            lambda_form: LambdaForm::Joint,
            phase: Phase::Free,
            force_desired: f64::NAN,
        }
    }
}

/// A control law: reads a sensor sample and the model, returns two joint torques
/// (N m) to hold over the coming control period.
///
/// `Send + Sync` so that a simulator can run on another thread (and Python can
/// release its lock around it); `Clone` (through [`ControllerClone`], implemented
/// for every `Clone` law) so that a simulator can be copied and reset.
///
/// The hot path: `sample` is called once per control period and should not
/// allocate (the shipped laws do not: tests/alloc.rs).
pub trait Controller: ControllerClone + Debug + Send + Sync + 'static {
    /// The law's name, for messages ("hamiltonian", "external", ...).
    fn name(&self) -> &str;

    /// Advances the law's own state (phase, integrators, filters) to the sample `s`
    /// of a period `dt` s long and returns the torques `[tau1, tau2]`, N m, held
    /// over that period.
    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error>;

    /// Whether the law can be evaluated in continuous time (`controller.rate_hz =
    /// 0`): then [`Controller::continuous_torque`] is called at every evaluation of
    /// the plant. False by default: a sampled law only.
    fn continuous(&self) -> bool {
        false
    }

    /// The torques at the state of `s` with the law's current state, changing no
    /// state (continuous time). Only called when [`Controller::continuous`].
    fn continuous_torque(&mut self, _model: &Model, _s: &Sensors) -> Result<[f64; 2], Error> {
        Err(Error::InvalidArgument(format!("the {} law has no continuous-time form", self.name())))
    }

    /// What the log shows at time `t` and coordinates `a` (length d): references,
    /// desired multipliers and phase. Defaults for a law without them.
    fn report(&self, _model: &Model, _t: f64, _a: &[f64]) -> Report {
        Report::default()
    }

    /// Whether the law takes its torques from the caller ([`Controller::command`]).
    fn takes_commands(&self) -> bool {
        false
    }

    /// Torques `[tau1, tau2]` (N m) from the caller for the coming period. A law
    /// that computes its own refuses them.
    fn command(&mut self, _tau: [f64; 2]) -> Result<(), Error> {
        Err(Error::InvalidArgument(format!("the {} law computes its own torques: it takes none from the caller", self.name())))
    }

    /// Whether a torque from [`Controller::command`] waits for the coming period.
    fn has_command(&self) -> bool {
        false
    }

    /// The law's own continuous state, for the linearised loop
    /// ([`crate::analysis::sampled_map`]): the integrators and filters it carries
    /// from one sample to the next, by name (with units) and value. Discrete state
    /// (the phase, a latched touch time) is not in it: the linearisation holds it.
    /// Empty by default: a law with hidden state that does not list it here is
    /// linearised as if that state were held at its current value.
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Sets the state [`Controller::internal_state`] lists, in its order (length
    /// as listed). The default accepts only an empty state.
    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        if x.is_empty() {
            Ok(())
        } else {
            Err(Error::InvalidArgument(format!("the {} law lists no internal state, got {} values", self.name(), x.len())))
        }
    }

    /// How many states the law's continuous-time form integrates in contact (its
    /// integrators, whose rates [`Controller::contact_state_rates`] gives), for
    /// the continuous-time loop on the contact manifold
    /// ([`crate::analysis::ContactLoop`]). 0 by default.
    fn contact_states(&self) -> usize {
        0
    }

    /// Sets those states (length [`Controller::contact_states`]).
    fn set_contact_states(&mut self, w: &[f64]) -> Result<(), Error> {
        check_internal_state(self.name(), w, self.contact_states())
    }

    /// Their rates in contact at the sample `s` (whose `normal_force` is the
    /// plant's), into `rates` (length [`Controller::contact_states`]).
    fn contact_state_rates(&mut self, _model: &Model, _s: &Sensors, rates: &mut [f64]) -> Result<(), Error> {
        check_internal_state(self.name(), rates, 0)
    }

    /// For a law whose torques are another law's plus the caller's (a residual,
    /// [`Residual`]): the other law's torques at the last sample, N m. `None` for
    /// every other law.
    fn base_torque(&self) -> Option<[f64; 2]> {
        None
    }
}

/// Checks that `x` has the `n` values a law's internal state has.
pub(crate) fn check_internal_state(name: &str, x: &[f64], n: usize) -> Result<(), Error> {
    if x.len() != n {
        return Err(Error::InvalidArgument(format!("the {name} law has {n} internal state values, got {}", x.len())));
    }
    if let Some(v) = x.iter().find(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!("the {name} law's internal state must be finite, got {v}")));
    }
    Ok(())
}

/// Copying and inspecting a boxed law; implemented for every `Clone` law.
pub trait ControllerClone {
    /// A boxed copy of the law, its state included.
    fn clone_box(&self) -> Box<dyn Controller>;
    /// The law as `Any`, to reach its own type (`downcast_ref::<Realisable>()`):
    /// for a caller that built the law itself; the simulator and the analysis use
    /// the [`Controller`] interface only.
    fn as_any(&self) -> &dyn Any;
    /// The law as mutable `Any`.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: Controller + Clone> ControllerClone for T {
    fn clone_box(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

impl Clone for Box<dyn Controller> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

named_enum! {
    /// What `lambda_desired` (and the logged `lambda`) means (`controller.lambda_form`).
    pub enum LambdaForm {
        /// The multiplier of `Phi1 = theta2 - acos z` (N m), the paper's.
        Joint = "joint",
        /// The multiplier of the gap (N): the normal force.
        Cartesian = "cartesian",
    }
}

/// The log's report of a Hamiltonian law at `a` on `surface` (the laws' own):
/// its references, its desired multipliers in its form
/// ([`ControllerSettings::multipliers_desired`]), its phase and its set normal
/// force (N).
pub fn hamiltonian_report(
    settings: &ControllerSettings,
    surface: &Surface,
    model: &Model,
    a: &[f64],
    theta_desired: [f64; 2],
    phase: ControlPhase,
    force_desired: f64,
) -> Report {
    Report {
        theta_desired,
        lambda_desired: settings.multipliers_desired(surface, model, a),
        lambda_form: settings.lambda_form,
        phase: phase.into(),
        force_desired,
    }
}

/// The normal force a Hamiltonian law on the circle about joint 1 is asked for
/// before it presses, N ([`ControllerSettings::normal_force_desired`] at the
/// undeformed arm with the elbow on the surface: a joint-form set point means a
/// force only on the surface): what the law logs in its approach. In contact it logs
/// the set force it presses with, evaluated at each sample.
pub fn hamiltonian_nominal_force(settings: &ControllerSettings, constraint: &JointConstraint, model: &Model) -> f64 {
    let surface = constraint.surface;
    settings.normal_force_desired(|| {
        let (th2, _) = constraint.elbow_angle_at_radius(model, surface.radius, 0.0, 0.0);
        let (s2, c2) = th2.sin_cos();
        surface.gap_terms_trig(model, s2, c2, 0.0, 0.0).g_theta2
    })
}

/// Multipliers in the scenario's form from the Cartesian one `mu` (the normal
/// force, N) at `a`. The joint form exists on the circle about joint 1 only;
/// elsewhere the multiplier is the Cartesian one whatever the form.
pub fn lambda_in_form(form: LambdaForm, surface: &Surface, model: &Model, a: &[f64], mu: f64) -> f64 {
    match (form, surface.centred()) {
        (LambdaForm::Joint, Some(c)) => c.joint_multiplier(model, a, mu),
        _ => mu,
    }
}

/// The Cartesian multiplier (the normal force, N) of `lambda1` given in `form` at `a`.
pub fn mu_from_form(form: LambdaForm, surface: &CentredCircle, model: &Model, a: &[f64], lambda1: f64) -> f64 {
    mu_from_form_with(form, surface.gap_elbow_derivative(model, a), lambda1)
}

/// [`mu_from_form`] from `dg/dtheta2` ([`CentredCircle::gap_elbow_derivative`]) at `a`.
pub fn mu_from_form_with(form: LambdaForm, g_theta2: f64, lambda1: f64) -> f64 {
    match form {
        LambdaForm::Joint => {
            let k = g_theta2.abs();
            if k > 0.0 {
                lambda1 / k
            } else {
                0.0
            }
        }
        LambdaForm::Cartesian => lambda1,
    }
}

/// The phase of the Hamiltonian laws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlPhase {
    /// Before the first touch.
    Approach,
    /// From the first touch on (latched).
    Contact,
}

impl From<ControlPhase> for Phase {
    fn from(p: ControlPhase) -> Self {
        match p {
            ControlPhase::Approach => Phase::Approach,
            ControlPhase::Contact => Phase::Contact,
        }
    }
}

/// The references `[theta1*, theta2*]` shared by the Hamiltonian laws: theta1* =
/// offset + rate t; theta2* the elbow on the surface for the measured deflection
/// (`acos z(dE)`), in the approach on the circle `approach_margin` past it, clamped
/// to the reachable range.
#[inline]
pub fn references(
    config: &ControllerSettings,
    constraint: &JointConstraint,
    phase: ControlPhase,
    model: &Model,
    t: f64,
    a: &[f64],
) -> [f64; 2] {
    let surface = constraint.surface;
    let radius = match phase {
        ControlPhase::Approach => surface.radius - surface.side.sign() * config.approach_margin,
        ControlPhase::Contact => surface.radius,
    };
    let de = model.tip_deflection(a);
    // Where the circle is out of reach for this deflection, the nearest reachable
    // elbow (the tip's axial shortening too, with arm.link2.axial_shortening).
    let (th2, _) = constraint.elbow_angle_at_length(model, radius, de, model.tip_axis_length(a));
    [config.theta1_desired.offset + config.theta1_desired.rate * t, th2]
}
