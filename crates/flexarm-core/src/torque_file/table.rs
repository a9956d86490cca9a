//! Stage `table`: the parser of three-column CSV tables (time and two values, the
//! rules of the module doc of [`super`]), for torque files ([`TORQUE_FORMAT`]) and
//! the angle histories of [`crate::angle_file`]. Errors name the file, the 1-based
//! line and character column and what would be valid.

use std::fmt::Write as _;
use std::path::Path;

use super::{TorqueFileError, COLUMNS};
use crate::text_file::{read_text, ReadError, MAX_TABLE_BYTES};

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
    /// What to do with a file over the size limit, for its error.
    pub too_large: &'static str,
}

/// The format of torque files: `t, tau_1, tau_2` (s, N m, N m).
pub const TORQUE_FORMAT: TableFormat =
    TableFormat { columns: COLUMNS, units: "s, N m, N m", readable: READABLE, too_large: TOO_LARGE };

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

/// Reads and parses a table file in `format`: at most
/// [`MAX_TABLE_BYTES`](crate::text_file::MAX_TABLE_BYTES), UTF-8 text without NUL
/// bytes ([`crate::text_file::read_text`]). An unreadable file (missing, a
/// directory, too large, not UTF-8 text) is an error naming it, with the line and
/// column of a byte that is not text.
pub fn load_table(path: &Path, format: &TableFormat) -> Result<Table, TorqueFileError> {
    let text = read_table_text(path, format)?;
    parse_table(&text, &path.display().to_string(), format)
}

/// The text of a table file in `format`, read as [`load_table`] reads it.
pub(crate) fn read_table_text(path: &Path, format: &TableFormat) -> Result<String, TorqueFileError> {
    read_text(path, MAX_TABLE_BYTES).map_err(|e| {
        let (line, column) = e.location().unzip();
        let message = match e {
            ReadError::TooLarge { .. } => format!("{e}: {}", format.too_large),
            _ => format!("{e}: {}", format.readable),
        };
        TorqueFileError::new(&path.display().to_string(), line, column, message)
    })
}

/// The 1-based line and character column (its first non-blank character) of data
/// row `row` (0-based) of a table's text that [`parse_table`] accepted.
pub(crate) fn row_location(text: &str, row: usize) -> Option<(usize, usize)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rows = text.split('\n').enumerate().filter(|(_, l)| !is_skipped(l)).skip(1);
    let (i, l) = rows.nth(row)?;
    Some((i + 1, l[..l.len() - l.trim_start().len()].chars().count() + 1))
}

/// What a torque file must be, for the error of an unreadable one.
pub(super) const READABLE: &str = "a torque file is a readable UTF-8 text file, CSV with the columns t, tau_1, tau_2";

/// What to do with a torque file over the size limit.
pub(super) const TOO_LARGE: &str = "a torque file holds at most 1 GiB (about 20 million rows of --record-torques, \
     5.5 hours at 1 kHz): drop rows the run does not need (a row holds its torques until the next), or split \
     the run with Simulator.reset";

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
        Ok(v) if v.is_infinite() && !s.to_ascii_lowercase().contains("inf") => Err(format!("{} (beyond the largest f64)", quoted(s))),
        _ => Err(quoted(s)),
    }
}

/// Longest text of the file quoted in an error, characters.
const QUOTED_CHARS: usize = 40;

/// `s` quoted for an error message: control characters escaped (`"\u{0}"`, so a
/// hostile file cannot write to the terminal), and cut after [`QUOTED_CHARS`]
/// characters with the length said.
pub(crate) fn quoted(s: &str) -> String {
    let n = s.chars().count();
    if n <= QUOTED_CHARS {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(QUOTED_CHARS).collect();
        format!("{head:?}... ({n} characters)")
    }
}

/// `s` as it is when it is short plain text, else [`quoted`].
fn short(s: &str) -> String {
    if s.chars().count() <= QUOTED_CHARS && !s.chars().any(char::is_control) {
        s.to_string()
    } else {
        quoted(s)
    }
}

/// `` `s` `` when it is short plain text without a backtick, else [`quoted`].
pub(crate) fn short_code(s: &str) -> String {
    if s.chars().count() <= QUOTED_CHARS && !s.chars().any(|c| c.is_control() || c == '`') {
        format!("`{s}`")
    } else {
        quoted(s)
    }
}

/// A comment line whose text after `#` is a header. Looks at no more than four
/// fields, so that a comment of a million commas costs no memory.
fn looks_like_header(line: &str, columns: &[&str; 3]) -> bool {
    let body = line.trim().trim_start_matches('#');
    let mut names = [""; 3];
    let mut count = 0;
    for name in body.split(',').map(str::trim) {
        if count == 3 {
            return false;
        }
        names[count] = name;
        count += 1;
    }
    names.sort_unstable();
    let mut want = *columns;
    want.sort_unstable();
    count == 3 && names == want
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
                    "found the number {} where the header should be: the first line that is not blank or a \
                     comment must be the header `{}`{hint}",
                    short(name),
                    columns.join(",")
                )
            } else {
                format!("unknown column {}: {valid}", short_code(name))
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
