//! The composite hybrid law (`controller.kind = "composite"`): the slow (rigid)
//! hybrid position/force law of [`super::hybrid`] plus a fast correction that
//! feeds the link's deflection rate back through the joints, after the
//! composite control of Siciliano and Book's singular-perturbation approach
//! (Siciliano, B. and Book, W. J., "A singular perturbation approach to control of
//! lightweight flexible manipulators", Int. J. Robotics Research 7(4), 1988):
//! `tau = tau_s + tau_f`, the slow law designed on the rigid model, the fast one
//! damping the elastic motion about the slow manifold.
//!
//! The slow law is the hybrid law itself (its `[controller.hybrid]` table, its
//! state, its approach and selection): this law holds a [`Hybrid`] and adds to
//! its torques, so there is one hybrid law. The fast correction (docs/controller.md,
//! "The composite law", eq. C1-C3) is a damper along the surface normal on the
//! rigid tip's motion relative to the true tip while the tip touches: the surface
//! holds the true tip along `n`, so the rigid tip moves along `n` by `-dE_dot (n .
//! b)` (`b` across link 2), and the damper's force `c dE_dot (n . b) n` reaches the
//! joints through `J_R^T n`.
//! The deflection rate is read from the sample's modal rates: the true ones under
//! the ideal loop, the shared estimator's from the measured gauge under
//! `[sensors]` (`sensors::ModalEstimator`), never the true modal state then.

use super::hybrid::{Hybrid, HybridSettings};
use super::task::Task;
use super::{Controller, Report, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The default fast gain, N s/m (docs/controller.md, "The composite law", the
/// rule behind it): half the smallest gain at which the paper case stops holding
/// the surface, over the ideal loop (0.5 N s/m) and the loop that reads a clean
/// gauge through the shared estimator (0.4 N s/m): a gain margin of 2 on the
/// lower. The linearised ideal loop at 8 s then has the pinned contact mode at
/// 19.4 Hz with a damping ratio of 0.229 (the hybrid law's: 18.5 Hz, 0.168).
pub const DEFAULT_FAST_GAIN: f64 = 0.2;

/// The largest fast gain accepted, N s/m: 60 times the ideal loop's limit, far past
/// the gains at which the paper case's loop stops holding the surface.
pub const MAX_FAST_GAIN: f64 = 30.0;

/// The composite law's own settings, the `[controller.composite]` table; the slow
/// law's are `[controller.hybrid]` (docs/controller.md, "The composite law").
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompositeSettings {
    /// The fast gain `c_f`: damping along the surface normal of the rigid tip's
    /// velocity relative to the true tip, fed by the deflection rate, N s/m (0:
    /// the hybrid law, to the bit).
    pub fast_gain: f64,
}

impl Default for CompositeSettings {
    fn default() -> Self {
        Self { fast_gain: DEFAULT_FAST_GAIN }
    }
}

impl CompositeSettings {
    /// Whether these are the defaults (the scenario then leaves the table out
    /// when it is written).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Settings for CompositeSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        let k = self.fast_gain;
        if !(k.is_finite() && (0.0..=MAX_FAST_GAIN).contains(&k)) {
            return Err(v.err("fast_gain", format!("must be a finite gain in [0, {MAX_FAST_GAIN}] N s/m, found {k}")));
        }
        Ok(())
    }
}

/// The composite law: the hybrid law plus the fast deflection-rate correction.
#[derive(Clone, Debug)]
pub struct Composite {
    /// The slow law, with its state.
    pub slow: Hybrid,
    /// The fast correction's settings.
    pub settings: CompositeSettings,
    /// The fast correction at the last sample `[tau1_f, tau2_f]`, N m (zeros when
    /// off: before the touch, released, or a zero gain).
    pub fast_torque: [f64; 2],
}

impl Composite {
    /// The law in the approach phase: the slow law on `task` with `slow`'s gains.
    pub fn new(task: Task, slow: HybridSettings, settings: CompositeSettings) -> Self {
        Self { slow: Hybrid::new(task, slow), settings, fast_torque: [0.0; 2] }
    }

    /// The fast correction `tau_f = c_f dE_dot (n . b) J_R^T n` (eq. C2), N m, at
    /// the measured joint angles `theta` (rad), the normal `n` at the rigid tip and
    /// its joint image `normal_lever = J_R^T n` (m), for the tip-deflection rate
    /// `de_dot` (m/s).
    #[inline]
    pub fn fast_correction(fast_gain: f64, theta: [f64; 2], n: [f64; 2], normal_lever: [f64; 2], de_dot: f64) -> [f64; 2] {
        // b = [-sin theta12, cos theta12], across link 2 (the direction of dE).
        let (s12, c12) = (theta[0] + theta[1]).sin_cos();
        let nb = -n[0] * s12 + n[1] * c12;
        let f = fast_gain * de_dot * nb;
        [f * normal_lever[0], f * normal_lever[1]]
    }

    /// The tip-deflection rate of the sample, m/s (eq. C3): link 2's modal rates
    /// (the truth under the ideal loop, the estimator's under `[sensors]`) through
    /// the modes' tip values.
    #[inline]
    pub fn deflection_rate(model: &Model, s: &Sensors) -> f64 {
        model.beam.tip_deflection(&s.a_dot[2 + model.link1_modes()..])
    }
}

impl Controller for Composite {
    fn name(&self) -> &str {
        "composite"
    }

    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        self.slow.internal_state()
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        self.slow.set_internal_state(x)
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        let mut tau = self.slow.sample(model, s, dt)?;
        self.fast_torque = [0.0; 2];
        // The correction acts while the normal is force-controlled (the tip
        // touches at this sample): the damper's sign comes from the tip held by
        // the surface. Off (a zero gain) the torques are the hybrid law's, to the bit.
        if self.settings.fast_gain != 0.0 && self.slow.force_selected {
            let h = &self.slow;
            // The gain rises with the slow law's force ramp from the first touch.
            let ramp = match h.latch.first_touch {
                Some(tc) if h.settings.force_ramp_time > 0.0 => ((s.t - tc) / h.settings.force_ramp_time).min(1.0),
                _ => 1.0,
            };
            let f = Self::fast_correction(ramp * self.settings.fast_gain, s.theta(), h.normal, h.normal_lever, Self::deflection_rate(model, s));
            tau = [tau[0] + f[0], tau[1] + f[1]];
            self.fast_torque = f;
        }
        Ok(tau)
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        self.slow.report(model, t, a)
    }
}
