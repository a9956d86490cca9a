//! Stage `schedule`: a torque schedule's rows (s; N m at joints 1 and 2), built
//! from rows or read from a file, the check that it covers a run's control periods,
//! the zero-order-hold sample at a time, and its writing back as a torque file
//! with every value round-tripping to the bit.

use std::path::Path;

use super::table::{load_table, parse_table, TORQUE_FORMAT};
use super::{TorqueFileError, COLUMNS, NO_FILE, TIME_TOLERANCE};

/// A torque schedule: rows `(t_k, [tau_1, tau_2])` with strictly increasing `t_k`
/// (s; N m at joints 1 and 2), at least one row, all values finite. Each row's
/// torques are held from its time to the next row's (zero-order hold).
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueSchedule {
    /// Row times t_k, s, strictly increasing.
    times: Vec<f64>,
    /// Row torques [tau_1, tau_2], N m, one per time.
    tau: Vec<[f64; 2]>,
    /// Where the first and the last row's times are in the file the schedule was
    /// read from: (1-based line, 1-based character column), for the errors of
    /// [`TorqueSchedule::check_covers`]; `None` for a schedule built by `new`.
    located: Option<[(usize, usize); 2]>,
}

impl TorqueSchedule {
    /// Builds a schedule from its rows, with the checks of a file: as many torque
    /// pairs as times, at least one row, finite values, strictly increasing times.
    /// Errors name [`NO_FILE`] and the 1-based row in `line`.
    ///
    /// ```
    /// use flexarm_core::torque_file::TorqueSchedule;
    /// let s = TorqueSchedule::new(vec![0.0, 0.5], vec![[1.0, 0.0], [0.0, -1.0]]).unwrap();
    /// assert_eq!(s.len(), 2);
    /// let e = TorqueSchedule::new(vec![0.0, 0.0], vec![[1.0, 0.0], [0.0, -1.0]]).unwrap_err();
    /// assert_eq!(e.line, Some(2));
    /// ```
    pub fn new(times: Vec<f64>, tau: Vec<[f64; 2]>) -> Result<Self, TorqueFileError> {
        if times.len() != tau.len() {
            return Err(TorqueFileError::new(
                NO_FILE,
                None,
                None,
                format!("{} times but {} torque pairs: give one pair [tau_1, tau_2] per time", times.len(), tau.len()),
            ));
        }
        if times.is_empty() {
            return Err(TorqueFileError::new(NO_FILE, None, None, "no rows: a schedule needs at least one row"));
        }
        for (i, (&t, pair)) in times.iter().zip(&tau).enumerate() {
            let row = Some(i + 1);
            for (name, v) in COLUMNS.iter().zip([t, pair[0], pair[1]]) {
                if !v.is_finite() {
                    return Err(TorqueFileError::new(
                        NO_FILE,
                        row,
                        None,
                        format!("column `{name}`: must be a finite number, found {v}"),
                    ));
                }
            }
            if i > 0 && !(t > times[i - 1]) {
                return Err(TorqueFileError::new(
                    NO_FILE,
                    row,
                    None,
                    format!("column `t`: times must increase strictly, found t = {t} s after t = {} s in row {i}", times[i - 1]),
                ));
            }
        }
        Ok(Self { times, tau, located: None })
    }

    /// Parses the text of a torque file (format in the module doc); `file` names it
    /// in errors. Linear in the text's length.
    ///
    /// ```
    /// use flexarm_core::torque_file::TorqueSchedule;
    /// let s = TorqueSchedule::parse_csv("t, tau_1, tau_2\n0, 1, 0\n0.5, 0, -1\n", "run.csv").unwrap();
    /// assert_eq!(s.times(), &[0.0, 0.5]);
    /// let e = TorqueSchedule::parse_csv("t,tau_1,tau_2\n0,1,abc\n", "run.csv").unwrap_err();
    /// assert_eq!(e.to_string(), "run.csv:2:5: column `tau_2`: must be a finite number, found \"abc\"");
    /// ```
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, TorqueFileError> {
        let (times, tau, located) = parse_table(text, file, &TORQUE_FORMAT)?;
        Ok(Self { times, tau, located })
    }

    /// Reads and parses a torque file; an unreadable file (missing, a directory,
    /// larger than [`MAX_TABLE_BYTES`](crate::text_file::MAX_TABLE_BYTES), not
    /// UTF-8 text) is an error naming it ([`load_table`]).
    pub fn load(path: &Path) -> Result<Self, TorqueFileError> {
        let (times, tau, located) = load_table(path, &TORQUE_FORMAT)?;
        Ok(Self { times, tau, located })
    }

    /// Checks that the schedule gives the torques of every control period of a run
    /// from `t_start` to `t_end` (s) with periods of `period` (s) starting at
    /// `t_start + j * period`, the last one cut at `t_end`:
    ///
    /// the first row is at or before `t_start` (tolerance `TIME_TOLERANCE *
    /// max(|t|, period)`), and the run is a valid one. The last row's torques hold
    /// to the end of the run, whenever it is: each row holds until the next, the
    /// last until the end (the zero-order hold the file means; [`Self::holds_last`]
    /// says for how long, for a note). Errors name [`NO_FILE`] (set the file with
    /// [`TorqueFileError::with_file`]) and, for a schedule read from a file, the
    /// line and column of the first row's time.
    ///
    /// ```
    /// use flexarm_core::torque_file::TorqueSchedule;
    /// let s = TorqueSchedule::parse_csv("t,tau_1,tau_2\n0.5,1,0\n1,0,0\n", "run.csv").unwrap();
    /// assert!(s.check_covers(0.5, 2.0, 0.001).is_ok()); // the row at 1 s holds to 2 s
    /// assert!(s.check_covers(0.0, 2.0, 0.001).is_err()); // nothing before 0.5 s
    /// ```
    pub fn check_covers(&self, t_start: f64, t_end: f64, period: f64) -> Result<(), TorqueFileError> {
        let fail = |message: String| Err(TorqueFileError::new(NO_FILE, None, None, message));
        // At the first row's time, when read from a file.
        let fail_at = |message: String| {
            let at = self.located.map(|l| l[0]);
            Err(TorqueFileError::new(NO_FILE, at.map(|a| a.0), at.map(|a| a.1), message))
        };
        if !(period.is_finite() && period > 0.0) {
            return fail(format!("the control period must be a finite number > 0 s, found {period}"));
        }
        if !(t_start.is_finite() && t_end.is_finite() && t_end > t_start) {
            return fail(format!("the run must span finite times t_start < t_end, found {t_start} s .. {t_end} s"));
        }
        let periods = (t_end - t_start) / period;
        if periods > 1e15 {
            return fail(format!("the run has {periods:e} control periods, more than 1e15"));
        }
        let tol = |t: f64| TIME_TOLERANCE * t.abs().max(period);
        let first = self.times[0];
        if first > t_start + tol(t_start) {
            let message = format!(
                "the file starts at t = {first} s but the run starts at t = {t_start} s: add a row at t = {t_start} s \
                 with the torques of the first control period"
            );
            return fail_at(message);
        }
        Ok(())
    }

    /// How long the last row's torques hold beyond the last row in a run from
    /// `t_start` to `t_end` with periods of `period` (s): `Some((t_last, t_end))`
    /// when the last row comes before the run's last control period starts (its
    /// torques then hold over more than one period: a run longer than the file,
    /// worth a note), `None` when a row reaches the last period.
    pub fn holds_last(&self, t_start: f64, t_end: f64, period: f64) -> Option<(f64, f64)> {
        let last = self.times[self.times.len() - 1];
        let last_start = last_period_start(t_start, t_end, period)?;
        (last < last_start - TIME_TOLERANCE * last_start.abs().max(period)).then_some((last, t_end))
    }

    /// The torques held at `t` (N m): those of the row with the largest `t_k <= t +
    /// TIME_TOLERANCE * |t|`, or of the first row when `t` is before it
    /// ([`check_covers`](Self::check_covers) rules that out for a run).
    ///
    /// `cursor` is the index of the row last returned (start at 0): a query at the
    /// same or a later time walks forward from it, so a run's queries cost O(1)
    /// amortised; a query further back or far ahead binary-searches. No allocation.
    ///
    /// ```
    /// use flexarm_core::torque_file::TorqueSchedule;
    /// let s = TorqueSchedule::new(vec![0.0, 0.0025], vec![[1.0, 0.0], [2.0, 0.0]]).unwrap();
    /// let mut cursor = 0;
    /// // Sampled at the period starts of a 1 kHz controller: the row at 2.5 ms
    /// // takes effect at 3 ms.
    /// let tau: Vec<f64> = (0..4).map(|k| s.at(k as f64 * 0.001, &mut cursor)[0]).collect();
    /// assert_eq!(tau, [1.0, 1.0, 1.0, 2.0]);
    /// ```
    pub fn at(&self, t: f64, cursor: &mut usize) -> [f64; 2] {
        /// Forward steps taken one by one before a binary search.
        const WALK: usize = 8;
        let reach = t + TIME_TOLERANCE * t.abs();
        let times = &self.times;
        let mut k = (*cursor).min(times.len() - 1);
        if times[k] > reach {
            // Backwards: the last row at or before `reach` (0 before the first).
            k = times[..k].partition_point(|&tk| tk <= reach).saturating_sub(1);
        } else {
            let mut steps = 0;
            while k + 1 < times.len() && times[k + 1] <= reach {
                k += 1;
                steps += 1;
                if steps == WALK {
                    k += times[k + 1..].partition_point(|&tk| tk <= reach);
                    break;
                }
            }
        }
        *cursor = k;
        self.tau[k]
    }

    /// Number of rows (at least 1).
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a schedule has at least one row.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Row times t_k, s, strictly increasing.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Row torques [tau_1, tau_2], N m, one per time.
    pub fn torques(&self) -> &[[f64; 2]] {
        &self.tau
    }

    /// Writes one row `t,tau_1,tau_2` (and a newline) in the form of
    /// [`TorqueSchedule::to_csv`].
    pub fn write_row(out: &mut impl std::fmt::Write, t: f64, tau: [f64; 2]) -> std::fmt::Result {
        write_number(out, t)?;
        out.write_char(',')?;
        write_number(out, tau[0])?;
        out.write_char(',')?;
        write_number(out, tau[1])?;
        out.write_char('\n')
    }

    /// The schedule as a torque file: the header `t,tau_1,tau_2` and one line per
    /// row, each number in Rust's shortest round-trip form (`{}`, or `{:e}` below
    /// 1e-5 or from 1e16 in magnitude, to keep subnormals and large values short),
    /// so that `parse_csv(to_csv())` gives back the same bits, negative zero
    /// included.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(16 + 40 * self.times.len());
        out.push_str("t,tau_1,tau_2\n");
        for (&t, &[a, b]) in self.times.iter().zip(&self.tau) {
            for (i, x) in [t, a, b].into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                // Writing to a String cannot fail.
                let _ = write_number(&mut out, x);
            }
            out.push('\n');
        }
        out
    }
}

/// `x` in Rust's shortest round-trip form: `{}`, or `{:e}` below 1e-5 or from 1e16
/// in magnitude (short subnormals and large values); parses back to the same bits.
fn write_number(out: &mut impl std::fmt::Write, x: f64) -> std::fmt::Result {
    let m = x.abs();
    if m != 0.0 && !(1e-5..1e16).contains(&m) {
        write!(out, "{x:e}")
    } else {
        write!(out, "{x}")
    }
}

/// The start of a run's last control period (s), the periods starting at
/// `t_start + j * period` as the simulator counts them: period j ends at
/// `min(t_start + (j + 1) period, t_end)` and the run stops once `t >= t_end`.
/// `None` for a run that is not one (non-finite, empty, more than 1e15 periods).
fn last_period_start(t_start: f64, t_end: f64, period: f64) -> Option<f64> {
    let periods = (t_end - t_start) / period;
    if !(periods.is_finite() && periods > 0.0 && periods <= 1e15) {
        return None;
    }
    let mut n = periods.ceil().max(1.0);
    while n > 1.0 && t_start + (n - 1.0) * period >= t_end {
        n -= 1.0;
    }
    while t_start + n * period < t_end {
        n += 1.0;
    }
    Some(t_start + (n - 1.0) * period)
}
