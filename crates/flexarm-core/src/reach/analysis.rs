//! The reach and the singular sets of the contact along a scenario's surface (what
//! `flexarm check` reports; docs/controller.md): the reachable part of the surface,
//! the arcs near a singular set, the arm at the initial tip's foot, and the
//! warnings, as a typed report ([`SurfaceReach`]) for the shells to render.
//!
//! The singular sets: the **arm singular** set (elbow straight or folded, theta2
//! within [`SINGULAR_MARGIN`] of 0 or pi), **link 2 along the surface normal** (the
//! elbow cannot press: dg/dtheta2 = 0) and, off the circle about joint 1, **joint 1
//! unloaded** (the normal through the contact point passes through joint 1: the
//! force has no moment about it). They are located along the reachable surface by
//! sampling it ([`SAMPLES`] points) with the arm put on each point by inverse
//! kinematics (undeformed link 2, the elbow branch of the initial theta2), and
//! reported as arc-length intervals; a warning is given where they matter: at the
//! foot of the initial tip on the surface (where the tip first presses when it moves
//! straight in), and, for a law tracking `controller.arc_length_desired` on a
//! surface other than the circle about joint 1, where the reference over the run
//! crosses the arm-singular set or leaves the reachable surface.

use super::{elbow_angle_on_circle, reach, surface_distances, surface_reach};
use crate::constraint::Surface;
use crate::control::ControllerKind;
use crate::error::ScenarioError;
use crate::{Model, Scenario};
use serde::Serialize;
use std::f64::consts::PI;

/// Distance from a singular set below which the contact is called near-singular
/// and warned about, rad (the elbow's angle from straight or folded, link 2's from
/// the normal, the normal's from joint 1 as seen from the contact point; below
/// [`super::SINGULAR_ELBOW_MARGIN`] = 0.01 rad the core refuses the circle).
pub const SINGULAR_MARGIN: f64 = 0.05;
/// Points sampled along the reachable surface (and along the arc-length reference).
pub const SAMPLES: usize = 721;

/// The reach of the arm along a surface and its singular arcs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SurfaceReach {
    /// The undeformed tip reaches radii in [|l1 - l2|, l1 + l2], m.
    pub reach_min_m: f64,
    /// See `reach_min_m`.
    pub reach_max_m: f64,
    /// Distances of the surface's points from joint 1, [near, far], m (far `None`:
    /// unbounded, a line).
    pub surface_distances_m: [Option<f64>; 2],
    /// The reachable distances from joint 1: the overlap of the surface's distances
    /// with the band of usable tip radii (elbow at least 0.01 rad from straight and
    /// folded), [from, to], m.
    pub reachable_distances_m: [f64; 2],
    /// The reachable part of the surface as arc-length intervals [from, to], m
    /// (`Surface::arc_length`; the whole circle about joint 1 is one interval).
    pub reachable_arcs_m: Vec<[f64; 2]>,
    /// Arc-length intervals of the reachable surface near a singular set (not
    /// sampled on the circle about joint 1: its elbow angle says it all).
    pub singular_arcs: Vec<SingularArc>,
    /// The arm on the surface point nearest the initial tip.
    pub initial_foot: Option<Foot>,
    /// Elbow angle with the undeformed tip on the circle about joint 1, |theta2*|,
    /// rad (the configuration is theta2 = +theta2* or -theta2*); circle about joint 1.
    pub elbow_angle_rad: Option<f64>,
    /// |theta2*| - 0: distance from the stretched singular configuration, rad.
    pub distance_from_stretched_rad: Option<f64>,
    /// pi - |theta2*|: distance from the folded singular configuration, rad.
    pub distance_from_folded_rad: Option<f64>,
    /// What a run would trip over, in the order found.
    #[serde(skip)]
    pub warnings: Vec<ReachWarning>,
}

/// A singular set of the contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SingularSet {
    /// The elbow straight or folded.
    Arm,
    /// Link 2 along the surface normal: the elbow cannot press.
    #[serde(rename = "link2_along_normal")]
    Link2AlongNormal,
    /// The normal through the contact point passes through joint 1.
    #[serde(rename = "joint1_unloaded")]
    Joint1Unloaded,
}

impl SingularSet {
    /// The set's name in the report: `"arm"`, `"link2_along_normal"`, `"joint1_unloaded"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Arm => "arm",
            Self::Link2AlongNormal => "link2_along_normal",
            Self::Joint1Unloaded => "joint1_unloaded",
        }
    }
}

/// An arc of the reachable surface near a singular set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SingularArc {
    /// Which set.
    pub set: SingularSet,
    /// Arc-length interval, m.
    pub from_m: f64,
    /// See `from_m`.
    pub to_m: f64,
}

/// The arm with the undeformed tip at a surface point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Foot {
    /// The point, m, base frame.
    pub point_m: [f64; 2],
    /// Its arc length, m.
    pub arc_length_m: f64,
    /// Its distance from joint 1, m.
    pub distance_m: f64,
    /// Within the reachable distances.
    pub reachable: bool,
    /// Joint angles putting the undeformed tip there (the initial elbow branch), rad.
    pub theta: [f64; 2],
    /// The elbow's distance from straight or folded, rad.
    pub elbow_margin_rad: f64,
    /// The angle between link 2 and the normal line, rad (0: along it).
    pub link2_normal_angle_rad: f64,
    /// The moment arm of the normal force about joint 1, m (0: joint 1 unloaded).
    pub joint1_moment_arm_m: f64,
}

/// A warning of the reach analysis, with its numbers (the shells word it).
#[derive(Clone, Debug, PartialEq)]
pub enum ReachWarning {
    /// The surface point nearest the initial tip is out of reach: moving straight
    /// in, the tip will not touch there.
    FootUnreachable {
        /// The point, m.
        point: [f64; 2],
        /// Its distance from joint 1, m.
        distance: f64,
        /// The reachable distances, m.
        reachable: [f64; 2],
    },
    /// The surface point nearest the initial tip is near a singular set (off the
    /// circle about joint 1).
    FootNearSingular {
        /// The point, m.
        point: [f64; 2],
        /// The elbow's margin and theta2 there, rad, when below [`SINGULAR_MARGIN`].
        elbow: Option<(f64, f64)>,
        /// Link 2's angle from the normal, rad, when below the margin.
        link2_normal_angle: Option<f64>,
        /// The normal's distance from joint 1, m, when its angle is below the margin.
        joint1_moment_arm: Option<f64>,
    },
    /// The arc-length reference over the run leaves the reachable surface.
    ReferenceUnreachable {
        /// s*(0) and s*(duration), m.
        from: f64,
        /// See `from`.
        to: f64,
        /// `sim.duration`, s.
        duration: f64,
        /// The reachable distances, m.
        reachable: [f64; 2],
        /// The arc-length intervals out of reach, m.
        arcs: Vec<[f64; 2]>,
    },
    /// The arc-length reference crosses the arm-singular set.
    ReferenceSingular {
        /// The arc-length intervals near it, m.
        arcs: Vec<[f64; 2]>,
    },
    /// The circle about joint 1 puts the elbow near straight or folded.
    CircleNearSingular {
        /// R, m.
        radius: f64,
        /// theta2* = acos(...), rad.
        elbow: f64,
        /// Nearer folded (pi) than stretched (0).
        folded: bool,
        /// Its distance from that configuration, rad.
        distance: f64,
        /// sqrt(l1^2 + l2^2), m: the best conditioned radius.
        better_radius: f64,
    },
}

impl ReachWarning {
    /// The scenario key the warning is about.
    pub fn key(&self) -> &'static str {
        match self {
            Self::FootUnreachable { .. } | Self::FootNearSingular { .. } => "initial.theta",
            Self::ReferenceUnreachable { .. } | Self::ReferenceSingular { .. } => "controller.arc_length_desired",
            Self::CircleNearSingular { .. } => "surface.radius",
        }
    }
}

/// The arm put on surface point `p` by inverse kinematics (undeformed link 2, elbow
/// branch `sigma` = +-1), and its singular-set measures against the normal `n` at
/// `p`: `(theta, elbow margin rad, link 2 - normal angle rad, joint 1 moment arm m)`.
pub fn arm_at(l1: f64, l2: f64, sigma: f64, p: [f64; 2], n: [f64; 2]) -> ([f64; 2], f64, f64, f64) {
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
pub fn runs(samples: &[(f64, bool)]) -> Vec<[f64; 2]> {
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

/// The reach analysis of `scenario` (its `model`, its plant `surface`, its initial
/// coordinates `a`). Errors (bad input, normally refused when the file was parsed):
/// the surface out of reach or singular, with the key.
pub fn analyse(scenario: &Scenario, model: &Model, surface: &Surface, a: &[f64]) -> Result<SurfaceReach, ScenarioError> {
    let p = &model.params;
    let (l1, l2) = (p.link1.length, p.link2.length);
    let centred = surface.centred();
    let key = if centred.is_some() { "surface.radius" } else { "surface" };
    let (lo, hi) = surface_reach(l1, l2, surface).map_err(|e| scenario.error_at(key, e.to_string()))?;
    let (near, far) = surface_distances(surface);
    let sigma = if a[1] < 0.0 { -1.0 } else { 1.0 };
    let margin_sin = SINGULAR_MARGIN.sin();
    let in_band = |q: [f64; 2]| {
        let r = q[0].hypot(q[1]);
        r >= lo - 1e-12 && r <= hi + 1e-12
    };
    let mut warnings = Vec::new();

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
                    (
                        s,
                        [
                            reachable,
                            reachable && elbow < SINGULAR_MARGIN,
                            reachable && link2 < SINGULAR_MARGIN,
                            reachable && arm / r < margin_sin,
                        ],
                    )
                })
                .collect();
            let column = |k: usize| flags.iter().map(|(s, f)| (*s, f[k])).collect::<Vec<_>>();
            reachable_arcs = runs(&column(0));
            for (k, set) in [(1, SingularSet::Arm), (2, SingularSet::Link2AlongNormal), (3, SingularSet::Joint1Unloaded)] {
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
        Foot {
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
        if !f.reachable {
            warnings.push(ReachWarning::FootUnreachable { point: f.point_m, distance: f.distance_m, reachable: [lo, hi] });
        } else if centred.is_none() {
            let r = f.distance_m.max(1e-12);
            let elbow = (f.elbow_margin_rad < SINGULAR_MARGIN).then_some((f.elbow_margin_rad, f.theta[1]));
            let link2_normal_angle = (f.link2_normal_angle_rad < SINGULAR_MARGIN).then_some(f.link2_normal_angle_rad);
            let joint1_moment_arm = (f.joint1_moment_arm_m / r < margin_sin).then_some(f.joint1_moment_arm_m);
            if elbow.is_some() || link2_normal_angle.is_some() || joint1_moment_arm.is_some() {
                warnings.push(ReachWarning::FootNearSingular {
                    point: f.point_m,
                    elbow,
                    link2_normal_angle,
                    joint1_moment_arm,
                });
            }
        }
    }

    // The arc-length reference of a law on a surface other than the circle about
    // joint 1: warn where it leaves the reachable surface or crosses the arm-singular set.
    let kind = scenario.experiment.controller.kind;
    if centred.is_none() && !matches!(kind, ControllerKind::None | ControllerKind::External) {
        if let Some((offset, rate)) = scenario.arc_length_reference() {
            let duration = scenario.file.sim.duration;
            let end = offset + rate * duration;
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
            let (u, g) = (runs(&unreachable), runs(&singular));
            if !u.is_empty() {
                warnings.push(ReachWarning::ReferenceUnreachable {
                    from: offset,
                    to: end,
                    duration,
                    reachable: [lo, hi],
                    arcs: u,
                });
            }
            if !g.is_empty() {
                warnings.push(ReachWarning::ReferenceSingular { arcs: g });
            }
        }
    }

    // The circle about joint 1: its elbow angle.
    let mut elbow = (None, None, None);
    if let Some(c) = centred {
        let r = c.radius;
        let t2 = elbow_angle_on_circle(l1, l2, r).map_err(|e| scenario.error_at("surface.radius", e.to_string()))?;
        let (d0, dpi) = (t2, PI - t2);
        if d0.min(dpi) < SINGULAR_MARGIN {
            warnings.push(ReachWarning::CircleNearSingular {
                radius: r,
                elbow: t2,
                folded: d0 > dpi,
                distance: d0.min(dpi),
                better_radius: (l1 * l1 + l2 * l2).sqrt(),
            });
        }
        elbow = (Some(t2), Some(d0), Some(dpi));
    }

    let (lo_reach, hi_reach) = reach(l1, l2);
    Ok(SurfaceReach {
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
        warnings,
    })
}
