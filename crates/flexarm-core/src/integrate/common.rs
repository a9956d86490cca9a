//! Helpers shared by the integrators: argument checks, the start of a step (FSAL
//! reuse or a first evaluation) and the work counters ([`StepBook`]), the span of
//! the last step for dense output ([`DenseSpan`]), the error norm, and explicit
//! FSAL Runge–Kutta stages ([`FsalTableau`], [`combine`]). The step sizes are in
//! [`super::control`], the loop that uses all of them in [`super::stepper`].
//! Nothing here allocates.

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

/// The bookkeeping of the step loop ([`super::stepper::Stepper`]): the argument
/// checks, the derivative at the step's start (reused from the end of the last
/// step, first same as last, when the caller continues from there; else one
/// evaluation), the FSAL flag that [`super::Integrator::reset`] clears, and the
/// work counters.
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

    /// The step's length `t1 - t0`, s.
    pub(crate) fn h(&self) -> f64 {
        self.t1 - self.t0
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

/// The first four coefficients of the Dormand–Prince continuous extensions
/// (DOPRI5's `rcont1..rcont4`, DOP853's `cont1..cont4`; Hairer–Nørsett–Wanner I,
/// II.6), into `c` (`4 n`) for the step `h` from `y0` to `y1` with the derivatives
/// `f0` and `f1` at its ends: `y0`, `dy = y1 - y0`, `h f0 - dy` and
/// `dy - h f1 - (h f0 - dy)`.
#[inline]
pub(crate) fn dense_head(c: &mut [f64], h: f64, y0: &[f64], y1: &[f64], f0: &[f64], f1: &[f64]) {
    let n = y0.len();
    for i in 0..n {
        let dy = y1[i] - y0[i];
        let bspl = h * f0[i] - dy;
        c[i] = y0[i];
        c[n + i] = dy;
        c[2 * n + i] = bspl;
        c[3 * n + i] = dy - h * f1[i] - bspl;
    }
}
