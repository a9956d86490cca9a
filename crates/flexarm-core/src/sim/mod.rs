//! Stage `sim`: the plant as an ODE, the simulator loop and the sampled log.
//!
//! The state is the Hamiltonian one, `y = [a; p]` (length 2d). The simulator
//! advances in control periods (`1 / controller.rate_hz`, or `sim.dt` when the rate
//! is 0); inside a period the torques are held (zero-order hold) and the chosen
//! integrator takes as many steps as its accuracy needs. Without a law to sample
//! (`controller.kind = "none"`) there are no periods: the integrator's steps run
//! uncut, as long as `sim.max_step` and the tolerance allow. Log samples are taken at
//! exact multiples of `1 / sim.log_rate_hz` from the integrator's dense output, not
//! at integrator steps, so logging costs only the samples it writes.
//!
//! The stage is six files: [`plant`] (the arm, its surface and torques as an
//! ODE system), [`simulator`] (the state, construction and read-outs),
//! [`period`] (sampling the law, the step and the run), [`loop_chain`] (the
//! sensor and actuator chains between the plant and the law), [`events`] (contact events located on the dense output, the
//! transitions between contact modes, the projection onto the surface) and
//! [`log`] (the logged rows and the energy balance along the run).

pub mod events;
pub mod log;
pub mod loop_chain;
pub mod period;
pub mod plant;
pub mod simulator;

pub use crate::control::Phase;
pub use events::{CONSTRAINT_DRIFT_LIMIT, RESTING_SPEED};
pub use log::{ImpactEvent, ImpactKind, Log, IMPACTS_RESERVED, LOG_ROWS_RESERVED};
pub use plant::{saturate, ContactMode, Plant, SurfaceContact, SLIP_REVERSAL_SPEED, STICK_SPEED};
pub use simulator::{ImpulseStats, RunStats, SensorReading, Simulator, MAX_EVENTS_PER_PERIOD, PROJECTION_TOLERANCE};

