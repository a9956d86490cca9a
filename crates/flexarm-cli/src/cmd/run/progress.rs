//! The run loop's clocks: `--live --speed`'s pacing and the progress line.

use std::io::{self, IsTerminal, Write};
use std::time::{Duration, Instant};

/// Wall time between redraws of the progress line.
const PROGRESS_EVERY: Duration = Duration::from_millis(100);

/// `--live --speed X`'s clock: simulated time t is due (t - t0) / X after `started`.
pub(super) struct Pacing {
    pub(super) started: Instant,
    pub(super) t0: f64,
    pub(super) speed: f64,
}

impl Pacing {
    /// Sleeps until simulated time `t` is due (at once if it is).
    pub(super) fn wait_for(&mut self, t: f64) {
        let due = Duration::try_from_secs_f64((t - self.t0).max(0.0) / self.speed)
            .ok()
            .and_then(|d| self.started.checked_add(d));
        if let Some(due) = due {
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }
}

/// A one-line progress display on stderr, drawn only when stderr is a terminal.
pub(super) struct Progress {
    enabled: bool,
    duration: f64,
    last: Option<Instant>,
    /// Characters of the last line drawn (to blank it out).
    width: usize,
}

impl Progress {
    pub(super) fn new(duration: f64) -> Self {
        Self { enabled: io::stderr().is_terminal(), duration, last: None, width: 0 }
    }

    pub(super) fn update(&mut self, t: f64) {
        if !self.enabled || self.last.is_some_and(|l| l.elapsed() < PROGRESS_EVERY) {
            return;
        }
        self.last = Some(Instant::now());
        let frac = (t / self.duration).clamp(0.0, 1.0);
        let width = 30;
        let filled = (frac * width as f64).round() as usize;
        let line = format!(
            "[{}{}] {:>3.0}%  t = {:.3} / {} s",
            "#".repeat(filled),
            " ".repeat(width - filled),
            100.0 * frac,
            t,
            self.duration
        );
        self.width = self.width.max(line.chars().count());
        let _ = write!(io::stderr(), "\r{line}");
    }

    pub(super) fn clear(&mut self) {
        if self.enabled && self.last.is_some() {
            let _ = write!(io::stderr(), "\r{}\r", " ".repeat(self.width));
        }
    }
}

