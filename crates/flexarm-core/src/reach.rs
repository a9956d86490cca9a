//! The reach of the arm: which circles about joint 1 the undeformed tip can follow,
//! and how far from singular the elbow is on them.
//!
//! With zero deflection the tip radius is `R(theta2) = sqrt(l1^2 + l2^2 + 2 l1 l2
//! cos theta2)`, which spans `|l1 - l2| ..= l1 + l2`. At the two ends the elbow is
//! straight (`theta2 = 0`) or folded (`theta2 = pi`), where `dR/dtheta2 = -l1 l2
//! sin theta2 / R` vanishes: `dtheta2/dR` is infinite and the constraint
//! `Phi1 = theta2 - acos z` of the paper (eq. 15) has no usable gradient. A circle
//! is therefore accepted only if its elbow angle keeps [`SINGULAR_ELBOW_MARGIN`]
//! from both ends. [`analysis`] locates the singular sets of the contact along any
//! surface (`flexarm check`'s report).

use crate::constraint::Surface;
use crate::error::Error;
use std::f64::consts::PI;

pub mod analysis;

/// Smallest distance of the elbow angle on the circle, `|theta2*|`, from 0 and from
/// pi that a scenario may use, rad. At 0.01 rad, `dtheta2/dR = R / (l1 l2 sin
/// theta2)` is 100 times its value at `theta2 = pi/2`; closer than that the radius
/// is within about `l1 l2 margin^2 / (2 R)` (12.5 um for the paper's arm) of the
/// singular reach, well inside the tip deflection, and the constraint is
/// numerically singular. `flexarm check` also warns below a wider margin.
pub const SINGULAR_ELBOW_MARGIN: f64 = 0.01;

/// Radii reached by the undeformed tip, `(|l1 - l2|, l1 + l2)`, m.
pub fn reach(l1: f64, l2: f64) -> (f64, f64) {
    ((l1 - l2).abs(), l1 + l2)
}

/// Tip radius with zero deflection at elbow angle `theta2`, m:
/// `sqrt(l1^2 + l2^2 + 2 l1 l2 cos theta2)`.
pub fn tip_radius(l1: f64, l2: f64, theta2: f64) -> f64 {
    (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * theta2.cos()).max(0.0).sqrt()
}

/// Elbow angle `|theta2*|` in `[0, pi]` (rad) that puts the undeformed tip on the
/// circle of `radius` (m) about joint 1: `acos((R^2 - l1^2 - l2^2) / (2 l1 l2))`.
///
/// Errors: [`Error::UnreachableSurface`] when `radius` lies outside the reach
/// `|l1 - l2| ..= l1 + l2` (or is not finite), [`Error::SingularSurface`] when it is
/// reachable only within [`SINGULAR_ELBOW_MARGIN`] of the stretched or folded elbow.
///
/// ```
/// use flexarm_core::reach::elbow_angle_on_circle;
/// // The paper's arm, l1 = l2 = 0.5 m, on R = 0.5 m: theta2* = 2 pi / 3.
/// let t2 = elbow_angle_on_circle(0.5, 0.5, 0.5).unwrap();
/// assert!((t2 - 2.0 * std::f64::consts::FRAC_PI_3).abs() < 1e-12);
/// assert!(elbow_angle_on_circle(0.5, 0.5, 1.2).is_err()); // beyond l1 + l2
/// assert!(elbow_angle_on_circle(0.5, 0.5, 1.0).is_err()); // stretched: singular
/// ```
pub fn elbow_angle_on_circle(l1: f64, l2: f64, radius: f64) -> Result<f64, Error> {
    let (min, max) = reach(l1, l2);
    if !(radius.is_finite() && radius >= min && radius <= max) {
        return Err(Error::UnreachableSurface { radius, min, max });
    }
    let cos_t2 = ((radius * radius - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let elbow = cos_t2.acos();
    if elbow < SINGULAR_ELBOW_MARGIN || PI - elbow < SINGULAR_ELBOW_MARGIN {
        return Err(Error::SingularSurface {
            radius,
            elbow_angle: elbow,
            margin: SINGULAR_ELBOW_MARGIN,
            min: tip_radius(l1, l2, PI - SINGULAR_ELBOW_MARGIN),
            max: tip_radius(l1, l2, SINGULAR_ELBOW_MARGIN),
        });
    }
    Ok(elbow)
}

/// Distances of a surface's points from joint 1, `(near, far)`, m: a circle of
/// radius R about c spans `| |c| - R | ..= |c| + R`, a line at distance `delta =
/// |n . p0|` spans `delta ..` (far = inf).
pub fn surface_distances(surface: &Surface) -> (f64, f64) {
    surface.distance_range([0.0, 0.0])
}

/// Whether the undeformed tip can reach `surface` with the elbow away from
/// straight and folded: the band of usable tip radii (the tip radii at
/// [`SINGULAR_ELBOW_MARGIN`] from either end of the reach) must meet the surface's
/// distances from joint 1. Returns the overlap `(lo, hi)`, m. The circle about
/// joint 1 gives the errors of [`elbow_angle_on_circle`].
pub fn surface_reach(l1: f64, l2: f64, surface: &Surface) -> Result<(f64, f64), Error> {
    if let Some(c) = surface.centred() {
        elbow_angle_on_circle(l1, l2, c.radius)?;
        return Ok((c.radius, c.radius));
    }
    let (near, far) = surface_distances(surface);
    let min = tip_radius(l1, l2, PI - SINGULAR_ELBOW_MARGIN);
    let max = tip_radius(l1, l2, SINGULAR_ELBOW_MARGIN);
    let (lo, hi) = (near.max(min), far.min(max));
    if !(lo < hi) {
        return Err(Error::SurfaceOutOfReach { surface: surface.describe(), near, far, min, max, margin: SINGULAR_ELBOW_MARGIN });
    }
    Ok((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ends_of_the_reach_are_singular_and_beyond_them_unreachable() {
        let (l1, l2) = (0.5, 0.3);
        assert_eq!(reach(l1, l2), (0.2, 0.8));
        for r in [0.1, 0.9, f64::NAN, f64::INFINITY, -0.5] {
            assert!(matches!(elbow_angle_on_circle(l1, l2, r), Err(Error::UnreachableSurface { .. })), "{r}");
        }
        for r in [0.2, 0.8, 0.8 - 1e-7, 0.2 + 1e-7] {
            assert!(matches!(elbow_angle_on_circle(l1, l2, r), Err(Error::SingularSurface { .. })), "{r}");
        }
        // The accepted band's ends are the tip radii at the margin.
        let Err(Error::SingularSurface { min, max, .. }) = elbow_angle_on_circle(l1, l2, 0.8) else { panic!() };
        assert!(elbow_angle_on_circle(l1, l2, max + 1e-9).is_err());
        assert!(elbow_angle_on_circle(l1, l2, min - 1e-9).is_err());
        assert!(elbow_angle_on_circle(l1, l2, min + 1e-9).is_ok());
        assert!(elbow_angle_on_circle(l1, l2, max - 1e-9).is_ok());
    }

    #[test]
    fn a_surface_is_reachable_where_its_distances_meet_the_usable_band() {
        use crate::constraint::{Shape, Side};
        let (l1, l2) = (0.5, 0.5);
        let line = |x: f64| Surface { shape: Shape::Line { point: [x, 0.3], normal: [1.0, 0.0] }, side: Side::Inside };
        // The wall X = 0.7 m: distances 0.7 .. inf meet the band up to ~1 m.
        let (lo, hi) = surface_reach(l1, l2, &line(0.7)).unwrap();
        assert_eq!(lo, 0.7);
        assert!((hi - tip_radius(l1, l2, SINGULAR_ELBOW_MARGIN)).abs() < 1e-15);
        assert!(matches!(surface_reach(l1, l2, &line(1.2)), Err(Error::SurfaceOutOfReach { .. })));
        // Beyond the stretched arm by less than the singular sliver: refused too.
        assert!(surface_reach(l1, l2, &line(1.0 - 1e-6)).is_err());
        // A circle about (0.4, 0) of radius 0.3 spans 0.1 ..= 0.7 m from joint 1.
        let off = Surface { shape: Shape::Circle { center: [0.4, 0.0], radius: 0.3 }, side: Side::Outside };
        assert_eq!(surface_distances(&off), (0.10000000000000003, 0.7));
        assert!(surface_reach(l1, l2, &off).is_ok());
        // A small circle far away is out of reach; one around the whole reach too.
        let far = Surface { shape: Shape::Circle { center: [2.0, 0.0], radius: 0.5 }, side: Side::Outside };
        assert!(surface_reach(l1, l2, &far).is_err());
        let around = Surface { shape: Shape::Circle { center: [0.1, 0.0], radius: 1.5 }, side: Side::Inside };
        assert!(surface_reach(l1, l2, &around).is_err());
    }

    #[test]
    fn elbow_angle_inverts_tip_radius() {
        for t2 in [0.02, 0.5, 1.5, 3.0] {
            let r = tip_radius(0.5, 0.4, t2);
            assert!((elbow_angle_on_circle(0.5, 0.4, r).unwrap() - t2).abs() < 1e-9, "{t2}");
        }
    }
}
