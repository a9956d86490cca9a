//! Step-size control, the stage of the shared step loop ([`super::stepper`]) that
//! chooses each step's size, in seconds: a fixed `dt` ([`FixedStep`]) or the
//! adaptive size of an error-controlled method ([`StepSize`]: the PI controller of
//! Gustafsson, the automatic first step of Hairer–Nørsett–Wanner I, II.4, the
//! largest step), both behind [`Control`], and the landing of the last step of an
//! interval on `t_end` ([`clip_step`], [`advance`]). Nothing here allocates.

use super::{IntegrateError, IntegratorOptions, OdeSystem, Stats};

/// The start of a step, for [`Control::begin`].
pub(crate) struct Start<'a> {
    /// Time, s.
    pub(crate) t: f64,
    /// State.
    pub(crate) y0: &'a [f64],
    /// `f(t, y0)`.
    pub(crate) f0: &'a [f64],
    /// The first stage was evaluated afresh: a discontinuity, after which the
    /// error history is forgotten.
    pub(crate) fresh: bool,
    /// Scratch of the state's length, for the automatic first step.
    pub(crate) scratch: [&'a mut [f64]; 2],
}

/// How the step loop sizes its steps (s): the method's [`super::stepper::Stages::Control`].
pub(crate) trait Control: Clone + std::fmt::Debug {
    /// At the start of a step, for a method of order `order`: an adaptive control
    /// without a step yet chooses the first one (one evaluation, counted in
    /// `stats`). A fixed step needs nothing (the default).
    #[inline]
    fn begin<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, start: Start<'_>, order: i32, o: &IntegratorOptions, stats: &mut Stats) {
        let _ = (sys, start, order, o, stats);
    }

    /// The step to attempt from `t` towards `t_end`: `(h, lands_on_t_end)`.
    fn trial(&self, t: f64, t_end: f64, o: &IntegratorOptions) -> Result<(f64, bool), IntegrateError>;

    /// After an accepted step `h` with error norm `err <= 1`; a proposed growth
    /// factor in `[1, hold]` keeps the step (1: none).
    fn accepted(&mut self, err: f64, h: f64, lands: bool, hold: f64);

    /// After a step `h` rejected by its error norm `err` (> 1, or non-finite).
    fn rejected(&mut self, err: f64, h: f64);

    /// After a step `h` whose Newton iteration failed with a fresh Jacobian: half
    /// the step, the controller's history untouched.
    fn halve(&mut self, h: f64);
}

/// The fixed step `dt` of `rk4` and `symplectic` (s); the step that reaches `t_end`
/// is shortened (or stretched by at most [`FIXED_SLACK`]) to land on it. Their
/// attempts are never rejected by an error norm, so only [`Control::trial`] acts.
#[derive(Clone, Debug)]
pub(crate) struct FixedStep {
    /// The step, s.
    dt: f64,
}

impl FixedStep {
    /// Steps of `o.dt`.
    pub(crate) fn new(o: &IntegratorOptions) -> Self {
        Self { dt: o.dt }
    }
}

impl Control for FixedStep {
    #[inline]
    fn trial(&self, t: f64, t_end: f64, _o: &IntegratorOptions) -> Result<(f64, bool), IntegrateError> {
        Ok(clip_step(t, t_end, self.dt, FIXED_SLACK))
    }

    fn accepted(&mut self, _err: f64, _h: f64, _lands: bool, _hold: f64) {}

    fn rejected(&mut self, _err: f64, _h: f64) {}

    fn halve(&mut self, _h: f64) {}
}

/// The step size of an adaptive integrator: the next size to try, its controller,
/// the largest step, the automatic first step and the landing on `t_end`.
#[derive(Clone, Debug)]
pub(crate) struct StepSize {
    /// Next step size to try (0 until the first step), s.
    h: f64,
    /// Largest step, s (may be infinite).
    max: f64,
    /// The error-based controller of the next size.
    ctrl: PiController,
}

impl StepSize {
    /// No step yet, at most `o.largest_step()`, controlled by `ctrl`.
    pub(crate) fn new(o: &IntegratorOptions, ctrl: PiController) -> Self {
        Self { h: 0.0, max: o.largest_step(), ctrl }
    }
}

impl Control for StepSize {
    /// Forgets the error history after a discontinuity, then chooses the first
    /// step (one evaluation) if none has been taken.
    #[inline]
    fn begin<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, start: Start<'_>, order: i32, o: &IntegratorOptions, stats: &mut Stats) {
        let Start { t, y0, f0, fresh, scratch: [y1, f1] } = start;
        if fresh {
            self.ctrl.reset();
        }
        if self.h == 0.0 {
            self.h = initial_step(sys, t, y0, f0, order, o, y1, f1);
            stats.rhs_evals += 1;
        }
    }

    /// `StepSizeTooSmall` for a step that is not a landing and below `h_min`.
    #[inline]
    fn trial(&self, t: f64, t_end: f64, o: &IntegratorOptions) -> Result<(f64, bool), IntegrateError> {
        let (h, lands) = clip_step(t, t_end, self.h.min(self.max), ADAPTIVE_SLACK);
        if !lands {
            check_h(t, h, o)?;
        }
        Ok((h, lands))
    }

    #[inline]
    fn accepted(&mut self, err: f64, h: f64, lands: bool, hold: f64) {
        // A step shortened to land on t_end says nothing against the nominal h.
        // When h already reaches the largest step, a landing step leaves every
        // later step the same whatever the factor (steps are min(h, max), a
        // rejection restarts from the step taken): skip the factor's powf.
        if lands && self.h >= self.max {
            self.ctrl.accept_unused(err);
            return;
        }
        let fac = self.ctrl.accept(err);
        let fac = if (1.0..=hold).contains(&fac) { 1.0 } else { fac };
        self.h = if lands { self.h.max(h * fac) } else { h * fac };
    }

    fn rejected(&mut self, err: f64, h: f64) {
        self.h = h * self.ctrl.reject(err);
    }

    fn halve(&mut self, h: f64) {
        self.h = h * 0.5;
    }
}

/// Landing slack of the fixed-step integrators: the step that would end within
/// `1e-6 dt` of `t_end` lands on it, so rounding accumulated in `t` over many steps
/// never leaves a sliver of a step.
pub(crate) const FIXED_SLACK: f64 = 1e-6;

/// Landing slack of the adaptive integrators (DOPRI5's 1.01 factor): a step
/// reaching within 1% of `t_end` is stretched to land on it.
pub(crate) const ADAPTIVE_SLACK: f64 = 0.01;

/// The step actually taken from `t` towards `t_end` when `h` is wanted: the
/// remaining interval if `h` would reach within `slack * h` of `t_end` (so that no
/// sliver of a step is left over), else `h`. Returns `(h, lands_on_t_end)`.
pub(crate) fn clip_step(t: f64, t_end: f64, h: f64, slack: f64) -> (f64, bool) {
    let rest = t_end - t;
    if h * (1.0 + slack) >= rest {
        (rest, true)
    } else {
        (h, false)
    }
}

/// The time reached by a step of `h` from `t`: exactly `t_end` on the landing step.
pub(crate) fn advance(t: f64, h: f64, t_end: f64, lands: bool) -> f64 {
    if lands {
        t_end
    } else {
        t + h
    }
}

/// Fails with `StepSizeTooSmall` when `h` is below `h_min` or no longer moves `t`.
pub(crate) fn check_h(t: f64, h: f64, o: &IntegratorOptions) -> Result<(), IntegrateError> {
    if h < o.h_min || t + h == t {
        Err(IntegrateError::StepSizeTooSmall {
            t,
            h,
            h_min: o.h_min,
        })
    } else {
        Ok(())
    }
}

/// PI step-size controller of Gustafsson (1991) in the form of Hairer–Nørsett–Wanner I,
/// II.4 (4.13) and the DOPRI5 code: `h_new = h * safety * err^-alpha * err_old^beta`,
/// with `alpha = 1/k - 0.75 beta` for an error estimate of order `k - 1`, clamped to
/// `[fac_min, fac_max]`, and no growth right after a rejection.
#[derive(Clone, Debug)]
pub(crate) struct PiController {
    alpha: f64,
    beta: f64,
    fac_min: f64,
    fac_max: f64,
    err_old: f64,
    /// `ERR_OLD_INIT^beta`: a sampled-data run resets the controller at every torque
    /// change, so most steps start from the reset value (one `powf` fewer).
    reset_pow: f64,
    rejected: bool,
}

/// Safety factor of the step-size controllers.
const SAFETY: f64 = 0.9;
/// Smallest step-size factor of one step.
const FAC_MIN: f64 = 0.2;
/// Initial (and reset) value of the previous error, as in DOPRI5.
const ERR_OLD_INIT: f64 = 1e-4;

impl PiController {
    /// A controller for an error estimate whose local error is `O(h^k)`, with PI gain
    /// `beta` and largest growth factor `fac_max` (smallest: 0.2).
    pub(crate) fn new(k: f64, beta: f64, fac_max: f64) -> Self {
        Self::with_limits(k, 1.0 / k - 0.75 * beta, beta, FAC_MIN, fac_max)
    }

    /// A controller with the exponent `alpha` on the error and the factor limits
    /// given (`k`, the order, is for the reader: `alpha` is usually `1/k - c beta`).
    pub(crate) fn with_limits(_k: f64, alpha: f64, beta: f64, fac_min: f64, fac_max: f64) -> Self {
        Self {
            alpha,
            beta,
            fac_min,
            fac_max,
            err_old: ERR_OLD_INIT,
            reset_pow: ERR_OLD_INIT.powf(beta),
            rejected: false,
        }
    }

    /// Forgets the error history (after a discontinuity).
    pub(crate) fn reset(&mut self) {
        self.err_old = ERR_OLD_INIT;
        self.rejected = false;
    }

    /// Step-size factor after an accepted step with error norm `err <= 1`.
    pub(crate) fn accept(&mut self, err: f64) -> f64 {
        let err = err.max(1e-10);
        let old_pow = if self.err_old == ERR_OLD_INIT { self.reset_pow } else { self.err_old.powf(self.beta) };
        let mut fac = (SAFETY * err.powf(-self.alpha) * old_pow)
            .clamp(self.fac_min, self.fac_max);
        if self.rejected {
            fac = fac.min(1.0);
        }
        self.accept_unused(err);
        fac
    }

    /// The controller's state after an accepted step with error norm `err <= 1`,
    /// as [`PiController::accept`], for a caller to whom the factor cannot matter
    /// (it skips the `powf`).
    pub(crate) fn accept_unused(&mut self, err: f64) {
        self.err_old = err.max(1e-10).max(ERR_OLD_INIT);
        self.rejected = false;
    }

    /// Step-size factor after a rejected step with error norm `err > 1` (or non-finite).
    pub(crate) fn reject(&mut self, err: f64) -> f64 {
        self.rejected = true;
        if err.is_finite() {
            (SAFETY * err.powf(-self.alpha)).clamp(self.fac_min, 1.0)
        } else {
            self.fac_min
        }
    }
}

/// Automatic initial step of Hairer–Nørsett–Wanner I, II.4 (algorithm after (4.14)),
/// for a method of order `order`, capped at `options.largest_step()`. `f0 = f(t, y0)`; `y1` and
/// `f1` are scratch of length `dim`. Costs one right-hand-side evaluation.
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y0: &[f64],
    f0: &[f64],
    order: i32,
    o: &IntegratorOptions,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64 {
    let n = y0.len() as f64;
    let sc = |i: usize| o.atol + o.rtol * y0[i].abs();
    let rms = |v: &dyn Fn(usize) -> f64| {
        ((0..y0.len()).map(|i| (v(i) / sc(i)).powi(2)).sum::<f64>() / n).sqrt()
    };
    let d0 = rms(&|i| y0[i]);
    let d1 = rms(&|i| f0[i]);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(o.largest_step());
    for ((y1, y0), f0) in y1.iter_mut().zip(y0).zip(f0) {
        *y1 = y0 + h0 * f0;
    }
    sys.rhs(t + h0, y1, f1);
    let d2 = rms(&|i| f1[i] - f0[i]) / h0;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 || !dm.is_finite() {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dm).powf(1.0 / (order as f64 + 1.0))
    };
    (100.0 * h0).min(h1).min(o.largest_step()).max(o.h_min)
}
