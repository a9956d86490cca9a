//! `flexarm check SCENARIO [--json]`: validates a scenario without simulating.
//!
//! Beyond parsing and building the model (which the core validates key by key), it
//! checks the physics a run would trip over: the surface must be reachable (the
//! distances of its points from joint 1 must meet the band of usable tip radii), the
//! initial tip on the free side of the surface (both refused at parse, exit 2), the
//! initial inertia matrix positive definite, and a fixed step small enough for the
//! highest mode.
//!
//! It warns near the singular sets of the contact (docs/controller.md): the core's
//! reach analysis (`flexarm_core::reach::analysis`) locates them along the reachable
//! surface and says where they matter; this command words and prints its report.

use crate::error::CliError;
use crate::output::{self, num, vector, Report};
use flexarm_core::constraint::Surface;
use flexarm_core::model::Data;
use flexarm_core::reach::analysis::{self, ReachWarning, SurfaceReach, SINGULAR_MARGIN};
use flexarm_core::control::ControllerKind;
use flexarm_core::integrate::IntegratorKind;
use flexarm_core::names::Named;
use flexarm_core::{Model, Scenario};
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::PathBuf;

/// Arguments of `flexarm check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Print the report as one JSON object on stdout (warnings also go to stderr).
    #[arg(long)]
    pub json: bool,
}

/// Largest `dt * omega_max` accepted without a warning for the fixed-step
/// integrators: classical RK4 is stable on the imaginary axis only up to 2.83; the
/// symplectic 2-stage Gauss–Legendre is stable at any step, but with fewer than
/// 2 pi / 2.5 = 2.5 steps per period it gets the highest mode's phase badly wrong.
const MAX_DT_OMEGA: f64 = 2.5;

/// The report `check` prints (and serialises for `--json`).
#[derive(Debug, Serialize)]
struct CheckReport {
    /// The scenario file.
    file: String,
    /// The scenario's `name`.
    name: String,
    model: ModelSummary,
    /// Present when the scenario has a surface.
    surface: Option<SurfaceReport>,
    initial: InitialReport,
    controller: ControllerReport,
    step: StepReport,
    /// Each warning as `file:line:col: key `x.y`: message`.
    warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
struct ModelSummary {
    /// Generalised coordinates d = 2 + n.
    dof: usize,
    /// Assumed modes n.
    modes: usize,
    /// Boundary condition of link 2's eigenproblem.
    boundary: &'static str,
    /// Link 1 mass, kg.
    link1_mass_kg: f64,
    /// Link 2's distributed beam mass rho A l, kg.
    link2_beam_mass_kg: f64,
    /// Tip point mass, kg.
    tip_mass_kg: f64,
    /// Natural frequencies of link 2's eigenproblem, rad/s (n).
    natural_frequencies_rad_s: Vec<f64>,
    /// The same in Hz (n).
    natural_frequencies_hz: Vec<f64>,
    /// A flexible link 1 (`[arm.link1]` with `modes`); absent for the rigid link.
    #[serde(skip_serializing_if = "Option::is_none")]
    link1_beam: Option<Link1Summary>,
}

#[derive(Debug, Serialize)]
struct Link1Summary {
    /// Link 1's assumed modes n1 (the coordinates a[2..2 + n1]).
    modes: usize,
    /// Boundary condition of link 1's eigenproblem (clamped-mass: the distal load at its tip).
    boundary: &'static str,
    /// Link 1's beam mass rho A l, kg.
    beam_mass_kg: f64,
    /// Natural frequencies of link 1's eigenproblem, rad/s (n1).
    natural_frequencies_rad_s: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct SurfaceReport {
    /// `"circle"` or `"line"`.
    shape: &'static str,
    /// The surface in words (`Surface::describe`).
    description: String,
    /// The free side as an inequality on the tip.
    free_side: String,
    /// Circle radius R, m (circles).
    radius_m: Option<f64>,
    /// Circle centre, m (circles).
    center_m: Option<[f64; 2]>,
    /// A point of the line and its unit outward normal (lines).
    point_m: Option<[f64; 2]>,
    normal: Option<[f64; 2]>,
    /// The free side, `"outside"` or `"inside"`.
    side: String,
    /// The reach analysis: reachable distances and arcs, singular arcs, the
    /// initial tip's foot, the circle's elbow angle.
    #[serde(flatten)]
    reach: SurfaceReach,
}

/// The reachable surface, its singular arcs, the initial tip's foot (the core's
/// analysis) and its warnings, worded.
fn surface_report(
    scenario: &Scenario,
    model: &Model,
    surface: &Surface,
    a: &[f64],
    warnings: &mut Vec<String>,
) -> Result<SurfaceReport, CliError> {
    let reach = analysis::analyse(scenario, model, surface, a)?;
    for w in &reach.warnings {
        warnings.push(scenario.error_at(w.key(), warning_text(w)).to_string());
    }
    let parameters = surface.parameters();
    Ok(SurfaceReport {
        shape: parameters.shape,
        description: surface.describe(),
        free_side: surface.free_side(),
        radius_m: parameters.number("radius"),
        center_m: parameters.vector("center"),
        point_m: parameters.vector("point"),
        normal: parameters.vector("normal"),
        side: scenario.file.surface.side.name().to_string(),
        reach,
    })
}

/// The words of a warning of the reach analysis.
fn warning_text(w: &ReachWarning) -> String {
    let at = |p: &[f64; 2]| format!("at the surface point nearest the initial tip, ({}, {}) m", num(p[0], 6), num(p[1], 6));
    let show = |r: &[[f64; 2]]| r.iter().map(|[a, b]| format!("{} .. {} m", num(*a, 4), num(*b, 4))).collect::<Vec<_>>().join(", ");
    match w {
        ReachWarning::FootUnreachable { point, distance, reachable: [lo, hi] } => format!(
            "{}, {} m from joint 1, the arm cannot reach the surface (reachable distances {} .. {} \
             m): moving straight in, the tip will not touch there",
            at(point),
            num(*distance, 6),
            num(*lo, 6),
            num(*hi, 6)
        ),
        ReachWarning::FootNearSingular { point, elbow, link2_normal_angle, joint1_moment_arm } => {
            let mut near_sets = Vec::new();
            if let Some((margin, theta2)) = elbow {
                near_sets.push(format!(
                    "the elbow is {} rad from straight or folded (theta2 = {} rad)",
                    num(*margin, 3),
                    num(*theta2, 6)
                ));
            }
            if let Some(angle) = link2_normal_angle {
                near_sets.push(format!(
                    "link 2 is {} rad from the surface normal (the elbow cannot press along it)",
                    num(*angle, 3)
                ));
            }
            if let Some(arm) = joint1_moment_arm {
                near_sets.push(format!("the normal passes {} m from joint 1 (joint 1 nearly unloaded)", num(*arm, 3)));
            }
            format!("{}, near a singular set of the contact (below {SINGULAR_MARGIN} rad): {}", at(point), near_sets.join("; "))
        }
        ReachWarning::ReferenceUnreachable { from, to, duration, reachable: [lo, hi], arcs } => format!(
            "the reference s*(t) runs over {} .. {} m of arc length in {} s and leaves the \
             reachable surface (distances {} .. {} m from joint 1) at s = {}",
            num(*from, 6),
            num(*to, 6),
            duration,
            num(*lo, 6),
            num(*hi, 6),
            show(arcs)
        ),
        ReachWarning::ReferenceSingular { arcs } => format!(
            "the reference s*(t) crosses the arm-singular set (elbow within {SINGULAR_MARGIN} rad \
             of straight or folded) at s = {}",
            show(arcs)
        ),
        ReachWarning::CircleNearSingular { radius, elbow, folded, distance, better_radius } => {
            let which = if *folded { "theta2 = pi (arm folded)" } else { "theta2 = 0 (arm stretched)" };
            format!(
                "on the circle of radius {radius} m the elbow angle is theta2* = {} rad, {} rad from the \
                 singular configuration {which} (less than {SINGULAR_MARGIN} rad): the constraint is \
                 nearly singular there; a radius nearer sqrt(l1^2 + l2^2) = {} m is better conditioned",
                num(*elbow, 6),
                num(*distance, 3),
                num(*better_radius, 6)
            )
        }
    }
}

#[derive(Debug, Serialize)]
struct InitialReport {
    /// Joint angles, rad (2).
    theta: [f64; 2],
    /// Joint rates, rad/s (2).
    theta_dot: [f64; 2],
    /// Modal amplitudes, m (n).
    q: Vec<f64>,
    /// Tip position [X, Y] in the base frame, deflection included, m.
    tip_m: [f64; 2],
    /// |tip|, m.
    tip_radius_m: f64,
    /// Tip deflection in link 2's frame, m.
    tip_deflection_m: f64,
    /// Distance of the tip from the surface into the free side, m (>= 0; 0 within
    /// 1e-9 m counts as in contact). Absent without a surface.
    clearance_m: Option<f64>,
    /// Free Hamiltonian at the initial state, J.
    energy_j: f64,
}

#[derive(Debug, Serialize)]
struct ControllerReport {
    /// `controller.kind`.
    kind: String,
    /// `controller.rate_hz`, Hz (0: evaluated continuously).
    rate_hz: f64,
    /// Where the torques come from: `"zero"` (`kind = "none"`), `"law"` (computed
    /// by the controller), `"external"` (given by the caller: `flexarm run SCENARIO
    /// --torques FILE.csv`).
    torques: &'static str,
}

#[derive(Debug, Serialize)]
struct StepReport {
    /// `sim.integrator`.
    integrator: String,
    /// Whether the integrator steps by `dt` (rk4, symplectic) or chooses its steps.
    fixed_step: bool,
    /// `sim.dt`, s (its default when the file sets none).
    dt_s: f64,
    /// The adaptive integrators' largest step (`Scenario::max_step`), s; `None`
    /// when unbounded.
    max_step_s: Option<f64>,
    /// Highest natural frequency of the model, rad/s.
    omega_max_rad_s: f64,
    /// `dt * omega_max`, dimensionless.
    dt_omega_max: f64,
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let (scenario, model) = super::load(&args.scenario)?;
    let report = analyse(&scenario, &model)?;
    for w in &report.warnings {
        output::warn(w);
    }
    if args.json {
        output::print_json(&report)
    } else {
        output::print(&render(&report))
    }
}

/// Runs every check; an error is bad input (exit 2), a warning goes in the report.
fn analyse(scenario: &Scenario, model: &Model) -> Result<CheckReport, CliError> {
    let mut warnings = Vec::new();
    let p = &model.params;
    let b = &p.link2;
    let omegas = model.natural_frequencies();
    let link1_beam = model.link1_beam().map(|b1| Link1Summary {
        modes: b1.len(),
        boundary: b1.params.boundary.name(),
        beam_mass_kg: b1.params.beam_mass(),
        natural_frequencies_rad_s: b1.natural_frequencies(),
    });
    let summary = ModelSummary {
        dof: model.dof(),
        modes: model.link2_modes(),
        boundary: b.boundary.name(),
        link1_mass_kg: p.link1.mass,
        link2_beam_mass_kg: b.beam_mass(),
        tip_mass_kg: b.tip_mass,
        natural_frequencies_hz: omegas.iter().map(|w| w / TAU).collect(),
        natural_frequencies_rad_s: omegas.clone(),
        link1_beam,
    };

    // Surface: reachability, singular sets, the initial tip's side and clearance.
    let (a, a_dot) = scenario.initial_state();
    let tip = model.tip_position(&a);
    let tip_radius = tip[0].hypot(tip[1]);
    let surface_shape = scenario.file.surface.surface();
    let surface = match &surface_shape {
        Some(sh) => Some(surface_report(scenario, model, sh, &a, &mut warnings)?),
        None => None,
    };
    // The core refuses an initial tip on the wrong side when it parses the file.
    let clearance = surface_shape.map(|sh| sh.distance(tip).max(0.0));

    // Initial energy: also proves the inertia matrix positive definite there.
    let d = model.dof();
    let mut data = Data::new(model);
    let mut mom = vec![0.0; d];
    let energy = model
        .momentum_into(&mut data, &a, &a_dot, &mut mom)
        .and_then(|()| model.hamiltonian(&mut data, &a, &mom))
        .map_err(|e| CliError::from(scenario.error_at("initial", format!("invalid initial state: {e}"))))?;

    // Step size against the highest mode.
    let sim = &scenario.file.sim;
    let omega_max = omegas
        .iter()
        .chain(summary.link1_beam.iter().flat_map(|b| &b.natural_frequencies_rad_s))
        .copied()
        .fold(0.0, f64::max);
    let fixed = !sim.integrator.is_adaptive();
    let dt_omega = sim.dt() * omega_max;
    if fixed && dt_omega > MAX_DT_OMEGA {
        warnings.push(
            scenario
                .error_at(
                    "sim.dt",
                    format!(
                        "the fixed step is too large for the highest mode: dt * omega_max = {} s * {} rad/s = {} \
                         > {MAX_DT_OMEGA}, {}; use sim.dt <= {} s, fewer modes, or the adaptive \"rk45\" or \
                         \"implicit\" integrator",
                        sim.dt(),
                        num(omega_max, 6),
                        num(dt_omega, 3),
                        if sim.integrator == IntegratorKind::Rk4 {
                            "past RK4's stability limit of 2.83 or close to it"
                        } else {
                            "so the symplectic integrator, though stable, gets the mode's phase badly wrong"
                        },
                        num(MAX_DT_OMEGA / omega_max, 2)
                    ),
                )
                .to_string(),
        );
    }

    // The controller: where the torques come from (the scenario has checked the
    // kind and the rate).
    let k = &scenario.file.controller;
    let controller = ControllerReport {
        kind: k.kind.to_string(),
        rate_hz: k.rate_hz,
        torques: match k.kind {
            ControllerKind::None => "zero",
            ControllerKind::External => "external",
            _ => "law",
        },
    };

    Ok(CheckReport {
        file: scenario.path.clone().unwrap_or_default(),
        name: scenario.file.name.clone(),
        model: summary,
        surface,
        initial: InitialReport {
            theta: [a[0], a[1]],
            theta_dot: [a_dot[0], a_dot[1]],
            q: a[2..].to_vec(),
            tip_m: tip,
            tip_radius_m: tip_radius,
            tip_deflection_m: model.tip_deflection(&a),
            clearance_m: clearance,
            energy_j: energy,
        },
        controller,
        step: StepReport {
            integrator: sim.integrator.to_string(),
            fixed_step: fixed,
            dt_s: sim.dt(),
            max_step_s: Some(scenario.max_step()).filter(|m| m.is_finite()),
            omega_max_rad_s: omega_max,
            dt_omega_max: dt_omega,
        },
        warnings,
    })
}

/// The human-readable report.
fn render(r: &CheckReport) -> String {
    let m = &r.model;
    let mut rep = Report::default();
    rep.line("scenario", format!("{} ({})", r.name, r.file));
    rep.line(
        "model",
        format!(
            "{} degrees of freedom: theta1, theta2{} and {} mode{} of link 2 ({})",
            m.dof,
            m.link1_beam.as_ref().map_or(String::new(), |b| format!(", {} of link 1", b.modes)),
            m.modes,
            if m.modes == 1 { "" } else { "s" },
            m.boundary
        ),
    );
    rep.line(
        "masses",
        format!(
            "link 1 {}{} kg; link 2 beam {} kg (rho A l), tip mass {} kg",
            if m.link1_beam.is_some() { "root body " } else { "" },
            num(m.link1_mass_kg, 6),
            num(m.link2_beam_mass_kg, 6),
            num(m.tip_mass_kg, 6)
        ),
    );
    let freqs: Vec<String> = m
        .natural_frequencies_rad_s
        .iter()
        .zip(&m.natural_frequencies_hz)
        .enumerate()
        .map(|(j, (w, f))| format!("{}: {} rad/s ({} Hz)", j + 1, num(*w, 6), num(*f, 6)))
        .collect();
    rep.line("frequencies", freqs.join("\n"));
    if let Some(b1) = &m.link1_beam {
        let f1: Vec<String> = b1
            .natural_frequencies_rad_s
            .iter()
            .enumerate()
            .map(|(j, w)| format!("{}: {} rad/s ({} Hz)", j + 1, num(*w, 6), num(*w / TAU, 6)))
            .collect();
        rep.line(
            "link 1",
            format!(
                "flexible: {} mode{} ({}; q[0..{}] of the modal coordinates), beam {} kg (rho A l); frequencies\n{}",
                b1.modes,
                if b1.modes == 1 { "" } else { "s" },
                b1.boundary,
                b1.modes,
                num(b1.beam_mass_kg, 6),
                f1.join("\n")
            ),
        );
    }

    match &r.surface {
        None => rep.line("surface", "none (free motion)"),
        Some(s) => {
            let far = match s.reach.surface_distances_m[1] {
                Some(f) => format!("{} m", num(f, 6)),
                None => "unbounded".to_string(),
            };
            let mut text = format!(
                "{} ({})\n\
                 reachable: the undeformed tip spans radii {} m .. {} m; the surface lies {} m .. {} from joint 1; \
                 reachable at distances {} m .. {} m from joint 1",
                s.description,
                s.free_side,
                num(s.reach.reach_min_m, 6),
                num(s.reach.reach_max_m, 6),
                num(s.reach.surface_distances_m[0].unwrap_or(0.0), 6),
                far,
                num(s.reach.reachable_distances_m[0], 6),
                num(s.reach.reachable_distances_m[1], 6),
            );
            if let (Some(t2), Some(d0), Some(dpi)) = (s.reach.elbow_angle_rad, s.reach.distance_from_stretched_rad, s.reach.distance_from_folded_rad) {
                text.push_str(&format!(
                    "\nelbow on the circle: theta2 = +/-{} rad; {} rad from theta2 = 0, {} rad from pi",
                    num(t2, 6),
                    num(d0, 4),
                    num(dpi, 4)
                ));
            } else {
                let arcs: Vec<String> =
                    s.reach.reachable_arcs_m.iter().map(|[a, b]| format!("{} .. {} m", num(*a, 4), num(*b, 4))).collect();
                text.push_str(&format!("\nreachable arc length: {}", arcs.join(", ")));
                for (set, what) in [
                    ("arm", "elbow straight or folded"),
                    ("link2_along_normal", "link 2 along the normal"),
                    ("joint1_unloaded", "joint 1 unloaded"),
                ] {
                    let arcs: Vec<String> = s
                        .reach.singular_arcs
                        .iter()
                        .filter(|a| a.set.name() == set)
                        .map(|a| format!("{} .. {} m", num(a.from_m, 4), num(a.to_m, 4)))
                        .collect();
                    if !arcs.is_empty() {
                        text.push_str(&format!("\nnear-singular ({what}) at arc length {}", arcs.join(", ")));
                    }
                }
            }
            if let Some(f) = &s.reach.initial_foot {
                text.push_str(&format!(
                    "\nnearest the initial tip: ({}, {}) m, arc length {} m, {} m from joint 1{}",
                    num(f.point_m[0], 6),
                    num(f.point_m[1], 6),
                    num(f.arc_length_m, 6),
                    num(f.distance_m, 6),
                    if f.reachable {
                        format!(
                            "; the arm there: theta = {} rad, link 2 at {} rad from the normal",
                            vector(&f.theta, 6),
                            num(f.link2_normal_angle_rad, 4)
                        )
                    } else {
                        " (out of reach)".to_string()
                    }
                ));
            }
            rep.line("surface", text);
        }
    }

    let i = &r.initial;
    let mut init = format!(
        "theta = {} rad, theta_dot = {} rad/s, q = {} m\n\
         tip at {} m, |tip| = {} m, deflection {} m",
        vector(&i.theta, 6),
        vector(&i.theta_dot, 6),
        vector(&i.q, 6),
        vector(&i.tip_m, 6),
        num(i.tip_radius_m, 6),
        num(i.tip_deflection_m, 6)
    );
    if let Some(c) = i.clearance_m {
        if c == 0.0 {
            init.push_str("\non the surface (in contact)");
        } else {
            init.push_str(&format!("\n{} m from the surface, on the free side", num(c, 6)));
        }
    }
    init.push_str(&format!("\nenergy H = {} J", num(i.energy_j, 6)));
    rep.line("initial", init);

    let c = &r.controller;
    let hold = if c.rate_hz > 0.0 {
        format!("at {} Hz, each held over its period (zero-order hold)", c.rate_hz)
    } else {
        "evaluated continuously (rate_hz = 0)".to_string()
    };
    rep.line(
        "controller",
        match c.torques {
            "zero" => "none: zero joint torques".to_string(),
            "external" => format!(
                "external: torques from the caller {hold}; give them with `flexarm run {} --torques FILE.csv` \
                 (columns t, tau_1, tau_2)",
                r.file
            ),
            _ => format!("{}: torques computed by the law {hold}", c.kind),
        },
    );

    let s = &r.step;
    let step = if s.fixed_step {
        format!("dt = {} s (fixed step)", s.dt_s)
    } else {
        match s.max_step_s {
            Some(m) => format!("largest step {m} s"),
            None => "largest step unbounded".to_string(),
        }
    };
    rep.line(
        "step",
        format!(
            "{}, {step}; omega_max = {} rad/s, dt * omega_max = {}",
            s.integrator,
            num(s.omega_max_rad_s, 6),
            num(s.dt_omega_max, 3)
        ),
    );
    let verdict = match r.warnings.len() {
        0 => "ok".to_string(),
        1 => "ok, 1 warning".to_string(),
        n => format!("ok, {n} warnings"),
    };
    rep.line("result", verdict);
    rep.render()
}
