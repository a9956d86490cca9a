//! The sampled closed loop over one control period, linearised from the
//! simulator's own step.

use super::{coordinate_name, eliminated_joint, put_on_surface};
use crate::contact::Tangential;
use crate::error::Error;
use crate::sim::{ContactMode, Simulator};

/// The sampled closed loop over one control period, linearised: the map
/// `x_k -> x_{k+1}` from one sample instant to the next, with the state
///
/// `x = [a without e, a_dot without e, w, tau_held]`
///
/// where `e` is the joint coordinate a rigid contact's constraint `g(a) = 0`
/// eliminates (the one of theta1, theta2 with the larger `|dg/dtheta|`; none off
/// the surface or on a compliant one), `w` the law's own continuous state
/// ([`Controller::internal_state`](crate::control::Controller::internal_state): integrators, filters) and `tau_held` the
/// torques held over the period that ended at the sample (in rigid contact the
/// force sensor reads the contact force under them; elsewhere they are not part
/// of the state). A perturbed state is lifted back onto the surface (`g = 0` by
/// Newton in `e`, `G a_dot = 0` for `e_dot`), so no multiplier belongs to the
/// constraint directions. The columns are central differences of the simulator's
/// own step (the same integrator, events, projection and law), time frozen at the
/// sample instant: the references move on as in the run, and the operating point
/// is the run's state, not an equilibrium. The multipliers' moduli say whether a
/// perturbation grows over a period (> 1) or decays (< 1).
#[derive(Clone, Debug)]
pub struct SampledMap {
    /// The sample instant, s.
    pub t: f64,
    /// The control period, s.
    pub period: f64,
    /// The contact mode at the sample.
    pub mode: ContactMode,
    /// The eliminated joint coordinate (0: theta1, 1: theta2) in rigid contact.
    pub eliminated: Option<usize>,
    /// The state's coordinates by name.
    pub names: Vec<String>,
    /// The operating point x.
    pub x: Vec<f64>,
    /// The map's Jacobian, n x n, row-major.
    pub matrix: Vec<f64>,
    /// The eigenvalues (the multipliers) `(re, im)` of the map without its frozen
    /// states, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// The states the period leaves unchanged and that change nothing else (their
    /// row and column those of the identity, to 1e-12): an integrator frozen
    /// before the touch, say. Each is a multiplier 1 that is not in
    /// `multipliers`.
    pub frozen: Vec<String>,
    /// How many values of the law's own state the map has
    /// ([`Controller::internal_state`](crate::control::Controller::internal_state); a law that lists none may still hide one).
    pub law_state: usize,
}

/// One multiplier as a continuous-time rate: `lambda = ln(mu) / T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// The multiplier `(re, im)`.
    pub multiplier: (f64, f64),
    /// Its modulus.
    pub modulus: f64,
    /// `ln(mu) / T` `(re, im)`, 1/s (`re = -inf` for a multiplier 0).
    pub rate: (f64, f64),
    /// Natural frequency `|lambda| / 2 pi`, Hz.
    pub frequency_hz: f64,
    /// Damping ratio `-re(lambda) / |lambda|` (1 for a real decaying multiplier).
    pub damping_ratio: f64,
}

impl SampledMap {
    /// The largest multiplier modulus.
    pub fn spectral_radius(&self) -> f64 {
        self.multipliers.first().map(|&(re, im)| re.hypot(im)).unwrap_or(0.0)
    }

    /// The multipliers as continuous-time rates, frequencies and damping ratios,
    /// largest modulus first (a complex pair appears twice, with `+im` first).
    pub fn modes(&self) -> Vec<Mode> {
        self.multipliers
            .iter()
            .map(|&(re, im)| {
                let modulus = re.hypot(im);
                let rate = (modulus.ln() / self.period, im.atan2(re) / self.period);
                let w = rate.0.hypot(rate.1);
                let (frequency_hz, damping_ratio) =
                    if w.is_finite() && w > 0.0 { (w / (2.0 * std::f64::consts::PI), -rate.0 / w) } else { (f64::INFINITY, 1.0) };
                Mode { multiplier: (re, im), modulus, rate, frequency_hz, damping_ratio }
            })
            .collect()
    }
}

/// Relative step of the central differences of [`sampled_map`].
pub const MAP_STEP: f64 = 1e-6;

/// The linearised sampled loop of `sim` at its current sample instant
/// ([`SampledMap`]); `sim` is not changed. Needs a simulator between periods
/// ([`Simulator::at_period_start`]) with a sampled law or a continuous one (whose
/// period is then `sim.dt`); a rigid contact that sticks (friction) is refused, as
/// is a perturbation that crosses a contact event within the period (an operating
/// point too close to a touch, release, stick or slip). Allocates; runs
/// `2 n` periods of the simulator.
pub fn sampled_map(sim: &Simulator) -> Result<SampledMap, Error> {
    sampled_map_with_step(sim, MAP_STEP)
}

/// [`sampled_map`] with the relative difference step `h` (the step of coordinate
/// `x_j` is `h (1 + |x_j|)`).
pub fn sampled_map_with_step(sim: &Simulator, h: f64) -> Result<SampledMap, Error> {
    if sim.free_running() {
        return Err(Error::InvalidArgument(
            "linearisation over a control period needs periods: controller.kind = \"none\" has none (put a law in the loop)".into(),
        ));
    }
    if !sim.at_period_start() {
        return Err(Error::InvalidArgument("linearisation needs the simulator between two control periods, before its end".into()));
    }
    if !(h.is_finite() && h > 0.0 && h < 1e-2) {
        return Err(Error::InvalidArgument(format!("the difference step must be in (0, 1e-2), got {h}")));
    }
    let plant = sim.plant();
    let mode = plant.mode;
    if mode == ContactMode::Rigid && plant.friction.is_on() && matches!(plant.tangential, Tangential::Stick { .. }) {
        return Err(Error::InvalidArgument(
            "linearisation of a sticking contact (a second constraint) is not supported; linearise where the tip slips".into(),
        ));
    }
    let mut base = sim.clone();
    base.take_log();
    let model = base.model().clone();
    let d = model.dof();
    let a0 = base.a().to_vec();
    let v0 = base.a_dot()?;
    let w0: Vec<f64> = base.controller().internal_state().iter().map(|&(_, v)| v).collect();
    let law_names: Vec<String> = base.controller().internal_state().iter().map(|&(n, _)| n.to_string()).collect();
    let surface = plant.surface.map(|s| s.surface);
    let held = mode == ContactMode::Rigid && !plant.continuous;
    let eliminated = match (mode, surface) {
        (ContactMode::Rigid, Some(s)) => Some(eliminated_joint(&model, &s, &a0, base.t())?),
        _ => None,
    };
    let kept: Vec<usize> = (0..d).filter(|&i| Some(i) != eliminated).collect();
    let mut names: Vec<String> = kept.iter().map(|&i| coordinate_name(i)).collect();
    names.extend(kept.iter().map(|&i| format!("{}_dot", coordinate_name(i))));
    names.extend(law_names);
    if held {
        names.extend(["tau1_held".to_string(), "tau2_held".to_string()]);
    }
    let pack = |a: &[f64], v: &[f64], w: &[f64], tau: [f64; 2]| -> Vec<f64> {
        let mut x: Vec<f64> = kept.iter().map(|&i| a[i]).collect();
        x.extend(kept.iter().map(|&i| v[i]));
        x.extend_from_slice(w);
        if held {
            x.extend_from_slice(&tau);
        }
        x
    };
    let x0 = pack(&a0, &v0, &w0, base.torque());
    let nk = kept.len();
    let nw = w0.len();
    // The state `x` on the surface: `(a, a_dot, w, tau)`.
    let lift = |x: &[f64]| -> Result<(Vec<f64>, Vec<f64>, Vec<f64>, [f64; 2]), Error> {
        let mut a = a0.clone();
        let mut v = v0.clone();
        for (j, &i) in kept.iter().enumerate() {
            a[i] = x[j];
            v[i] = x[nk + j];
        }
        if let (Some(k), Some(s)) = (eliminated, surface) {
            put_on_surface(&model, &s, k, &mut a, &mut v)?;
        }
        let w = x[2 * nk..2 * nk + nw].to_vec();
        let tau = if held { [x[2 * nk + nw], x[2 * nk + nw + 1]] } else { base.torque() };
        Ok((a, v, w, tau))
    };
    let events = base.stats().contact_events;
    let step_from = |x: &[f64]| -> Result<Vec<f64>, Error> {
        let (a, v, w, tau) = lift(x)?;
        let mut s = base.clone();
        s.place_state(&a, &v, tau)?;
        s.controller_mut().set_internal_state(&w)?;
        s.step()?;
        if s.plant().mode != mode || s.stats().contact_events != events {
            return Err(Error::InvalidArgument(format!(
                "linearisation at t = {} s: a perturbed state crossed a contact event within the period (touch, release, stick or slip); linearise further from one",
                crate::error::Time(base.t())
            )));
        }
        let a1 = s.a().to_vec();
        let v1 = s.a_dot()?;
        let w1: Vec<f64> = s.controller().internal_state().iter().map(|&(_, v)| v).collect();
        Ok(pack(&a1, &v1, &w1, s.torque()))
    };
    let n = x0.len();
    let mut matrix = vec![0.0; n * n];
    let mut x = x0.clone();
    for j in 0..n {
        let hj = h * (1.0 + x0[j].abs());
        x[j] = x0[j] + hj;
        let fp = step_from(&x)?;
        x[j] = x0[j] - hj;
        let fm = step_from(&x)?;
        x[j] = x0[j];
        for i in 0..n {
            matrix[i * n + j] = (fp[i] - fm[i]) / (2.0 * hj);
        }
    }
    if matrix.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!("linearisation at t = {} s: a non-finite map", crate::error::Time(base.t()))));
    }
    // States that neither change nor act: split off their multipliers 1.
    let is_frozen = |i: usize| {
        (0..n).all(|j| {
            let e = if i == j { 1.0 } else { 0.0 };
            (matrix[i * n + j] - e).abs() < 1e-12 && (matrix[j * n + i] - e).abs() < 1e-12
        })
    };
    let moving: Vec<usize> = (0..n).filter(|&i| !is_frozen(i)).collect();
    let frozen: Vec<String> = (0..n).filter(|&i| is_frozen(i)).map(|i| names[i].clone()).collect();
    let nm = moving.len();
    let mat = nalgebra::DMatrix::from_fn(nm, nm, |r, c| matrix[moving[r] * n + moving[c]]);
    let mut multipliers: Vec<(f64, f64)> = mat.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
    multipliers.sort_by(|p, q| q.0.hypot(q.1).total_cmp(&p.0.hypot(p.1)).then(q.1.total_cmp(&p.1)));
    Ok(SampledMap { t: base.t(), period: base.period(), mode, eliminated, names, x: x0, matrix, multipliers, frozen, law_state: nw })
}
