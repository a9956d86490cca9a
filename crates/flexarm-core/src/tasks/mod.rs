//! Learning tasks built on the simulator: episodes with an observation, a reward
//! and termination rules, stepped a whole environment step (several control
//! periods) per call. The Python package wraps them as Gymnasium environments
//! (docs/gym.md); the arithmetic lives here so that N episodes step in one call
//! without the interpreter, and so that the single and the vector environment
//! share one implementation.
//!
//! - [`press_track`]: press the tip on a circle about joint 1 with a set force
//!   while tracking a reference along it (`flexarm/PressTrack-v0`).

pub mod press_track;
