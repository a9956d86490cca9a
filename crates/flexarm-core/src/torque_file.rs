//! Torque schedules of `controller.kind = "external"`: the joint torques a caller
//! supplies, one pair per control period, held over the period (zero-order hold).
//! On the command line they come from a CSV file (`flexarm run SCENARIO --torques
//! FILE.csv`); the format is in `docs/scenario.md` ("Torque files"):
//!
//! ```text
//! # t (s), tau_1 (N m), tau_2 (N m)
//! t,tau_1,tau_2
//! 0,0.5,0
//! 0.25,0.5,-0.1
//! 1,0,0
//! ```
//!
//! - The header names the three columns `t`, `tau_1`, `tau_2`, each once, in any
//!   order; spaces around the names are ignored; other columns are refused.
//! - Blank lines and lines starting with `#` are skipped; LF or CRLF line endings, a
//!   final newline or none, and a UTF-8 byte order mark are accepted. Fields are
//!   separated by commas, without quoting.
//! - Each data row holds three finite numbers; the times increase strictly; there is
//!   at least one row.
//!
//! **Hold rule.** Row `k` holds its torques from `t_k` until the next row's time. The
//! controller samples the schedule at each control period start `s = t_start + j *
//! period` and holds that sample over the period, so a row that falls inside a
//! period takes effect at the next period start, and of several rows inside one
//! period only the last counts. A row counts as reached at `s` when `t_k <= s +
//! TIME_TOLERANCE * |s|` ([`TIME_TOLERANCE`]): a row written as `0.0015` is then
//! taken at the period start computed as `5.0 * 0.0003`, one ulp below it.
//!
//! Errors are [`TorqueFileError`]s that name the file, the 1-based line and the
//! 1-based character column (counted in characters from the line's start, pointing
//! at the offending field's first non-blank character), and say what would be
//! valid, e.g. ``torques.csv:4:7: column `tau_2`: must be a finite number, found
//! "abc"``.
//!
//! The module is independent of the controllers: it only reads, checks and samples
//! the schedule.

// `!(t > prev)` is meant: NaN must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::fmt::{self, Write as _};
use std::path::Path;

/// Relative tolerance on times: a row at `t_k` is in effect at `t` when `t_k <= t +
/// TIME_TOLERANCE * |t|`. One part in 1e9 covers the few ulps by which a decimal
/// time (`0.0015`) and the same time computed as `k as f64 * period` can differ,
/// and times summed row by row over millions of rows, while it stays below a
/// thousandth of the control period up to t = 1e6 periods.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// The column names of a torque file, in the order [`TorqueSchedule::to_csv`]
/// writes them: time (s), joint 1 torque (N m), joint 2 torque (N m).
pub const COLUMNS: [&str; 3] = ["t", "tau_1", "tau_2"];

/// Name put in [`TorqueFileError::file`] when a schedule was not read from a file
/// ([`TorqueSchedule::new`], [`TorqueSchedule::check_covers`]).
pub const NO_FILE: &str = "<schedule>";

/// A problem with a torque file or schedule: where it is and what would be valid.
///
/// Displayed as `FILE:LINE:COLUMN: MESSAGE`, the line and column left out when
/// unknown; the message starts with ``column `tau_2`: `` when one column is at fault.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueFileError {
    /// The file the schedule was read from, or [`NO_FILE`].
    pub file: String,
    /// 1-based line of the file; for [`TorqueSchedule::new`], the 1-based row.
    pub line: Option<usize>,
    /// 1-based character column of the offending field's first non-blank
    /// character (or where a missing field would start), if known.
    pub column: Option<usize>,
    /// What was found and what would be valid.
    pub message: String,
}

impl TorqueFileError {
    pub(crate) fn new(file: &str, line: Option<usize>, column: Option<usize>, message: impl Into<String>) -> Self {
        Self { file: file.to_string(), line, column, message: message.into() }
    }

    /// The same error naming `file`: for the errors of
    /// [`TorqueSchedule::check_covers`], which does not know where the schedule was
    /// read from.
    pub fn with_file(mut self, file: impl Into<String>) -> Self {
        self.file = file.into();
        self
    }
}

impl fmt::Display for TorqueFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for TorqueFileError {}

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
    /// not UTF-8) is an error naming it.
    pub fn load(path: &Path) -> Result<Self, TorqueFileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| TorqueFileError::new(&name, None, None, format!("cannot read the file: {e}: {READABLE}")))?;
        Self::parse_csv(&text, &name)
    }

    /// Checks that the schedule gives the torques of every control period of a run
    /// from `t_start` to `t_end` (s) with periods of `period` (s) starting at
    /// `t_start + j * period`, the last one cut at `t_end`:
    ///
    /// - the first row is at or before `t_start`;
    /// - the last row is at or after the last period's start, so that a file cut
    ///   short is not silently held to the end (a row at `t_end` repeating the last
    ///   torques says "hold to the end").
    ///
    /// Both use a tolerance of `TIME_TOLERANCE * max(|t|, period)`. Errors name
    /// [`NO_FILE`] (set the file with [`TorqueFileError::with_file`]) and, for a
    /// schedule read from a file, the line and column of the first or last row's
    /// time.
    ///
    /// ```
    /// use flexarm_core::torque_file::TorqueSchedule;
    /// let s = TorqueSchedule::parse_csv("t,tau_1,tau_2\n0,1,0\n0.999,0,0\n", "run.csv").unwrap();
    /// assert!(s.check_covers(0.0, 1.0, 0.001).is_ok());
    /// assert!(s.check_covers(0.0, 2.0, 0.001).is_err());
    /// ```
    pub fn check_covers(&self, t_start: f64, t_end: f64, period: f64) -> Result<(), TorqueFileError> {
        let fail = |message: String| Err(TorqueFileError::new(NO_FILE, None, None, message));
        // At the first (0) or last (1) row's time, when read from a file.
        let fail_at = |row: usize, message: String| {
            let at = self.located.map(|l| l[row]);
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
        let (first, last) = (self.times[0], self.times[self.times.len() - 1]);
        if first > t_start + tol(t_start) {
            let message = format!(
                "the file starts at t = {first} s but the run starts at t = {t_start} s: add a row at t = {t_start} s \
                 with the torques of the first control period"
            );
            return fail_at(0, message);
        }
        // The number of periods as the simulator counts them: period j ends at
        // min(t_start + (j + 1) period, t_end) and the run stops once t >= t_end.
        let mut n = periods.ceil().max(1.0);
        while n > 1.0 && t_start + (n - 1.0) * period >= t_end {
            n -= 1.0;
        }
        while t_start + n * period < t_end {
            n += 1.0;
        }
        let last_start = t_start + (n - 1.0) * period;
        if last < last_start - tol(last_start) {
            let message = format!(
                "the file ends at t = {last} s; the run's last control period starts at t = {last_start} s: add rows \
                 up to it (a row at t = {t_end} s repeating the last torques holds them to the end)"
            );
            return fail_at(1, message);
        }
        Ok(())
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

/// How a three-column table names its columns and says what they hold: the
/// torque files' [`TORQUE_FORMAT`], the angle histories of `controller.kind =
/// "servo"` ([`crate::angle_file`]).
#[derive(Clone, Copy, Debug)]
pub struct TableFormat {
    /// The column names, time first, in the order written.
    pub columns: [&'static str; 3],
    /// The columns' units, e.g. `"s, N m, N m"`.
    pub units: &'static str,
    /// What a file of this kind is, for the error of an unreadable one.
    pub readable: &'static str,
}

/// The format of torque files: `t, tau_1, tau_2` (s, N m, N m).
pub const TORQUE_FORMAT: TableFormat = TableFormat { columns: COLUMNS, units: "s, N m, N m", readable: READABLE };

/// A table's rows (time; the two values), with where its first and last row's
/// times are: [`TorqueSchedule::parse_csv`]'s parser for any [`TableFormat`].
pub type Table = (Vec<f64>, Vec<[f64; 2]>, Option<[(usize, usize); 2]>);

/// Parses the text of a three-column table in `format` (the rules of a torque
/// file, module doc); `file` names it in errors. Linear in the text's length.
pub fn parse_table(text: &str, file: &str, format: &TableFormat) -> Result<Table, TorqueFileError> {
    let columns = &format.columns;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, column: Option<usize>, message: String| {
        TorqueFileError::new(file, Some(line), column, message)
    };
    let mut lines = text.split('\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)));

    // The header: the first line that is not blank or a comment. A commented
    // line that looks like a header is remembered for the hint.
    let mut commented_header = None;
    let (header_line, header) = loop {
        match lines.next() {
            None => {
                let mut message = format!(
                    "no header: the first line that is not blank or a comment must name the columns {}",
                    columns.join(",")
                );
                if let Some(n) = commented_header {
                    let _ = write!(message, "{}", commented_hint(n));
                }
                return Err(TorqueFileError::new(file, None, None, message));
            }
            Some((n, l)) if is_skipped(l) => {
                if commented_header.is_none() && looks_like_header(l, columns) {
                    commented_header = Some(n);
                }
            }
            Some(found) => break found,
        }
    };
    // order[j]: which of t, tau_1, tau_2 the file's column j holds.
    let order = parse_header(header, header_line, commented_header, format, &err)?;

    // The data rows.
    let mut times = Vec::new();
    let mut tau = Vec::new();
    let mut last_line = 0;
    let (mut first_at, mut last_at) = (None, (0, 0));
    for (n, l) in lines {
        if is_skipped(l) {
            continue;
        }
        let mut row = [0.0; 3];
        let mut t_start = 0;
        let mut count = 0;
        for (start, field) in fields(l) {
            count += 1;
            if count > 3 {
                return Err(err(
                    n,
                    Some(column_at(l, start)),
                    format!(
                        "{} fields, expected 3 ({}, as in the header on line {header_line})",
                        l.split(',').count(),
                        header_names(&order, columns)
                    ),
                ));
            }
            let which = order[count - 1];
            if which == 0 {
                t_start = start;
            }
            row[which] = parse_number(field).map_err(|found| {
                let message = format!("column `{}`: must be a finite number, found {found}", columns[which]);
                err(n, Some(column_at(l, start)), message)
            })?;
        }
        if count < 3 {
            return Err(err(
                n,
                Some(l.chars().count() + 1),
                format!(
                    "{count} field{}, expected 3 ({}, as in the header on line {header_line}): column `{}` is missing",
                    if count == 1 { "" } else { "s" },
                    header_names(&order, columns),
                    columns[order[count]]
                ),
            ));
        }
        let [t, v1, v2] = row;
        if let Some(&prev) = times.last() {
            if !(t > prev) {
                return Err(err(
                    n,
                    Some(column_at(l, t_start)),
                    format!(
                        "column `t`: times must increase strictly, found t = {t} s after t = {prev} s on line {last_line}"
                    ),
                ));
            }
        }
        times.push(t);
        tau.push([v1, v2]);
        last_line = n;
        last_at = (n, column_at(l, t_start));
        first_at.get_or_insert(last_at);
    }
    if times.is_empty() {
        return Err(err(
            header_line,
            None,
            format!(
                "no data rows after the header: add at least one row `{}` ({}), e.g. `0,0,0`",
                columns.join(", "),
                format.units
            ),
        ));
    }
    let located = first_at.map(|first| [first, last_at]);
    Ok((times, tau, located))
}

/// Reads and parses a table file in `format`; an unreadable file (missing, a
/// directory, not UTF-8) is an error naming it.
pub fn load_table(path: &Path, format: &TableFormat) -> Result<Table, TorqueFileError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| TorqueFileError::new(&name, None, None, format!("cannot read the file: {e}: {}", format.readable)))?;
    parse_table(&text, &name, format)
}

/// What a torque file must be, for the error of an unreadable one.
const READABLE: &str = "a torque file is a readable UTF-8 text file, CSV with the columns t, tau_1, tau_2";

/// Blank lines and `#` comments.
fn is_skipped(line: &str) -> bool {
    let l = line.trim();
    l.is_empty() || l.starts_with('#')
}

/// The comma-separated fields of a line with their byte offsets.
fn fields(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut start = 0;
    line.split(',').map(move |f| {
        let s = start;
        start += f.len() + 1;
        (s, f)
    })
}

/// 1-based character column of the first non-blank character of the field at byte
/// `start` (the field's start when it is blank).
fn column_at(line: &str, start: usize) -> usize {
    let field = line[start..].split(',').next().unwrap_or("");
    let lead = field.len() - field.trim_start().len();
    let at = if field.trim().is_empty() { start } else { start + lead };
    line[..at].chars().count() + 1
}

/// A finite number, or the text to quote in the error.
fn parse_number(field: &str) -> Result<f64, String> {
    let s = field.trim();
    if s.is_empty() {
        return Err("an empty field".into());
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        // `1e400` parses as infinity.
        Ok(v) if v.is_infinite() && !s.to_ascii_lowercase().contains("inf") => Err(format!("\"{s}\" (beyond the largest f64)")),
        _ => Err(format!("\"{s}\"")),
    }
}

/// A comment line whose text after `#` is a header.
fn looks_like_header(line: &str, columns: &[&str; 3]) -> bool {
    let body = line.trim().trim_start_matches('#');
    let mut names: Vec<&str> = body.split(',').map(str::trim).collect();
    names.sort_unstable();
    let mut want = *columns;
    want.sort_unstable();
    names == want
}

fn commented_hint(line: usize) -> String {
    format!(
        " (line {line} looks like the header but starts with `#`, which makes it a comment: remove the `#`; \
         numpy.savetxt writes it so unless given comments=\"\")"
    )
}

/// The header's column names in file order.
fn header_names(order: &[usize; 3], columns: &[&str; 3]) -> String {
    order.iter().map(|&c| columns[c]).collect::<Vec<_>>().join(", ")
}

/// Which of t, tau_1, tau_2 each of the header's columns holds.
fn parse_header(
    header: &str,
    n: usize,
    commented_header: Option<usize>,
    format: &TableFormat,
    err: &impl Fn(usize, Option<usize>, String) -> TorqueFileError,
) -> Result<[usize; 3], TorqueFileError> {
    let columns = &format.columns;
    let valid = format!("the header names the columns {} ({}), each once, in any order", columns.join(", "), format.units);
    let mut order = [usize::MAX; 3];
    // seen[c]: the file column (0-based) that named columns[c].
    let mut seen = [None; 3];
    for (j, (start, field)) in fields(header).enumerate() {
        let name = field.trim();
        let col = Some(column_at(header, start));
        let Some(c) = columns.iter().position(|&v| v == name) else {
            let message = if name.is_empty() {
                format!("empty column name: {valid}")
            } else if parse_number(name).is_ok() {
                let hint = commented_header.map(commented_hint).unwrap_or_default();
                format!(
                    "found the number {name} where the header should be: the first line that is not blank or a \
                     comment must be the header `{}`{hint}",
                    columns.join(",")
                )
            } else {
                format!("unknown column `{name}`: {valid}")
            };
            return Err(err(n, col, message));
        };
        if let Some(first) = seen[c] {
            return Err(err(n, col, format!("column `{name}` appears twice (fields {} and {}): {valid}", first + 1, j + 1)));
        }
        seen[c] = Some(j);
        order[j] = c;
    }
    if let Some(c) = seen.iter().position(Option::is_none) {
        // Located where the missing name would be added: after the header's end.
        let end = Some(header.trim_end().chars().count() + 1);
        return Err(err(n, end, format!("missing column `{}`: {valid}", columns[c])));
    }
    Ok(order)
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

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t,tau_1,tau_2\n";

    fn parse(text: &str) -> Result<TorqueSchedule, TorqueFileError> {
        TorqueSchedule::parse_csv(text, "run.csv")
    }

    /// The error of `text`, checked to name the file, `line` and `column`.
    fn error(text: &str, line: Option<usize>, column: Option<usize>) -> TorqueFileError {
        let e = parse(text).expect_err(text);
        assert_eq!((e.file.as_str(), e.line, e.column), ("run.csv", line, column), "{e}");
        e
    }

    #[test]
    fn parses_comments_blank_lines_crlf_spaces_and_any_column_order() {
        let text = "\u{feff}# torques of run 3\r\n\r\n  tau_2 , t,tau_1  \r\n0, 0, 1\r\n# a comment\r\n   \r\n1.5e-1,0.25,-2";
        let s = parse(text).unwrap();
        assert_eq!(s.times(), &[0.0, 0.25]);
        assert_eq!(s.torques(), &[[1.0, 0.0], [-2.0, 0.15]]);
        assert_eq!((s.len(), s.is_empty()), (2, false));
        // A final newline or none.
        assert_eq!(parse("t,tau_1,tau_2\n0,1,2").unwrap(), parse("t,tau_1,tau_2\n0,1,2\n").unwrap());
    }

    #[test]
    fn display_names_file_line_column_and_column_name() {
        let e = error("t,tau_1,tau_2\n0,1,2\n0.5, 1,  abc\n", Some(3), Some(10));
        assert_eq!(e.to_string(), "run.csv:3:10: column `tau_2`: must be a finite number, found \"abc\"");
        let e = TorqueFileError::new("a.csv", Some(2), None, "x");
        assert_eq!(e.to_string(), "a.csv:2: x");
        assert_eq!(e.with_file("b.csv").to_string(), "b.csv:2: x");
        assert_eq!(TorqueFileError::new("a.csv", None, Some(3), "x").to_string(), "a.csv: x");
    }

    #[test]
    fn header_errors() {
        // Empty file, only comments.
        let e = error("", None, None);
        assert!(e.message.starts_with("no header"), "{e}");
        error("# only\n\n", None, None);
        // A header commented out (numpy.savetxt's default), with data after it.
        let e = error("# t,tau_1,tau_2\n0,1,2\n", Some(2), Some(1));
        assert!(e.message.contains("found the number 0") && e.message.contains("line 1 looks like the header"), "{e}");
        let e = error("# t, tau_1, tau_2\n", None, None);
        assert!(e.message.contains("line 1 looks like the header"), "{e}");
        // Unknown, empty, duplicate and missing columns.
        let e = error("t,tau_1, tau_3\n", Some(1), Some(10));
        assert_eq!(
            e.message,
            "unknown column `tau_3`: the header names the columns t, tau_1, tau_2 (s, N m, N m), each once, in any order"
        );
        let e = error("t,tau_1,tau_2,extra\n0,0,0,0\n", Some(1), Some(15));
        assert!(e.message.starts_with("unknown column `extra`"), "{e}");
        let e = error("t,,tau_2\n", Some(1), Some(3));
        assert!(e.message.starts_with("empty column name"), "{e}");
        let e = error("t,tau_1,tau_2,t\n", Some(1), Some(15));
        assert!(e.message.starts_with("column `t` appears twice (fields 1 and 4)"), "{e}");
        // A missing column is located after the header's end, where it would go.
        let e = error("t , tau_2  \n0,1\n", Some(1), Some(10));
        assert!(e.message.starts_with("missing column `tau_1`"), "{e}");
        let e = error("\u{feff}tau_1,tau_2\r\n", Some(1), Some(12));
        assert!(e.message.starts_with("missing column `t`"), "{e}");
        // Names are case-sensitive and carry no units.
        error("T,tau_1,tau_2\n", Some(1), Some(1));
        error("t [s],tau_1,tau_2\n", Some(1), Some(1));
    }

    #[test]
    fn row_errors_name_line_and_character_column() {
        // Not finite: text, NaN, infinities, overflow, empty field.
        for (row, col, found) in [
            ("0,abc,0", 3, "\"abc\""),
            ("0,1,NaN", 5, "\"NaN\""),
            ("0, inf,0", 4, "\"inf\""),
            ("0,1,-infinity", 5, "\"-infinity\""),
            ("0,1e400,0", 3, "\"1e400\" (beyond the largest f64)"),
            ("0,,0", 3, "an empty field"),
            ("0,1,  ", 5, "an empty field"),
            ("x,1,2", 1, "\"x\""),
        ] {
            let e = error(&format!("{HEADER}# c\n{row}\n"), Some(3), Some(col));
            let name = ["t", "tau_1", "tau_2"][row[..col - 1].matches(',').count()];
            assert_eq!(e.message, format!("column `{name}`: must be a finite number, found {found}"), "{row}");
        }
        // The column is named from the header's order.
        let e = error("tau_2,t,tau_1\n1,0,oops\n", Some(2), Some(5));
        assert!(e.message.starts_with("column `tau_1`"), "{e}");
        // Character columns count characters, not bytes.
        let e = error("t,tau_1,tau_2\n0,1,µ\n", Some(2), Some(5));
        assert!(e.message.contains("\"µ\""), "{e}");
        // Too few and too many fields.
        let e = error(&format!("{HEADER}0,1\n"), Some(2), Some(4));
        assert_eq!(e.message, "2 fields, expected 3 (t, tau_1, tau_2, as in the header on line 1): column `tau_2` is missing");
        let e = error(&format!("{HEADER}0\n"), Some(2), Some(2));
        assert!(e.message.starts_with("1 field, expected 3"), "{e}");
        let e = error(&format!("{HEADER}0,1,2,3\n"), Some(2), Some(7));
        assert!(e.message.starts_with("4 fields, expected 3"), "{e}");
        let e = error(&format!("{HEADER}0,1,2,\n"), Some(2), Some(7));
        assert!(e.message.starts_with("4 fields, expected 3"), "{e}");
    }

    #[test]
    fn times_must_increase_strictly() {
        let e = error(&format!("{HEADER}0,0,0\n\n0.5,1,1\n0.5,2,2\n"), Some(5), Some(1));
        assert_eq!(e.message, "column `t`: times must increase strictly, found t = 0.5 s after t = 0.5 s on line 4");
        let e = error("tau_1, tau_2, t\n0,0,1\n0,0,  0.25\n", Some(3), Some(7));
        assert_eq!(e.message, "column `t`: times must increase strictly, found t = 0.25 s after t = 1 s on line 2");
        // -0 and 0 are the same time.
        error(&format!("{HEADER}-0,0,0\n0,1,1\n"), Some(3), Some(1));
    }

    #[test]
    fn needs_a_data_row() {
        let e = error("# c\nt,tau_1,tau_2\n# no rows\n\n", Some(2), None);
        assert!(e.message.starts_with("no data rows after the header"), "{e}");
    }

    #[test]
    fn new_checks_like_the_file_with_row_numbers() {
        let e = TorqueSchedule::new(vec![0.0], vec![]).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), (NO_FILE, None));
        assert!(e.message.starts_with("1 times but 0 torque pairs"), "{e}");
        assert!(TorqueSchedule::new(vec![], vec![]).unwrap_err().message.starts_with("no rows"));
        let e = TorqueSchedule::new(vec![0.0, 1.0], vec![[0.0, 0.0], [f64::NAN, 0.0]]).unwrap_err();
        assert_eq!(e.to_string(), "<schedule>:2: column `tau_1`: must be a finite number, found NaN");
        let e = TorqueSchedule::new(vec![0.0, 1.0, 0.5], vec![[0.0; 2]; 3]).unwrap_err();
        assert_eq!(e.to_string(), "<schedule>:3: column `t`: times must increase strictly, found t = 0.5 s after t = 1 s in row 2");
        let e = TorqueSchedule::new(vec![f64::INFINITY], vec![[0.0; 2]]).unwrap_err();
        assert_eq!((e.line, e.message.as_str()), (Some(1), "column `t`: must be a finite number, found inf"));
    }

    #[test]
    fn load_names_an_unreadable_file() {
        let path = std::env::temp_dir().join(format!("flexarm-torque-file-test-{}.csv", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let e = TorqueSchedule::load(&path).unwrap_err();
        assert_eq!(e.file, path.display().to_string());
        assert!(e.message.starts_with("cannot read the file: "), "{e}");
        assert!(e.message.ends_with(": a torque file is a readable UTF-8 text file, CSV with the columns t, tau_1, tau_2"), "{e}");
        std::fs::write(&path, "t,tau_1,tau_2\n0,1,2\n0,1,2\n").unwrap();
        let e = TorqueSchedule::load(&path).unwrap_err();
        std::fs::remove_file(&path).unwrap();
        assert_eq!((e.file, e.line), (path.display().to_string(), Some(3)));
    }

    /// xorshift64*: reproducible bit patterns without a dependency.
    fn next(state: &mut u64) -> u64 {
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        state.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    #[test]
    fn csv_round_trip_is_bit_identical() {
        let special = [
            0.0,
            -0.0,
            f64::from_bits(1),         // smallest subnormal
            -f64::from_bits(0x000f_ffff_ffff_ffff), // largest subnormal
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            0.1 + 0.2,
            1e16,
            9999999999999998.0,
            1e-5,
            9.999999999999999e-6,
            -1.5e300,
            123456.789,
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15;
        let mut values: Vec<f64> = special.to_vec();
        while values.len() < 3000 {
            // Random bits (all exponents) and random decimals.
            let bits = f64::from_bits(next(&mut state));
            if bits.is_finite() {
                values.push(bits);
            }
            values.push((next(&mut state) % 2_000_001) as f64 * 1e-3 - 1000.0);
        }
        // Times: distinct finite values sorted (subnormals, -0 and huge times included).
        let mut times: Vec<f64> = values.iter().copied().filter(|t| *t != 0.0).collect();
        times.push(-0.0);
        times.sort_by(f64::total_cmp);
        times.dedup();
        let tau: Vec<[f64; 2]> = (0..times.len()).map(|i| [values[i % values.len()], values[(7 * i + 3) % values.len()]]).collect();
        let s = TorqueSchedule::new(times, tau).unwrap();
        let text = s.to_csv();
        assert!(text.starts_with("t,tau_1,tau_2\n"));
        let back = parse(&text).unwrap();
        let bits = |s: &TorqueSchedule| -> Vec<u64> {
            s.times().iter().zip(s.torques()).flat_map(|(t, p)| [t.to_bits(), p[0].to_bits(), p[1].to_bits()]).collect()
        };
        assert_eq!(bits(&back), bits(&s));
        assert_eq!(back.to_csv(), text);
        // Short forms: exponents for the extremes, plain decimals otherwise.
        let s = TorqueSchedule::new(vec![-0.0, 0.001, 1e300], vec![[f64::from_bits(1), 0.25], [1.0, -0.0], [1e-5, 1e16]]).unwrap();
        assert_eq!(s.to_csv(), "t,tau_1,tau_2\n-0,5e-324,0.25\n0.001,1,-0\n1e300,0.00001,1e16\n");
    }

    #[test]
    fn at_walks_forward_with_a_cursor() {
        let times: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let tau: Vec<[f64; 2]> = (0..1000).map(|k| [k as f64, -(k as f64)]).collect();
        let s = TorqueSchedule::new(times, tau).unwrap();
        let mut cursor = 0;
        // Finer queries than rows: each row is held until the next.
        for j in 0..10_000 {
            let t = j as f64 * 0.001;
            let want = (j / 10) as f64;
            assert_eq!(s.at(t, &mut cursor), [want, -want], "t = {t}");
            assert_eq!(cursor, j / 10);
        }
        // Past the last row: the last row; before the first: the first.
        assert_eq!(s.at(1e6, &mut cursor), [999.0, -999.0]);
        assert_eq!(s.at(-1.0, &mut cursor), [0.0, 0.0]);
        assert_eq!(cursor, 0);
        // A far jump forward, back again, and an out-of-range cursor.
        assert_eq!(s.at(7.345, &mut cursor), [734.0, -734.0]);
        assert_eq!(s.at(2.0, &mut cursor), [200.0, -200.0]);
        assert_eq!(s.at(2.005, &mut cursor), [200.0, -200.0]);
        let mut far = 5000;
        assert_eq!(s.at(3.0, &mut far), [300.0, -300.0]);
        assert_eq!(far, 300);
        // One row.
        let one = TorqueSchedule::new(vec![0.0], vec![[4.0, 5.0]]).unwrap();
        let mut c = 0;
        assert_eq!([one.at(-1.0, &mut c), one.at(0.0, &mut c), one.at(9.0, &mut c)], [[4.0, 5.0]; 3]);
    }

    #[test]
    fn off_grid_rows_take_effect_at_the_next_period_start() {
        // 1 kHz controller; rows at 0, 2.5 ms, 2.7 ms (superseded before 3 ms) and 2.8 ms.
        let s = parse(&format!("{HEADER}0,1,0\n0.0025,2,0\n0.0027,3,0\n0.0028,4,0\n0.0061,5,0\n")).unwrap();
        let mut cursor = 0;
        let held: Vec<f64> = (0..9).map(|k| s.at(k as f64 * 0.001, &mut cursor)[0]).collect();
        assert_eq!(held, [1.0, 1.0, 1.0, 4.0, 4.0, 4.0, 4.0, 5.0, 5.0]);
    }

    #[test]
    fn at_takes_rows_written_in_decimal_at_computed_period_starts() {
        // Rows written as decimals ("0.0015") against period starts computed as
        // k * period; at 0.0003 s many of those are one ulp below the row.
        for (period, digits) in [(0.0003, 4), (0.001, 3), (0.0009, 4)] {
            let mut text = HEADER.to_string();
            let scale = 10u64.pow(digits);
            let step = (period * scale as f64).round() as u64;
            for k in 0..3000u64 {
                let units = k * step;
                text.push_str(&format!("{}.{:0w$},{k},0\n", units / scale, units % scale, w = digits as usize));
            }
            let s = parse(&text).unwrap();
            let below = (0..3000).filter(|&k| s.times()[k] > k as f64 * period).count();
            if period == 0.0003 {
                assert!(below > 100, "the test should meet period starts below their row: {below}");
            }
            let mut cursor = 0;
            for k in 0..3000 {
                assert_eq!(s.at(k as f64 * period, &mut cursor)[0], k as f64, "period {period}, k = {k}");
            }
            assert!(s.check_covers(0.0, 3000.0 * period, period).is_ok());
        }
        // The tolerance is relative: a row 1e-6 s after t = 1 s is not reached there.
        let s = TorqueSchedule::new(vec![0.0, 1.0 + 1e-6, 2.0 + 1e-9], vec![[0.0; 2], [1.0; 2], [2.0; 2]]).unwrap();
        let mut c = 0;
        assert_eq!(s.at(1.0, &mut c), [0.0; 2]);
        assert_eq!(s.at(2.0, &mut c), [2.0; 2]);
    }

    #[test]
    fn check_covers() {
        let on_grid = |n: usize, period: f64| {
            let times: Vec<f64> = (0..n).map(|k| k as f64 * period).collect();
            TorqueSchedule::new(times, vec![[0.0; 2]; n]).unwrap()
        };
        // 1000 periods of 1 ms: rows 0 ..= 0.999 s cover 1 s.
        let s = on_grid(1000, 0.001);
        s.check_covers(0.0, 1.0, 0.001).unwrap();
        // A duration that is not a multiple: the last (short) period starts at 1 s.
        let e = s.check_covers(0.0, 1.0005, 0.001).unwrap_err();
        assert_eq!(
            e.to_string(),
            "<schedule>: the file ends at t = 0.999 s; the run's last control period starts at t = 1 s: add rows up \
             to it (a row at t = 1.0005 s repeating the last torques holds them to the end)"
        );
        assert_eq!(e.clone().with_file("run.csv").to_string(), format!("run.csv: {}", e.message));
        let e = s.check_covers(0.0, 2.0, 0.001).unwrap_err();
        assert!(e.message.starts_with("the file ends at t = 0.999 s; the run's last control period starts at t = 1.999 s"), "{e}");
        // A row at the duration holds to the end.
        let s = parse(&format!("{HEADER}0,1,1\n1,1,1\n")).unwrap();
        s.check_covers(0.0, 1.0, 0.001).unwrap();
        s.check_covers(0.0, 1.0, 0.3).unwrap();
        // One period.
        parse(&format!("{HEADER}0,1,1\n")).unwrap().check_covers(0.0, 0.5, 1.0).unwrap();
        // A last row 1e-10 s before the last period start is within the tolerance.
        let s = parse(&format!("{HEADER}0,0,0\n0.9989999999,0,0\n")).unwrap();
        s.check_covers(0.0, 1.0, 0.001).unwrap();
        // The file starts after the run.
        let s = parse(&format!("{HEADER}0.001,0,0\n1,0,0\n")).unwrap();
        let e = s.check_covers(0.0, 1.0, 0.001).unwrap_err();
        assert_eq!(
            e.message,
            "the file starts at t = 0.001 s but the run starts at t = 0 s: add a row at t = 0 s with the torques of \
             the first control period"
        );
        s.check_covers(0.001, 1.0, 0.001).unwrap();
        s.check_covers(0.0015, 1.0, 0.001).unwrap();
        // A schedule read from a file: the errors point at the first or last row's
        // time (line, character column); one built by `new` has no lines.
        let s = parse("tau_1,  t ,tau_2\n# c\n0, 0.5,0\n\n0,  1,0\n").unwrap();
        let e = s.check_covers(0.0, 2.0, 0.001).unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(4)), "{e}");
        assert!(e.message.starts_with("the file starts at t = 0.5 s"), "{e}");
        let e = s.check_covers(0.5, 2.0, 0.001).unwrap_err().with_file("run.csv");
        assert!(e.to_string().starts_with("run.csv:5:5: the file ends at t = 1 s"), "{e}");
        let e = on_grid(2, 0.5).check_covers(-1.0, 2.0, 0.5).unwrap_err();
        assert_eq!((e.line, e.column), (None, None), "{e}");
        // Invalid runs are errors, not panics.
        for (a, b, p) in [(0.0, 1.0, 0.0), (0.0, 1.0, f64::NAN), (1.0, 1.0, 0.1), (0.0, f64::INFINITY, 0.1), (0.0, 1e10, 1e-9)] {
            assert!(s.check_covers(a, b, p).is_err(), "{a} {b} {p}");
        }
    }
}
