//! The lockstep network loop (docs/network.md): a law served over UDP to a
//! simulator elsewhere, one request in flight.
//!
//! - [`packet`]: the datagram, a 32-byte header and little-endian doubles, its
//!   encoder and its decoder (which refuses every malformed datagram).
//! - [`serve`]: the controller's end (`flexarm serve-controller`): builds the
//!   scenario's law through the registry and answers each sensor packet with a
//!   torque packet.
//! - [`remote`]: the simulator's end (`flexarm run --remote-controller`): a
//!   [`flexarm_core::control::Controller`] that sends each sample and waits for
//!   its answer; a missing answer holds the safe torque, zero ([`SAFE_TORQUE`]).
//!
//! Both ends count what they drop ([`Counts`]).

pub mod packet;
pub mod remote;
pub mod serve;

pub use remote::{RemoteController, DEFAULT_TIMEOUT};
pub use serve::{serve, ServeOptions, ServeStop, ServeSummary, ServedLaw};

use serde::Serialize;

/// The torques `[tau_1, tau_2]`, N m, held over a period whose answer did not
/// come in time: zero (the motors off; the arm falls under gravity and leans on
/// the surface, as with the power cut, rather than holding a stale torque).
pub const SAFE_TORQUE: [f64; 2] = [0.0, 0.0];

/// What one end of the loop saw, packet by packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Sensor packets sent (simulator) or answered (controller).
    pub samples: u64,
    /// Periods whose answer did not come within the timeout: the safe torque
    /// (zero) was held over them (simulator only).
    pub timeouts: u64,
    /// Report requests sent (simulator) or answered (controller): one per logged row.
    pub reports: u64,
    /// Report requests unanswered within the timeout: the row logs no references
    /// (simulator only).
    pub report_timeouts: u64,
    /// Datagrams dropped as malformed: wrong size, magic or version, unknown kind,
    /// a non-finite value, a kind this end does not expect, a sample of the wrong
    /// length.
    pub bad: u64,
    /// Datagrams dropped as old: an answer to an earlier request (a late answer),
    /// or a sample not newer than the last one answered.
    pub stale: u64,
    /// Datagrams from another address than the session's peer (controller only;
    /// the simulator's socket is connected to its controller, so the system drops
    /// them).
    pub foreign: u64,
}
