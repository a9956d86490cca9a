//! `flexarm check SCENARIO [--json]`: validates a scenario without simulating.
//!
//! Beyond parsing and building the model (which the core validates key by key), it
//! checks the physics a run would trip over: the surface circle must be reachable,
//! its elbow angle away from the singular configurations, the initial tip on the
//! free side of the surface, the initial inertia matrix positive definite, and a
//! fixed step small enough for the highest mode.

use crate::error::CliError;
use crate::output::{self, num, vector, Report};
use flexarm_core::model::Data;
use flexarm_core::reach;
use flexarm_core::{Model, Scenario};
use serde::Serialize;
use std::f64::consts::{PI, TAU};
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

/// Distance of the elbow angle on the circle from theta2 = 0 or pi below which the
/// constraint is called near-singular and warned about, rad (below
/// `reach::SINGULAR_ELBOW_MARGIN` = 0.01 rad the core refuses the circle).
const SINGULAR_MARGIN: f64 = 0.05;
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
    /// Present when `surface.shape = "circle"`.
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
}

#[derive(Debug, Serialize)]
struct SurfaceReport {
    /// Circle radius R about joint 1, m.
    radius_m: f64,
    /// The free side, `"outside"` (|tip| >= R) or `"inside"`.
    side: String,
    /// The undeformed tip reaches radii in [|l1 - l2|, l1 + l2], m.
    reach_min_m: f64,
    reach_max_m: f64,
    /// Elbow angle with the undeformed tip on the circle, |theta2*|, rad (the
    /// configuration is theta2 = +theta2* or -theta2*).
    elbow_angle_rad: f64,
    /// |theta2*| - 0: distance from the stretched singular configuration, rad.
    distance_from_stretched_rad: f64,
    /// pi - |theta2*|: distance from the folded singular configuration, rad.
    distance_from_folded_rad: f64,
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
    /// Whether `dt` is the fixed step (rk4, symplectic) or the largest step.
    fixed_step: bool,
    /// `sim.dt`, s.
    dt_s: f64,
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
    let summary = ModelSummary {
        dof: model.dof(),
        modes: model.modes(),
        boundary: b.boundary.name(),
        link1_mass_kg: p.link1.mass,
        link2_beam_mass_kg: b.beam_mass(),
        tip_mass_kg: b.tip_mass,
        natural_frequencies_hz: omegas.iter().map(|w| w / TAU).collect(),
        natural_frequencies_rad_s: omegas.clone(),
    };

    // Surface: reachability of the circle by the undeformed tip, whose radius is
    // sqrt(l1^2 + l2^2 + 2 l1 l2 cos theta2), and the elbow angle on it.
    let sf = &scenario.file.surface;
    let surface = if sf.shape == "circle" {
        let (l1, l2, r) = (p.link1.length, b.length, sf.radius);
        let (lo, hi) = reach::reach(l1, l2);
        // The core refuses unreachable and singular circles when it parses the file.
        let t2 = reach::elbow_angle_on_circle(l1, l2, r)
            .map_err(|e| CliError::from(scenario.error_at("surface.radius", e.to_string())))?;
        let (d0, dpi) = (t2, PI - t2);
        if d0.min(dpi) < SINGULAR_MARGIN {
            let (which, d) =
                if d0 <= dpi { ("theta2 = 0 (arm stretched)", d0) } else { ("theta2 = pi (arm folded)", dpi) };
            warnings.push(
                scenario
                    .error_at(
                        "surface.radius",
                        format!(
                            "on the circle of radius {r} m the elbow angle is theta2* = {} rad, {} rad from the \
                             singular configuration {which} (less than {SINGULAR_MARGIN} rad): the constraint is \
                             nearly singular there; a radius nearer sqrt(l1^2 + l2^2) = {} m is better conditioned",
                            num(t2, 6),
                            num(d, 3),
                            num((l1 * l1 + l2 * l2).sqrt(), 6)
                        ),
                    )
                    .to_string(),
            );
        }
        Some(SurfaceReport {
            radius_m: r,
            side: sf.side.clone(),
            reach_min_m: lo,
            reach_max_m: hi,
            elbow_angle_rad: t2,
            distance_from_stretched_rad: d0,
            distance_from_folded_rad: dpi,
        })
    } else {
        None
    };

    // Initial state: tip position (deflection included) and its side of the surface.
    let (a, a_dot) = scenario.initial_state();
    let tip = model.tip_position(&a);
    let tip_radius = tip[0].hypot(tip[1]);
    let clearance = match &surface {
        None => None,
        Some(s) => {
            let outside = s.side == "outside";
            // The core refuses an initial tip on the wrong side when it parses the file.
            let c = if outside { tip_radius - s.radius_m } else { s.radius_m - tip_radius };
            Some(c.max(0.0))
        }
    };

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
    let omega_max = omegas.iter().copied().fold(0.0, f64::max);
    let fixed = matches!(sim.integrator.as_str(), "rk4" | "symplectic");
    let dt_omega = sim.dt * omega_max;
    if fixed && dt_omega > MAX_DT_OMEGA {
        warnings.push(
            scenario
                .error_at(
                    "sim.dt",
                    format!(
                        "the fixed step is too large for the highest mode: dt * omega_max = {} s * {} rad/s = {} \
                         > {MAX_DT_OMEGA}, {}; use sim.dt <= {} s, fewer modes, or the adaptive \"rk45\" or \
                         \"implicit\" integrator",
                        sim.dt,
                        num(omega_max, 6),
                        num(dt_omega, 3),
                        if sim.integrator == "rk4" {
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
        kind: k.kind.clone(),
        rate_hz: k.rate_hz,
        torques: match k.kind.as_str() {
            "none" => "zero",
            "external" => "external",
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
            integrator: sim.integrator.clone(),
            fixed_step: fixed,
            dt_s: sim.dt,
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
            "{} degrees of freedom: theta1, theta2 and {} mode{} of link 2 ({})",
            m.dof,
            m.modes,
            if m.modes == 1 { "" } else { "s" },
            m.boundary
        ),
    );
    rep.line(
        "masses",
        format!(
            "link 1 {} kg; link 2 beam {} kg (rho A l), tip mass {} kg",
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

    match &r.surface {
        None => rep.line("surface", "none (free motion)"),
        Some(s) => {
            let free = if s.side == "outside" { ">=" } else { "<=" };
            rep.line(
                "surface",
                format!(
                    "circle of radius {} m about joint 1, free side {} (|tip| {free} {} m)\n\
                     reachable: the undeformed tip spans radii {} m .. {} m\n\
                     elbow on the circle: theta2 = +/-{} rad; {} rad from theta2 = 0, {} rad from pi",
                    s.radius_m,
                    s.side,
                    s.radius_m,
                    num(s.reach_min_m, 6),
                    num(s.reach_max_m, 6),
                    num(s.elbow_angle_rad, 6),
                    num(s.distance_from_stretched_rad, 4),
                    num(s.distance_from_folded_rad, 4)
                ),
            );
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
    rep.line(
        "step",
        format!(
            "{}, dt = {} s ({}); omega_max = {} rad/s, dt * omega_max = {}",
            s.integrator,
            s.dt_s,
            if s.fixed_step { "fixed step" } else { "largest step" },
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
