//! Umbrella crate of the flexarm workspace: re-exports [`flexarm_core`], and holds
//! the system-level tests (`tests/`) and benchmarks (`benches/`). The README follows;
//! its Rust example runs as a doctest.
#![doc = include_str!("../README.md")]
pub use flexarm_core::*;
