//! # flexarm-core
//!
//! Model, integrators and controllers of a planar two-link arm whose second link is
//! a flexible Euler–Bernoulli beam (assumed modes, tip mass), after Choi, Lee and
//! Thompson (1998).
//!
//! The crate is a pipeline of named stages, one module each:
//! [`beam`] (mode shapes and their integrals) -> [`model`] (kinematics, inertia
//! matrix, stiffness, Hamiltonian, equations of motion) -> [`integrate`]
//! (time integrators) -> [`sim`] (the simulator that runs them and samples a log).
//! [`energy`] accounts for the energy balance of a run.
//! [`reach`] says which surface circles the arm can follow; [`scenario`] reads and
//! validates the TOML experiment files and compiles each into one
//! [`scenario::Experiment`], from which a simulator is built; [`control`] holds the
//! laws, each with its own settings; [`metrics`] the figures of merit of a run;
//! [`analysis`] the linearised plant and loops; [`tasks`] the learning tasks (the
//! Gymnasium environments' episodes, reward and observation).
//!
//! Generalised coordinates are `a = [theta1, theta2, q1..qn]` (rad, rad, m-scaled
//! modal amplitudes, see [`beam`]); momenta `p = M(a) a_dot`.
#![warn(missing_docs)]

pub mod analysis;
pub mod angle_file;
pub mod batch;
pub mod beam;
pub mod constraint;
pub mod contact;
pub mod control;
pub mod energy;
pub mod error;
pub mod integrate;
pub mod linalg;
pub mod metrics;
pub mod model;
pub mod names;
pub mod reach;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod sweep_file;
pub mod tasks;
pub mod text_file;
pub mod torque_file;

pub use error::{Error, ScenarioError};
pub use model::Model;
pub use scenario::Scenario;
