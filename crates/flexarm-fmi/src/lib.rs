//! FMI 2.0 co-simulation units of flexarm (docs/fmi.md): the plant (the arm in
//! contact, torques in, the sensor sample out) and the controller (the
//! scenario's law, the sample in, torques out), each a standard FMU that
//! `flexarm fmu SCENARIO --part plant|controller -o NAME.fmu` writes.
//!
//! - [`variables`] holds the units' variables (names, value references, units),
//!   one table for the model description and the library;
//! - [`description`] writes `modelDescription.xml`;
//! - [`unit`] is a unit's behaviour (state machine, parameters, steps, errors)
//!   in safe Rust;
//! - [`api`] has the `fmi2*` C functions of the shared library
//!   (`binaries/linux64/<modelIdentifier>.so`), thin over [`unit`].
//!
//! A unit steps at the scenario's control period only: the plant's step is the
//! simulator's own control period ([`flexarm_core::sim::Simulator::step_with_torque`],
//! through the `[sensors]` and `[actuator]` chains when the scenario has them),
//! so a master that reads the plant, sets the controller, reads its torques and
//! steps both reproduces `flexarm run` to the bit.

pub mod api;
pub mod description;
pub mod unit;
pub mod variables;

pub use description::Description;
pub use variables::Part;
