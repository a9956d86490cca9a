//! The shipped laws by kind: builds the law a scenario's `[controller]` selects,
//! one match arm per [`ControllerKind`], from the law's own settings.
//!
//! Everything a scenario can get wrong about a law is checked when it is parsed
//! ([`crate::scenario::Settings`]); what is left here needs the built model, the
//! scenario's directory (angle files) or the plant's surface.

use super::task::Task;
use super::{
    Composite, Controller, ControllerKind, ControllerSettings, External, ForcePi, Hybrid, Impedance, Literal, Pd, Realisable, RealisableSurface,
    Residual, Servo, StateSpace, ZeroTorque,
};
use crate::angle_file::AngleHistory;
use crate::constraint::{JointConstraint, Surface};
use crate::error::Error;
use crate::model::Model;
use crate::scenario::Scenario;
use crate::torque_file::TorqueSchedule;

/// The law of `scenario` (`controller.kind`) for `model`, with the surface the
/// plant has (`None`: free motion). The external law starts without torques (see
/// [`External`]).
pub fn from_scenario(scenario: &Scenario, model: &Model, surface: Option<Surface>) -> Result<Box<dyn Controller>, Error> {
    let k = &scenario.experiment.controller;
    // Every law is given the surface it believes in: the plant's moved by
    // controller.surface_error along its outward normal (the plant keeps the true one).
    let surface = surface.map(|s| s.shifted(k.surface_error));
    let (a, _) = scenario.initial_state();
    let branch = k.elbow.branch(a[1]);
    // The laws that need a surface have one (checked by the scenario).
    let believed = || surface.ok_or_else(|| Error::from(scenario.error_at("controller.kind", format!("\"{}\" needs a surface", k.kind))));
    let task = || -> Result<Task, Error> {
        let surface = believed()?;
        // An absent arc-length offset is the arc length of the initial tip's foot
        // on the laws' surface.
        let arc_offset = k.arc_length_desired.offset.unwrap_or_else(|| surface.arc_length(model.tip_position(&a)));
        Ok(Task::new(model, k, arc_offset, surface, branch))
    };
    Ok(match k.kind {
        ControllerKind::None => zero_torque(),
        ControllerKind::External => Box::new(External::new(k.lambda_form)),
        ControllerKind::Hamiltonian => {
            let surface = believed()?;
            match surface.centred() {
                Some(circle) => Box::new(Realisable::new(model, k.clone(), JointConstraint::new(circle, branch))),
                None => {
                    let (offset, rate) = scenario.arc_length_reference().unwrap_or((0.0, k.arc_length_desired.rate));
                    Box::new(RealisableSurface::new(model, k.clone(), surface, branch, offset, rate))
                }
            }
        }
        ControllerKind::HamiltonianLiteral => {
            let circle = believed()?
                .centred()
                .ok_or_else(|| Error::from(scenario.error_at("controller.kind", "\"hamiltonian-literal\" runs on the circle about joint 1 only")))?;
            Box::new(Literal::new(model, k.clone(), JointConstraint::new(circle, branch)))
        }
        ControllerKind::Hybrid => Box::new(Hybrid::new(task()?, k.hybrid.clone())),
        ControllerKind::Composite => Box::new(Composite::new(task()?, k.hybrid.clone(), k.composite.clone())),
        ControllerKind::Impedance => Box::new(Impedance::new(task()?, k.impedance.clone())),
        ControllerKind::ForcePi => Box::new(ForcePi::new(task()?, k.force_pi.clone())),
        ControllerKind::Pd => Box::new(Pd::new(model, task()?, k.pd.clone())),
        ControllerKind::Servo => {
            let sv = k.servo.as_ref().ok_or_else(|| missing_table(scenario, k))?;
            let history = angle_file(scenario, "controller.servo.reference", &sv.reference)?;
            Box::new(Servo::new(history, sv.clone(), k.lambda_form))
        }
        ControllerKind::StateSpace => {
            let ss = k.state_space.as_ref().ok_or_else(|| missing_table(scenario, k))?;
            let reference = match &ss.reference {
                Some(name) => Some(angle_file(scenario, "controller.state_space.reference", name)?),
                None => None,
            };
            // Its outputs are currents through the actuator's torque constants when
            // there is one, torques otherwise.
            let gain = scenario.experiment.actuator.map_or([1.0, 1.0], |act| act.torque_constant);
            Box::new(StateSpace::new(ss, 1.0 / k.rate_hz, gain, reference, k.lambda_form)?)
        }
        #[cfg(feature = "test-law")]
        ControllerKind::TestPd => Box::new(super::test_pd::TestPd::new(k.test_pd.clone())),
    })
}

/// The error of a law whose table is absent (the scenario refuses it first).
fn missing_table(scenario: &Scenario, k: &ControllerSettings) -> Error {
    scenario.error_at("controller.kind", format!("\"{}\" needs its [controller] table", k.kind)).into()
}

/// The law of `scenario` wrapped in a [`Residual`]: each period's torques are the
/// law's plus the caller's. Refused for a law that takes its torques from the
/// caller already (`external`).
pub fn residual_from_scenario(scenario: &Scenario, model: &Model, surface: Option<Surface>) -> Result<Box<dyn Controller>, Error> {
    let base = from_scenario(scenario, model, surface)?;
    if base.takes_commands() {
        return Err(scenario
            .error_at("controller.kind", format!("a residual needs a law that computes its own torques, not \"{}\"", base.name()))
            .into());
    }
    Ok(Box::new(Residual::new(base)?))
}

/// An angle file named in the scenario at `key`, relative to the scenario file's
/// directory, read and checked to cover the run. A bad file is an error on `key`
/// naming the file, line and column.
fn angle_file(scenario: &Scenario, key: &str, name: &str) -> Result<AngleHistory, Error> {
    let mut path = std::path::PathBuf::from(name);
    if path.is_relative() {
        if let Some(dir) = scenario.path.as_deref().and_then(|p| std::path::Path::new(p).parent()) {
            path = dir.join(path);
        }
    }
    let history = AngleHistory::load(&path).map_err(|e| Error::from(scenario.error_at(key, e.to_string())))?;
    history
        .check_covers(0.0, scenario.experiment.clock.duration)
        .map_err(|e| Error::from(scenario.error_at(key, e.with_file(path.display().to_string()).to_string())))?;
    Ok(history)
}

/// The zero-torque law (`controller.kind = "none"`), the plant's default.
pub fn zero_torque() -> Box<dyn Controller> {
    Box::new(ZeroTorque)
}

/// The external law of `scenario` playing back `schedule` (the command line's
/// torque file).
pub fn external_playback(scenario: &Scenario, schedule: TorqueSchedule) -> Box<dyn Controller> {
    Box::new(External::with_schedule(scenario.experiment.controller.lambda_form, schedule))
}
