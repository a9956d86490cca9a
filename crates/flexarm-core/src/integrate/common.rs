//! Helpers shared by the integrators: argument checks, the start of a step (FSAL
//! reuse or a first evaluation) and the work counters ([`StepBook`]), the span of
//! the last step for dense output ([`DenseSpan`]), error norm, step landing,
//! adaptive step-size bookkeeping ([`StepSize`], [`PiController`]), the automatic
//! initial step and explicit FSAL Runge–Kutta stages. Nothing here allocates.

use super::{IntegrateError, IntegratorOptions, OdeSystem, Stats};

/// Checks the options and the dimension given to an integrator's `new`.
pub(crate) fn check_new(dim: usize, o: &IntegratorOptions) -> Result<(), IntegrateError> {
    if dim == 0 {
        return Err(IntegrateError::InvalidInput("dimension must be at least 1"));
    }
    if !(o.rtol.is_finite() && o.rtol > 0.0) {
        return Err(IntegrateError::InvalidInput("rtol must be finite and > 0"));
    }
    if !(o.atol.is_finite() && o.atol >= 0.0) {
        return Err(IntegrateError::InvalidInput("atol must be finite and >= 0"));
    }
    if !(o.dt.is_finite() && o.dt > 0.0) {
        return Err(IntegrateError::InvalidInput("dt must be finite and > 0"));
    }
    if let Some(m) = o.max_step {
        if !(m > 0.0) {
            return Err(IntegrateError::InvalidInput("max_step must be > 0 (infinity: unbounded)"));
        }
    }
    if !(o.h_min.is_finite() && o.h_min >= 0.0 && o.h_min <= o.dt && o.h_min <= o.largest_step()) {
        return Err(IntegrateError::InvalidInput(
            "h_min must be finite, >= 0 and <= dt and max_step",
        ));
    }
    Ok(())
}

/// The bookkeeping every integrator's `step` repeats: the argument checks, the
/// derivative at the step's start (reused from the end of the last step, first
/// same as last, when the caller continues from there; else one evaluation), the
/// FSAL flag that [`super::Integrator::reset`] clears, and the work counters.
#[derive(Clone, Debug)]
pub(crate) struct StepBook {
    /// Dimension of the system.
    pub(crate) n: usize,
    /// The derivative kept at the end of the last step is valid for the
    /// right-hand side in force.
    pub(crate) fsal: bool,
    /// Work counters since the integrator was made.
    pub(crate) stats: Stats,
    /// The right-hand side changed at the end of the last step and the caller gave
    /// its new derivative there ([`StepBook::reset_with`]): the next step starts
    /// from it, but forgets the step-size history as after an evaluation afresh.
    discontinuity: bool,
}

impl StepBook {
    /// Bookkeeping for systems of dimension `n`.
    pub(crate) fn new(n: usize) -> Self {
        Self { n, fsal: false, stats: Stats::default(), discontinuity: false }
    }

    /// The right-hand side changed: the next step evaluates its first stage.
    pub(crate) fn reset(&mut self) {
        self.fsal = false;
        self.discontinuity = false;
    }

    /// The right-hand side changed at the end of the last step, where its new
    /// derivative is `f`: when `ends_here` (the caller's `(t, y)` is that end) and
    /// `f` is finite of the right length, `f` goes into `f_keep` (the integrator's
    /// FSAL store) and the next step uses it; otherwise as [`StepBook::reset`].
    pub(crate) fn reset_with(&mut self, ends_here: bool, f: &[f64], f_keep: &mut [f64]) {
        if ends_here && f.len() == self.n && all_finite(f) {
            f_keep.copy_from_slice(f);
            self.fsal = true;
            self.discontinuity = true;
        } else {
            self.reset();
        }
    }

    /// Checks the arguments of a step from `(t, y)` towards `t_end` and leaves
    /// `f(t, y)` in `f0`. When `ends_here` (the caller continues exactly from the end
    /// of the last step) and the FSAL derivative is valid, it is copied from `f_end`
    /// (`None`: `f0` already holds it); otherwise it is evaluated and counted.
    /// Returns `true` when evaluated afresh: a discontinuity, after which the
    /// step-size history should be forgotten. Clears the FSAL flag, so that a
    /// failure later in the step makes the next call evaluate again.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn begin<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        t_end: f64,
        ends_here: bool,
        f_end: Option<&[f64]>,
        f0: &mut [f64],
    ) -> Result<bool, IntegrateError> {
        check_step(self.n, sys, t, y, t_end)?;
        let fresh = !(self.fsal && ends_here);
        let restart = std::mem::take(&mut self.discontinuity) && !fresh;
        if fresh {
            sys.rhs(t, y, f0);
            self.stats.rhs_evals += 1;
            if !all_finite(f0) {
                return Err(IntegrateError::NonFinite { t });
            }
        } else if let Some(f_end) = f_end {
            f0.copy_from_slice(f_end);
        }
        self.fsal = false;
        Ok(fresh || restart)
    }

    /// Counts an accepted step and marks its end derivative valid (FSAL).
    pub(crate) fn accepted(&mut self) {
        self.fsal = true;
        self.stats.steps += 1;
    }
}

/// The last accepted step `[t0, t1]`, for dense output.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DenseSpan {
    /// Start of the step, s.
    pub(crate) t0: f64,
    /// End of the step, s.
    pub(crate) t1: f64,
    /// False until a step has been stored.
    pub(crate) valid: bool,
}

impl DenseSpan {
    /// Records the accepted step `[t0, t1]`.
    pub(crate) fn store(&mut self, t0: f64, t1: f64) {
        self.t0 = t0;
        self.t1 = t1;
        self.valid = true;
    }

    /// True if `t` is the end of the stored step.
    pub(crate) fn ends_at(&self, t: f64) -> bool {
        self.valid && t == self.t1
    }

    /// The step's fraction `(t - t0) / (t1 - t0)` at `t`.
    pub(crate) fn theta(&self, t: f64) -> f64 {
        (t - self.t0) / (self.t1 - self.t0)
    }

    /// Checks a dense-output query: a step exists, `len` is the state's length
    /// `dim`, and `t` lies in `[t0, t1]` up to a rounding slack of `1e-9 (t1 - t0)`.
    pub(crate) fn check(&self, t: f64, len: usize, dim: usize) -> Result<(), IntegrateError> {
        if !self.valid {
            return Err(IntegrateError::InvalidInput("no step has been taken yet"));
        }
        if len != dim {
            return Err(IntegrateError::InvalidInput(
                "output length differs from the integrator's dimension",
            ));
        }
        let slack = 1e-9 * (self.t1 - self.t0);
        if !(t >= self.t0 - slack && t <= self.t1 + slack) {
            return Err(IntegrateError::InvalidInput(
                "interpolation time outside the last step",
            ));
        }
        Ok(())
    }
}

/// The step size of an adaptive integrator: the next size to try, its controller,
/// the largest step, the automatic first step and the landing on `t_end`.
#[derive(Clone, Debug)]
pub(crate) struct StepSize {
    /// Next step size to try (0 until the first step), s.
    pub(crate) h: f64,
    /// Largest step, s (may be infinite).
    pub(crate) max: f64,
    pub(crate) ctrl: PiController,
}

impl StepSize {
    /// No step yet, at most `o.largest_step()`, controlled by `ctrl`.
    pub(crate) fn new(o: &IntegratorOptions, ctrl: PiController) -> Self {
        Self { h: 0.0, max: o.largest_step(), ctrl }
    }

    /// Chooses the first step (one evaluation, counted in `stats`) if none has
    /// been taken; `f0 = f(t, y0)`, `y1` and `f1` are scratch.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn start<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y0: &[f64],
        f0: &[f64],
        order: i32,
        o: &IntegratorOptions,
        y1: &mut [f64],
        f1: &mut [f64],
        stats: &mut Stats,
    ) {
        if self.h == 0.0 {
            self.h = initial_step(sys, t, y0, f0, order, o, y1, f1);
            stats.rhs_evals += 1;
        }
    }

    /// The step to attempt from `t` towards `t_end`: `(h, lands_on_t_end)`;
    /// `StepSizeTooSmall` for a step that is not a landing and below `h_min`.
    pub(crate) fn trial(&self, t: f64, t_end: f64, o: &IntegratorOptions) -> Result<(f64, bool), IntegrateError> {
        let (h, lands) = clip_step(t, t_end, self.h.min(self.max), ADAPTIVE_SLACK);
        if !lands {
            check_h(t, h, o)?;
        }
        Ok((h, lands))
    }

    /// The next size after an accepted step `h` with error norm `err <= 1`; a
    /// proposed growth factor in `[1, hold]` keeps the step (pass 1 for none).
    pub(crate) fn accepted(&mut self, err: f64, h: f64, lands: bool, hold: f64) {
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

    /// The next size after a rejected step `h` with error norm `err`.
    pub(crate) fn rejected(&mut self, err: f64, h: f64) {
        self.h = h * self.ctrl.reject(err);
    }
}

/// Checks the arguments of `step`: lengths, a forward finite interval, a finite state.
pub(crate) fn check_step<S: OdeSystem + ?Sized>(
    dim: usize,
    sys: &S,
    t: f64,
    y: &[f64],
    t_end: f64,
) -> Result<(), IntegrateError> {
    if sys.dim() != dim {
        return Err(IntegrateError::InvalidInput(
            "system dimension differs from the integrator's",
        ));
    }
    if y.len() != dim {
        return Err(IntegrateError::InvalidInput(
            "state length differs from the integrator's dimension",
        ));
    }
    if !(t.is_finite() && t_end.is_finite()) {
        return Err(IntegrateError::InvalidInput("t and t_end must be finite"));
    }
    if t_end <= t {
        return Err(IntegrateError::InvalidInput("t_end must be greater than t"));
    }
    if !all_finite(y) {
        return Err(IntegrateError::NonFinite { t });
    }
    Ok(())
}

/// True if every entry is finite.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// RMS of `err_i / (atol + rtol * max(|y0_i|, |y1_i|))` (Hairer–Nørsett–Wanner I,
/// II.4 (4.11)). Non-finite if any input is.
pub(crate) fn error_norm(err: &[f64], y0: &[f64], y1: &[f64], o: &IntegratorOptions) -> f64 {
    let sum: f64 = err
        .iter()
        .zip(y0.iter().zip(y1))
        .map(|(e, (a, b))| {
            let r = e / (o.atol + o.rtol * a.abs().max(b.abs()));
            r * r
        })
        .sum();
    (sum / err.len() as f64).sqrt()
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

/// Butcher tableau of an explicit Runge–Kutta method whose last row is its weight
/// vector `b` and whose last node is 1, so the last stage is `f(t + h, y1)`: first
/// same as last (FSAL). Stage 0 is `f(t, y0)`; row `i` holds `a[i+1][0..=i]`.
pub(crate) struct FsalTableau {
    /// Nodes `c_1..c_s` of the stages after the first.
    pub(crate) c: &'static [f64],
    /// Rows `a_{i,0..i}` for those stages; the last row is `b`.
    pub(crate) a: &'static [&'static [f64]],
}

impl FsalTableau {
    /// Number of stages including the first.
    pub(crate) const fn stages(&self) -> usize {
        self.c.len() + 1
    }

    /// Runs the stages of one step of size `h` from `(t, y0)`. `k` holds `stages()`
    /// derivative vectors of length `n = y0.len()` back to back, the first one
    /// `f(t, y0)` on entry; `ys` is scratch; `y1` receives the new state and the last
    /// vector of `k` is `f(t + h, y1)`. Returns the number of evaluations made.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        t: f64,
        h: f64,
        y0: &[f64],
        k: &mut [f64],
        ys: &mut [f64],
        y1: &mut [f64],
    ) -> u64 {
        let n = y0.len();
        let last = self.a.len() - 1;
        for (s, (row, c)) in self.a.iter().zip(self.c).enumerate() {
            let (done, rest) = k.split_at_mut((s + 1) * n);
            let out: &mut [f64] = if s == last { y1 } else { ys };
            combine(out, Some(y0), h, row, done);
            if s == last {
                sys.rhs_at_end(t + c * h, out, &mut rest[..n]);
            } else {
                sys.rhs(t + c * h, out, &mut rest[..n]);
            }
        }
        self.a.len() as u64
    }
}

/// `out = y0 + scale * sum_j w[j] * v_j` (`y0 = 0` when `None`) for vectors `v_j`
/// of length `out.len()` stored back to back in `vs`; zero weights are skipped.
pub(crate) fn combine(out: &mut [f64], y0: Option<&[f64]>, scale: f64, w: &[f64], vs: &[f64]) {
    let n = out.len();
    match y0 {
        Some(y0) => out.copy_from_slice(y0),
        None => out.fill(0.0),
    }
    for (j, &wj) in w.iter().enumerate() {
        if wj != 0.0 {
            let c = scale * wj;
            for (o, v) in out.iter_mut().zip(&vs[j * n..(j + 1) * n]) {
                *o += c * v;
            }
        }
    }
}
