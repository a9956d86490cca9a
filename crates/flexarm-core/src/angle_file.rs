//! Joint-angle histories of `controller.kind = "servo"`: the reference a stiff
//! servo drives the joints along, e.g. a measured hub angle to replay
//! (docs/validation.md, "Prescribed joint motion"). Read from a CSV file named by
//! `controller.servo.reference`; the format is a torque file's
//! ([`crate::torque_file`], docs/scenario.md "Torque files") with the columns `t`,
//! `theta1`, `theta2` (s, rad, rad), and its errors are the same
//! [`TorqueFileError`]s naming the file, the 1-based line and character column:
//!
//! ```text
//! t,theta1,theta2
//! 0,0,0
//! 0.002,0,1.5e-5
//! ```
//!
//! **Interpolation.** Between rows the reference is the cubic Hermite interpolant
//! of the rows' angles with slopes from the three-point formula (the derivative at
//! a row of the parabola through it and its two neighbours, one-sided at the ends):
//! the angle and its rate are continuous, the acceleration is finite and jumps at
//! the rows. A piecewise-linear reference would have a rate that jumps at every row
//! and an infinite acceleration there, which a stiff servo's damping term turns into
//! torque spikes. A parabola through three rows is reproduced exactly (tests).
//! Before the first row and after the last the reference holds the end row's angle
//! at zero rate. A run must start at or after the first row
//! ([`AngleHistory::check_covers`]); it may go on past the last, the servo then
//! holding the last row's angles, as a torque file's last row holds its torques.

use crate::torque_file::{parse_table, read_table_text, row_location, TableFormat, TorqueFileError, NO_FILE};
use std::path::Path;

/// The column names of an angle history: time (s), joint 1 and joint 2 angles (rad).
pub const ANGLE_COLUMNS: [&str; 3] = ["t", "theta1", "theta2"];

/// The format of angle-history files.
pub const ANGLE_FORMAT: TableFormat = TableFormat {
    columns: ANGLE_COLUMNS,
    units: "s, rad, rad",
    readable: "an angle history is a readable UTF-8 text file, CSV with the columns t, theta1, theta2",
    too_large: "an angle history holds at most 1 GiB (about 25 million rows): keep the rows the run needs",
};

/// A joint-angle history: rows `(t_k, [theta1, theta2])`, strictly increasing
/// times, at least one row, with the slopes of its cubic Hermite interpolant.
#[derive(Clone, Debug, PartialEq)]
pub struct AngleHistory {
    times: Vec<f64>,
    theta: Vec<[f64; 2]>,
    /// Slopes (rad/s) at the rows.
    slope: Vec<[f64; 2]>,
    /// Line and column of the first and last row's times in the file, if read from one.
    located: Option<[(usize, usize); 2]>,
}

impl AngleHistory {
    /// Parses the text of an angle file; `file` names it in errors.
    ///
    /// ```
    /// use flexarm_core::angle_file::AngleHistory;
    /// let h = AngleHistory::parse_csv("t,theta1,theta2\n0,0,0\n1,0,1\n", "ref.csv").unwrap();
    /// assert_eq!(h.len(), 2);
    /// let e = AngleHistory::parse_csv("t,theta1,theta2\n0,x,0\n", "ref.csv").unwrap_err();
    /// assert_eq!(e.to_string(), "ref.csv:2:3: column `theta1`: must be a finite number, found \"x\"");
    /// ```
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, TorqueFileError> {
        let (times, theta, located) = parse_table(text, file, &ANGLE_FORMAT)?;
        let history = Self::from_rows(times, theta, located);
        match history.overflowing_interval() {
            None => Ok(history),
            Some(k) => {
                let (line, column) = row_location(text, k + 1).unzip();
                let (t0, t1) = (history.times[k], history.times[k + 1]);
                Err(TorqueFileError::new(
                    file,
                    line,
                    column,
                    format!(
                        "the reference between this row (t = {t1} s) and the one before (t = {t0} s) is not a finite \
                         number: their angles change too much for the time between them (its rate overflows); \
                         angles are in rad, times in s"
                    ),
                ))
            }
        }
    }

    /// Reads and parses an angle file (at most
    /// [`MAX_TABLE_BYTES`](crate::text_file::MAX_TABLE_BYTES), UTF-8 text).
    pub fn load(path: &Path) -> Result<Self, TorqueFileError> {
        let text = read_table_text(path, &ANGLE_FORMAT)?;
        Self::parse_csv(&text, &path.display().to_string())
    }

    fn from_rows(times: Vec<f64>, theta: Vec<[f64; 2]>, located: Option<[(usize, usize); 2]>) -> Self {
        let n = times.len();
        let mut slope = vec![[0.0; 2]; n];
        if n >= 2 {
            let d = |k: usize, j: usize| (theta[k + 1][j] - theta[k][j]) / (times[k + 1] - times[k]);
            for j in 0..2 {
                if n == 2 {
                    slope[0][j] = d(0, j);
                    slope[1][j] = d(0, j);
                    continue;
                }
                for k in 1..n - 1 {
                    let (h0, h1) = (times[k] - times[k - 1], times[k + 1] - times[k]);
                    slope[k][j] = (h1 * d(k - 1, j) + h0 * d(k, j)) / (h0 + h1);
                }
                // One-sided three-point slopes at the ends (exact for a parabola).
                let (h0, h1) = (times[1] - times[0], times[2] - times[1]);
                slope[0][j] = ((2.0 * h0 + h1) * d(0, j) - h0 * d(1, j)) / (h0 + h1);
                let m = n - 1;
                let (h0, h1) = (times[m - 1] - times[m - 2], times[m] - times[m - 1]);
                slope[m][j] = ((2.0 * h1 + h0) * d(m - 1, j) - h1 * d(m - 2, j)) / (h0 + h1);
            }
        }
        Self { times, theta, slope, located }
    }

    /// The first interval `k` (rows k and k + 1) on which [`AngleHistory::at`] could
    /// give a number that is not finite, if any: its width, slopes or the bounds of
    /// the Hermite terms overflow. On [0, 1] the basis functions are bounded by
    /// |h00|, |h01| <= 1 and |h10|, |h11| <= 4/27, their derivatives by |d00|,
    /// |d01| <= 1.5 and |d10|, |d11| <= 1, so the angle is bounded by |y0| + |y1| +
    /// |h m0| + |h m1| and the rate by 1.5 (|y0| + |y1|) / h + |m0| + |m1|; both
    /// below f64::MAX / 2 (and every partial sum with them) makes `at` finite.
    fn overflowing_interval(&self) -> Option<usize> {
        let ok = |x: f64| x < f64::MAX / 2.0;
        (0..self.times.len().saturating_sub(1)).find(|&k| {
            let h = self.times[k + 1] - self.times[k];
            !(0..2).all(|j| {
                let (y0, y1) = (self.theta[k][j].abs(), self.theta[k + 1][j].abs());
                let (m0, m1) = (self.slope[k][j].abs(), self.slope[k + 1][j].abs());
                ok(h) && ok(1.5 * (y0 + y1)) && ok(y0 + y1 + h * m0 + h * m1) && ok(1.5 * (y0 + y1) / h + m0 + m1)
            })
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a history has at least one row.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Row times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Row angles [theta1, theta2], rad, one per time.
    pub fn angles(&self) -> &[[f64; 2]] {
        &self.theta
    }

    /// Checks that the rows start the run `t_start ..= t_end` (s): the first row at
    /// or before `t_start` (relative tolerance
    /// [`crate::torque_file::TIME_TOLERANCE`]); after the last row the reference
    /// holds its angles at zero rate to `t_end` (the module doc). Errors name
    /// [`NO_FILE`] and the first row's line.
    pub fn check_covers(&self, t_start: f64, t_end: f64) -> Result<(), TorqueFileError> {
        let _ = t_end; // the run's end: any, the last row holds to it
        let tol = |t: f64| crate::torque_file::TIME_TOLERANCE * t.abs().max(1.0);
        let at = |row: usize| self.located.map(|l| l[row]);
        let first = self.times[0];
        if first > t_start + tol(t_start) {
            let a = at(0);
            return Err(TorqueFileError::new(
                NO_FILE,
                a.map(|a| a.0),
                a.map(|a| a.1),
                format!("the history starts at t = {first} s but the run starts at t = {t_start} s: add a row at t = {t_start} s"),
            ));
        }
        Ok(())
    }

    /// The reference angles (rad) and rates (rad/s) at `t`: the cubic Hermite
    /// interpolant (module doc). `cursor` is the index of the interval last used
    /// (start at 0): queries at increasing times cost O(1) amortised.
    pub fn at(&self, t: f64, cursor: &mut usize) -> ([f64; 2], [f64; 2]) {
        let n = self.times.len();
        let times = &self.times;
        if n == 1 || t < times[0] {
            return (self.theta[0], [0.0; 2]);
        }
        if t >= times[n - 1] {
            return (self.theta[n - 1], [0.0; 2]);
        }
        // The interval k with times[k] <= t < times[k + 1].
        let inside = |k: usize| times[k] <= t && t < times[k + 1];
        let mut k = (*cursor).min(n - 2);
        if !inside(k) {
            k = if k + 2 < n && inside(k + 1) { k + 1 } else { times.partition_point(|&tk| tk <= t) - 1 };
        }
        *cursor = k;
        let h = times[k + 1] - times[k];
        let s = (t - times[k]) / h;
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
        let (d00, d10, d01, d11) =
            (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
        let mut th = [0.0; 2];
        let mut w = [0.0; 2];
        for j in 0..2 {
            let (y0, y1, m0, m1) = (self.theta[k][j], self.theta[k + 1][j], self.slope[k][j], self.slope[k + 1][j]);
            th[j] = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1;
            w[j] = (d00 * y0 + d01 * y1) / h + d10 * m0 + d11 * m1;
        }
        (th, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_parabola_and_its_rate() {
        // Non-uniform rows of theta1 = 1 + 2t - 3t^2, theta2 = 0.5 t^2.
        let ts = [0.0, 0.1, 0.25, 0.3, 0.6, 1.0];
        let mut text = String::from("t,theta1,theta2\n");
        for t in ts {
            text += &format!("{t},{},{}\n", 1.0 + 2.0 * t - 3.0 * t * t, 0.5 * t * t);
        }
        let h = AngleHistory::parse_csv(&text, "p.csv").unwrap();
        let mut c = 0;
        for i in 0..=200 {
            let t = i as f64 / 200.0;
            let (th, w) = h.at(t, &mut c);
            assert!((th[0] - (1.0 + 2.0 * t - 3.0 * t * t)).abs() < 1e-12, "t = {t}: {th:?}");
            assert!((th[1] - 0.5 * t * t).abs() < 1e-12);
            if t < 1.0 {
                assert!((w[0] - (2.0 - 6.0 * t)).abs() < 1e-10, "t = {t}: {w:?}");
                assert!((w[1] - t).abs() < 1e-10);
            }
        }
        // Backwards queries find their interval too.
        let (th, _) = h.at(0.05, &mut c);
        assert!((th[1] - 0.5 * 0.05 * 0.05).abs() < 1e-12);
    }

    #[test]
    fn rate_is_continuous_at_rows_and_held_outside() {
        let h = AngleHistory::parse_csv("t,theta2,theta1\n0,0,0\n1,1,0\n2,0,0\n3,0,0\n", "s.csv").unwrap();
        let mut c = 0;
        for tk in [1.0, 2.0] {
            let (_, a) = h.at(tk - 1e-9, &mut c);
            let (_, b) = h.at(tk + 1e-9, &mut c);
            assert!((a[1] - b[1]).abs() < 1e-6, "{a:?} {b:?}");
        }
        assert_eq!(h.at(-1.0, &mut c), ([0.0, 0.0], [0.0; 2]));
        assert_eq!(h.at(5.0, &mut c), ([0.0, 0.0], [0.0; 2]));
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = AngleHistory::parse_csv("t,theta1,tau_2\n0,0,0\n", "r.csv").unwrap_err();
        assert_eq!((e.line, e.column), (Some(1), Some(10)));
        assert!(
            e.message.contains("unknown column `tau_2`") && e.message.contains("t, theta1, theta2 (s, rad, rad)"),
            "{e}"
        );
        let e = AngleHistory::parse_csv("t,theta1,theta2\n0,0,0\n0,1,1\n", "r.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.csv:3:1: column `t`: times must increase strictly, found t = 0 s after t = 0 s on line 2"
        );
        let e = AngleHistory::parse_csv("t,theta1,theta2\n", "r.csv").unwrap_err();
        assert!(e.message.contains("`t, theta1, theta2` (s, rad, rad)"), "{e}");
        let h = AngleHistory::parse_csv("t,theta1,theta2\n0.5,0,0\n1,0,0\n", "r.csv").unwrap();
        let e = h.check_covers(0.0, 1.0).unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(1)));
        // Past the last row the reference holds it at zero rate.
        assert!(h.check_covers(0.5, 2.0).is_ok());
        assert!(h.check_covers(0.5, 1.0).is_ok());
        let mut cursor = 0;
        assert_eq!(h.at(2.0, &mut cursor), ([0.0, 0.0], [0.0, 0.0]));
        let e = AngleHistory::load(Path::new("/nonexistent/ref.csv")).unwrap_err();
        assert!(
            e.to_string().starts_with("/nonexistent/ref.csv: cannot read the file") && e.message.contains("theta1"),
            "{e}"
        );
    }
}
