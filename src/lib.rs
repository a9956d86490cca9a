//! Umbrella crate of the flexarm workspace: re-exports [`flexarm_core`], and holds
//! the system-level tests (`tests/`) and benchmarks (`benches/`).
pub use flexarm_core::*;
