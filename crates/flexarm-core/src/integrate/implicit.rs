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

use super::common::{advance, all_finite, check_new, combine, error_norm, PiController, StepBook, StepSize};
use super::hermite::Hermite;
use super::newton::{fd_jacobian, lu_factor, lu_solve};
use super::{IntegrateError, Integrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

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

/// Adaptive SDIRK4 (see the module documentation): L-stable, order 4 with an
/// embedded order-3 error estimate, step at most `options.dt`, the error norm of
/// [`super::Rk45`]. Work per step: 5 stages of 1–10 Newton iterations (one evaluation
/// each), one LU of `dim x dim` when `h` or `J` changed, a Jacobian (`dim + 1`
/// evaluations) when Newton slows down.
#[derive(Clone, Debug)]
pub struct Sdirk4 {
    opts: IntegratorOptions,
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
    /// New state, `n`.
    y1: Vec<f64>,
    /// Jacobian, row-major `n x n`.
    jac: Vec<f64>,
    /// LU factors of `I - h_lu gamma J`, row-major `n x n`.
    lu: Vec<f64>,
    /// Row pivots of `lu`, `n`.
    piv: Vec<usize>,
    /// Step size `lu` was factored for (NaN: none).
    h_lu: f64,
    /// `jac` holds a Jacobian (possibly from an earlier point).
    jac_valid: bool,
    /// `jac` was computed at the start of the current step.
    jac_fresh: bool,
    /// Recompute `jac` before the next attempt.
    jac_refresh: bool,
    /// Newton contraction estimate carried between stages and steps.
    eta: f64,
    /// Largest Newton rate of the current attempt.
    theta_max: f64,
    dense: Hermite,
    /// Argument checks, FSAL reuse of `dense.f1`, counters.
    book: StepBook,
    /// Next step size, its controller and bound.
    size: StepSize,
}

impl Sdirk4 {
    /// Stable name of the method.
    pub const NAME: &'static str = "sdirk4";

    /// Allocates the workspace (two `dim x dim` matrices and a few vectors) for
    /// systems of dimension `dim`.
    pub fn new(dim: usize, options: &IntegratorOptions) -> Result<Self, IntegrateError> {
        check_new(dim, options)?;
        let v = || vec![0.0; dim];
        Ok(Self {
            opts: options.clone(),
            n: dim,
            // Hairer's RADAU5 default FNEWT.
            kappa: (10.0 * f64::EPSILON / options.rtol).max(0.03f64.min(options.rtol.sqrt())),
            z: vec![0.0; STAGES * dim],
            base: v(),
            ys: v(),
            fz: v(),
            delta: v(),
            err: v(),
            f0: v(),
            y1: v(),
            jac: vec![0.0; dim * dim],
            lu: vec![0.0; dim * dim],
            piv: vec![0; dim],
            h_lu: f64::NAN,
            jac_valid: false,
            jac_fresh: false,
            jac_refresh: false,
            eta: 1.0,
            theta_max: 0.0,
            dense: Hermite::new(dim),
            book: StepBook::new(dim),
            size: StepSize::new(options, PiController::new(ORDER as f64, BETA, FAC_MAX)),
        })
    }

    /// Factors `I - h gamma J` into `lu`.
    fn factor(&mut self, h: f64) -> bool {
        let n = self.n;
        let hg = h * GAMMA;
        for (l, j) in self.lu.iter_mut().zip(&self.jac) {
            *l = -hg * j;
        }
        for i in 0..n {
            self.lu[i * n + i] += 1.0;
        }
        self.book.stats.factorizations += 1;
        let ok = lu_factor(&mut self.lu, n, &mut self.piv);
        self.h_lu = if ok { h } else { f64::NAN };
        ok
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
            self.book.stats.rhs_evals += 1;
            for ((d, f), z) in self.delta.iter_mut().zip(&self.fz).zip(zi.iter()) {
                *d = hg * f - z;
            }
            if !all_finite(&self.delta) {
                return false;
            }
            lu_solve(&self.lu, n, &self.piv, &mut self.delta);
            let dn = error_norm(&self.delta, y, y, &self.opts);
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
    fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        h: f64,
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
            if !self.solve_stage(sys, i, t, y, h) {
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
        lu_solve(&self.lu, n, &self.piv, &mut self.err);
        Some(error_norm(&self.err, y, &self.y1, &self.opts))
    }

    /// Makes `jac` the Jacobian at `(t, y)`, first making `f0` exactly `f(t, y)`.
    fn refresh_jacobian<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        f0_exact: &mut bool,
    ) -> Result<(), IntegrateError> {
        if !*f0_exact {
            sys.rhs(t, y, &mut self.f0);
            self.book.stats.rhs_evals += 1;
            *f0_exact = true;
        }
        self.book.stats.jacobians += 1;
        self.book.stats.rhs_evals += self.n as u64;
        if !(all_finite(&self.f0)
            && fd_jacobian(
                sys,
                t,
                y,
                &self.f0,
                &mut self.jac,
                &mut self.ys,
                &mut self.fz,
            ))
        {
            self.jac_valid = false;
            return Err(IntegrateError::NonFinite { t });
        }
        self.jac_valid = true;
        self.jac_fresh = true;
        self.jac_refresh = false;
        self.h_lu = f64::NAN;
        Ok(())
    }
}

impl Integrator for Sdirk4 {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Implicit
    }

    fn dim(&self) -> usize {
        self.n
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        let ends_here = self.dense.continues_at(*t, y);
        let mut f0_exact = self.book.begin(sys, *t, y, t_end, ends_here, Some(&self.dense.f1), &mut self.f0)?;
        if f0_exact {
            self.size.ctrl.reset();
        }
        self.size.start(sys, *t, y, &self.f0, ORDER, &self.opts, &mut self.ys, &mut self.fz, &mut self.book.stats);
        self.jac_fresh = false;
        loop {
            let (h, lands) = self.size.trial(*t, t_end, &self.opts)?;
            if !self.jac_valid || (self.jac_refresh && !self.jac_fresh) {
                self.refresh_jacobian(sys, *t, y, &mut f0_exact)?;
            }
            // A singular iteration matrix is handled like a Newton failure.
            let outcome = if h == self.h_lu || self.factor(h) {
                self.attempt(sys, *t, y, h)
            } else {
                None
            };
            match outcome {
                Some(err) if err <= 1.0 && all_finite(&self.y1) => {
                    let inv_hg = 1.0 / (h * GAMMA);
                    for (f, z) in self.fz.iter_mut().zip(&self.z[(STAGES - 1) * self.n..]) {
                        *f = z * inv_hg;
                    }
                    let t1 = advance(*t, h, t_end, lands);
                    self.dense.store(*t, t1, y, &self.f0, &self.y1, &self.fz);
                    self.size.accepted(err, h, lands, HOLD_MAX);
                    if self.theta_max > THETA_REFRESH {
                        self.jac_refresh = true;
                    }
                    *t = t1;
                    y.copy_from_slice(&self.y1);
                    self.book.accepted();
                    return Ok(());
                }
                Some(err) => {
                    self.book.stats.rejected += 1;
                    self.size.rejected(err, h);
                }
                None if !self.jac_fresh => {
                    // Retry the same step with a Jacobian at the current point.
                    self.book.stats.rejected += 1;
                    self.jac_refresh = true;
                }
                None => {
                    self.book.stats.rejected += 1;
                    self.size.h = h * 0.5;
                }
            }
        }
    }

    fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        self.dense.interpolate(t, out)
    }

    fn reset(&mut self) {
        self.book.reset();
    }

    fn stats(&self) -> Stats {
        self.book.stats
    }

    fn t_prev(&self) -> f64 {
        self.dense.span.t0
    }
}
