//! Fuzz target: the angle-history parser (`AngleHistory::parse_csv`, the file of
//! `controller.servo.reference` and `controller.state_space.reference`) and what
//! the servo relies on in a history it accepts.
//!
//! Any panic is a bug. Beyond that it asserts the contract (docs/reliability.md,
//! "Fuzzing"): a refusal as for torque files (file, line in the text, column in
//! the line, no control character); an accepted history has at least one row,
//! strictly increasing finite times and finite angles; its interpolant passes
//! through the rows and is finite, angle and rate, everywhere (at the rows,
//! between them, before and after them); `check_covers` accepts the span of the
//! rows and a run past the last (held there), and refuses a run that starts
//! before the first, locating the row.
#![no_main]

use flexarm_core::angle_file::AngleHistory;
use libfuzzer_sys::fuzz_target;

#[path = "common/table.rs"]
mod table;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match AngleHistory::parse_csv(text, "fuzz.csv") {
        Err(e) => table::check_error(text, &e),
        Ok(h) => {
            let (times, theta) = (h.times(), h.angles());
            table::check_rows(times, theta);
            assert!(!h.is_empty() && h.len() == times.len());
            let finite = |t: f64, (th, w): ([f64; 2], [f64; 2])| {
                assert!(th.iter().chain(&w).all(|v| v.is_finite()), "at({t}) = {th:?}, {w:?} from {times:?} {theta:?}");
                th
            };
            let mut cursor = 0;
            for (k, &t) in times.iter().enumerate() {
                let th = finite(t, h.at(t, &mut cursor));
                assert!(th == theta[k], "at the row t = {t}: {th:?}, the row {:?}", theta[k]);
                if let Some(&next) = times.get(k + 1) {
                    for f in [1e-9, 0.25, 0.5, 0.75, 1.0 - 1e-9] {
                        let tm = t + (next - t) * f;
                        finite(tm, h.at(tm, &mut cursor));
                        let mut fresh = 0;
                        assert_eq!(h.at(tm, &mut fresh), h.at(tm, &mut cursor), "cursor at {tm}");
                    }
                }
            }
            let (first, last) = (times[0], times[times.len() - 1]);
            finite(first - 1.0, h.at(first - 1.0, &mut cursor));
            finite(last + 1.0, h.at(last + 1.0, &mut cursor));
            // Coverage: the rows' span, and runs beyond it at either end.
            h.check_covers(first, last).expect("the span of the rows");
            let early = first - 1.0 - first.abs();
            if early.is_finite() {
                let e = h.check_covers(early, last).expect_err("a run before the first row");
                assert_eq!(e.line, table::row_line(text, 0), "{e}");
            }
            let late = last + 1.0 + last.abs();
            if late.is_finite() {
                h.check_covers(first, late).expect("a run past the last row: it is held");
            }
        }
    }
});
