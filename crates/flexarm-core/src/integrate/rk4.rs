//! The classical fixed-step Runge–Kutta method of order 4 (Kutta 1901) with cubic
//! Hermite dense output.

use super::common::{all_finite, FsalTableau};
use super::control::FixedStep;
use super::hermite::Hermite;
use super::stepper::{integrator, Attempt, FirstStage, Stages, Trial, Work};
use super::{IntegrateError, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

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

integrator! {
    /// Classical 4th-order Runge–Kutta with the fixed step `options.dt` (the step that
    /// reaches `t_end` is shortened to land on it exactly): 4 evaluations per step, the
    /// end derivative being reused as the next step's first stage; dense output by cubic
    /// Hermite interpolation.
    pub struct Rk4(Kutta4);
    /// Allocates the workspace for systems of dimension `dim`; only `options.dt` is used.
    fn new;
}

/// The stages of [`Rk4`] and its Hermite dense output.
#[derive(Clone, Debug)]
struct Kutta4 {
    n: usize,
    /// Stage derivatives, `STAGES * n`.
    k: Vec<f64>,
    /// Stage state scratch, `n`.
    ys: Vec<f64>,
    /// New state, `n`.
    y1: Vec<f64>,
    /// The last step's ends; `dense.f1` is the next step's first stage.
    dense: Hermite,
}

impl Stages for Kutta4 {
    const KIND: IntegratorKind = IntegratorKind::Rk4;
    const NAME: &'static str = "rk4";
    const ORDER: i32 = 4;
    type Control = FixedStep;

    fn new(n: usize, _o: &IntegratorOptions) -> Self {
        Self { n, k: vec![0.0; STAGES * n], ys: vec![0.0; n], y1: vec![0.0; n], dense: Hermite::new(n) }
    }

    fn control(o: &IntegratorOptions) -> FixedStep {
        FixedStep::new(o)
    }

    fn first_stage(&mut self) -> FirstStage<'_> {
        FirstStage { f0: &mut self.k[..self.n], kept: Some(&self.dense.f1), scratch: [&mut self.ys, &mut self.y1] }
    }

    fn end(&self) -> &[f64] {
        &self.dense.y1
    }

    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError> {
        w.stats.rhs_evals += RK4.run(sys, s.t0, s.h, s.y0, &mut self.k, &mut self.ys, &mut self.y1);
        if !(all_finite(&self.y1) && all_finite(&self.k[(STAGES - 1) * self.n..])) {
            return Err(IntegrateError::NonFinite { t: s.t0 });
        }
        Ok(Attempt::Accept(0.0))
    }

    fn accept<S: OdeSystem + ?Sized>(&mut self, _sys: &mut S, s: &Trial<'_>, _stats: &mut Stats) -> Result<(), IntegrateError> {
        let n = self.n;
        self.dense.store(s.y0, &self.k[..n], &self.y1, &self.k[(STAGES - 1) * n..]);
        Ok(())
    }

    fn interpolate(&self, th: f64, h: f64, out: &mut [f64]) {
        self.dense.eval(th, h, out)
    }
}
