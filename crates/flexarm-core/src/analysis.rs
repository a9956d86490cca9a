//! Linearised closed loop of the plant in rigid contact, on the constraint
//! manifold: reduced state `z = [theta1, q, theta1_dot, q_dot, w]` (w: the
//! controller's own states), lifted to the surface by `theta2 = f(dE)`,
//! `theta2_dot = f'(dE) dE_dot`, so that `g = g_dot = 0` exactly and the
//! Baumgarte terms vanish: the vector field is the exact constrained dynamics and
//! no eigenvalue belongs to the constraint directions. The Jacobian is a central
//! finite difference. Not for the hot path (allocates).

use crate::constraint::{CentredCircle, JointConstraint, Surface};
use crate::contact::ContactLaw;
use crate::control::literal::{Literal, LiteralOptions};
use crate::control::{mu_from_form, ControlPhase, Controller, ControllerConfig, Realisable};
use crate::error::Error;
use crate::model::{Data, Model};
use crate::contact::Tangential;
use crate::sim::{ContactMode, Plant, Simulator, SurfaceContact};

/// Which law closes the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// The literal law in contact phase, with this reading.
    Literal(LiteralOptions),
    /// The realisable controller in contact phase.
    Realisable,
}

/// The closed loop in rigid contact as a function of the reduced state.
#[derive(Clone, Debug)]
pub struct ContactLoop {
    /// Plant (mode Rigid, controller evaluated in the right-hand side).
    pub plant: Plant,
    /// The joint constraint.
    pub constraint: JointConstraint,
    /// The law.
    pub law: Law,
    data: Data,
}

impl ContactLoop {
    /// The loop of `law` with `config` on `surface` (elbow branch `branch`).
    pub fn new(model: Model, surface: CentredCircle, branch: f64, config: ControllerConfig, law: Law) -> Self {
        let constraint = JointConstraint::new(surface, branch);
        let control = match law {
            Law::Literal(opt) => {
                let mut c = Literal::with_options(&model, config, constraint, opt);
                c.phase = ControlPhase::Contact;
                Box::new(c) as Box<dyn Controller>
            }
            Law::Realisable => {
                let mut c = Realisable::new(&model, config, constraint);
                c.phase = ControlPhase::Contact;
                Box::new(c) as Box<dyn Controller>
            }
        };
        let data = Data::new(&model);
        let mut plant = Plant::new(model);
        plant.surface = Some(SurfaceContact { surface: surface.into(), law: ContactLaw::Rigid { restitution: 0.0 } });
        plant.mode = ContactMode::Rigid;
        plant.control = control;
        plant.continuous = true;
        Self { plant, constraint, law, data }
    }

    /// Number of controller states in z.
    pub fn controller_states(&self) -> usize {
        match self.law {
            Law::Literal(_) => 4,
            Law::Realisable => 1,
        }
    }

    /// Length of z: 2 (d - 1) + controller states.
    pub fn dim(&self) -> usize {
        2 * (self.plant.model.dof() - 1) + self.controller_states()
    }

    /// The full state on the surface `(a, a_dot)` of the reduced `z`.
    pub fn lift(&self, z: &[f64]) -> Result<(Vec<f64>, Vec<f64>), Error> {
        let m = &self.plant.model;
        let d = m.dof();
        let n = d - 2;
        let mut a = vec![0.0; d];
        let mut v = vec![0.0; d];
        a[0] = z[0];
        a[2..].copy_from_slice(&z[1..1 + n]);
        v[0] = z[1 + n];
        v[2..].copy_from_slice(&z[2 + n..2 + 2 * n]);
        let de = m.tip_deflection(&a);
        let e = self
            .constraint
            .elbow(m, de, m.tip_shortening(&a))
            .ok_or_else(|| Error::InvalidArgument("the surface is out of reach".into()))?;
        a[1] = e.theta2;
        v[1] = e.d1 * m.beam.tip_deflection(&v[2..]);
        if m.has_axial_shortening() {
            // theta2 = f(dE, u_l): its rate gains f_ul u_l_dot.
            let n = m.link2_modes();
            let mut du = vec![0.0; n];
            m.tip_shortening_gradient_into(&a, &mut du);
            v[1] += e.d_ul * crate::linalg::dot(&du, &v[2..2 + n]);
        }
        Ok((a, v))
    }

    /// `z_dot` at (t, z).
    pub fn field(&mut self, t: f64, z: &[f64]) -> Result<Vec<f64>, Error> {
        let d = self.plant.model.dof();
        let n = d - 2;
        let (a, v) = self.lift(z)?;
        let w = &z[2 + 2 * n..];
        let law = self.plant.control.as_any_mut();
        if let Some(c) = law.downcast_mut::<Literal>() {
            c.integral.copy_from_slice(w);
        } else if let Some(c) = law.downcast_mut::<Realisable>() {
            c.force_integral = w[0];
        }
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(&a);
        {
            let (ya, yp) = y.split_at_mut(d);
            self.plant.model.momentum_into(&mut self.data, ya, &v, yp)?;
        }
        let mut dy = vec![0.0; 2 * d];
        self.plant.eval(t, &y, &mut dy)?;
        // a_ddot = M^-1 (p_dot - M_dot v).
        let m = &self.plant.model;
        let mut acc = vec![0.0; d];
        m.mass_matrix_rate_times_into(&a, &v, &mut acc);
        for i in 0..d {
            acc[i] = dy[d + i] - acc[i];
        }
        m.factor_mass_matrix(&mut self.data, &a)?;
        m.solve_factored(&self.data, &mut acc);
        let mut out = Vec::with_capacity(self.dim());
        out.push(v[0]);
        out.extend_from_slice(&v[2..]);
        out.push(acc[0]);
        out.extend_from_slice(&acc[2..]);
        let mu = self.plant.contact.mu;
        let law = self.plant.control.as_any_mut();
        if let Some(c) = law.downcast_mut::<Literal>() {
            let terms = c.contact_terms(m, t, &a, &v)?;
            out.extend_from_slice(&terms.integral_rate);
        } else if let Some(c) = law.downcast_mut::<Realisable>() {
            let surface = c.constraint.surface;
            let mu_des = mu_from_form(c.config.lambda_form, &surface, m, &a, c.config.lambda_desired[0]);
            out.push(surface.pressing_torque(m, &a, mu_des - mu));
        }
        Ok(out)
    }

    /// Central finite-difference Jacobian of the field at (t, z), row-major.
    pub fn jacobian(&mut self, t: f64, z: &[f64]) -> Result<Vec<f64>, Error> {
        let nz = z.len();
        let mut jac = vec![0.0; nz * nz];
        let mut zp = z.to_vec();
        for j in 0..nz {
            let h = 1e-7 * (1.0 + z[j].abs());
            zp[j] = z[j] + h;
            let fp = self.field(t, &zp)?;
            zp[j] = z[j] - h;
            let fm = self.field(t, &zp)?;
            zp[j] = z[j];
            for i in 0..nz {
                jac[i * nz + j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        Ok(jac)
    }

    /// Eigenvalues `(re, im)` of the Jacobian at (t, z), largest real part first.
    pub fn eigenvalues(&mut self, t: f64, z: &[f64]) -> Result<Vec<(f64, f64)>, Error> {
        let nz = z.len();
        let jac = self.jacobian(t, z)?;
        if jac.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument("non-finite closed-loop Jacobian".into()));
        }
        let mat = nalgebra::DMatrix::from_row_slice(nz, nz, &jac);
        let mut ev: Vec<(f64, f64)> = mat.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
        ev.sort_by(|x, y| y.0.total_cmp(&x.0));
        Ok(ev)
    }
}

/// The paper's operating point in reduced coordinates: on the surface with the
/// beam undeflected (q = q_dot = 0, so theta2 = acos z(0)), theta1 = theta1*(t)
/// moving at `theta1_dot`, controller states zero.
pub fn operating_point(lp: &ContactLoop, theta1: f64, theta1_dot: f64) -> Vec<f64> {
    let n = lp.plant.model.dof() - 2;
    let mut z = vec![0.0; lp.dim()];
    z[0] = theta1;
    z[1 + n] = theta1_dot;
    z
}

/// Largest real part of the closed-loop eigenvalues at the paper's operating
/// point at time `t` (theta1 = theta1*(t), theta1_dot = the config's rate).
pub fn max_real_part(lp: &mut ContactLoop, config: &ControllerConfig, t: f64) -> Result<f64, Error> {
    let z = operating_point(lp, config.theta1_offset + config.theta1_rate * t, config.theta1_rate);
    Ok(lp.eigenvalues(t, &z)?[0].0)
}

/// The sampled closed loop over one control period, linearised: the map
/// `x_k -> x_{k+1}` from one sample instant to the next, with the state
///
/// `x = [a without e, a_dot without e, w, tau_held]`
///
/// where `e` is the joint coordinate a rigid contact's constraint `g(a) = 0`
/// eliminates (the one of theta1, theta2 with the larger `|dg/dtheta|`; none off
/// the surface or on a compliant one), `w` the law's own continuous state
/// ([`Controller::internal_state`]: integrators, filters) and `tau_held` the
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
    /// ([`Controller::internal_state`]; a law that lists none may still hide one).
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

/// The name of coordinate `i` of `a`: `theta1`, `theta2`, then `q1`, `q2`, ...
fn coordinate_name(i: usize) -> String {
    match i {
        0 => "theta1".to_string(),
        1 => "theta2".to_string(),
        _ => format!("q{}", i - 1),
    }
}

/// The joint coordinate eliminated on a rigid contact's constraint manifold at `a`:
/// the one whose gap derivative is the larger (an error naming time `t` where the
/// gap depends on neither joint).
fn eliminated_joint(model: &Model, s: &Surface, a: &[f64], t: f64) -> Result<usize, Error> {
    let d = model.dof();
    let (mut jac, mut g) = (vec![0.0; 2 * d], vec![0.0; d]);
    s.gap_gradient_into(model, a, &mut jac, &mut g);
    let k = if g[1].abs() >= g[0].abs() { 1 } else { 0 };
    if !(g[k].abs() > 1e-9) {
        return Err(Error::InvalidArgument(format!(
            "the gap does not depend on the joints at t = {t} s (dg/dtheta = [{:e}, {:e}]): a singular contact",
            g[0], g[1]
        )));
    }
    Ok(k)
}

/// Puts a perturbed state back on the surface `s`: Newton on `g` for `a[k]`, then
/// `a_dot[k]` from `G a_dot = 0`, so that `g = g_dot = 0` exactly.
fn put_on_surface(model: &Model, s: &Surface, k: usize, a: &mut [f64], v: &mut [f64]) -> Result<(), Error> {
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
                base.t()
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
        return Err(Error::InvalidArgument(format!("linearisation at t = {} s: a non-finite map", base.t())));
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

/// Names of the outputs `y = C x + D u` of [`linearize`], in order: the joint
/// angles (rad) and rates (rad/s), the tip position in the base frame (m) and the
/// tip deflection in link 2's frame (m): what the sensors of
/// [`crate::control::Sensors`] read, less the contact force.
pub const LINEAR_OUTPUTS: [&str; 7] = ["theta1", "theta2", "theta1_dot", "theta2_dot", "tip_x", "tip_y", "tip_deflection"];

/// The continuous-time linearisation of the arm's free motion at one state
/// ([`linearize`]): `x_dot = A x + B u`, `y = C x + D u` for small deviations
/// from the operating point, with the state `x = [a, a_dot]` (without the locked
/// joints' angles and rates) and the input `u = tau = [tau1, tau2]` (N m).
#[derive(Clone, Debug)]
pub struct Linearization {
    /// The state's coordinates by name (`theta1`, .., `q1`, .., `theta1_dot`, ..).
    pub names: Vec<String>,
    /// The operating point x.
    pub x: Vec<f64>,
    /// The torques at the operating point, N m.
    pub tau: [f64; 2],
    /// The joints held fixed (their rows and columns removed), `[joint 1, joint 2]`.
    pub locked: [bool; 2],
    /// `A = d x_dot / d x`, nx x nx, row-major (1/s, 1/s^2 and mixed units).
    pub a: Vec<f64>,
    /// `B = d x_dot / d tau`, nx x 2, row-major.
    pub b: Vec<f64>,
    /// The outputs y by name, the rows of C and D: [`LINEAR_OUTPUTS`], and in
    /// contact ([`linearize_at`]) also `normal_force` (N).
    pub outputs: Vec<String>,
    /// `C = d y / d x`, ny x nx, row-major.
    pub c: Vec<f64>,
    /// `D = d y / d tau`, ny x 2: zero in free motion (no output feeds the torque
    /// through); in contact the normal force's row is not.
    pub d: Vec<f64>,
    /// The joint coordinate eliminated on a rigid contact's constraint manifold
    /// (0: theta1, 1: theta2; [`linearize_at`]), `None` otherwise.
    pub eliminated: Option<usize>,
    /// The eigenvalues of A `(re, im)`, 1/s, by modulus, then imaginary part
    /// (a complex pair `+im` first).
    pub eigenvalues: Vec<(f64, f64)>,
    /// The oscillatory pairs (one entry per pair, `im > 0`), lowest natural
    /// frequency first.
    pub oscillatory: Vec<Oscillation>,
}

/// One complex pair `lambda = -zeta w +- i w sqrt(1 - zeta^2)` of a [`Linearization`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    /// The eigenvalue with `im > 0`, 1/s.
    pub eigenvalue: (f64, f64),
    /// Natural frequency `|lambda| / 2 pi`, Hz.
    pub frequency_hz: f64,
    /// Damped frequency `im / 2 pi`, Hz.
    pub damped_frequency_hz: f64,
    /// Damping ratio `-re / |lambda|` (negative: a growing oscillation).
    pub damping_ratio: f64,
}

impl Linearization {
    /// Number of states nx.
    pub fn states(&self) -> usize {
        self.names.len()
    }
}

/// Relative step of the central differences of [`linearize`] (with one
/// Richardson extrapolation: truncation error of order h^4).
pub const LINEARIZE_STEP: f64 = 1e-5;

/// The arm's free-motion dynamics linearised at `(a, a_dot, tau)` ([`Linearization`]):
/// `A` and `B` by central differences of the model's own accelerations
/// `a_ddot = M^-1 (p_dot - M_dot a_dot)` ([`Model::dynamics_into`]: strain,
/// gravity, modal and joint damping, velocity terms), Richardson-extrapolated,
/// with the kinematic rows `d a / dt = a_dot` exact; `C` from the tip Jacobian
/// (exact); `D = 0`. No contact (free motion); no controller (open loop: close a
/// law around `B` and `C`, or see [`sampled_map`]). Allocates.
pub fn linearize(model: &Model, a: &[f64], a_dot: &[f64], tau: [f64; 2]) -> Result<Linearization, Error> {
    linearize_locked(model, a, a_dot, tau, [false, false])
}

/// [`linearize`] with the joints of `locked` held fixed at their angles in `a`
/// (their rates in `a_dot` must be zero): the constraint torques absorb what the
/// motion would need there, the state keeps the other coordinates, and `B`'s
/// column of a locked joint is zero. Both locked: the beam clamped at joint 2
/// (its frequencies are the clamped-mass eigenproblem's); joint 1 locked only: a
/// flexible link on a free hub of inertia `J_h` at joint 2.
pub fn linearize_locked(model: &Model, a: &[f64], a_dot: &[f64], tau: [f64; 2], locked: [bool; 2]) -> Result<Linearization, Error> {
    model.check_state(a, a_dot)?;
    if !(tau[0].is_finite() && tau[1].is_finite()) {
        return Err(Error::InvalidArgument(format!("tau must be finite, got {tau:?}")));
    }
    for (j, &l) in locked.iter().enumerate() {
        if l && a_dot[j] != 0.0 {
            return Err(Error::InvalidArgument(format!(
                "joint {} is locked: its rate a_dot[{j}] must be 0, got {}",
                j + 1,
                a_dot[j]
            )));
        }
    }
    let d = model.dof();
    let free: Vec<usize> = (0..d).filter(|&i| !(i < 2 && locked[i])).collect();
    let nf = free.len();
    let nx = 2 * nf;
    let mut names: Vec<String> = free.iter().map(|&i| coordinate_name(i)).collect();
    names.extend(free.iter().map(|&i| format!("{}_dot", coordinate_name(i))));
    let mut x0: Vec<f64> = free.iter().map(|&i| a[i]).collect();
    x0.extend(free.iter().map(|&i| a_dot[i]));

    // The free coordinates' accelerations at x (locked ones at rest):
    // M_ff a_ddot_f = (p_dot - M_dot v)_f.
    let mut data = Data::new(model);
    let mut accel = |x: &[f64], u: [f64; 2]| -> Result<Vec<f64>, Error> {
        let mut aa = a.to_vec();
        let mut vv = a_dot.to_vec();
        for (k, &i) in free.iter().enumerate() {
            aa[i] = x[k];
            vv[i] = x[nf + k];
        }
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(&aa);
        {
            let (ya, yp) = y.split_at_mut(d);
            model.momentum_into(&mut data, ya, &vv, yp)?;
        }
        let mut dy = vec![0.0; 2 * d];
        model.dynamics_into(&mut data, &y, u, None, &mut dy)?;
        let mut f = vec![0.0; d];
        model.mass_matrix_rate_times_into(&aa, &vv, &mut f);
        for i in 0..d {
            f[i] = dy[d + i] - f[i];
        }
        let m = model.mass_matrix(&aa)?;
        let mff = nalgebra::DMatrix::from_fn(nf, nf, |r, c| m[free[r] * d + free[c]]);
        let rhs = nalgebra::DVector::from_fn(nf, |r, _| f[free[r]]);
        let chol = nalgebra::Cholesky::new(mff).ok_or(Error::SingularInertia)?;
        Ok(chol.solve(&rhs).iter().copied().collect())
    };
    let mut am = vec![0.0; nx * nx];
    for k in 0..nf {
        am[k * nx + nf + k] = 1.0; // d a_f / dt = a_dot_f, exactly
    }
    for j in 0..nx {
        let h = LINEARIZE_STEP * (1.0 + x0[j].abs());
        let mut g = |s: f64| {
            let mut x = x0.clone();
            x[j] += s;
            accel(&x, tau)
        };
        let col = richardson(&mut g, h)?;
        for k in 0..nf {
            am[(nf + k) * nx + j] = col[k];
        }
    }
    let mut bm = vec![0.0; nx * 2];
    for u in 0..2 {
        if locked[u] {
            continue;
        }
        // The accelerations are affine in tau: one central difference is exact
        // up to rounding.
        let h = 1.0 + tau[u].abs();
        let (mut tp, mut tm) = (tau, tau);
        tp[u] += h;
        tm[u] -= h;
        let (fp, fm) = (accel(&x0, tp)?, accel(&x0, tm)?);
        for k in 0..nf {
            bm[(nf + k) * 2 + u] = (fp[k] - fm[k]) / (2.0 * h);
        }
    }
    if am.iter().chain(&bm).any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument("linearisation: a non-finite Jacobian".into()));
    }
    // Outputs: joint angles and rates, tip position (tip Jacobian), tip deflection.
    let no = LINEAR_OUTPUTS.len();
    let mut cm = vec![0.0; no * nx];
    let mut jac = vec![0.0; 2 * d];
    model.tip_jacobian_into(a, &mut jac);
    for (k, &i) in free.iter().enumerate() {
        if i < 2 {
            cm[i * nx + k] = 1.0;
            cm[(2 + i) * nx + nf + k] = 1.0;
        }
        cm[4 * nx + k] = jac[i];
        cm[5 * nx + k] = jac[d + i];
        // Link 2's tip deflection: its modes follow link 1's (n1 = 0 when rigid).
        let n1 = model.link1_modes();
        if i >= 2 + n1 {
            cm[6 * nx + k] = model.beam.tip[i - 2 - n1];
        }
    }
    let outputs = LINEAR_OUTPUTS.iter().map(|s| s.to_string()).collect();
    let (eigenvalues, oscillatory) = spectrum(nx, &am);
    Ok(Linearization {
        names,
        x: x0,
        tau,
        locked,
        a: am,
        b: bm,
        outputs,
        c: cm,
        d: vec![0.0; no * 2],
        eliminated: None,
        eigenvalues,
        oscillatory,
    })
}

/// The eigenvalues of the nx x nx matrix `am` (by modulus, then imaginary part)
/// and its oscillatory pairs (lowest natural frequency first).
fn spectrum(nx: usize, am: &[f64]) -> (Vec<(f64, f64)>, Vec<Oscillation>) {
    let mat = nalgebra::DMatrix::from_row_slice(nx, nx, am);
    let mut eigenvalues: Vec<(f64, f64)> = mat.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
    eigenvalues.sort_by(|p, q| p.0.hypot(p.1).total_cmp(&q.0.hypot(q.1)).then(q.1.total_cmp(&p.1)));
    let scale = eigenvalues.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max);
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut oscillatory: Vec<Oscillation> = eigenvalues
        .iter()
        .filter(|&&(re, im)| im > 1e-9 * scale && re.hypot(im) > 1e-7 * scale)
        .map(|&(re, im)| {
            let w = re.hypot(im);
            Oscillation { eigenvalue: (re, im), frequency_hz: w / two_pi, damped_frequency_hz: im / two_pi, damping_ratio: -re / w }
        })
        .collect();
    oscillatory.sort_by(|p, q| p.frequency_hz.total_cmp(&q.frequency_hz));
    (eigenvalues, oscillatory)
}

/// Richardson-extrapolated central difference of g(s) at s = 0:
/// (4 D(h/2) - D(h)) / 3 with D(h) = (g(h) - g(-h)) / 2h (truncation error O(h^4)).
fn richardson(g: &mut dyn FnMut(f64) -> Result<Vec<f64>, Error>, h: f64) -> Result<Vec<f64>, Error> {
    let (p1, m1) = (g(h)?, g(-h)?);
    let (p2, m2) = (g(0.5 * h)?, g(-0.5 * h)?);
    Ok((0..p1.len()).map(|i| (4.0 * (p2[i] - m2[i]) / h - (p1[i] - m1[i]) / (2.0 * h)) / 3.0).collect())
}

/// The open-loop plant linearised at the simulator's current state and torques,
/// in its contact mode ([`Linearization`]):
/// - free motion: [`linearize`];
/// - compliant contact: the same with the surface's spring and damper in the
///   right-hand side (one smooth vector field while the tip stays pressed in);
/// - rigid contact (slipping, or frictionless): on the constraint manifold
///   `g(a) = 0, G(a) a_dot = 0`. The joint coordinate `e` whose gap derivative is
///   the larger is eliminated (as in [`sampled_map`]); the reduced state
///   `x = [a without e, a_dot without e]` is lifted to the surface by Newton on
///   `g` for `e` and `e_dot = -(G_rest . a_dot_rest) / G_e`, so that every
///   perturbed state satisfies the constraint exactly and the vector field is the
///   exact constrained dynamics (no eigenvalue belongs to the constraint's
///   directions). The outputs gain `normal_force` (N), which the torques feed
///   through (D's last row).
///
/// The accelerations come from the plant's own right-hand side
/// ([`Plant::eval`]: the contact multiplier or spring, friction, damping),
/// `a_ddot = M^-1 (p_dot - M_dot a_dot)`, by Richardson-extrapolated central
/// differences; `C` by differences of the outputs of the lifted state. A sticking
/// contact (a second constraint) is refused. Allocates; not for the hot path.
pub fn linearize_at(sim: &mut Simulator) -> Result<Linearization, Error> {
    let a0 = sim.a().to_vec();
    let v0 = sim.a_dot()?;
    let tau0 = sim.torque();
    let mut plant: Plant = sim.plant().clone();
    let mode = plant.mode;
    if mode == ContactMode::Free {
        return linearize(&plant.model, &a0, &v0, tau0);
    }
    if mode == ContactMode::Rigid && plant.friction.is_on() && matches!(plant.tangential, Tangential::Stick { .. }) {
        return Err(Error::InvalidArgument(
            "linearisation of a sticking contact (a second constraint) is not supported; linearise where the tip slips".into(),
        ));
    }
    // Open loop: the torques are the input, whatever law the scenario has.
    plant.continuous = false;
    let t = sim.t();
    let model = plant.model.clone();
    let d = model.dof();
    let surface = plant.surface.map(|s| s.surface);
    let eliminated = match (mode, surface) {
        (ContactMode::Rigid, Some(s)) => Some(eliminated_joint(&model, &s, &a0, t)?),
        _ => None,
    };
    let kept: Vec<usize> = (0..d).filter(|&i| Some(i) != eliminated).collect();
    let nk = kept.len();
    let nx = 2 * nk;
    let mut names: Vec<String> = kept.iter().map(|&i| coordinate_name(i)).collect();
    names.extend(kept.iter().map(|&i| format!("{}_dot", coordinate_name(i))));
    let mut x0: Vec<f64> = kept.iter().map(|&i| a0[i]).collect();
    x0.extend(kept.iter().map(|&i| v0[i]));

    // The full state (a, a_dot) of a reduced x, on the surface in rigid contact.
    let lift = |x: &[f64]| -> Result<(Vec<f64>, Vec<f64>), Error> {
        let mut a = a0.clone();
        let mut v = v0.clone();
        for (j, &i) in kept.iter().enumerate() {
            a[i] = x[j];
            v[i] = x[nk + j];
        }
        if let (Some(k), Some(s)) = (eliminated, surface) {
            put_on_surface(&model, &s, k, &mut a, &mut v)?;
        }
        Ok((a, v))
    };
    // The kept coordinates' accelerations and the normal force at (x, u).
    let mut accel = |x: &[f64], u: [f64; 2]| -> Result<(Vec<f64>, f64), Error> {
        let (a, v) = lift(x)?;
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(&a);
        {
            let (ya, yp) = y.split_at_mut(d);
            model.momentum_into(&mut plant.data, ya, &v, yp)?;
        }
        plant.tau = u;
        let mut dy = vec![0.0; 2 * d];
        plant.eval(t, &y, &mut dy)?;
        if plant.mode != mode {
            return Err(Error::InvalidArgument(format!("linearisation at t = {t} s: a perturbed state left the contact mode")));
        }
        let mut f = vec![0.0; d];
        model.mass_matrix_rate_times_into(&a, &v, &mut f);
        for i in 0..d {
            f[i] = dy[d + i] - f[i];
        }
        let m = nalgebra::DMatrix::from_row_slice(d, d, &model.mass_matrix(&a)?);
        let chol = nalgebra::Cholesky::new(m).ok_or(Error::SingularInertia)?;
        let acc = chol.solve(&nalgebra::DVector::from_vec(f));
        Ok((kept.iter().map(|&i| acc[i]).collect(), plant.contact.normal_force))
    };
    let mut am = vec![0.0; nx * nx];
    for k in 0..nk {
        am[k * nx + nk + k] = 1.0; // d a_kept / dt = a_dot_kept, exactly
    }
    let mut force_row = vec![0.0; nx];
    for j in 0..nx {
        let h = LINEARIZE_STEP * (1.0 + x0[j].abs());
        let mut g = |s: f64| {
            let mut x = x0.clone();
            x[j] += s;
            let (mut acc, fnorm) = accel(&x, tau0)?;
            acc.push(fnorm);
            Ok(acc)
        };
        let col = richardson(&mut g, h)?;
        for k in 0..nk {
            am[(nk + k) * nx + j] = col[k];
        }
        force_row[j] = col[nk];
    }
    let mut bm = vec![0.0; nx * 2];
    let mut force_d = [0.0; 2];
    for u in 0..2 {
        // Affine in tau: one central difference is exact up to rounding.
        let h = 1.0 + tau0[u].abs();
        let (mut tp, mut tm) = (tau0, tau0);
        tp[u] += h;
        tm[u] -= h;
        let ((fp, np), (fm, nm)) = (accel(&x0, tp)?, accel(&x0, tm)?);
        for k in 0..nk {
            bm[(nk + k) * 2 + u] = (fp[k] - fm[k]) / (2.0 * h);
        }
        force_d[u] = (np - nm) / (2.0 * h);
    }
    // Outputs of the lifted state: joint angles and rates, tip, tip deflection.
    let outputs_of = |x: &[f64]| -> Result<Vec<f64>, Error> {
        let (a, v) = lift(x)?;
        let tip = model.tip_position(&a);
        Ok(vec![a[0], a[1], v[0], v[1], tip[0], tip[1], model.tip_deflection(&a)])
    };
    let no = LINEAR_OUTPUTS.len() + 1;
    let mut cm = vec![0.0; no * nx];
    for j in 0..nx {
        let h = LINEARIZE_STEP * (1.0 + x0[j].abs());
        let mut g = |s: f64| {
            let mut x = x0.clone();
            x[j] += s;
            outputs_of(&x)
        };
        let col = richardson(&mut g, h)?;
        for (r, c) in col.iter().enumerate() {
            cm[r * nx + j] = *c;
        }
        cm[(no - 1) * nx + j] = force_row[j];
    }
    let mut dm = vec![0.0; no * 2];
    dm[(no - 1) * 2..].copy_from_slice(&force_d);
    if am.iter().chain(&bm).chain(&cm).chain(&dm).any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!("linearisation at t = {t} s: a non-finite Jacobian")));
    }
    let mut outputs: Vec<String> = LINEAR_OUTPUTS.iter().map(|s| s.to_string()).collect();
    outputs.push("normal_force".into());
    let (eigenvalues, oscillatory) = spectrum(nx, &am);
    Ok(Linearization {
        names,
        x: x0,
        tau: tau0,
        locked: [false, false],
        a: am,
        b: bm,
        outputs,
        c: cm,
        d: dm,
        eliminated,
        eigenvalues,
        oscillatory,
    })
}
