//! Stage `integrate`: time integrators for first-order systems `dy/dt = f(t, y)`.
//!
//! Every integrator owns its workspace (stage vectors, Jacobian, factorisation),
//! sized once from the system's dimension when the integrator is made; `step`
//! allocates nothing on the heap. The physical state `y` is owned by the caller.
//!
//! Protocol (the same for every integrator):
//! 1. `new(dim, &options)` of the chosen type (or `AnyIntegrator::new(kind, dim,
//!    &options)`) checks the options and allocates the workspace.
//! 2. `step(sys, &mut t, y, t_end)` takes one accepted step from `t` towards
//!    `t_end` (never past it), updating `t` and `y` in place.
//! 3. `interpolate(t_query, out)` (or `try_interpolate`, which reports misuse)
//!    evaluates the dense output of the last accepted step, for `t_query` in
//!    `[t_prev, t]`.
//! 4. `reset()` must be called whenever the system's right-hand side changes
//!    discontinuously (a new zero-order-hold torque, an impact that jumps `y`):
//!    it drops the derivative cached from the previous step (FSAL). A state `y` or
//!    time `t` that differs from where the last step ended is detected and treated
//!    the same way, but a changed right-hand side cannot be: call `reset`.
//!
//! On error, `t` and `y` are left as they were before the call.
//!
//! Methods, all behind the [`Integrator`] trait and selectable at run time through
//! [`IntegratorKind`] and [`AnyIntegrator`]:
//!
//! | kind | type | method | step |
//! | --- | --- | --- | --- |
//! | `rk45` | [`Rk45`] | Dormand–Prince 5(4), explicit | adaptive, at most `max_step` |
//! | `rk853` | [`Rk853`] | Dormand–Prince 8(5,3) (Hairer's DOP853), explicit | adaptive, at most `max_step` |
//! | `rk4` | [`Rk4`] | classical Runge–Kutta 4, explicit | fixed `dt` |
//! | `implicit` | [`Sdirk4`] | Hairer–Wanner SDIRK4, L-stable, order 4(3) | adaptive, at most `max_step` |
//! | `symplectic` | [`GaussLegendre4`] | 2-stage Gauss–Legendre collocation, order 4 | fixed `dt` |
//!
//! Every method runs the same step loop (`stepper.rs`: the first stage and its
//! reuse, the attempts, rejections and retries, the landing on `t_end`, the span
//! of the last step for dense output, the counters) and supplies its stages, one
//! attempt, what an accepted attempt completes and its dense output; the step
//! size is fixed or chosen by a PI controller (`control.rs`). The rest: argument
//! checks, bookkeeping, error norm and explicit tableaux (`common.rs`), cubic
//! Hermite dense output (`hermite.rs`), the implicit methods' Jacobian and
//! iteration matrix (`newton.rs`), one file per method.

mod common;
mod control;
mod error;
mod hermite;
mod implicit;
mod newton;
mod rk4;
mod rk45;
mod rk853;
mod stepper;
mod symplectic;

pub use error::{IntegrateError, UnknownIntegrator};
pub use implicit::Sdirk4;
pub use rk4::Rk4;
pub use rk45::Rk45;
pub use rk853::Rk853;
pub use symplectic::GaussLegendre4;

/// A first-order ODE system `dy/dt = f(t, y)` of fixed dimension.
pub trait OdeSystem {
    /// Length of the state vector `y`.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dydt` (both of length `dim()`). Must not allocate.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]);

    /// [`OdeSystem::rhs`] at a step's candidate end point `y1` (Dormand-Prince's
    /// FSAL stage): the state the caller is likely to ask about next. A system
    /// that remembers its last evaluation keeps this one; the default is `rhs`.
    fn rhs_at_end(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.rhs(t, y, dydt)
    }
}

/// Integrator settings, all in SI units (seconds).
#[derive(Clone, Debug, PartialEq)]
pub struct IntegratorOptions {
    /// Relative tolerance of the adaptive integrators (per component).
    pub rtol: f64,
    /// Absolute tolerance of the adaptive integrators (per component).
    pub atol: f64,
    /// Step size of the fixed-step integrators (`rk4`, `symplectic`), s; also the
    /// largest step of the adaptive ones when `max_step` is `None`.
    pub dt: f64,
    /// Largest step of the adaptive integrators (`rk45`, `rk853`, `implicit`), s;
    /// `Some(f64::INFINITY)` leaves them unbounded, `None` takes `dt` (the meaning
    /// `dt` had before `max_step` existed).
    pub max_step: Option<f64>,
    /// Smallest step an adaptive integrator may take before it gives up, s.
    pub h_min: f64,
}

impl Default for IntegratorOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            dt: 1e-4,
            max_step: None,
            h_min: 1e-14,
        }
    }
}

impl IntegratorOptions {
    /// The largest step of the adaptive integrators: `max_step`, else `dt`, s.
    pub fn largest_step(&self) -> f64 {
        self.max_step.unwrap_or(self.dt)
    }
}

/// Work counters of an integrator since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (error test or Newton failure).
    pub rejected: u64,
    /// Right-hand-side evaluations (including those spent on Jacobians).
    pub rhs_evals: u64,
    /// Jacobian evaluations.
    pub jacobians: u64,
    /// LU factorisations.
    pub factorizations: u64,
}

/// The operations every integrator offers (see the module documentation for the
/// step protocol). All of them are free of heap allocation.
pub trait Integrator {
    /// Which method this is.
    fn kind(&self) -> IntegratorKind;

    /// Length of the state vectors the integrator was made for.
    fn dim(&self) -> usize;

    /// Takes one accepted step from `*t` towards `t_end > *t` (landing on `t_end`
    /// exactly when it is reached, never passing it), updating `*t` (s) and `y`
    /// (length [`Self::dim`]) in place.
    ///
    /// Errors: `InvalidInput` for wrong lengths (`sys.dim()` or `y.len()`) or a bad
    /// interval; `NonFinite` for a non-finite state or derivative; `StepSizeTooSmall`,
    /// `NewtonFailed`, `SingularMatrix` when the method cannot proceed. On error `*t`
    /// and `y` are unchanged.
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError>;

    /// Like [`Self::reset`], for a change of the right-hand side at the end `(t, y)`
    /// of the last accepted step where the caller knows the new derivative `f`
    /// (length [`Self::dim`]): the next step takes `f` as its first stage, which
    /// then costs no evaluation (the simulator hands over the plant's evaluation
    /// carried over to new torques). The step-size history is forgotten as after
    /// `reset`. A method without a reusable first stage, or a `(t, y)` that is not
    /// the last step's end, resets instead.
    fn reset_at_end(&mut self, t: f64, y: &[f64], f: &[f64]) {
        let _ = (t, y, f);
        self.reset();
    }

    /// Dense output: writes the state at time `t` (s) of the last accepted step
    /// `[t_prev, t]` into `out` (length [`Self::dim`]). `InvalidInput` before the first
    /// step, for a wrong length, or for `t` outside the step.
    fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError>;

    /// Like [`Self::try_interpolate`], but fills `out` with NaN instead of failing.
    fn interpolate(&self, t: f64, out: &mut [f64]) {
        if self.try_interpolate(t, out).is_err() {
            out.fill(f64::NAN);
        }
    }

    /// Forgets the derivative cached from the last step: call it whenever the
    /// right-hand side changes discontinuously. Keeps the step size, the Jacobian and
    /// the dense output of the last step.
    fn reset(&mut self);

    /// Work counters since the integrator was made.
    fn stats(&self) -> Stats;

    /// Start of the last accepted step, s (0 before the first step).
    fn t_prev(&self) -> f64;

    /// Steps until `*t == t_end` (nothing to do if it already is). `InvalidInput` if
    /// `t_end < *t` or either is not finite; otherwise the errors of [`Self::step`].
    fn integrate_to<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        if !(t.is_finite() && t_end.is_finite() && t_end >= *t) {
            return Err(IntegrateError::InvalidInput(
                "integrate_to needs finite t <= t_end",
            ));
        }
        while *t < t_end {
            self.step(sys, t, y, t_end)?;
        }
        Ok(())
    }
}

/// The integration methods, for choosing one at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IntegratorKind {
    /// Adaptive explicit Dormand–Prince 5(4): [`Rk45`].
    Rk45,
    /// Fixed-step classical Runge–Kutta 4: [`Rk4`].
    Rk4,
    /// Adaptive L-stable SDIRK 4(3) for stiff systems: [`Sdirk4`].
    Implicit,
    /// Fixed-step symplectic Gauss–Legendre of order 4: [`GaussLegendre4`].
    Symplectic,
    /// Adaptive explicit Dormand–Prince 8(5,3) with 7th-order dense output: [`Rk853`].
    Rk853,
}

impl IntegratorKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 5] = [Self::Rk45, Self::Rk4, Self::Implicit, Self::Symplectic, Self::Rk853];

    /// The kind's stable name: "rk45", "rk4", "implicit", "symplectic" or "rk853".
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rk45 => "rk45",
            Self::Rk4 => "rk4",
            Self::Implicit => "implicit",
            Self::Symplectic => "symplectic",
            Self::Rk853 => "rk853",
        }
    }

    /// The stable name of the method implementing the kind (the type's `NAME`).
    pub const fn method(self) -> &'static str {
        match self {
            Self::Rk45 => Rk45::NAME,
            Self::Rk4 => Rk4::NAME,
            Self::Implicit => Sdirk4::NAME,
            Self::Symplectic => GaussLegendre4::NAME,
            Self::Rk853 => Rk853::NAME,
        }
    }

    /// True for the kinds that choose their own step size (at most
    /// `options.largest_step()`).
    pub const fn is_adaptive(self) -> bool {
        matches!(self, Self::Rk45 | Self::Implicit | Self::Rk853)
    }
}

impl std::fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for IntegratorKind {
    type Err = UnknownIntegrator;

    /// Parses a kind name or a method name, ignoring ASCII case and surrounding space.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        Self::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s) || k.method().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownIntegrator(s.to_owned()))
    }
}

/// One integrator of any kind, dispatching by `match`. Its inherent methods mirror
/// [`Integrator`], so callers need not import the trait.
#[derive(Clone, Debug)]
pub enum AnyIntegrator {
    /// Dormand–Prince 5(4).
    Rk45(Rk45),
    /// Classical Runge–Kutta 4.
    Rk4(Rk4),
    /// SDIRK4.
    Implicit(Sdirk4),
    /// Gauss–Legendre 4.
    Symplectic(GaussLegendre4),
    /// Dormand–Prince 8(5,3).
    Rk853(Rk853),
}

/// Runs `$body` with `$i` bound to the integrator inside `$any`.
macro_rules! dispatch {
    ($any:expr, $i:ident => $body:expr) => {
        match $any {
            AnyIntegrator::Rk45($i) => $body,
            AnyIntegrator::Rk4($i) => $body,
            AnyIntegrator::Implicit($i) => $body,
            AnyIntegrator::Symplectic($i) => $body,
            AnyIntegrator::Rk853($i) => $body,
        }
    };
}

impl AnyIntegrator {
    /// Allocates an integrator of `kind` for systems of dimension `dim`.
    pub fn new(
        kind: IntegratorKind,
        dim: usize,
        options: &IntegratorOptions,
    ) -> Result<Self, IntegrateError> {
        Ok(match kind {
            IntegratorKind::Rk45 => Self::Rk45(Rk45::new(dim, options)?),
            IntegratorKind::Rk4 => Self::Rk4(Rk4::new(dim, options)?),
            IntegratorKind::Implicit => Self::Implicit(Sdirk4::new(dim, options)?),
            IntegratorKind::Symplectic => Self::Symplectic(GaussLegendre4::new(dim, options)?),
            IntegratorKind::Rk853 => Self::Rk853(Rk853::new(dim, options)?),
        })
    }

    /// See [`Integrator::kind`].
    pub fn kind(&self) -> IntegratorKind {
        dispatch!(self, i => i.kind())
    }

    /// See [`Integrator::dim`].
    pub fn dim(&self) -> usize {
        dispatch!(self, i => i.dim())
    }

    /// See [`Integrator::step`].
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        dispatch!(self, i => i.step(sys, t, y, t_end))
    }

    /// See [`Integrator::try_interpolate`].
    pub fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        dispatch!(self, i => i.try_interpolate(t, out))
    }

    /// See [`Integrator::interpolate`].
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        Integrator::interpolate(self, t, out)
    }

    /// See [`Integrator::reset`].
    pub fn reset(&mut self) {
        dispatch!(self, i => i.reset())
    }

    /// See [`Integrator::reset_at_end`].
    pub fn reset_at_end(&mut self, t: f64, y: &[f64], f: &[f64]) {
        dispatch!(self, i => i.reset_at_end(t, y, f))
    }

    /// See [`Integrator::stats`].
    pub fn stats(&self) -> Stats {
        dispatch!(self, i => i.stats())
    }

    /// See [`Integrator::t_prev`].
    pub fn t_prev(&self) -> f64 {
        dispatch!(self, i => i.t_prev())
    }

    /// See [`Integrator::integrate_to`].
    pub fn integrate_to<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        Integrator::integrate_to(self, sys, t, y, t_end)
    }
}

impl Integrator for AnyIntegrator {
    fn kind(&self) -> IntegratorKind {
        AnyIntegrator::kind(self)
    }

    fn dim(&self) -> usize {
        AnyIntegrator::dim(self)
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        AnyIntegrator::step(self, sys, t, y, t_end)
    }

    fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        AnyIntegrator::try_interpolate(self, t, out)
    }

    fn reset(&mut self) {
        AnyIntegrator::reset(self)
    }

    fn reset_at_end(&mut self, t: f64, y: &[f64], f: &[f64]) {
        AnyIntegrator::reset_at_end(self, t, y, f)
    }

    fn stats(&self) -> Stats {
        AnyIntegrator::stats(self)
    }

    fn t_prev(&self) -> f64 {
        AnyIntegrator::t_prev(self)
    }
}
