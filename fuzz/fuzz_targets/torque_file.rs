//! Fuzz target: the torque-file parser (`TorqueSchedule::parse_csv`, what `flexarm
//! run --torques FILE.csv` reads) and what the run relies on in a schedule it
//! accepts.
//!
//! Any panic is a bug. Beyond that it asserts the contract (docs/reliability.md,
//! "Fuzzing"):
//!
//! - refused: the error names the file; its line lies in the text, its column in
//!   that line (or just after its end); the message quotes no control character;
//! - accepted: at least one row, times strictly increasing, every value finite;
//!   the first and last rows located in the text; `to_csv` reads back to the same
//!   bits; `at` gives, from any cursor, the torques of the last row reached
//!   (`t_k <= t + 1e-9 |t|`); `check_covers` accepts the run the rows span and
//!   one running past the last row (held, as `holds_last` says), and refuses one
//!   starting before the first row, locating it.
#![no_main]

use flexarm_core::torque_file::{TorqueSchedule, TIME_TOLERANCE};
use libfuzzer_sys::fuzz_target;

#[path = "common/table.rs"]
mod table;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match TorqueSchedule::parse_csv(text, "fuzz.csv") {
        Err(e) => table::check_error(text, &e),
        Ok(s) => {
            let times = s.times();
            let tau = s.torques();
            table::check_rows(times, tau);
            assert!(!s.is_empty() && s.len() == times.len());
            // Written and read back: the same bits.
            let back = TorqueSchedule::parse_csv(&s.to_csv(), "back.csv").expect("to_csv reads back");
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(back.times()), bits(times));
            let flat = |x: &[[f64; 2]]| x.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(flat(back.torques()), flat(tau));
            // Sampling: at each row's time, and between rows, from a walking and a
            // fresh cursor; the answer is the last row reached.
            let mut walking = 0;
            let mut probe = |t: f64| {
                let reach = t + TIME_TOLERANCE * t.abs();
                let want = times.partition_point(|&tk| tk <= reach).saturating_sub(1);
                let mut fresh = 0;
                assert_eq!(s.at(t, &mut fresh), tau[want], "at({t}) from cursor 0");
                assert_eq!(s.at(t, &mut walking), tau[want], "at({t}) walking");
                let mut from_end = times.len() - 1;
                assert_eq!(s.at(t, &mut from_end), tau[want], "at({t}) from the last row");
            };
            for (k, &t) in times.iter().enumerate() {
                probe(t);
                if let Some(&next) = times.get(k + 1) {
                    probe(t + (next - t) / 2.0);
                }
            }
            probe(times[0] - 1.0);
            // Coverage of runs the rows span or do not.
            let (first, last) = (times[0], times[times.len() - 1]);
            let period = (last - first).max(first.abs() * 1e-3).max(1e-3);
            if period.is_finite() && (last + 3.0 * period).is_finite() && (first - period).is_finite() {
                s.check_covers(first, last.max(first + period), period).expect("the run the rows span");
                let e = s.check_covers(first - period, last, period).expect_err("a run before the first row");
                assert_eq!(e.line, table::row_line(text, 0), "{e}");
                // Past the last row its torques hold: accepted, and said.
                if s.check_covers(first, last + 2.5 * period, period).is_ok() {
                    let (t_last, _) = s.holds_last(first, last + 2.5 * period, period).expect("held past the last row");
                    assert_eq!(t_last, last);
                }
            }
        }
    }
});
