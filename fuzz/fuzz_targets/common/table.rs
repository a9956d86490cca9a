//! What the table targets (torque and angle files) assert of every parse: the
//! format's rules (docs/scenario.md, "Torque files") rewritten here, independent
//! of the parser.

use flexarm_core::torque_file::TorqueFileError;

/// The lines of `text` as the format counts them: after a byte order mark, split
/// at LF, a CR before it dropped.
fn lines(text: &str) -> Vec<&str> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect()
}

fn skipped(line: &str) -> bool {
    let l = line.trim();
    l.is_empty() || l.starts_with('#')
}

/// The 1-based line of data row `k` (0-based): the rows follow the header, the
/// first line that is not blank or a comment.
pub fn row_line(text: &str, k: usize) -> Option<usize> {
    let mut kept = lines(text).into_iter().enumerate().filter(|(_, l)| !skipped(l)).skip(1);
    kept.nth(k).map(|(i, _)| i + 1)
}

/// A refusal names the file, a line of the text and a column inside that line (or
/// just after its end), and quotes no control character.
pub fn check_error(text: &str, e: &TorqueFileError) {
    let shown = e.to_string();
    assert_eq!(e.file, "fuzz.csv", "{shown}");
    assert!(!e.message.is_empty(), "{shown}");
    assert!(!shown.chars().any(char::is_control), "a control character in {shown:?}");
    let lines = lines(text);
    if let Some(line) = e.line {
        assert!(line >= 1 && line <= lines.len(), "line {line} of {} in {shown}", lines.len());
        if let Some(col) = e.column {
            let width = lines[line - 1].chars().count();
            assert!(col >= 1 && col <= width + 1, "column {col} of a line of {width} in {shown}");
        }
    } else {
        assert!(e.column.is_none(), "a column without a line in {shown}");
    }
}

/// Accepted rows: at least one, as many value pairs as times, all finite, the
/// times strictly increasing.
pub fn check_rows(times: &[f64], values: &[[f64; 2]]) {
    assert!(!times.is_empty());
    assert_eq!(times.len(), values.len());
    assert!(times.iter().chain(values.iter().flatten()).all(|v| v.is_finite()), "{times:?} {values:?}");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "times not increasing: {times:?}");
}
