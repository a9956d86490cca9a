//! The shipped laws by name: builds the law a scenario's `[controller]` names.

use super::{elbow_branch, Controller, ControllerConfig, External, LambdaForm, Literal, Realisable, ZeroTorque};
use crate::constraint::{JointConstraint, Surface};
use crate::error::Error;
use crate::model::Model;
use crate::scenario::{Scenario, EXTERNAL_NEEDS_RATE};

/// The law of `scenario` (`controller.kind`) for `model`, with the surface the
/// plant has (`None`: free motion). The Hamiltonian laws need a surface; the
/// external law starts without torques (see [`External`]).
pub fn from_scenario(scenario: &Scenario, model: &Model, surface: Option<Surface>) -> Result<Box<dyn Controller>, Error> {
    let k = &scenario.file.controller;
    let lambda_form = if k.lambda_form == "cartesian" { LambdaForm::Cartesian } else { LambdaForm::Joint };
    match k.kind.as_str() {
        "none" => Ok(zero_torque()),
        "external" => {
            if k.rate_hz == 0.0 {
                return Err(scenario.error_at("controller.rate_hz", EXTERNAL_NEEDS_RATE).into());
            }
            Ok(Box::new(External::new(lambda_form)))
        }
        kind @ ("hamiltonian" | "hamiltonian-literal") => {
            let Some(surface) = surface else {
                return Err(scenario
                    .error_at(
                        "controller.kind",
                        format!("\"{kind}\" needs a surface: set surface.shape = \"circle\" (or controller.kind = \"none\")"),
                    )
                    .into());
            };
            let config = hamiltonian_config(scenario);
            let (a, _) = scenario.initial_state();
            let constraint = JointConstraint::new(surface, elbow_branch(&k.elbow, a[1]));
            Ok(if kind == "hamiltonian" {
                Box::new(Realisable::new(model, config, constraint))
            } else {
                Box::new(Literal::new(model, config, constraint))
            })
        }
        other => Err(scenario
            .error_at("controller.kind", format!("unknown controller kind \"{other}\""))
            .into()),
    }
}

/// The zero-torque law (`controller.kind = "none"`), the plant's default.
pub fn zero_torque() -> Box<dyn Controller> {
    Box::new(ZeroTorque)
}

/// The settings of the Hamiltonian laws from `[controller]`.
pub fn hamiltonian_config(scenario: &Scenario) -> ControllerConfig {
    let k = &scenario.file.controller;
    ControllerConfig {
        ki: [k.ki[0], k.ki[1], k.ki[2], k.ki[3]],
        kp: [k.kp[0], k.kp[1], k.kp[2], k.kp[3]],
        lambda_desired: [k.lambda_desired[0], k.lambda_desired[1]],
        lambda_form: if k.lambda_form == "cartesian" { LambdaForm::Cartesian } else { LambdaForm::Joint },
        theta1_offset: k.theta1_desired.offset,
        theta1_rate: k.theta1_desired.rate,
        approach_margin: k.approach_margin,
        force_integral_gain: k.force_integral_gain,
        joint2_damping: k.joint2_damping,
        // The filter is part of the sampled controller; in continuous time there is
        // nothing to alias and the law uses the rates themselves.
        velocity_filter_hz: if k.rate_hz > 0.0 { k.velocity_filter_hz } else { 0.0 },
    }
}
