//! The `[controller]` table: which law (`kind`), the keys every law shares, and
//! one field per law that has a table of its own. Each law's table is the type
//! that law uses, defined in the law's file with its defaults and checks
//! ([`Settings`]); this file lists them.
//!
//! Adding a law with its own table touches, here: its variant of
//! [`ControllerKind`], its field of [`ControllerSettings`] and one line of
//! [`ControllerSettings::validate`]; then one arm of [`super::registry`].

use super::composite::CompositeSettings;
use super::force_pi::ForcePiSettings;
use super::hybrid::HybridSettings;
use super::impedance::ImpedanceSettings;
use super::pd::PdSettings;
use super::servo::ServoSettings;
use super::state_space::StateSpaceSettings;
use super::{mu_from_form_with, LambdaForm};
use crate::constraint::Surface;
use crate::error::ScenarioError;
use crate::model::Model;
use crate::names::named_enum;
use crate::scenario::file::ShapeKind;
use crate::scenario::{table, table_opt, Settings, Validator, EXTERNAL_NEEDS_RATE, MAX_REFERENCE, MAX_SURFACE_ERROR};
use serde::{Deserialize, Serialize};

named_enum! {
    /// The law in the loop (`controller.kind`), docs/controller.md.
    pub enum ControllerKind {
        /// Zero torque; the run has no control periods.
        None = "none",
        /// The realisable Hamiltonian law ([`super::Realisable`], on other surfaces
        /// [`super::RealisableSurface`]).
        Hamiltonian = "hamiltonian",
        /// The paper's printed law rebuilt ([`super::Literal`]).
        HamiltonianLiteral = "hamiltonian-literal",
        /// Torques from the caller ([`super::External`]).
        External = "external",
        /// Hybrid position/force control ([`super::Hybrid`]).
        Hybrid = "hybrid",
        /// The composite hybrid law: hybrid plus deflection-rate feedback
        /// ([`super::Composite`]).
        Composite = "composite",
        /// Impedance control ([`super::Impedance`]).
        Impedance = "impedance",
        /// Explicit PI force control ([`super::ForcePi`]).
        ForcePi = "force-pi",
        /// Joint PD with gravity compensation ([`super::Pd`]).
        Pd = "pd",
        /// A stiff joint servo along an angle file ([`super::Servo`]).
        Servo = "servo",
        /// A discrete state-space law on named signals ([`super::StateSpace`]).
        StateSpace = "state-space",
        /// A joint PD that exists only for the test of docs/extending.md
        /// ([`super::test_pd::TestPd`], cargo feature `test-law`).
        @cfg(feature = "test-law") TestPd = "test-pd",
    }
}

impl ControllerKind {
    /// The Hamiltonian laws (`hamiltonian`, `hamiltonian-literal`): written for a
    /// rigid link 1 and a surface, their multiplier set point optionally given as
    /// `lambda_desired`.
    pub fn is_hamiltonian(self) -> bool {
        matches!(self, Self::Hamiltonian | Self::HamiltonianLiteral)
    }

    /// The laws that press on a surface and need one.
    pub fn needs_surface(self) -> bool {
        #[cfg(feature = "test-law")]
        if self == Self::TestPd {
            return false;
        }
        !matches!(self, Self::None | Self::External | Self::Servo | Self::StateSpace)
    }
}

named_enum! {
    /// The elbow branch of the joint constraint (`controller.elbow`).
    pub enum ElbowSetting {
        /// The sign of the initial theta2 (positive when it is 0).
        Auto = "auto",
        /// theta2 > 0.
        Positive = "positive",
        /// theta2 < 0.
        Negative = "negative",
    }
}

impl ElbowSetting {
    /// The branch's sign, +1 or -1, for an initial elbow angle `theta2` (rad).
    pub fn branch(self, theta2: f64) -> f64 {
        match self {
            Self::Negative => -1.0,
            Self::Positive => 1.0,
            Self::Auto if theta2 < 0.0 => -1.0,
            Self::Auto => 1.0,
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

/// The `[controller]` table: the law and its settings.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// The law.
    pub kind: ControllerKind,
    /// Sample rate of the zero-order hold, Hz (0: continuous).
    pub rate_hz: f64,
    /// Force-loop gains (paper k_i).
    pub ki: Vec<f64>,
    /// Position-loop gains (paper k_p).
    pub kp: Vec<f64>,
    /// The Hamiltonian laws' multiplier set point `[lambda1*, lambda2*]` in
    /// `lambda_form`, an explicit override of `force_desired` (absent: they press
    /// with `force_desired`). The other laws do not read it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_desired: Option<Vec<f64>>,
    /// What the multipliers mean, in `lambda_desired` and in the log.
    pub lambda_form: LambdaForm,
    /// Reference of theta1 (the circle about joint 1).
    #[serde(deserialize_with = "table")]
    pub theta1_desired: Ramp,
    /// Tangential reference as an arc length (every other surface).
    #[serde(deserialize_with = "table")]
    pub arc_length_desired: ArcRamp,
    /// Elbow branch of the joint constraint.
    pub elbow: ElbowSetting,
    /// Approach phase: how far past the surface the approach aims the tip, m, so
    /// that it touches in finite time.
    pub approach_margin: f64,
    /// Gain of the slow integral of the contact-force error (realisable
    /// controller), 1/s: the integral state is in N m s.
    pub force_integral_gain: f64,
    /// Damping on joint 2 in contact (realisable controller), N m s/rad.
    pub joint2_damping: f64,
    /// Cut-off of the low-pass filter on the joint rates of the damping terms
    /// (realisable controller), Hz; 0 = no filter (and none in continuous time).
    pub velocity_filter_hz: f64,
    /// The set normal force, N (>= 0 presses the tip on the surface): what every
    /// law that presses is asked for (the Hamiltonian laws unless `lambda_desired`
    /// overrides it).
    pub force_desired: f64,
    /// Error of the surface the controllers know, m: they are given the plant's
    /// surface moved by this distance along its outward normal (a circle's radius
    /// plus it, a line's point plus it times the normal); the plant keeps the true
    /// one. 0: the controllers know the surface exactly.
    pub surface_error: f64,
    // The laws' own tables.
    /// Settings of `kind = "hybrid"`.
    #[serde(deserialize_with = "table")]
    pub hybrid: HybridSettings,
    /// Settings of `kind = "composite"`'s fast correction (its slow law's are
    /// `hybrid`). Written only when not the defaults, so that a scenario without
    /// the table (and the scenario every log carries) reads as before the law.
    #[serde(skip_serializing_if = "CompositeSettings::is_default", deserialize_with = "table")]
    pub composite: CompositeSettings,
    /// Settings of `kind = "impedance"`.
    #[serde(deserialize_with = "table")]
    pub impedance: ImpedanceSettings,
    /// Settings of `kind = "force-pi"`.
    #[serde(deserialize_with = "table")]
    pub force_pi: ForcePiSettings,
    /// Settings of `kind = "pd"`.
    #[serde(deserialize_with = "table")]
    pub pd: PdSettings,
    /// Settings of `kind = "servo"` (required by it; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "table_opt")]
    pub servo: Option<ServoSettings>,
    /// Settings of `kind = "state-space"` (required by it; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "table_opt")]
    pub state_space: Option<StateSpaceSettings>,
    /// Settings of `kind = "test-pd"` (cargo feature `test-law`).
    #[cfg(feature = "test-law")]
    #[serde(deserialize_with = "table")]
    pub test_pd: super::test_pd::TestPdSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            kind: ControllerKind::None,
            rate_hz: 1000.0,
            ki: vec![5.0; 4],
            kp: vec![5.0; 4],
            lambda_desired: None,
            lambda_form: LambdaForm::Joint,
            theta1_desired: Ramp::default(),
            arc_length_desired: ArcRamp::default(),
            elbow: ElbowSetting::Auto,
            approach_margin: 0.01,
            force_integral_gain: 1.0,
            joint2_damping: 0.1,
            velocity_filter_hz: 50.0,
            force_desired: 1.0,
            surface_error: 0.0,
            hybrid: HybridSettings::default(),
            composite: CompositeSettings::default(),
            impedance: ImpedanceSettings::default(),
            force_pi: ForcePiSettings::default(),
            pd: PdSettings::default(),
            servo: None,
            state_space: None,
            #[cfg(feature = "test-law")]
            test_pd: Default::default(),
        }
    }
}

impl ControllerSettings {
    /// The cut-off of the realisable laws' joint-rate filter, Hz:
    /// `velocity_filter_hz` for a sampled law; 0 (no filter) in continuous time
    /// (`rate_hz = 0`), where there is nothing to alias.
    #[inline]
    pub fn rate_filter_hz(&self) -> f64 {
        if self.rate_hz > 0.0 {
            self.velocity_filter_hz
        } else {
            0.0
        }
    }

    /// The Hamiltonian laws' set normal force mu* on the circle about joint 1, N,
    /// where `dg/dtheta2 = g_theta2()`: with `lambda_desired`, its lambda1* in
    /// `lambda_form` as a force ([`mu_from_form_with`]); without it,
    /// `force_desired` (and `g_theta2` is not evaluated).
    #[inline]
    pub fn normal_force_desired(&self, g_theta2: impl FnOnce() -> f64) -> f64 {
        match &self.lambda_desired {
            Some(l) => mu_from_form_with(self.lambda_form, g_theta2(), l[0]),
            None => self.force_desired,
        }
    }

    /// The same on any other surface, where the multiplier is the normal force (a
    /// `lambda_desired` there is in the Cartesian form): lambda1*, or
    /// `force_desired`, N.
    #[inline]
    pub fn normal_force_desired_off_centre(&self) -> f64 {
        self.lambda_desired.as_ref().map_or(self.force_desired, |l| l[0])
    }

    /// The Hamiltonian laws' desired multipliers `[lambda1*, lambda2*]` for the log,
    /// in `lambda_form` at `a`: `lambda_desired` as given, or `force_desired` in the
    /// form ([`super::lambda_in_form`]) and 0.
    pub fn multipliers_desired(&self, surface: &Surface, model: &Model, a: &[f64]) -> [f64; 2] {
        match &self.lambda_desired {
            Some(l) => [l[0], l[1]],
            None => [super::lambda_in_form(self.lambda_form, surface, model, a, self.force_desired), 0.0],
        }
    }

    /// Checks that need the model: on a surface other than the circle about
    /// joint 1, the Hamiltonian law's arc-length reference must stay in the arm's
    /// reach over the run ([`super::realisable_surface::check_reference`]); `a` is
    /// the initial state.
    pub fn validate_with_model(&self, v: &Validator, model: &Model, a: &[f64]) -> Result<(), ScenarioError> {
        let file = v.file();
        let Some(surface) = file.surface.surface() else { return Ok(()) };
        if self.kind != ControllerKind::Hamiltonian || surface.centred().is_some() {
            return Ok(());
        }
        let offset = self.arc_length_desired.offset.unwrap_or_else(|| surface.arc_length(model.tip_position(a)));
        super::realisable_surface::check_reference(v, model, &surface, offset, self.arc_length_desired.rate, file.sim.duration)
    }
}

/// Checks an optional law table: as given, or an error at `controller.kind` when
/// the selected law needs it and it is absent (`keys` names what it holds).
fn required_table<T: Settings>(
    v: &Validator,
    name: &str,
    table: &Option<T>,
    law: ControllerKind,
    selected: ControllerKind,
    keys: &str,
) -> Result<(), ScenarioError> {
    match table {
        Some(t) => t.validate(&v.scope(name), law == selected),
        None if law == selected => Err(v.err("kind", format!("\"{law}\" needs a [controller.{name}] table with {keys}"))),
        None => Ok(()),
    }
}

impl Settings for ControllerSettings {
    /// The common keys, each law's table (whether its law is selected or not),
    /// and what the selected law needs of the surface.
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        use ControllerKind as K;
        let kind = self.kind;
        v.non_negative("rate_hz", self.rate_hz)?;
        if kind == K::External && self.rate_hz == 0.0 {
            return Err(v.err("rate_hz", EXTERNAL_NEEDS_RATE));
        }
        v.gains("ki", &self.ki, 4, "one gain per constraint function")?;
        v.gains("kp", &self.kp, 4, "one gain per constraint function")?;
        if let Some(l) = &self.lambda_desired {
            v.length("lambda_desired", l, 2, "lambda1*, lambda2*")?;
        }
        // The reference: beyond 1e3 rad (160 turns) or 1e3 rad/s it is a units
        // mistake, and the controller's torques make the closed loop too stiff to
        // integrate in any useful time (found by the property test: 2^40 rad took
        // 20 s a period).
        for (key, x, unit) in [
            ("theta1_desired.offset", self.theta1_desired.offset, "rad"),
            ("theta1_desired.rate", self.theta1_desired.rate, "rad/s"),
            ("arc_length_desired.offset", self.arc_length_desired.offset.unwrap_or(0.0), "m"),
            ("arc_length_desired.rate", self.arc_length_desired.rate, "m/s"),
        ] {
            if !(x.is_finite() && x.abs() <= MAX_REFERENCE) {
                return Err(v.err(key, format!("must be a finite number in -{MAX_REFERENCE:e}..={MAX_REFERENCE:e} {unit}, found {x}")));
            }
        }
        crate::non_negative_fields!(v, self, approach_margin, force_integral_gain, joint2_damping, velocity_filter_hz, force_desired)?;
        // A believed-surface error of a tenth of a metre or more is not an error of
        // the surface's position but another surface.
        let e = self.surface_error;
        if !(e.is_finite() && e.abs() < MAX_SURFACE_ERROR) {
            return Err(v.err("surface_error", format!("must be a finite distance with |e| < {MAX_SURFACE_ERROR} m, found {e}")));
        }
        let sf = &v.file().surface;
        if sf.shape == ShapeKind::Circle && sf.radius + e <= 0.0 {
            return Err(v.err(
                "surface_error",
                format!("the believed circle's radius surface.radius + surface_error must be > 0, found {} m", sf.radius + e),
            ));
        }

        // The laws' own tables.
        self.hybrid.validate(&v.scope("hybrid"), matches!(kind, K::Hybrid | K::Composite))?;
        self.composite.validate(&v.scope("composite"), kind == K::Composite)?;
        self.impedance.validate(&v.scope("impedance"), kind == K::Impedance)?;
        self.force_pi.validate(&v.scope("force_pi"), kind == K::ForcePi)?;
        self.pd.validate(&v.scope("pd"), kind == K::Pd)?;
        required_table(v, "servo", &self.servo, K::Servo, kind, "reference (an angle file), stiffness and damping")?;
        required_table(v, "state_space", &self.state_space, K::StateSpace, kind, "a, b, c, d, inputs, joints")?;
        #[cfg(feature = "test-law")]
        self.test_pd.validate(&v.scope("test_pd"), kind == K::TestPd)?;

        // What the selected law needs of the surface.
        let Some(surface) = sf.surface() else {
            if kind.needs_surface() {
                return Err(v.err(
                    "kind",
                    format!("\"{kind}\" needs a surface: set surface.shape = \"circle\" (or controller.kind = \"none\")"),
                ));
            }
            return Ok(());
        };
        if surface.centred().is_none() {
            if kind == K::HamiltonianLiteral {
                let why = "the printed law (eq. 13-49) is written for the circle about joint 1, through the elbow \
                           constraint theta2 = acos z; it runs there only (surface.shape = \"circle\", center = [0, 0])";
                return Err(v.err("kind", format!("\"{kind}\": {why}; this surface is a {}", surface.describe())));
            }
            if kind == K::Hamiltonian && self.lambda_desired.is_some() && self.lambda_form == LambdaForm::Joint {
                return Err(v.err(
                    "lambda_form",
                    format!(
                        "must be \"cartesian\" on this surface (a {}): the joint form, the multiplier of the paper's \
                         Phi1 = theta2 - acos z in N m, exists only for the circle about joint 1; with \"cartesian\", \
                         lambda_desired[0] is the normal force in N",
                        surface.describe()
                    ),
                ));
            }
        }
        Ok(())
    }
}
