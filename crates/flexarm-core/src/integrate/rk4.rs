//! The classical fixed-step Runge–Kutta method of order 4 (Kutta 1901) with cubic
//! Hermite dense output.

use super::common::{advance, all_finite, check_new, clip_step, FsalTableau, StepBook, FIXED_SLACK};
use super::hermite::Hermite;
use super::{IntegrateError, Integrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// The classical tableau (Hairer–Nørsett–Wanner I, Table II.1.2, left), extended by
/// the row `b` so that the last stage is `f(t + h, y1)`, the derivative the Hermite
/// dense output needs and the next step's first stage.
const RK4: FsalTableau = FsalTableau {
    c: &[0.5, 0.5, 1.0, 1.0],
    a: &[
        &[0.5],
        &[0.0, 0.5],
        &[0.0, 0.0, 1.0],
        &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    ],
};

/// Number of derivative vectors of a step (4 stages and `f(t + h, y1)`).
const STAGES: usize = RK4.stages();

/// Classical 4th-order Runge–Kutta with the fixed step `options.dt` (the step that
/// reaches `t_end` is shortened to land on it exactly): 4 evaluations per step, the
/// end derivative being reused as the next step's first stage; dense output by cubic
/// Hermite interpolation.
#[derive(Clone, Debug)]
pub struct Rk4 {
    dt: f64,
    n: usize,
    /// Stage derivatives, `STAGES * n`.
    k: Vec<f64>,
    /// Stage state scratch, `n`.
    ys: Vec<f64>,
    /// New state, `n`.
    y1: Vec<f64>,
    dense: Hermite,
    /// Argument checks, FSAL reuse of `dense.f1`, counters.
    book: StepBook,
}

impl Rk4 {
    /// Stable name of the method.
    pub const NAME: &'static str = "rk4";

    /// Allocates the workspace for systems of dimension `dim`; only `options.dt` is used.
    pub fn new(dim: usize, options: &IntegratorOptions) -> Result<Self, IntegrateError> {
        check_new(dim, options)?;
        Ok(Self {
            dt: options.dt,
            n: dim,
            k: vec![0.0; STAGES * dim],
            ys: vec![0.0; dim],
            y1: vec![0.0; dim],
            dense: Hermite::new(dim),
            book: StepBook::new(dim),
        })
    }
}

impl Integrator for Rk4 {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Rk4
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
        let n = self.n;
        let ends_here = self.dense.continues_at(*t, y);
        self.book.begin(sys, *t, y, t_end, ends_here, Some(&self.dense.f1), &mut self.k[..n])?;
        let (h, lands) = clip_step(*t, t_end, self.dt, FIXED_SLACK);
        self.book.stats.rhs_evals += RK4.run(sys, *t, h, y, &mut self.k, &mut self.ys, &mut self.y1);
        let f1 = &self.k[(STAGES - 1) * n..];
        if !(all_finite(&self.y1) && all_finite(f1)) {
            return Err(IntegrateError::NonFinite { t: *t });
        }
        let t1 = advance(*t, h, t_end, lands);
        self.dense.store(*t, t1, y, &self.k[..n], &self.y1, f1);
        *t = t1;
        y.copy_from_slice(&self.y1);
        self.book.accepted();
        Ok(())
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
