//! Where a key is in the scenario's text: its line and column, the dotted key at
//! a position, the table a missing key belongs to. The errors of every stage
//! (deserialisation, validation, physics) are located with these.

use crate::error::ScenarioError;
use std::ops::Range;

/// Locates errors in one scenario text: the file's name and its text.
#[derive(Clone, Copy, Debug)]
pub struct Locator<'a> {
    /// The text.
    pub text: &'a str,
    /// The name errors give the text (a path, or `None`).
    pub file: &'a Option<String>,
}

impl Locator<'_> {
    /// The error for dotted `key`, located at its value in the text (or at its
    /// nearest written parent table; unlocated when neither is written).
    pub fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let (line, column) = locate(self.text, key).map(|s| line_col(self.text, s.start)).unzip();
        ScenarioError { file: self.file.clone(), key: Some(key.to_string()), line, column, message: message.into() }
    }
}

/// The key named by serde's "missing field `x`" message.
pub(super) fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split('`').next().filter(|k| !k.is_empty())
}

/// One part of a dotted key as TOML writes it: bare when it may be, else quoted
/// (an empty key `""`, a key with a dot or a space in it).
fn key_part(k: &str) -> String {
    if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        k.to_string()
    } else {
        format!("{k:?}")
    }
}

/// The longest leading part of dotted `key` that names a table in `text` ("" for
/// the root): where a missing key belongs.
pub(super) fn table_prefix(text: &str, key: &str) -> String {
    let Ok(root) = toml::de::DeTable::parse(text) else { return String::new() };
    let mut table = root.get_ref();
    let mut parts = Vec::new();
    for part in key.split('.') {
        match table.iter().find(|(k, _)| k.get_ref().as_ref() == part).map(|(_, v)| v.get_ref()) {
            Some(toml::de::DeValue::Table(t)) => {
                parts.push(part);
                table = t;
            }
            _ => break,
        }
    }
    parts.join(".")
}

/// 1-based line and column of byte offset `pos` in `text`.
pub(crate) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text[..pos.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte span of the value at dotted `key` in `text`, if the key is written there;
/// otherwise the span of its nearest written parent table.
pub(super) fn locate(text: &str, key: &str) -> Option<Range<usize>> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let mut best: Option<Range<usize>> = None;
    for part in key.split('.') {
        let Some((_, value)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == part) else {
            break;
        };
        best = Some(value.span());
        match value.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    best
}

/// Dotted path of the key written at byte offset `pos` (its name or its value), so
/// that a type error or an unknown key is reported as `contact.stiffnes`, not
/// `stiffnes`. None for text outside any key (syntax errors).
pub(super) fn key_at(text: &str, pos: usize) -> Option<String> {
    fn search(table: &toml::de::DeTable, pos: usize, path: &mut Vec<String>) -> bool {
        for (k, v) in table.iter() {
            path.push(key_part(k.get_ref()));
            if k.span().contains(&pos) {
                return true;
            }
            match v.get_ref() {
                // A table's own span may be only its header: look inside it always,
                // then at the table itself (a missing key is reported there).
                toml::de::DeValue::Table(t) if search(t, pos, path) => return true,
                toml::de::DeValue::Table(_) if v.span().contains(&pos) => return true,
                toml::de::DeValue::Table(_) => {}
                _ if v.span().contains(&pos) => return true,
                _ => {}
            }
            path.pop();
        }
        false
    }
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    search(root.get_ref(), pos, &mut path).then(|| path.join("."))
}
