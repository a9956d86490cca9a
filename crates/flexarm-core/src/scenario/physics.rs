//! The physics a run would trip over at t = 0, once every key is valid on its own:
//! checks that need the built model.

use super::experiment::initial_state;
use super::file::ScenarioFile;
use super::validate::Validator;
use super::ON_SURFACE_TOL;
use crate::names::Named;
use crate::error::ScenarioError;
use crate::model::{ArmParams, Data, Model};

/// The model builds with finite constants, the initial inertia matrix is positive
/// definite and the initial energy finite, the initial tip is on the free side
/// of the surface (within [`ON_SURFACE_TOL`]), and the law's settings hold with
/// this model ([`ControllerSettings::validate_with_model`](crate::control::ControllerSettings::validate_with_model)).
pub(super) fn check_physics(s: &ScenarioFile, arm: &ArmParams, v: &Validator) -> Result<(), ScenarioError> {
    let model = Model::new(arm.clone()).map_err(|e| v.err("arm", e.to_string()))?;
    if let Some(w) = model.natural_frequencies().iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return Err(v.err(
            "arm.link2",
            format!(
                "the beam's eigenproblem gives a natural frequency of {w} rad/s: density, area, area_moment, \
                 youngs_modulus and tip_mass must give finite, positive frequencies"
            ),
        ));
    }
    let d = model.dof();
    let m0 = model.mass_matrix(&vec![0.0; d]).map_err(|e| v.err("arm", e.to_string()))?;
    if m0.iter().any(|x| !x.is_finite()) {
        return Err(v.err("arm", "the arm's parameters give a non-finite inertia matrix: masses, inertias or lengths too large"));
    }

    // Initial state: inertia positive definite and energy finite there.
    let (a, a_dot) = initial_state(&s.initial, model.modes());
    // The assumed modes describe small deflections: a tip deflection beyond the
    // link's length is no state of this model.
    let deflection = model.tip_deflection(&a);
    if !deflection.is_finite() || deflection.abs() > arm.link2.length {
        return Err(v.err(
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
            return Err(v.err(
                "initial",
                format!("the initial state has a non-finite energy ({h} J): initial.theta_dot or initial.q_dot too large"),
            ))
        }
        Err(e) => {
            return Err(v.err(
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
            return Err(v.err(
                "initial.theta",
                format!(
                    "the initial tip at ({:.6}, {:.6}) m is on the wrong side of the surface ({}): surface.side = \
                     \"{}\" makes {} the free side, and the tip penetrates it by {:.3e} m; choose initial.theta (and \
                     initial.q) with the tip on the free side",
                    tip[0],
                    tip[1],
                    surface.describe(),
                    s.surface.side.name(),
                    surface.free_side(),
                    -clearance
                ),
            ));
        }
    }
    s.controller.validate_with_model(&v.scope("controller"), &model, &a)
}
