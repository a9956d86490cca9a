//! The shipped laws by name: builds the law a scenario's `[controller]` names.

use super::force_pi::ForcePiGains;
use super::hybrid::HybridGains;
use super::impedance::ImpedanceGains;
use super::pd::PdGains;
use super::task::{Task, TaskConfig};
use super::{
    elbow_branch, Controller, ControllerConfig, External, ForcePi, Hybrid, Impedance, LambdaForm, Literal, Pd, Realisable,
    RealisableSurface, Servo, ZeroTorque,
};
use crate::angle_file::AngleHistory;
use crate::constraint::{JointConstraint, Surface};
use crate::error::Error;
use crate::model::Model;
use crate::scenario::{Scenario, EXTERNAL_NEEDS_RATE};
use crate::torque_file::TorqueSchedule;

/// The law of `scenario` (`controller.kind`) for `model`, with the surface the
/// plant has (`None`: free motion). The Hamiltonian laws need a surface; the
/// external law starts without torques (see [`External`]).
pub fn from_scenario(scenario: &Scenario, model: &Model, surface: Option<Surface>) -> Result<Box<dyn Controller>, Error> {
    // Every law is given the surface it believes in: the plant's moved by
    // controller.surface_error along its outward normal (the plant keeps the true one).
    let surface = surface.map(|s| s.shifted(scenario.file.controller.surface_error));
    let k = &scenario.file.controller;
    let lambda_form = lambda_form(scenario);
    match k.kind.as_str() {
        "none" => Ok(zero_torque()),
        "external" => {
            if k.rate_hz == 0.0 {
                return Err(scenario.error_at("controller.rate_hz", EXTERNAL_NEEDS_RATE).into());
            }
            Ok(Box::new(External::new(lambda_form)))
        }
        "servo" => servo(scenario),
        "state-space" => state_space(scenario),
        kind @ ("hybrid" | "impedance" | "force-pi" | "pd") => {
            let Some(surface) = surface else {
                return Err(scenario
                    .error_at(
                        "controller.kind",
                        format!("\"{kind}\" needs a surface: set surface.shape = \"circle\" (or controller.kind = \"none\")"),
                    )
                    .into());
            };
            let (a, _) = scenario.initial_state();
            let task = Task::new(model, task_config(scenario, model, &surface), surface, elbow_branch(&k.elbow, a[1]));
            Ok(match kind {
                "hybrid" => {
                    let h = &k.hybrid;
                    Box::new(Hybrid::new(
                        task,
                        HybridGains {
                            position_gain: h.position_gain,
                            velocity_gain: h.velocity_gain,
                            force_gain: h.force_gain,
                            force_integral_gain: h.force_integral_gain,
                            normal_damping: h.normal_damping,
                            modal_damping_gain: h.modal_damping_gain,
                            force_ramp_time: h.force_ramp_time,
                        },
                    ))
                }
                "impedance" => {
                    let i = &k.impedance;
                    Box::new(Impedance::new(
                        task,
                        ImpedanceGains {
                            tangential_stiffness: i.tangential_stiffness,
                            normal_stiffness: i.normal_stiffness,
                            damping: i.damping,
                            compensate_beam: i.compensate_beam,
                        },
                    ))
                }
                "force-pi" => {
                    let f = &k.force_pi;
                    Box::new(ForcePi::new(
                        task,
                        ForcePiGains {
                            force_gain: f.force_gain,
                            force_integral_gain: f.force_integral_gain,
                            normal_damping: f.normal_damping,
                            tangential_stiffness: f.tangential_stiffness,
                            tangential_damping: f.tangential_damping,
                        },
                    ))
                }
                _ => {
                    let p = &k.pd;
                    let gains = PdGains {
                        stiffness: [p.stiffness[0], p.stiffness[1]],
                        damping: [p.damping[0], p.damping[1]],
                        press: p.press,
                    };
                    Box::new(Pd::new(model, task, gains))
                }
            })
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
            let Some(circle) = surface.centred() else {
                if kind == "hamiltonian" {
                    return realisable_on_surface(scenario, model, surface, config);
                }
                let why = "the printed law (eq. 13-49) is written for the circle about joint 1, through the elbow \
                           constraint theta2 = acos z; it runs there only (surface.shape = \"circle\", center = [0, 0])";
                return Err(scenario.error_at("controller.kind", format!("\"{kind}\": {why}; this surface is a {}", surface.describe())).into());
            };
            let constraint = JointConstraint::new(circle, elbow_branch(&k.elbow, a[1]));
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

/// The realisable law on a surface other than the circle about joint 1
/// ([`RealisableSurface`]): the multiplier must be the normal force
/// (`lambda_form = "cartesian"`), and the arc-length reference must stay where the
/// arm reaches the surface with the elbow away from straight and folded.
fn realisable_on_surface(
    scenario: &Scenario,
    model: &Model,
    surface: Surface,
    config: ControllerConfig,
) -> Result<Box<dyn Controller>, Error> {
    let k = &scenario.file.controller;
    if config.lambda_form == LambdaForm::Joint {
        return Err(scenario
            .error_at(
                "controller.lambda_form",
                format!(
                    "must be \"cartesian\" on this surface (a {}): the joint form, the multiplier of the paper's \
                     Phi1 = theta2 - acos z in N m, exists only for the circle about joint 1; with \"cartesian\", \
                     lambda_desired[0] is the normal force in N",
                    surface.describe()
                ),
            )
            .into());
    }
    let (offset, rate) = scenario
        .arc_length_reference()
        .ok_or_else(|| Error::from(scenario.error_at("controller.arc_length_desired", "needs a surface")))?;
    // The reference path must stay in the usable band of tip distances from joint 1.
    let (l1, l2) = (model.params.link1.length, model.params.link2.length);
    let margin = crate::reach::SINGULAR_ELBOW_MARGIN;
    let (lo, hi) = (
        crate::reach::tip_radius(l1, l2, std::f64::consts::PI - margin),
        crate::reach::tip_radius(l1, l2, margin),
    );
    let duration = scenario.file.sim.duration;
    let steps = 1000;
    for i in 0..=steps {
        let t = duration * i as f64 / steps as f64;
        let p = surface.point_at(offset + rate * t);
        let r = p[0].hypot(p[1]);
        if !(r >= lo && r <= hi) {
            return Err(scenario
                .error_at(
                    "controller.arc_length_desired",
                    format!(
                        "the reference s*(t) = {offset:.6} m + {rate} m/s * t leaves the arm's reach at t = {t:.3} s: \
                         the surface point ({:.4}, {:.4}) m is {r:.4} m from joint 1, and the tip reaches {lo:.4} m ..= \
                         {hi:.4} m with the elbow at least {margin} rad from straight and folded; shorten sim.duration \
                         or change the offset or rate",
                        p[0], p[1]
                    ),
                )
                .into());
        }
    }
    let (a, _) = scenario.initial_state();
    let branch = elbow_branch(&k.elbow, a[1]);
    Ok(Box::new(RealisableSurface::new(model, config, surface, branch, offset, rate)))
}

/// The servo of `[controller.servo]`: its angle file read (relative to the
/// scenario file's directory) and checked to cover the run. A bad file is an error
/// on `controller.servo.reference` naming the file, line and column.
fn servo(scenario: &Scenario) -> Result<Box<dyn Controller>, Error> {
    let key = "controller.servo.reference";
    let Some(sv) = &scenario.file.controller.servo else {
        return Err(scenario.error_at("controller.kind", "\"servo\" needs a [controller.servo] table").into());
    };
    let history = angle_file(scenario, key, &sv.reference)?;
    Ok(Box::new(Servo::new(
        history,
        [sv.stiffness[0], sv.stiffness[1]],
        [sv.damping[0], sv.damping[1]],
        lambda_form(scenario),
    )))
}

/// An angle file named in the scenario at `key`, relative to the scenario file's
/// directory, read and checked to cover the run.
fn angle_file(scenario: &Scenario, key: &str, name: &str) -> Result<AngleHistory, Error> {
    let mut path = std::path::PathBuf::from(name);
    if path.is_relative() {
        if let Some(dir) = scenario.path.as_deref().and_then(|p| std::path::Path::new(p).parent()) {
            path = dir.join(path);
        }
    }
    let history = AngleHistory::load(&path).map_err(|e| Error::from(scenario.error_at(key, e.to_string())))?;
    history
        .check_covers(0.0, scenario.file.sim.duration)
        .map_err(|e| Error::from(scenario.error_at(key, e.with_file(path.display().to_string()).to_string())))?;
    Ok(history)
}

/// The state-space law of `[controller.state_space]`, its outputs currents through
/// the `[actuator]`'s torque constants when there is one.
fn state_space(scenario: &Scenario) -> Result<Box<dyn Controller>, Error> {
    use super::state_space::{Signal, StateSpace, StateSpaceConfig};
    let Some(ss) = &scenario.file.controller.state_space else {
        return Err(scenario.error_at("controller.kind", "\"state-space\" needs a [controller.state_space] table").into());
    };
    let reference = match &ss.reference {
        Some(name) => Some(angle_file(scenario, "controller.state_space.reference", name)?),
        None => None,
    };
    let flat = |m: &Vec<Vec<f64>>| m.iter().flatten().copied().collect::<Vec<f64>>();
    let gain = match &scenario.file.actuator {
        Some(act) => [act.torque_constant[0], act.torque_constant[1]],
        None => [1.0, 1.0],
    };
    let mut law = StateSpace::new(StateSpaceConfig {
        a: flat(&ss.a),
        b: flat(&ss.b),
        c: flat(&ss.c),
        d: flat(&ss.d),
        n: ss.a.len(),
        inputs: ss.inputs.iter().filter_map(|s| Signal::parse(s)).collect(),
        joints: ss.joints.iter().map(|&j| (j - 1) as usize).collect(),
        gain,
        reference,
        period: 1.0 / scenario.file.controller.rate_hz,
        filter_wc: 2.0 * std::f64::consts::PI * ss.deflection_filter_hz,
        filter_zeta: ss.deflection_filter_damping,
        rate_filter_wc: 2.0 * std::f64::consts::PI * ss.rate_filter_hz,
        rate_filter_zeta: ss.rate_filter_damping,
        lambda_form: lambda_form(scenario),
    })?;
    if let Some(x0) = &ss.initial_state {
        law.set_state(x0)?;
    }
    Ok(Box::new(law))
}

/// The zero-torque law (`controller.kind = "none"`), the plant's default.
pub fn zero_torque() -> Box<dyn Controller> {
    Box::new(ZeroTorque)
}

/// The form of the multipliers (`controller.lambda_form`) in which the laws and
/// the log write them.
pub fn lambda_form(scenario: &Scenario) -> LambdaForm {
    if scenario.file.controller.lambda_form == "cartesian" {
        LambdaForm::Cartesian
    } else {
        LambdaForm::Joint
    }
}

/// The external law of `scenario` playing back `schedule` (the command line's
/// torque file).
pub fn external_playback(scenario: &Scenario, schedule: TorqueSchedule) -> Box<dyn Controller> {
    Box::new(External::with_schedule(lambda_form(scenario), schedule))
}

/// The settings of the Hamiltonian laws from `[controller]`.
pub fn hamiltonian_config(scenario: &Scenario) -> ControllerConfig {
    let k = &scenario.file.controller;
    ControllerConfig {
        ki: [k.ki[0], k.ki[1], k.ki[2], k.ki[3]],
        kp: [k.kp[0], k.kp[1], k.kp[2], k.kp[3]],
        lambda_desired: [k.lambda_desired[0], k.lambda_desired[1]],
        lambda_form: lambda_form(scenario),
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

/// The shared settings of the baseline laws from `[controller]`, for the laws'
/// `surface`: an absent `arc_length_desired.offset` is the arc length of the
/// initial tip's foot on that surface.
pub fn task_config(scenario: &Scenario, model: &Model, surface: &Surface) -> TaskConfig {
    let k = &scenario.file.controller;
    let arc_offset = k.arc_length_desired.offset.unwrap_or_else(|| {
        let (a, _) = scenario.initial_state();
        surface.arc_length(model.tip_position(&a))
    });
    TaskConfig {
        theta1_offset: k.theta1_desired.offset,
        theta1_rate: k.theta1_desired.rate,
        arc_offset,
        arc_rate: k.arc_length_desired.rate,
        force_desired: k.force_desired,
        approach_margin: k.approach_margin,
        approach_ki: [k.ki[0], k.ki[1]],
        approach_kp: [k.kp[0], k.kp[1]],
        lambda_form: lambda_form(scenario),
    }
}
