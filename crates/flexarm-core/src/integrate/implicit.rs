//! Adaptive L-stable singly diagonally implicit Runge–Kutta method SDIRK4 of
//! Hairer & Wanner, for stiff systems.
//!
//! Method and coefficients: Hairer–Wanner, *Solving ODEs II*, §IV.6, Table 6.5
//! (gamma = 1/4, 5 stages, order 4, stiffly accurate and hence L-stable, with an
//! embedded 3rd-order solution), the method of Hairer's SDIRK4 code. The values below
//! were cross-checked against independent public transcriptions of that table, which
//! agree on `A`, `c`, `b_hat` and the error vector
//! `b - b_hat = (-3/16, -27/32, 25/32, 0, 1/4)`.
//!
//! Each stage solves `Z_i = h gamma f(t + c_i h, y0 + sum_{j<i} (a_ij / gamma) Z_j + Z_i)`
//! for `Z_i = h gamma k_i` by simplified Newton with the matrix `I - h gamma J` (one LU
//! for all stages), the convergence control of Hairer–Wanner II, §IV.8 (rate `theta`,
//! `eta = theta / (1 - theta)`, early stop when divergence is predicted). `J` is a
//! forward-difference Jacobian, kept across steps while Newton converges fast, and the
//! LU is kept while `h` does not change. The embedded error is filtered through
//! `(I - h gamma J)^-1` (the device HW II §IV.8 uses for RADAU5, after Shampine) so
//! that stiff components do not reject steps. Dense output is cubic Hermite with the
//! derivatives `k = Z / (h gamma)` at both ends (no extra evaluation).

use super::common::{all_finite, combine, error_norm};
use super::control::{PiController, StepSize};
use super::hermite::Hermite;
use super::newton::{Jacobian, NewtonMatrix};
use super::stepper::{integrator, Attempt, FirstStage, Stages, Trial, Work};
use super::{IntegrateError, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// Diagonal coefficient gamma.
const GAMMA: f64 = 0.25;
/// Number of stages.
const STAGES: usize = 5;
/// Nodes `c_i`.
const C: [f64; STAGES] = [0.25, 0.75, 11.0 / 20.0, 0.5, 1.0];
/// Strictly lower part of `A` (the diagonal is `GAMMA`); row 4 is also `b` (first 4
/// weights; `b_5 = gamma`), the method being stiffly accurate.
const A: [&[f64]; STAGES] = [
    &[],
    &[0.5],
    &[17.0 / 50.0, -1.0 / 25.0],
    &[371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0],
    &[25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0],
];
/// Weights of the embedded 3rd-order solution.
const B_HAT: [f64; STAGES] = [59.0 / 48.0, -17.0 / 96.0, 225.0 / 32.0, -85.0 / 12.0, 0.0];
/// Error weights on the `Z_i`: `(b_i - b_hat_i) / gamma`.
const E: [f64; STAGES] = [
    (A[4][0] - B_HAT[0]) / GAMMA,
    (A[4][1] - B_HAT[1]) / GAMMA,
    (A[4][2] - B_HAT[2]) / GAMMA,
    (A[4][3] - B_HAT[3]) / GAMMA,
    (GAMMA - B_HAT[4]) / GAMMA,
];

/// Order of the method, for the initial step.
const ORDER: i32 = 4;
/// PI gain for an error estimate of order 3 (Hairer–Nørsett–Wanner I, II.4: 0.08).
const BETA: f64 = 0.08;
/// Largest step growth of one step.
const FAC_MAX: f64 = 5.0;
/// Newton iterations per stage before giving up.
const MAX_NEWTON: usize = 10;
/// The Jacobian is recomputed at the next step when a Newton rate exceeded this.
const THETA_REFRESH: f64 = 0.1;
/// A proposed step-size ratio in `[1, HOLD_MAX]` keeps `h`, and so the LU (RADAU5's
/// `quot1, quot2` device).
const HOLD_MAX: f64 = 1.2;

integrator! {
    /// Adaptive SDIRK4 (see the module documentation): L-stable, order 4 with an
    /// embedded order-3 error estimate, step at most `options.dt`, the error norm of
    /// [`super::Rk45`]. Work per step: 5 stages of 1–10 Newton iterations (one evaluation
    /// each), one LU of `dim x dim` when `h` or `J` changed, a Jacobian (`dim + 1`
    /// evaluations) when Newton slows down.
    pub struct Sdirk4(Sdirk);
    /// Allocates the workspace (two `dim x dim` matrices and a few vectors) for
    /// systems of dimension `dim`.
    fn new;
}

/// The stages of [`Sdirk4`]: stage increments, Newton's workspace, the Jacobian and
/// the LU of the iteration matrix, the Hermite dense output.
#[derive(Clone, Debug)]
struct Sdirk {
    n: usize,
    /// Newton tolerance on the scaled increment, from `rtol`.
    kappa: f64,
    /// Stage increments `Z_i = h gamma k_i`, `STAGES * n`.
    z: Vec<f64>,
    /// Known part of the current stage, `n`.
    base: Vec<f64>,
    /// Stage state, `n`.
    ys: Vec<f64>,
    /// Derivative scratch, `n`.
    fz: Vec<f64>,
    /// Newton increment, `n`.
    delta: Vec<f64>,
    /// Error estimate, `n`.
    err: Vec<f64>,
    /// Derivative at the step's start, `n`.
    f0: Vec<f64>,
    /// `f0` is `f(t, y)` itself (evaluated at the step's start), not the last
    /// step's derivative `Z_5 / (h gamma)`.
    f0_exact: bool,
    /// New state, `n`.
    y1: Vec<f64>,
    /// The Jacobian, `n x n`, kept across steps while Newton converges fast.
    jac: Jacobian,
    /// The iteration matrix `I - h gamma J` and its LU, `n x n`.
    matrix: NewtonMatrix,
    /// Newton contraction estimate carried between stages and steps.
    eta: f64,
    /// Largest Newton rate of the current attempt.
    theta_max: f64,
    /// The last accepted step's ends; `dense.f1` is the next step's first stage.
    dense: Hermite,
}

impl Sdirk {
    /// Factors `I - h gamma J`. False if singular.
    fn factor(&mut self, h: f64, stats: &mut Stats) -> bool {
        let n = self.n;
        let hg = h * GAMMA;
        let m = &mut self.matrix.lu;
        for (l, j) in m.iter_mut().zip(&self.jac.m) {
            *l = -hg * j;
        }
        for i in 0..n {
            m[i * n + i] += 1.0;
        }
        self.matrix.factor(h, stats)
    }

    /// Solves stage `i` of a step of size `h` from `(t, y)` by simplified Newton,
    /// leaving `Z_i` in `z`; `base` holds the known part of the stage. False if Newton
    /// diverged, was predicted too slow, or met a non-finite derivative.
    fn solve_stage<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        i: usize,
        t: f64,
        y: &[f64],
        h: f64,
        w: &mut Work<'_>,
    ) -> bool {
        let n = self.n;
        let hg = h * GAMMA;
        let ti = t + C[i] * h;
        let mut eta = self.eta.max(f64::EPSILON).powf(0.8);
        let mut dn_old = 0.0;
        for it in 0..MAX_NEWTON {
            let zi = &mut self.z[i * n..(i + 1) * n];
            for ((s, b), z) in self.ys.iter_mut().zip(&self.base).zip(zi.iter()) {
                *s = b + z;
            }
            sys.rhs(ti, &self.ys, &mut self.fz);
            w.stats.rhs_evals += 1;
            for ((d, f), z) in self.delta.iter_mut().zip(&self.fz).zip(zi.iter()) {
                *d = hg * f - z;
            }
            if !all_finite(&self.delta) {
                return false;
            }
            self.matrix.solve(&mut self.delta);
            let dn = error_norm(&self.delta, y, y, w.opts);
            if it > 0 {
                let theta = dn / dn_old;
                self.theta_max = self.theta_max.max(theta);
                if theta >= 0.99 {
                    return false;
                }
                eta = theta / (1.0 - theta);
                // Predicted increment after the remaining iterations still too large.
                if theta.powi((MAX_NEWTON - 1 - it) as i32) / (1.0 - theta) * dn > self.kappa {
                    return false;
                }
            }
            for (z, d) in zi.iter_mut().zip(&self.delta) {
                *z += d;
            }
            if eta * dn <= self.kappa || dn == 0.0 {
                self.eta = eta;
                return true;
            }
            dn_old = dn;
        }
        false
    }

    /// One attempt of a step of size `h` from `(t, y)` with the current LU: all
    /// stages, the new state in `y1`, and the scaled error norm; `None` if Newton failed.
    fn solve_stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        h: f64,
        w: &mut Work<'_>,
    ) -> Option<f64> {
        let n = self.n;
        self.theta_max = 0.0;
        for (i, row) in A.iter().enumerate() {
            combine(&mut self.base, Some(y), 1.0 / GAMMA, row, &self.z);
            // Predictor: Z_1 = h gamma f(t, y); later stages start from the previous one.
            if i == 0 {
                for (z, f) in self.z[..n].iter_mut().zip(&self.f0) {
                    *z = h * GAMMA * f;
                }
            } else {
                self.z.copy_within((i - 1) * n..i * n, i * n);
            }
            if !self.solve_stage(sys, i, t, y, h, w) {
                return None;
            }
        }
        // Stiffly accurate: y1 is the last stage.
        for ((y1, b), z) in self
            .y1
            .iter_mut()
            .zip(&self.base)
            .zip(&self.z[(STAGES - 1) * n..])
        {
            *y1 = b + z;
        }
        combine(&mut self.err, None, 1.0, &E, &self.z);
        self.matrix.solve(&mut self.err);
        Some(error_norm(&self.err, y, &self.y1, w.opts))
    }

    /// Evaluates the Jacobian at `(t, y)`, first making `f0` exactly `f(t, y)`.
    fn refresh_jacobian<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        stats: &mut Stats,
    ) -> Result<(), IntegrateError> {
        if !self.f0_exact {
            sys.rhs(t, y, &mut self.f0);
            stats.rhs_evals += 1;
            self.f0_exact = true;
        }
        if !self.jac.evaluate(sys, t, y, &self.f0, [&mut self.ys, &mut self.fz], stats) {
            return Err(IntegrateError::NonFinite { t });
        }
        self.matrix.forget();
        Ok(())
    }
}

impl Stages for Sdirk {
    const KIND: IntegratorKind = IntegratorKind::Implicit;
    const NAME: &'static str = "sdirk4";
    const ORDER: i32 = ORDER;
    const HOLD: f64 = HOLD_MAX;
    type Control = StepSize;

    fn new(n: usize, o: &IntegratorOptions) -> Self {
        let v = || vec![0.0; n];
        Self {
            n,
            // Hairer's RADAU5 default FNEWT.
            kappa: (10.0 * f64::EPSILON / o.rtol).max(0.03f64.min(o.rtol.sqrt())),
            z: vec![0.0; STAGES * n],
            base: v(),
            ys: v(),
            fz: v(),
            delta: v(),
            err: v(),
            f0: v(),
            f0_exact: false,
            y1: v(),
            jac: Jacobian::new(n),
            matrix: NewtonMatrix::new(n),
            eta: 1.0,
            theta_max: 0.0,
            dense: Hermite::new(n),
        }
    }

    fn control(o: &IntegratorOptions) -> StepSize {
        StepSize::new(o, PiController::new(ORDER as f64, BETA, FAC_MAX))
    }

    fn first_stage(&mut self) -> FirstStage<'_> {
        FirstStage { f0: &mut self.f0, kept: Some(&self.dense.f1), scratch: [&mut self.ys, &mut self.fz] }
    }

    fn end(&self) -> &[f64] {
        &self.dense.y1
    }

    fn prepare(&mut self, fresh: bool) {
        self.f0_exact = fresh;
        self.jac.fresh = false;
    }

    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError> {
        if !self.jac.valid || (self.jac.refresh && !self.jac.fresh) {
            self.refresh_jacobian(sys, s.t0, s.y0, w.stats)?;
        }
        // A singular iteration matrix is handled like a Newton failure.
        let outcome = if self.matrix.holds(s.h) || self.factor(s.h, w.stats) {
            self.solve_stages(sys, s.t0, s.y0, s.h, w)
        } else {
            None
        };
        Ok(match outcome {
            Some(err) => Attempt::judge(err, || all_finite(&self.y1)),
            None if !self.jac.fresh => {
                // Retry the same step with a Jacobian at the current point.
                self.jac.refresh = true;
                Attempt::Retry
            }
            None => Attempt::Halve,
        })
    }

    fn accept<S: OdeSystem + ?Sized>(&mut self, _sys: &mut S, s: &Trial<'_>, _stats: &mut Stats) -> Result<(), IntegrateError> {
        // The end derivative k_5 = Z_5 / (h gamma), for the dense output and as the
        // next step's first stage.
        let inv_hg = 1.0 / (s.h * GAMMA);
        for (f, z) in self.fz.iter_mut().zip(&self.z[(STAGES - 1) * self.n..]) {
            *f = z * inv_hg;
        }
        self.dense.store(s.y0, &self.f0, &self.y1, &self.fz);
        if self.theta_max > THETA_REFRESH {
            self.jac.refresh = true;
        }
        Ok(())
    }

    fn interpolate(&self, th: f64, h: f64, out: &mut [f64]) {
        self.dense.eval(th, h, out)
    }
}
