//! The one step loop of every integrator ([`Stepper`]), each method supplying its
//! stages ([`Stages`]).
//!
//! A step from `(t, y)` towards `t_end`, whatever the method:
//! 1. the argument checks and the first stage `f(t, y)`, kept from the end of the
//!    last step (first same as last) when the caller continues from there, else
//!    evaluated ([`StepBook::begin`]; a fresh evaluation is a discontinuity);
//! 2. the step size's start ([`Control::begin`]: the adaptive controller forgets
//!    its history after a discontinuity and picks the first step);
//! 3. attempts until one is accepted: the size to try ([`Control::trial`], which
//!    lands the last step on `t_end` and fails below `h_min`), the method's
//!    [`Stages::attempt`], and on its verdict ([`Attempt`]) a rejection by the
//!    error norm, a retry of the same step, or a halving;
//! 4. the accepted step: [`Stages::accept`] (dense output, the next first stage),
//!    the controller's next size, the span `[t0, t1]` kept for dense output, the
//!    new `(t, y)` and the counters.
//!
//! On any error `t` and `y` are left as they were. The public integrator types
//! ([`super::Rk45`], ...) are this loop over their method's stages
//! ([`integrator!`]).

use super::common::{check_new, DenseSpan, StepBook};
use super::control::{advance, Control, Start};
use super::{IntegrateError, Integrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// One step being attempted: from `(t0, y0)` over `h` (s) to `t1` (`t_end` itself
/// on the landing step, else `t0 + h`).
pub(crate) struct Trial<'a> {
    /// Start of the step, s.
    pub(crate) t0: f64,
    /// Its size, s.
    pub(crate) h: f64,
    /// Its end, s.
    pub(crate) t1: f64,
    /// The state at `t0` (the caller's, unchanged until the step is accepted).
    pub(crate) y0: &'a [f64],
}

/// What an attempt reads and counts besides its step.
pub(crate) struct Work<'a> {
    /// The integrator's options (tolerances for the error norms).
    pub(crate) opts: &'a IntegratorOptions,
    /// The last accepted step's span (for methods that extrapolate its dense
    /// output into the next step).
    pub(crate) last: &'a DenseSpan,
    /// The work counters: evaluations, Jacobians, factorisations.
    pub(crate) stats: &'a mut Stats,
}

/// A method's buffers for the first stage of a step.
pub(crate) struct FirstStage<'a> {
    /// Receives `f(t, y)`.
    pub(crate) f0: &'a mut [f64],
    /// Where the derivative at the last step's end is kept, when it is not `f0`
    /// itself (`None`: `f0` is that store).
    pub(crate) kept: Option<&'a [f64]>,
    /// Two scratch vectors for the automatic first step.
    pub(crate) scratch: [&'a mut [f64]; 2],
}

/// The verdict on one attempt at a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Attempt {
    /// Accepted, with its error norm (0 for the fixed-step methods).
    Accept(f64),
    /// Rejected by its error norm (> 1, or a non-finite result): the controller
    /// shrinks the step by it.
    Reject(f64),
    /// Failed for a reason a fresh Jacobian may cure (the method has asked for
    /// one): the same step again.
    Retry,
    /// Newton failed even with a fresh Jacobian: half the step.
    Halve,
}

impl Attempt {
    /// The error test: accepted when `err <= 1` and `finite()` (asked only then:
    /// the new state and the derivatives the method keeps are finite).
    #[inline]
    pub(crate) fn judge(err: f64, finite: impl FnOnce() -> bool) -> Self {
        if err <= 1.0 && finite() {
            Self::Accept(err)
        } else {
            Self::Reject(err)
        }
    }
}

/// What a method supplies to the step loop: its workspace, one attempt at a step,
/// what an accepted attempt completes, and its dense output. Nothing here may
/// allocate after [`Stages::new`].
pub(crate) trait Stages: Clone + std::fmt::Debug {
    /// The kind it implements.
    const KIND: IntegratorKind;
    /// Its stable name (the public type's `NAME`).
    const NAME: &'static str;
    /// Order of the propagated solution (for the automatic first step).
    const ORDER: i32;
    /// A proposed growth factor in `[1, HOLD]` keeps the step (1: none).
    const HOLD: f64 = 1.0;
    /// How its steps are sized.
    type Control: Control;

    /// The workspace for systems of dimension `n` (options already checked).
    fn new(n: usize, o: &IntegratorOptions) -> Self;

    /// The step-size control it starts from.
    fn control(o: &IntegratorOptions) -> Self::Control;

    /// The buffers of the first stage.
    fn first_stage(&mut self) -> FirstStage<'_>;

    /// The state at the end of the last step: compared with the caller's to decide
    /// whether it continues from there (only while the kept derivative is valid,
    /// that is after an accepted step).
    fn end(&self) -> &[f64];

    /// Before the attempts of a step; `fresh`: the first stage was evaluated afresh.
    #[inline]
    fn prepare(&mut self, fresh: bool) {
        let _ = fresh;
    }

    /// One attempt at the step `s` (the first stage in place); errors end the step.
    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError>;

    /// Completes the accepted attempt `s`: the dense output and the derivative the
    /// next step starts from. An error (a non-finite extra stage) ends the step.
    fn accept<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, stats: &mut Stats) -> Result<(), IntegrateError>;

    /// The dense output of the last accepted step at the fraction `th` of its
    /// length `h` (s). No checks.
    fn interpolate(&self, th: f64, h: f64, out: &mut [f64]);

    /// The store of the first stage, for [`Integrator::reset_at_end`]; `None` for a
    /// method that cannot start from a derivative handed over (it resets).
    #[inline]
    fn first_stage_store(&mut self) -> Option<&mut [f64]> {
        None
    }
}

/// An integrator: the step loop over a method's stages `M`, with the step size,
/// the bookkeeping and the last step's span.
#[derive(Clone, Debug)]
pub(crate) struct Stepper<M: Stages> {
    /// The method's workspace.
    m: M,
    /// Its step size.
    control: M::Control,
    opts: IntegratorOptions,
    /// Argument checks, first-stage reuse, counters.
    book: StepBook,
    /// The last accepted step `[t0, t1]`.
    span: DenseSpan,
}

impl<M: Stages> Stepper<M> {
    /// Checks the options and allocates the workspace for systems of dimension `dim`.
    pub(crate) fn new(dim: usize, o: &IntegratorOptions) -> Result<Self, IntegrateError> {
        check_new(dim, o)?;
        Ok(Self { m: M::new(dim, o), control: M::control(o), opts: o.clone(), book: StepBook::new(dim), span: DenseSpan::default() })
    }
}

impl<M: Stages> Integrator for Stepper<M> {
    fn kind(&self) -> IntegratorKind {
        M::KIND
    }

    fn dim(&self) -> usize {
        self.book.n
    }

    #[inline]
    fn step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: &mut f64, y: &mut [f64], t_end: f64) -> Result<(), IntegrateError> {
        // The first stage: kept from the last step's end when the caller continues
        // from there (first same as last), else evaluated; then the step size.
        let ends_here = self.span.ends_at(*t) && y == self.m.end();
        let FirstStage { f0, kept, scratch } = self.m.first_stage();
        let fresh = self.book.begin(sys, *t, y, t_end, ends_here, kept, f0)?;
        let start = Start { t: *t, y0: y, f0, fresh, scratch };
        self.control.begin(sys, start, M::ORDER, &self.opts, &mut self.book.stats);
        self.m.prepare(fresh);
        // A failure below leaves the method's trial state and first stage stale:
        // `begin` cleared the FSAL flag, so the next call evaluates afresh.
        loop {
            let (h, lands) = self.control.trial(*t, t_end, &self.opts)?;
            let t1 = advance(*t, h, t_end, lands);
            let s = Trial { t0: *t, h, t1, y0: y };
            let mut w = Work { opts: &self.opts, last: &self.span, stats: &mut self.book.stats };
            match self.m.attempt(sys, &s, &mut w)? {
                // Complete the step, size the next one, keep the span, move on.
                Attempt::Accept(err) => {
                    self.m.accept(sys, &s, &mut self.book.stats)?;
                    self.control.accepted(err, h, lands, M::HOLD);
                    self.span.store(*t, t1);
                    *t = t1;
                    y.copy_from_slice(self.m.end());
                    self.book.accepted();
                    return Ok(());
                }
                Attempt::Reject(err) => {
                    self.book.stats.rejected += 1;
                    self.control.rejected(err, h);
                }
                Attempt::Retry => self.book.stats.rejected += 1,
                Attempt::Halve => {
                    self.book.stats.rejected += 1;
                    self.control.halve(h);
                }
            }
        }
    }

    fn reset_at_end(&mut self, t: f64, y: &[f64], f: &[f64]) {
        let ends_here = self.span.ends_at(t) && y == self.m.end();
        match self.m.first_stage_store() {
            Some(keep) => self.book.reset_with(ends_here, f, keep),
            None => self.book.reset(),
        }
    }

    fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        self.span.check(t, out.len(), self.book.n)?;
        self.m.interpolate(self.span.theta(t), self.span.h(), out);
        Ok(())
    }

    fn reset(&mut self) {
        self.book.reset();
    }

    fn stats(&self) -> Stats {
        self.book.stats
    }

    fn t_prev(&self) -> f64 {
        self.span.t0
    }
}

/// Defines a public integrator type `$name` as the [`Stepper`] over the stages
/// `$stages`: the type with its `NAME` and `new`, and its [`Integrator`] impl,
/// which delegates to the loop.
macro_rules! integrator {
    ($(#[$doc:meta])* pub struct $name:ident($stages:ty); $(#[$new_doc:meta])* fn new;) => {
        $(#[$doc])*
        #[derive(Clone, Debug)]
        pub struct $name($crate::integrate::stepper::Stepper<$stages>);

        impl $name {
            /// Stable name of the method.
            pub const NAME: &'static str = <$stages as $crate::integrate::stepper::Stages>::NAME;

            $(#[$new_doc])*
            pub fn new(dim: usize, options: &$crate::integrate::IntegratorOptions) -> Result<Self, $crate::integrate::IntegrateError> {
                $crate::integrate::stepper::Stepper::new(dim, options).map(Self)
            }
        }

        impl $crate::integrate::Integrator for $name {
            fn kind(&self) -> $crate::integrate::IntegratorKind {
                self.0.kind()
            }

            fn dim(&self) -> usize {
                self.0.dim()
            }

            #[inline]
            fn step<S: $crate::integrate::OdeSystem + ?Sized>(
                &mut self,
                sys: &mut S,
                t: &mut f64,
                y: &mut [f64],
                t_end: f64,
            ) -> Result<(), $crate::integrate::IntegrateError> {
                self.0.step(sys, t, y, t_end)
            }

            fn reset_at_end(&mut self, t: f64, y: &[f64], f: &[f64]) {
                self.0.reset_at_end(t, y, f)
            }

            fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), $crate::integrate::IntegrateError> {
                self.0.try_interpolate(t, out)
            }

            fn reset(&mut self) {
                self.0.reset()
            }

            fn stats(&self) -> $crate::integrate::Stats {
                self.0.stats()
            }

            fn t_prev(&self) -> f64 {
                self.0.t_prev()
            }
        }
    };
}
pub(crate) use integrator;
