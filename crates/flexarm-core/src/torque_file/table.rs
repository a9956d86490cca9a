//! Stage `table`: the parser of three-column CSV tables (time and two values, the
//! rules of the module doc of [`super`]), for torque files ([`TORQUE_FORMAT`]) and
//! the angle histories of [`crate::angle_file`]. Errors name the file, the 1-based
//! line and character column and what would be valid.

use std::fmt::Write as _;
use std::path::Path;

use super::{TorqueFileError, COLUMNS};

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
/// times are: the parser of
/// [`TorqueSchedule::parse_csv`](super::TorqueSchedule::parse_csv), for any
/// [`TableFormat`].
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
pub(super) const READABLE: &str = "a torque file is a readable UTF-8 text file, CSV with the columns t, tau_1, tau_2";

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
