//! Rendering shared by the commands: aligned text tables, `label  value` reports,
//! number formatting, JSON, and writing to stdout / stderr without panicking.

use crate::error::CliError;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::{self, Write};

/// Writes `text` to stdout. A write error (closed pipe, full disk) becomes a
/// [`CliError::Output`] instead of the panic `println!` would raise.
pub fn print(text: &str) -> Result<(), CliError> {
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// Writes `value` as one line of JSON to stdout, and nothing else.
pub fn print_json<T: Serialize>(value: &T) -> Result<(), CliError> {
    let mut text = serde_json::to_string(value).map_err(|e| CliError::Output(io::Error::other(e)))?;
    text.push('\n');
    print(&text)
}

/// Prints `warning: <message>` on stderr (ignored if stderr is closed).
pub fn warn(message: &str) {
    let _ = writeln!(io::stderr(), "warning: {message}");
}

/// Prints `note: <message>` on stderr (ignored if stderr is closed).
pub fn note(message: &str) {
    let _ = writeln!(io::stderr(), "note: {message}");
}

/// A text table of numbers: a header row, then rows of already formatted cells,
/// right-aligned, each column as wide as its widest cell, columns two spaces apart.
#[derive(Debug)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column headers.
    pub fn new(columns: &[&str]) -> Self {
        Self { header: columns.iter().map(|h| h.to_string()).collect(), rows: Vec::new() }
    }

    /// Appends a row; it must have one cell per column.
    pub fn row(&mut self, cells: Vec<String>) {
        debug_assert_eq!(cells.len(), self.header.len());
        self.rows.push(cells);
    }

    /// The table as text, each line indented by `indent` spaces, ending in a newline.
    pub fn render(&self, indent: usize) -> String {
        let mut width: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for row in &self.rows {
            for (w, cell) in width.iter_mut().zip(row) {
                *w = (*w).max(cell.chars().count());
            }
        }
        let mut text = String::new();
        for row in std::iter::once(&self.header).chain(&self.rows) {
            let mut line = " ".repeat(indent);
            for (i, cell) in row.iter().enumerate() {
                if i > 0 {
                    line.push_str("  ");
                }
                let _ = write!(line, "{cell:>w$}", w = width[i]);
            }
            text.push_str(line.trim_end());
            text.push('\n');
        }
        text
    }
}

/// A report of `label  value` lines with the labels padded to one width; a value
/// spanning several lines keeps its continuation lines aligned under the first.
#[derive(Debug, Default)]
pub struct Report {
    lines: Vec<(String, String)>,
}

impl Report {
    /// Appends a line.
    pub fn line(&mut self, label: &str, value: impl Into<String>) {
        self.lines.push((label.to_string(), value.into()));
    }

    /// The report as text, ending in a newline.
    pub fn render(&self) -> String {
        let w = self.lines.iter().map(|(l, _)| l.chars().count()).max().unwrap_or(0);
        let mut text = String::new();
        for (label, value) in &self.lines {
            for (i, part) in value.lines().enumerate() {
                let label = if i == 0 { label.as_str() } else { "" };
                let _ = writeln!(text, "{label:<w$}  {part}");
            }
        }
        text
    }
}

/// `x` with `digits` significant digits: fixed notation for magnitudes in
/// [1e-4, 10^digits), scientific otherwise, trailing zeros kept (table columns).
pub fn sig(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let exp = x.abs().log10().floor() as i32;
    if (-4..digits as i32).contains(&exp) {
        let decimals = (digits as i32 - 1 - exp).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.prec$e}", prec = digits - 1)
    }
}

/// Like [`sig`], trailing zeros of the fraction dropped (prose).
pub fn num(x: f64, digits: usize) -> String {
    let s = sig(x, digits);
    match s.split_once('e') {
        Some((mantissa, exp)) => format!("{}e{exp}", trim_zeros(mantissa)),
        None => trim_zeros(&s).to_string(),
    }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A vector as `[a, b, ...]` with [`num`]-formatted entries.
pub fn vector(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| num(*x, digits)).collect();
    format!("[{}]", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(34.2912, 6), "34.2912");
        assert_eq!(sig(223.6, 6), "223.600");
        assert_eq!(sig(0.000123456, 3), "0.000123");
        assert_eq!(sig(1.5e-7, 3), "1.50e-7");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(num(223.6, 6), "223.6");
        assert_eq!(num(2.0, 6), "2");
        assert_eq!(num(1.5e-7, 3), "1.5e-7");
        assert_eq!(num(-0.5, 3), "-0.5");
    }

    #[test]
    fn table_aligns_columns() {
        let mut t = Table::new(&["mode", "omega"]);
        t.row(vec!["1".into(), "34.29".into()]);
        t.row(vec!["10".into(), "1".into()]);
        assert_eq!(t.render(2), "  mode  omega\n     1  34.29\n    10      1\n");
    }

    #[test]
    fn report_aligns_labels() {
        let mut r = Report::default();
        r.line("a", "1");
        r.line("long", "2\n3");
        assert_eq!(r.render(), "a     1\nlong  2\n      3\n");
    }
}
