//! Ctrl-C (SIGINT) and SIGTERM during `flexarm run`: the run loop polls a flag
//! between control periods, stops, and closes the log as after a failure, so that
//! an interrupted run leaves a complete MCAP file with its summary section.
//!
//! The handlers only store the signal number in an atomic (signal-hook's `flag`
//! module: async-signal-safe, no thread). A second signal while the log is being
//! closed ends the process at once with the conventional status 128 + signal,
//! leaving only the `.partial` file, never a file that claims to be complete.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use std::io;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The signals a run handles.
const SIGNALS: [i32; 2] = [SIGINT, SIGTERM];

/// A termination signal, as received.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal(pub i32);

impl Signal {
    /// `SIGINT` or `SIGTERM`.
    pub fn name(self) -> &'static str {
        match self.0 {
            SIGINT => "SIGINT",
            SIGTERM => "SIGTERM",
            _ => "a signal",
        }
    }

    /// The shell's convention: 128 + the signal number (130 for SIGINT, 143 for
    /// SIGTERM).
    pub fn exit_code(self) -> u8 {
        u8::try_from(128 + self.0).unwrap_or(1)
    }
}

/// The handlers installed for one run.
pub struct Interrupt {
    received: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers of SIGINT and SIGTERM.
    pub fn install() -> io::Result<Self> {
        let received = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(AtomicBool::new(false));
        for sig in SIGNALS {
            // Order matters: the shutdown is checked before this signal arms it, so
            // it fires on the second signal only.
            flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))?;
            flag::register(sig, Arc::clone(&armed))?;
            flag::register_usize(sig, Arc::clone(&received), sig as usize)?;
        }
        Ok(Self { received })
    }

    /// The signal received so far, if any (the last one, if several).
    pub fn received(&self) -> Option<Signal> {
        match self.received.load(Ordering::Relaxed) {
            0 => None,
            s => Some(Signal(s as i32)),
        }
    }
}
