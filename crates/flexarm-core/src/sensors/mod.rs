//! Stage `sensors`: what stands between the plant and the law. The sensor chains
//! turn the true sample into the measured one, a shared estimator turns the
//! measured gauges into modal coordinates, and the actuator chain turns the law's
//! commanded torque into the applied one (docs/scenario.md, `[sensors]` and
//! `[actuator]`; docs/controller.md, "What each law sees").
//!
//! The settings types are the scenario's `[sensors]` table as written; they
//! check themselves ([`Settings`]) and are embedded in the compiled experiment as
//! `Option<SensorSettings>` (absent: the ideal sensors, the paper's case to the
//! bit). Every element's default is the identity.

pub mod actuator;
pub mod chain;
pub mod filter;

pub use actuator::{ActuatorChain, TorqueProfile};
pub use chain::{Measured, ModalEstimator, SensorChain};

use crate::error::ScenarioError;
use crate::names::named_enum;
use crate::scenario::{table, Settings, Validator};
use serde::{Deserialize, Serialize};

/// Longest delay of a sensor or of the actuators, in control periods.
pub const MAX_DELAY_PERIODS: i64 = 10_000;

/// `[sensors]`: one seed for every noise source and a table per signal.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSettings {
    /// Seed of every noise source (each source draws from its own stream derived
    /// from the seed and its name): same seed, same run to the bit. >= 0.
    #[serde(default)]
    pub seed: i64,
    /// The hub encoders.
    #[serde(default, deserialize_with = "table")]
    pub joint_angle: JointAngleSensor,
    /// The joint rates the law reads.
    #[serde(default, deserialize_with = "table")]
    pub joint_rate: JointRateSensor,
    /// Link 2's strain gauge (and link 1's where link 1 is flexible).
    #[serde(default, deserialize_with = "table")]
    pub strain_gauge: GaugeSensor,
    /// The tip force sensor.
    #[serde(default, deserialize_with = "table")]
    pub force: ForceSensor,
}

/// `[sensors.joint_angle]`: an encoder per hub. It counts the true angle (times
/// `1 + gain_error`, with electrical noise before the count); the bias, a home
/// offset, is added in software after counting, so every measured angle is an
/// integer number of counts plus the bias.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointAngleSensor {
    /// rad per count at the hub; 0: no quantisation.
    pub resolution: f64,
    /// Standard deviation of the noise before counting, rad.
    pub noise_std: f64,
    /// Home offsets `[b1, b2]`, rad.
    pub bias: Vec<f64>,
    /// Relative gain error.
    pub gain_error: f64,
    /// Delay, whole control periods.
    pub delay_periods: i64,
}

impl Default for JointAngleSensor {
    fn default() -> Self {
        Self { resolution: 0.0, noise_std: 0.0, bias: vec![0.0; 2], gain_error: 0.0, delay_periods: 0 }
    }
}

named_enum! {
    /// `sensors.joint_rate.source`.
    pub enum RateSource {
        /// The true rate (a tachometer): gain, noise, then the filter.
        True = "true",
        /// The measured angle differenced over the period, then the filter.
        Difference = "difference",
    }
}

/// `[sensors.joint_rate]`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointRateSensor {
    /// `"true"` (default: the true rate, with gain error and noise) or
    /// `"difference"` (the measured angle differenced over the period).
    pub source: RateSource,
    /// Corner of the low-pass, Hz; 0: none.
    pub cutoff_hz: f64,
    /// Damping ratio: given, the second-order filter the rig uses (for
    /// `"difference"`, `s wc^2 / (s^2 + 2 zeta wc s + wc^2)` on the measured angle:
    /// the rate filter of the state-space law's `theta1_dot_filtered`); absent,
    /// first order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Standard deviation of a tachometer's noise, rad/s (`source = "true"` only).
    pub noise_std: f64,
    /// A tachometer's relative gain error (`source = "true"` only).
    pub gain_error: f64,
    /// Delay after the filter, whole control periods (a differenced rate also
    /// carries the angles' delay).
    pub delay_periods: i64,
}

impl Default for JointRateSensor {
    fn default() -> Self {
        Self { source: RateSource::True, cutoff_hz: 0.0, damping: None, noise_std: 0.0, gain_error: 0.0, delay_periods: 0 }
    }
}

/// `[sensors.strain_gauge]`: every gauge (link 2's; link 1's where it is flexible).
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaugeSensor {
    /// Standard deviation of the noise, rad (of the gauge angle).
    pub noise_std: f64,
    /// Offset, rad.
    pub bias: f64,
    /// Relative gain error.
    pub gain_error: f64,
    /// Corner of the first-order low-pass, Hz; 0: none.
    pub cutoff_hz: f64,
    /// Delay, whole control periods.
    pub delay_periods: i64,
}

/// `[sensors.force]`: the tip force sensor.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceSensor {
    /// Standard deviation of the noise, N.
    pub noise_std: f64,
    /// Offset, N.
    pub bias: f64,
    /// Relative gain error.
    pub gain_error: f64,
    /// Corner of the first-order low-pass, Hz; 0: none.
    pub cutoff_hz: f64,
    /// Saturation: the reading is clipped to `[-range, range]`, N; 0: none.
    pub range: f64,
    /// Delay, whole control periods.
    pub delay_periods: i64,
    /// The law sees contact when the measured force exceeds this, N (absent:
    /// `5 noise_std + |bias|`, 0 for an ideal sensor: any positive force). Five
    /// standard deviations: a false touch once in 3.5 million samples of noise
    /// alone (about one hour at 1 kHz); at 3 the latched touch of the
    /// Hamiltonian laws fires in free motion within a second.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_threshold: Option<f64>,
}

impl ForceSensor {
    /// The contact threshold in use, N ([`ForceSensor::contact_threshold`]).
    pub fn threshold(&self) -> f64 {
        self.contact_threshold.unwrap_or(5.0 * self.noise_std + self.bias.abs())
    }
}

/// `v`'s check of a delay key.
fn delay(v: &Validator, key: &str, d: i64) -> Result<(), ScenarioError> {
    if !(0..=MAX_DELAY_PERIODS).contains(&d) {
        return Err(v.err(key, format!("must be a whole number of control periods in 0..={MAX_DELAY_PERIODS}, found {d}")));
    }
    Ok(())
}

/// `v`'s check of a relative gain error: finite, > -1 (a gain > 0).
fn gain_error(v: &Validator, key: &str, g: f64) -> Result<(), ScenarioError> {
    if !(g.is_finite() && g > -1.0) {
        return Err(v.err(key, format!("must be a finite relative error > -1 (the gain 1 + gain_error > 0), found {g}")));
    }
    Ok(())
}

/// Checks a finite value.
fn finite(v: &Validator, key: &str, x: f64) -> Result<(), ScenarioError> {
    v.finite(key, &[x])
}

/// The checks of a public delay value (also used by `[actuator]`).
pub fn check_delay(v: &Validator, key: &str, d: i64) -> Result<(), ScenarioError> {
    delay(v, key, d)
}

impl Settings for SensorSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        let file = v.file();
        if file.free_running() || file.controller.rate_hz == 0.0 {
            return Err(v.root().err(
                "sensors",
                "needs a sampled law (controller.rate_hz > 0 and controller.kind other than \"none\"): sensors are read at the control periods",
            ));
        }
        if self.seed < 0 {
            return Err(v.err("seed", format!("must be an integer >= 0, found {}", self.seed)));
        }
        let ja = &self.joint_angle;
        let w = v.scope("joint_angle");
        w.non_negative("resolution", ja.resolution)?;
        w.non_negative("noise_std", ja.noise_std)?;
        w.length("bias", &ja.bias, 2, "b1, b2 (rad)")?;
        gain_error(&w, "gain_error", ja.gain_error)?;
        delay(&w, "delay_periods", ja.delay_periods)?;
        let jr = &self.joint_rate;
        let w = v.scope("joint_rate");
        w.non_negative("cutoff_hz", jr.cutoff_hz)?;
        if let Some(z) = jr.damping {
            w.positive("damping", z)?;
            if jr.cutoff_hz == 0.0 {
                return Err(w.err("damping", "is the second-order filter's damping: give cutoff_hz > 0 too (0 means no filter)"));
            }
        }
        w.non_negative("noise_std", jr.noise_std)?;
        gain_error(&w, "gain_error", jr.gain_error)?;
        if jr.source == RateSource::Difference {
            for (key, given) in [("noise_std", jr.noise_std != 0.0), ("gain_error", jr.gain_error != 0.0)] {
                if given {
                    return Err(w.err(
                        key,
                        "is a tachometer's (source = \"true\"): a differenced rate carries the encoders' errors (set them in [sensors.joint_angle])",
                    ));
                }
            }
        }
        delay(&w, "delay_periods", jr.delay_periods)?;
        let g = &self.strain_gauge;
        let w = v.scope("strain_gauge");
        w.non_negative("noise_std", g.noise_std)?;
        finite(&w, "bias", g.bias)?;
        gain_error(&w, "gain_error", g.gain_error)?;
        w.non_negative("cutoff_hz", g.cutoff_hz)?;
        delay(&w, "delay_periods", g.delay_periods)?;
        let f = &self.force;
        let w = v.scope("force");
        w.non_negative("noise_std", f.noise_std)?;
        finite(&w, "bias", f.bias)?;
        gain_error(&w, "gain_error", f.gain_error)?;
        w.non_negative("cutoff_hz", f.cutoff_hz)?;
        w.non_negative("range", f.range)?;
        delay(&w, "delay_periods", f.delay_periods)?;
        if let Some(t) = f.contact_threshold {
            w.non_negative("contact_threshold", t)?;
        }
        Ok(())
    }
}
