//! `flexarm check SCENARIO [--json]`: validates a scenario without simulating.
//!
//! Beyond parsing and building the model (which the core validates key by key), it
//! checks the physics a run would trip over: the surface must be reachable (the
//! distances of its points from joint 1 must meet the band of usable tip radii), the
//! initial tip on the free side of the surface (both refused at parse, exit 2), the
//! initial inertia matrix positive definite, and a fixed step small enough for the
//! highest mode.
//!
//! It warns near the singular sets of the contact (docs/controller.md): the **arm
//! singular** set (elbow straight or folded, theta2 within [`SINGULAR_MARGIN`] of 0
//! or pi), **link 2 along the surface normal** (the elbow cannot press: dg/dtheta2 =
//! 0) and, off the circle about joint 1, **joint 1 unloaded** (the normal through
//! the contact point passes through joint 1: the force has no moment about it). The
//! sets are located along the reachable surface by sampling it ([`SAMPLES`] points)
//! with the arm put on each point by inverse kinematics (undeformed link 2, the
//! elbow branch of the initial theta2), and reported as arc-length intervals; a
//! warning is given where they matter: at the foot of the initial tip on the surface
//! (where the tip first presses when it moves straight in), and, for a law tracking
//! `controller.arc_length_desired` on a surface other than the circle about joint
//! 1, where the reference over the run crosses the arm-singular set or leaves the
//! reachable surface.

use crate::error::CliError;
use crate::output::{self, num, vector, Report};
use flexarm_core::constraint::Surface;
use flexarm_core::model::Data;
use flexarm_core::reach;
use flexarm_core::control::ControllerKind;
use flexarm_core::integrate::IntegratorKind;
use flexarm_core::names::Named;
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
/// Points sampled along the reachable surface (and along the arc-length reference).
const SAMPLES: usize = 721;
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
    /// The undeformed tip reaches radii in [|l1 - l2|, l1 + l2], m.
    reach_min_m: f64,
    reach_max_m: f64,
    /// Distances of the surface's points from joint 1, [near, far], m (far `null`:
    /// unbounded, a line).
    surface_distances_m: [Option<f64>; 2],
    /// The reachable distances from joint 1: the overlap of the surface's distances
    /// with the band of usable tip radii (elbow at least 0.01 rad from straight and
    /// folded), [from, to], m.
    reachable_distances_m: [f64; 2],
    /// The reachable part of the surface as arc-length intervals [from, to], m
    /// (`Surface::arc_length`; the whole circle about joint 1 is one interval).
    reachable_arcs_m: Vec<[f64; 2]>,
    /// Arc-length intervals of the reachable surface near a singular set.
    singular_arcs: Vec<SingularArc>,
    /// The arm on the surface point nearest the initial tip.
    initial_foot: Option<FootReport>,
    /// Elbow angle with the undeformed tip on the circle about joint 1, |theta2*|,
    /// rad (the configuration is theta2 = +theta2* or -theta2*); circle about joint 1.
    elbow_angle_rad: Option<f64>,
    /// |theta2*| - 0: distance from the stretched singular configuration, rad.
    distance_from_stretched_rad: Option<f64>,
    /// pi - |theta2*|: distance from the folded singular configuration, rad.
    distance_from_folded_rad: Option<f64>,
}

/// An arc of the reachable surface near a singular set.
#[derive(Debug, Serialize)]
struct SingularArc {
    /// `"arm"` (elbow straight or folded), `"link2_along_normal"` or
    /// `"joint1_unloaded"`.
    set: &'static str,
    /// Arc-length interval, m.
    from_m: f64,
    to_m: f64,
}

/// The arm with the undeformed tip at a surface point.
#[derive(Debug, Serialize)]
struct FootReport {
    /// The point, m, base frame.
    point_m: [f64; 2],
    /// Its arc length, m.
    arc_length_m: f64,
    /// Its distance from joint 1, m.
    distance_m: f64,
    /// Within the reachable distances.
    reachable: bool,
    /// Joint angles putting the undeformed tip there (the initial elbow branch), rad.
    theta: [f64; 2],
    /// Measures of the singular sets there: the elbow's distance from straight or
    /// folded, rad; the angle between link 2 and the normal line, rad (0: along it);
    /// the moment arm of the normal force about joint 1, m (0: joint 1 unloaded).
    elbow_margin_rad: f64,
    link2_normal_angle_rad: f64,
    joint1_moment_arm_m: f64,
}

/// The arm put on surface point `p` by inverse kinematics (undeformed link 2, elbow
/// branch `sigma` = +-1), and its singular-set measures against the normal `n` at
/// `p`: `(theta, elbow margin rad, link 2 - normal angle rad, joint 1 moment arm m)`.
fn arm_at(l1: f64, l2: f64, sigma: f64, p: [f64; 2], n: [f64; 2]) -> ([f64; 2], f64, f64, f64) {
    let r = p[0].hypot(p[1]);
    let c2 = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let t2 = sigma * c2.acos();
    let t1 = p[1].atan2(p[0]) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
    let elbow = t2.abs().min(PI - t2.abs());
    let (us, uc) = (t1 + t2).sin_cos();
    // |u2 x n| = sin of the angle between link 2 and the normal line.
    let link2 = (uc * n[1] - us * n[0]).abs().clamp(0.0, 1.0).asin();
    let arm = (p[0] * n[1] - p[1] * n[0]).abs();
    ([t1, t2], elbow, link2, arm)
}

/// Runs of consecutive `true` flags of `samples` (arc length, flag) as intervals.
fn runs(samples: &[(f64, bool)]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    let mut open: Option<[f64; 2]> = None;
    for &(s, flag) in samples {
        match (&mut open, flag) {
            (Some(run), true) => run[1] = s,
            (None, true) => open = Some([s, s]),
            (Some(run), false) => {
                out.push(*run);
                open = None;
            }
            (None, false) => {}
        }
    }
    out.extend(open);
    out
}

/// Sample points of `surface` (arc length, point), [`SAMPLES`] of them: a circle all
/// round, a line over the part within `far` (m) of joint 1 (`Surface::arc_range_within`).
fn surface_samples(surface: &Surface, far: f64) -> Vec<(f64, [f64; 2])> {
    let (from, to) = surface.arc_range_within([0.0, 0.0], far);
    (0..SAMPLES)
        .map(|k| {
            let s = from + (to - from) * k as f64 / (SAMPLES - 1) as f64;
            (s, surface.point_at(s))
        })
        .collect()
}

/// The reachable surface, its singular arcs, the initial tip's foot and the warnings.
fn surface_report(
    scenario: &Scenario,
    model: &Model,
    surface: &Surface,
    a: &[f64],
    warnings: &mut Vec<String>,
) -> Result<SurfaceReport, CliError> {
    let p = &model.params;
    let (l1, l2) = (p.link1.length, p.link2.length);
    let sf = &scenario.file.surface;
    let centred = surface.centred();
    let key = if centred.is_some() { "surface.radius" } else { "surface" };
    // The core refuses unreachable surfaces when it parses the file.
    let (lo, hi) =
        reach::surface_reach(l1, l2, surface).map_err(|e| CliError::from(scenario.error_at(key, e.to_string())))?;
    let (near, far) = reach::surface_distances(surface);
    let sigma = if a[1] < 0.0 { -1.0 } else { 1.0 };
    let margin_sin = SINGULAR_MARGIN.sin();
    let in_band = |q: [f64; 2]| {
        let r = q[0].hypot(q[1]);
        r >= lo - 1e-12 && r <= hi + 1e-12
    };

    // Along the reachable surface (the circle about joint 1 is at one radius: its
    // elbow angle says it all, below).
    let (mut reachable_arcs, mut singular_arcs) = (Vec::new(), Vec::new());
    match centred {
        Some(c) => reachable_arcs.push([-PI * c.radius, PI * c.radius]),
        None => {
            let samples = surface_samples(surface, hi);
            let flags: Vec<(f64, [bool; 4])> = samples
                .iter()
                .map(|&(s, q)| {
                    let reachable = in_band(q);
                    let (_, elbow, link2, arm) = arm_at(l1, l2, sigma, q, surface.frame(q).0);
                    let r = q[0].hypot(q[1]).max(1e-12);
                    (s, [reachable, reachable && elbow < SINGULAR_MARGIN, reachable && link2 < SINGULAR_MARGIN, reachable && arm / r < margin_sin])
                })
                .collect();
            let column = |k: usize| flags.iter().map(|(s, f)| (*s, f[k])).collect::<Vec<_>>();
            reachable_arcs = runs(&column(0));
            for (k, set) in [(1, "arm"), (2, "link2_along_normal"), (3, "joint1_unloaded")] {
                for [from, to] in runs(&column(k)) {
                    singular_arcs.push(SingularArc { set, from_m: from, to_m: to });
                }
            }
        }
    }

    // The foot of the initial tip on the surface.
    let tip = model.tip_position(a);
    let foot_point = surface.point_at(surface.arc_length(tip));
    let foot = foot_point.iter().all(|x| x.is_finite()).then(|| {
        let (theta, elbow, link2, arm) = arm_at(l1, l2, sigma, foot_point, surface.frame(foot_point).0);
        FootReport {
            point_m: foot_point,
            arc_length_m: surface.arc_length(foot_point),
            distance_m: foot_point[0].hypot(foot_point[1]),
            reachable: in_band(foot_point),
            theta,
            elbow_margin_rad: elbow,
            link2_normal_angle_rad: link2,
            joint1_moment_arm_m: arm,
        }
    });
    if let Some(f) = &foot {
        let at = format!("at the surface point nearest the initial tip, ({}, {}) m", num(f.point_m[0], 6), num(f.point_m[1], 6));
        if !f.reachable {
            warnings.push(
                scenario
                    .error_at(
                        "initial.theta",
                        format!(
                            "{at}, {} m from joint 1, the arm cannot reach the surface (reachable distances {} .. {} \
                             m): moving straight in, the tip will not touch there",
                            num(f.distance_m, 6),
                            num(lo, 6),
                            num(hi, 6)
                        ),
                    )
                    .to_string(),
            );
        } else if centred.is_none() {
            let r = f.distance_m.max(1e-12);
            let mut near_sets = Vec::new();
            if f.elbow_margin_rad < SINGULAR_MARGIN {
                near_sets.push(format!(
                    "the elbow is {} rad from straight or folded (theta2 = {} rad)",
                    num(f.elbow_margin_rad, 3),
                    num(f.theta[1], 6)
                ));
            }
            if f.link2_normal_angle_rad < SINGULAR_MARGIN {
                near_sets.push(format!(
                    "link 2 is {} rad from the surface normal (the elbow cannot press along it)",
                    num(f.link2_normal_angle_rad, 3)
                ));
            }
            if f.joint1_moment_arm_m / r < margin_sin {
                near_sets.push(format!(
                    "the normal passes {} m from joint 1 (joint 1 nearly unloaded)",
                    num(f.joint1_moment_arm_m, 3)
                ));
            }
            if !near_sets.is_empty() {
                warnings.push(
                    scenario
                        .error_at(
                            "initial.theta",
                            format!(
                                "{at}, near a singular set of the contact (below {SINGULAR_MARGIN} rad): {}",
                                near_sets.join("; ")
                            ),
                        )
                        .to_string(),
                );
            }
        }
    }

    // The arc-length reference of a law on a surface other than the circle about
    // joint 1: warn where it leaves the reachable surface or crosses the arm-singular set.
    let kind = scenario.experiment.controller.kind;
    if centred.is_none() && !matches!(kind, ControllerKind::None | ControllerKind::External) {
        if let Some((offset, rate)) = scenario.arc_length_reference() {
            let end = offset + rate * scenario.file.sim.duration;
            let (s0, s1) = (offset.min(end), offset.max(end));
            let mut unreachable = Vec::new();
            let mut singular = Vec::new();
            for k in 0..SAMPLES {
                let s = s0 + (s1 - s0) * k as f64 / (SAMPLES - 1) as f64;
                let q = surface.point_at(s);
                let ok = in_band(q);
                let (_, elbow, _, _) = arm_at(l1, l2, sigma, q, surface.frame(q).0);
                unreachable.push((s, !ok));
                singular.push((s, ok && elbow < SINGULAR_MARGIN));
            }
            let show = |r: &[[f64; 2]]| r.iter().map(|[a, b]| format!("{} .. {} m", num(*a, 4), num(*b, 4))).collect::<Vec<_>>().join(", ");
            let (u, g) = (runs(&unreachable), runs(&singular));
            if !u.is_empty() {
                warnings.push(
                    scenario
                        .error_at(
                            "controller.arc_length_desired",
                            format!(
                                "the reference s*(t) runs over {} .. {} m of arc length in {} s and leaves the \
                                 reachable surface (distances {} .. {} m from joint 1) at s = {}",
                                num(offset, 6),
                                num(end, 6),
                                scenario.file.sim.duration,
                                num(lo, 6),
                                num(hi, 6),
                                show(&u)
                            ),
                        )
                        .to_string(),
                );
            }
            if !g.is_empty() {
                warnings.push(
                    scenario
                        .error_at(
                            "controller.arc_length_desired",
                            format!(
                                "the reference s*(t) crosses the arm-singular set (elbow within {SINGULAR_MARGIN} rad \
                                 of straight or folded) at s = {}",
                                show(&g)
                            ),
                        )
                        .to_string(),
                );
            }
        }
    }

    // The circle about joint 1: its elbow angle.
    let mut elbow = (None, None, None);
    if let Some(c) = centred {
        let r = c.radius;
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
        elbow = (Some(t2), Some(d0), Some(dpi));
    }

    let (lo_reach, hi_reach) = reach::reach(l1, l2);
    let parameters = surface.parameters();
    Ok(SurfaceReport {
        shape: parameters.shape,
        description: surface.describe(),
        free_side: surface.free_side(),
        radius_m: parameters.number("radius"),
        center_m: parameters.vector("center"),
        point_m: parameters.vector("point"),
        normal: parameters.vector("normal"),
        side: sf.side.name().to_string(),
        reach_min_m: lo_reach,
        reach_max_m: hi_reach,
        surface_distances_m: [Some(near), far.is_finite().then_some(far)],
        reachable_distances_m: [lo, hi],
        reachable_arcs_m: reachable_arcs,
        singular_arcs,
        initial_foot: foot,
        elbow_angle_rad: elbow.0,
        distance_from_stretched_rad: elbow.1,
        distance_from_folded_rad: elbow.2,
    })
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
            let far = match s.surface_distances_m[1] {
                Some(f) => format!("{} m", num(f, 6)),
                None => "unbounded".to_string(),
            };
            let mut text = format!(
                "{} ({})\n\
                 reachable: the undeformed tip spans radii {} m .. {} m; the surface lies {} m .. {} from joint 1; \
                 reachable at distances {} m .. {} m from joint 1",
                s.description,
                s.free_side,
                num(s.reach_min_m, 6),
                num(s.reach_max_m, 6),
                num(s.surface_distances_m[0].unwrap_or(0.0), 6),
                far,
                num(s.reachable_distances_m[0], 6),
                num(s.reachable_distances_m[1], 6),
            );
            if let (Some(t2), Some(d0), Some(dpi)) = (s.elbow_angle_rad, s.distance_from_stretched_rad, s.distance_from_folded_rad) {
                text.push_str(&format!(
                    "\nelbow on the circle: theta2 = +/-{} rad; {} rad from theta2 = 0, {} rad from pi",
                    num(t2, 6),
                    num(d0, 4),
                    num(dpi, 4)
                ));
            } else {
                let arcs: Vec<String> =
                    s.reachable_arcs_m.iter().map(|[a, b]| format!("{} .. {} m", num(*a, 4), num(*b, 4))).collect();
                text.push_str(&format!("\nreachable arc length: {}", arcs.join(", ")));
                for (set, what) in [
                    ("arm", "elbow straight or folded"),
                    ("link2_along_normal", "link 2 along the normal"),
                    ("joint1_unloaded", "joint 1 unloaded"),
                ] {
                    let arcs: Vec<String> = s
                        .singular_arcs
                        .iter()
                        .filter(|a| a.set == set)
                        .map(|a| format!("{} .. {} m", num(a.from_m, 4), num(a.to_m, 4)))
                        .collect();
                    if !arcs.is_empty() {
                        text.push_str(&format!("\nnear-singular ({what}) at arc length {}", arcs.join(", ")));
                    }
                }
            }
            if let Some(f) = &s.initial_foot {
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
