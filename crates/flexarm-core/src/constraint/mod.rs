//! Stage `constraint`: the surface the tip presses on, as a signed distance (the
//! gap), and the paper's joint constraints and Poisson brackets of the constraint
//! Hamiltonian system on the circle about joint 1.
//!
//! Files by stage: `shape.rs` the interface of a shape, [`SurfaceShape`] (level
//! set, curvature, arc length, extent, drawing, words), `circle.rs` and `line.rs`
//! the shipped shapes ([`Circle`], [`Line`]), `surface.rs` the [`Shape`] enum and its
//! dispatch (the one `match` on the shape) and [`Surface`] (a shape and its free
//! side: the gap and its derivatives), `joint.rs` the paper's circle about joint 1
//! and its joint constraint, `brackets.rs` the Poisson brackets and the lemma. A
//! shape of the user's own implements [`SurfaceShape`] and enters as
//! [`Shape::custom`] (docs/contact.md, "Surfaces").
//!
//! A [`Surface`] is a shape (a circle anywhere, a straight line, or the user's own)
//! and a free side with sign `s`: +1 when the tip lives on the side the shape's outward normal
//! points to (outside the circle; the side of the line its `normal` points to), -1
//! on the other. Its **gap** is the signed distance of the tip from the surface,
//! `g(a) = s phi(tip(a))` (m), >= 0 on the free side, with `phi = |x - c| - R` for
//! a circle and `phi = n . (x - p0)` for a line. The contact force on the arm is
//! `G^T mu` with `G = dg/da`; since |grad phi| = 1, `mu` is the normal force on
//! the tip in newtons. [`Surface::gap_terms_into`] gives g, G, the gap's rate and
//! its velocity-product acceleration on every shape, through the tip Jacobian.
//!
//! The paper's surface, a circle about joint 1 ([`CentredCircle`], paper eq. 11), is
//! the one case where the gap does not depend on theta1; it keeps a fast path
//! ([`CentredCircle::gap_terms_trig`], no tip Jacobian) equal to the general one to
//! rounding, and two descriptions of the constraint:
//!
//! - the gap `g = s (|tip| - R)` (m) and its Cartesian multiplier `mu` (N);
//! - the **joint constraint** of eq. 13-15, `Phi1(a) = k (theta2 - f(dE))`, where
//!   `f(dE)` is the elbow angle that puts the tip on the circle for the tip
//!   deflection `dE` (the paper's `acos z`) and `k = s sigma` with `sigma` = +1 on
//!   the elbow branch theta2 > 0, -1 on theta2 < 0. The sign `k` makes a positive
//!   multiplier `lambda1` press the tip onto the surface whatever the side and the
//!   branch; for the paper's case (outside, theta2 > 0) `k = 1` and Phi1 is the
//!   printed `theta2 - acos z`. `Phi2 = {Phi1, H} = dPhi1/da . M^-1 p` is its
//!   phase-space velocity form (eq. 16).
//!
//! `f` is written without the paper's closed form of z: with `rho = sqrt(l2^2 +
//! dE^2)` and `beta = atan2(dE, l2)`, the tip radius is `|tip|^2 = l1^2 + rho^2 +
//! 2 l1 rho cos(theta2 + beta)`, so `f(dE) = sigma acos(zt) - beta` with
//! `zt = (R^2 - l1^2 - rho^2) / (2 l1 rho)`. It is singular where `|zt| -> 1`
//! (elbow straight or folded: `d f / d dE` grows without bound).
//!
//! Poisson brackets are over the whole phase space (joints and modes):
//! `{F, G} = sum_i dF/da_i dG/dp_i - dF/dp_i dG/da_i`, so that `F_dot = {F, H}`.

mod brackets;
mod circle;
mod joint;
mod line;
mod shape;
mod surface;

pub use brackets::{bracket, BracketWork, Brackets};
pub use circle::Circle;
pub use joint::{CentredCircle, ElbowOnSurface, GapTerms, JointConstraint};
pub use line::{clip_to_window, segment_within, Line};
pub use shape::{Drawing, Parameter, Region, ShapeParameters, SurfaceShape};
pub use surface::{Gap, Shape, Side, Surface};

#[cfg(test)]
mod tests;
