//! The open-loop plant linearised at one state: `x_dot = A x + B u`,
//! `y = C x + D u`, in free motion and in contact.

use super::{coordinate_name, eliminated_joint, put_on_surface};
use crate::contact::Tangential;
use crate::error::Error;
use crate::model::{Data, Model};
use crate::sim::{ContactMode, Plant, Simulator};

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
/// law around `B` and `C`, or see [`sampled_map`](super::sampled_map)). Allocates.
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
///   the larger is eliminated (as in [`sampled_map`](super::sampled_map)); the reduced state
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
            return Err(Error::InvalidArgument(format!("linearisation at t = {} s: a perturbed state left the contact mode", crate::error::Time(t))));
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
        return Err(Error::InvalidArgument(format!("linearisation at t = {} s: a non-finite Jacobian", crate::error::Time(t))));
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
