use crate::error::Time;

/// Why an integrator step failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The adaptive step size fell below `h_min`.
    #[error("step size {h:e} s fell below the minimum {h_min:e} s at t = {} s", Time(*.t))]
    StepSizeTooSmall {
        /// Time at which the step was attempted, s.
        t: f64,
        /// Step size that was rejected, s.
        h: f64,
        /// The floor, s.
        h_min: f64,
    },
    /// The state or its derivative became NaN or infinite.
    #[error("state became non-finite at t = {} s", Time(*.t))]
    NonFinite {
        /// Time of the failed step, s.
        t: f64,
    },
    /// The Newton iteration of an implicit integrator did not converge.
    #[error("Newton iteration did not converge at t = {} s (step {h:e} s)", Time(*.t))]
    NewtonFailed {
        /// Time of the failed step, s.
        t: f64,
        /// Step size, s.
        h: f64,
    },
    /// The iteration matrix of an implicit integrator is singular.
    #[error("singular iteration matrix at t = {} s", Time(*.t))]
    SingularMatrix {
        /// Time of the failed step, s.
        t: f64,
    },
    /// Caller error: buffers of the wrong length or a bad time interval.
    #[error("invalid integrator call: {0}")]
    InvalidInput(&'static str),
}

/// A name that is not an integrator kind or method (see `IntegratorKind`'s `FromStr`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown integrator {0:?} (expected rk45, rk853, rk4, implicit or symplectic)")]
pub struct UnknownIntegrator(pub String);
