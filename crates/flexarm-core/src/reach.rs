//! The reach of the arm: which circles about joint 1 the undeformed tip can follow,
//! and how far from singular the elbow is on them.
//!
//! With zero deflection the tip radius is `R(theta2) = sqrt(l1^2 + l2^2 + 2 l1 l2
//! cos theta2)`, which spans `|l1 - l2| ..= l1 + l2`. At the two ends the elbow is
//! straight (`theta2 = 0`) or folded (`theta2 = pi`), where `dR/dtheta2 = -l1 l2
//! sin theta2 / R` vanishes: `dtheta2/dR` is infinite and the constraint
//! `Phi1 = theta2 - acos z` of the paper (eq. 15) has no usable gradient. A circle
//! is therefore accepted only if its elbow angle keeps [`SINGULAR_ELBOW_MARGIN`]
//! from both ends.

use crate::error::Error;
use std::f64::consts::PI;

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
    fn elbow_angle_inverts_tip_radius() {
        for t2 in [0.02, 0.5, 1.5, 3.0] {
            let r = tip_radius(0.5, 0.4, t2);
            assert!((elbow_angle_on_circle(0.5, 0.4, r).unwrap() - t2).abs() < 1e-9, "{t2}");
        }
    }
}
