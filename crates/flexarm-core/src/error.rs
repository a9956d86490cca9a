//! Typed errors of the core crate. Library code never panics on user input: every
//! public entry checks sizes and values and returns one of these.

use crate::integrate::IntegrateError;
use std::fmt;

/// A problem with a scenario: where it is (file, key, line, column) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// File the scenario was read from, if any.
    pub file: Option<String>,
    /// Dotted key path, e.g. `arm.link2.modes`, if the error belongs to one key.
    pub key: Option<String>,
    /// 1-based line of the offending text, if known.
    pub line: Option<usize>,
    /// 1-based column of the offending text, if known.
    pub column: Option<usize>,
    /// What was found and what would be valid.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.file.as_deref().unwrap_or("<scenario>"))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        f.write_str(": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Every error of flexarm-core.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// The scenario file is unreadable, malformed or physically invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// Model data that cannot build a model (reported when built without a scenario).
    #[error("invalid model: {0}")]
    Model(String),
    /// A function was called with arguments of the wrong size or value.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Time integration failed.
    #[error("integration failed: {0}")]
    Integrate(#[from] IntegrateError),
    /// The run cannot go on: contact chattering, constraint drift past its bound, a
    /// singular constraint or bracket matrix, a controller failure.
    #[error("simulation stopped at t = {} s: {reason}", Time(*.t))]
    Diverged {
        /// Simulated time, s.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// The inertia matrix lost positive definiteness (non-finite or absurd state).
    #[error("inertia matrix is not positive definite at the given state")]
    SingularInertia,
    /// The surface circle lies outside the reach of the undeformed tip (see
    /// [`crate::reach`]). A scenario reports it as a [`ScenarioError`] on
    /// `surface.radius`.
    #[error(
        "the arm cannot reach a circle of radius {radius} m: the undeformed tip reaches radii \
         |l1 - l2| = {min} m ..= l1 + l2 = {max} m"
    )]
    UnreachableSurface {
        /// The circle's radius, m.
        radius: f64,
        /// Smallest radius the undeformed tip reaches, |l1 - l2|, m.
        min: f64,
        /// Largest radius the undeformed tip reaches, l1 + l2, m.
        max: f64,
    },
    /// The surface circle is reachable only with the elbow (nearly) straight or
    /// folded, where the constraint is singular (see [`crate::reach`]).
    #[error(
        "the circle of radius {radius} m is reached only at the elbow angle theta2* = {elbow_angle:.6} rad, \
         within {margin} rad of the singular straight (0) or folded (pi) elbow; use a radius in \
         {min:.6} m ..= {max:.6} m"
    )]
    SingularSurface {
        /// The circle's radius, m.
        radius: f64,
        /// |theta2*| on the circle, rad.
        elbow_angle: f64,
        /// The smallest accepted distance from 0 and pi, rad.
        margin: f64,
        /// Smallest accepted radius (elbow at pi - margin), m.
        min: f64,
        /// Largest accepted radius (elbow at margin), m.
        max: f64,
    },
    /// A surface other than the circle about joint 1 lies outside the band of
    /// distances from joint 1 the tip reaches with the elbow away from straight
    /// and folded (see [`crate::reach::surface_reach`]).
    #[error(
        "the arm cannot reach the surface ({surface}): its points lie {near:.6} m ..= {far} m from joint 1, \
         and the undeformed tip reaches {min:.6} m ..= {max:.6} m from it with the elbow at least {margin} rad from \
         straight and folded"
    )]
    SurfaceOutOfReach {
        /// The surface, in words.
        surface: String,
        /// Smallest distance of a surface point from joint 1, m.
        near: f64,
        /// Largest distance of a surface point from joint 1, m (inf for a line).
        far: f64,
        /// Smallest usable tip radius, m.
        min: f64,
        /// Largest usable tip radius, m.
        max: f64,
        /// The elbow margin, rad.
        margin: f64,
    },
}

impl Error {
    /// True for failures of a run that had been accepted (the simulation diverged or
    /// met a singularity): the CLI exits with status 1 and Python raises
    /// `flexarm.SimulationError`. False for bad input.
    pub fn is_simulation_failure(&self) -> bool {
        matches!(self, Error::Integrate(_) | Error::Diverged { .. })
    }

    /// Simulated time of a simulation failure, s, when the error carries one.
    pub fn time(&self) -> Option<f64> {
        use crate::integrate::IntegrateError as E;
        match self {
            Error::Integrate(
                E::StepSizeTooSmall { t, .. } | E::NonFinite { t } | E::NewtonFailed { t, .. } | E::SingularMatrix { t },
            )
            | Error::Diverged { t, .. } => Some(*t),
            _ => None,
        }
    }
}

/// Checks that a slice has the expected length, naming it in the error.
pub(crate) fn check_len(name: &str, got: usize, want: usize) -> Result<(), Error> {
    if got == want {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!("{name} must have length {want}, got {got}")))
    }
}

/// A time (s) as every message prints it: rounded to 12 significant digits,
/// then in its shortest form, so that a time reached by summing steps reads
/// `t = 3.768 s`, not `t = 3.7680000000000002 s` (12 digits still tell apart
/// the steps of a microsecond over a day). Non-finite times print as they are.
///
/// ```
/// use flexarm_core::error::Time;
/// assert_eq!(Time(0.1 + 0.2).to_string(), "0.3");
/// assert_eq!(Time(3.7680000000000002).to_string(), "3.768");
/// assert_eq!(Time(1e-7).to_string(), "0.0000001");
/// assert_eq!(Time(86_400.000_001).to_string(), "86400.000001");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Time(pub f64);

impl std::fmt::Display for Time {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.0;
        if !t.is_finite() || t == 0.0 {
            return write!(f, "{t}");
        }
        let rounded: f64 = format!("{t:.11e}").parse().unwrap_or(t);
        write!(f, "{rounded}")
    }
}

