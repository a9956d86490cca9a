//! Linearised loops and plants: not for the hot path (they allocate).
//!
//! - [`contact_loop`]: the continuous-time closed loop of a Hamiltonian law in
//!   rigid contact, on the constraint manifold ([`ContactLoop`]).
//! - [`sampled`]: the sampled closed loop of any law over one control period, from
//!   the simulator's own step ([`sampled_map`]).
//! - [`plant`]: the open-loop plant's `A, B, C, D` in free motion and in contact
//!   ([`linearize`], [`linearize_at`]).
//!
//! Every one of them sees the law through the [`Controller`](crate::control::Controller)
//! interface only.

pub mod contact_loop;
pub mod plant;
pub mod sampled;

pub use contact_loop::{max_real_part, operating_point, ContactLoop, Law};
pub use plant::{linearize, linearize_at, linearize_locked, Linearization, Oscillation, LINEARIZE_STEP, LINEAR_OUTPUTS};
pub use sampled::{sampled_map, sampled_map_with_step, Mode, SampledMap, MAP_STEP};

use crate::constraint::Surface;
use crate::error::Error;
use crate::model::Model;

/// The name of coordinate `i` of `a`: `theta1`, `theta2`, then `q1`, `q2`, ...
pub(crate) fn coordinate_name(i: usize) -> String {
    match i {
        0 => "theta1".to_string(),
        1 => "theta2".to_string(),
        _ => format!("q{}", i - 1),
    }
}

/// The joint coordinate eliminated on a rigid contact's constraint manifold at `a`:
/// the one whose gap derivative is the larger (an error naming time `t` where the
/// gap depends on neither joint).
pub(crate) fn eliminated_joint(model: &Model, s: &Surface, a: &[f64], t: f64) -> Result<usize, Error> {
    let d = model.dof();
    let (mut jac, mut g) = (vec![0.0; 2 * d], vec![0.0; d]);
    s.gap_gradient_into(model, a, &mut jac, &mut g);
    let k = if g[1].abs() >= g[0].abs() { 1 } else { 0 };
    if !(g[k].abs() > 1e-9) {
        return Err(Error::InvalidArgument(format!(
            "the gap does not depend on the joints at t = {} s (dg/dtheta = [{:e}, {:e}]): a singular contact",
            crate::error::Time(t),
            g[0],
            g[1]
        )));
    }
    Ok(k)
}

/// Puts a perturbed state back on the surface `s`: Newton on `g` for `a[k]`, then
/// `a_dot[k]` from `G a_dot = 0`, so that `g = g_dot = 0` exactly.
pub(crate) fn put_on_surface(model: &Model, s: &Surface, k: usize, a: &mut [f64], v: &mut [f64]) -> Result<(), Error> {
    let d = model.dof();
    let (mut jac, mut g) = (vec![0.0; 2 * d], vec![0.0; d]);
    let mut converged = false;
    for _ in 0..50 {
        let gap = s.gap_gradient_into(model, a, &mut jac, &mut g);
        if gap.abs() < 1e-15 {
            converged = true;
            break;
        }
        a[k] -= gap / g[k];
    }
    if !converged {
        return Err(Error::InvalidArgument("linearisation: the perturbed state could not be put back on the surface".into()));
    }
    s.gap_gradient_into(model, a, &mut jac, &mut g);
    let rest: f64 = (0..d).filter(|&i| i != k).map(|i| g[i] * v[i]).sum();
    v[k] = -rest / g[k];
    Ok(())
}
