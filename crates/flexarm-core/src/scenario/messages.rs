//! The deserialiser's and the TOML parser's messages in a user's words.
//!
//! serde says `invalid type: string "two", expected an integer`, `expected a
//! sequence` and `unknown field`; the TOML parser says `invalid float, expected
//! nothing`. A scenario's author reads keys, numbers, arrays and tables, so each
//! message is rewritten here once, for every caller (files, `Scenario::replace`,
//! sweeps): the kind of value wanted with an example, the valid range of an
//! integer key, the nearest valid key to a misspelt one, and a syntax error as
//! what is wrong on the line. A message this module does not know passes through
//! unchanged.

/// The valid range of an integer key, for its type error (the keys
/// `validate` checks against the same bounds).
fn integer_range(key: &str) -> Option<String> {
    match key {
        "arm.link2.modes" | "arm.link1.modes" => Some(format!("in 1..={}", crate::beam::MAX_MODES)),
        _ => None,
    }
}

/// A deserialisation message (types, unknown keys) at dotted `key`, rewritten.
pub(crate) fn deserialize(message: &str, key: Option<&str>) -> String {
    if let Some(rest) = message.strip_prefix("invalid type: ") {
        if let Some((found, expected)) = rest.rsplit_once(", expected ") {
            return format!("must be {}, found {}", wanted(expected, key), found_value(found));
        }
    }
    // An integer outside its type's range (a seed past i64::MAX, a count below 0).
    if let Some(rest) = message.strip_prefix("invalid value: ") {
        if let Some((found, expected)) = rest.rsplit_once(", expected ") {
            let range = key.and_then(integer_range).or_else(|| integer_type_range(expected));
            if let (Some(r), true) = (range, found.starts_with("integer ")) {
                return format!("must be an integer {r}, found {}", found_value(found));
            }
        }
    }
    if let Some(rest) = message.strip_prefix("unknown field `") {
        if let Some((name, tail)) = rest.split_once('`') {
            let valid: Vec<&str> = tail
                .trim_start_matches(", expected one of ")
                .trim_start_matches(", expected ")
                .split(", ")
                .filter_map(|k| k.strip_prefix('`')?.strip_suffix('`'))
                .collect();
            let listed = valid.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ");
            return match (did_you_mean(name, &valid), valid.is_empty()) {
                (_, true) => format!("unknown key `{name}`: this table takes no keys"),
                (Some(near), false) => format!("unknown key `{name}`: did you mean `{near}`? The valid keys here are {listed}"),
                (None, false) => format!("unknown key `{name}`: the valid keys here are {listed}"),
            };
        }
    }
    message.to_string()
}

/// The range of an integer type serde names, as far as TOML can write it (its
/// integers are 64-bit signed, so nothing above i64::MAX).
fn integer_type_range(expected: &str) -> Option<String> {
    match expected {
        "an integer" | "i64" => Some(format!("in {}..={} (TOML's integers are 64-bit signed)", i64::MIN, i64::MAX)),
        "u64" | "usize" => Some(format!("in 0..={}", i64::MAX)),
        "u32" => Some(format!("in 0..={}", u32::MAX)),
        "i32" => Some(format!("in {}..={}", i32::MIN, i32::MAX)),
        _ => None,
    }
}

/// What a key wants, from serde's `expected ...`, in words with an example.
fn wanted(expected: &str, key: Option<&str>) -> String {
    match expected {
        "an integer" | "i64" | "usize" | "u32" => {
            match key.and_then(integer_range) {
                Some(r) => format!("an integer {r}"),
                None => "an integer (a whole number like 4)".to_string(),
            }
        }
        "a number" | "f64" => "a number (like 0.5 or 2)".to_string(),
        "a sequence" => "an array (like [0.1, 0.4])".to_string(),
        "a string" => "text in quotes (like \"circle\")".to_string(),
        "a boolean" => "true or false".to_string(),
        e if e.starts_with("struct ") || e == "a map" => "a table ([name] or { key = value })".to_string(),
        e => e.to_string(),
    }
}

/// The value serde found, in words (`string "two"` -> `the text "two"`).
fn found_value(found: &str) -> String {
    if let Some(s) = found.strip_prefix("string ") {
        return format!("the text {s}");
    }
    for prefix in ["floating point ", "integer "] {
        if let Some(n) = found.strip_prefix(prefix) {
            return format!("the number {}", n.trim_matches('`'));
        }
    }
    if let Some(b) = found.strip_prefix("boolean ") {
        return b.trim_matches('`').to_string();
    }
    match found {
        "sequence" => "an array".to_string(),
        "map" => "a table".to_string(),
        f => f.to_string(),
    }
}

/// A TOML syntax error's message, rewritten: what is wrong, in the words of a
/// scenario's author. The place (line and column) is the error's own.
pub(crate) fn syntax(message: &str) -> String {
    let m = message.trim();
    // The parser's own words before ", expected ...", matched on their start.
    let what = m.split(", expected").next().unwrap_or(m);
    let number = "this is not a number: a number is written like 0.5, -2 or 1.5e-3 (digits on both sides of one \
                  decimal point, no unit or text after it)";
    let plain = match what {
        "invalid float" | "invalid mantissa" | "invalid integer" | "invalid exponent" => number,
        "unclosed table" => "a table header is not closed: write it as [name] on a line of its own",
        "unclosed array of tables" => "an array-of-tables header is not closed: write it as [[name]]",
        "string values must be quoted" => {
            "a value is missing or is bare text: write a number (like 0.5, no unit after it), true or false, text in \
             quotes (like \"circle\"), an array (like [0.1, 0.4]) or a table ({ key = value })"
        }
        "key with no value" => "a key without a value: write key = value",
        "unclosed array" | "missing comma between array elements" => {
            "an array's values are separated by commas and the array closed with ] (like [0.1, 0.4])"
        }
        "invalid basic string" | "invalid literal string" => "text in quotes is not closed: end it with its quote",
        "duplicate key" => "a key or a table is written twice: keep one",
        "unexpected key or value" => "text after the value: a line holds one key = value and at most a # comment",
        w if w.starts_with("extra ") => "text after the value: a line holds one key = value and at most a # comment",
        _ => return format!("{m} (TOML syntax)"),
    };
    format!("{plain} (TOML syntax: {m})")
}

/// The valid name nearest to `name`, when it is near enough to be a slip: an
/// edit distance (insertions, deletions, substitutions, adjacent swaps) of at
/// most one for names of up to four characters, two up to eight, three beyond.
pub(crate) fn did_you_mean<'a>(name: &str, valid: &[&'a str]) -> Option<&'a str> {
    let limit = match name.chars().count() {
        0..=4 => 1,
        5..=8 => 2,
        _ => 3,
    };
    valid
        .iter()
        .map(|v| (edit_distance(name, v), *v))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, v)| v)
}

/// Optimal string alignment distance between `a` and `b` (characters).
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for j in 0..=b.len() {
        d[0][j] = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_insertions_deletions_substitutions_and_swaps() {
        assert_eq!(edit_distance("radus", "radius"), 1);
        assert_eq!(edit_distance("stiffnes", "stiffness"), 1);
        assert_eq!(edit_distance("raidus", "radius"), 1);
        assert_eq!(edit_distance("kindd", "kind"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("youngs_modulos", "youngs_modulus"), 1);
        assert_eq!(edit_distance("colour", "name"), 6);
    }

    #[test]
    fn did_you_mean_suggests_only_near_names() {
        let keys = ["shape", "radius", "center", "point", "normal", "side"];
        assert_eq!(did_you_mean("radus", &keys), Some("radius"));
        assert_eq!(did_you_mean("centre", &keys), Some("center"));
        assert_eq!(did_you_mean("colour", &keys), None);
        assert_eq!(did_you_mean("x", &keys), None);
    }

    #[test]
    fn type_errors_say_what_is_wanted_with_an_example_and_the_range() {
        assert_eq!(
            deserialize("invalid type: string \"two\", expected an integer", Some("arm.link2.modes")),
            format!("must be an integer in 1..={}, found the text \"two\"", crate::beam::MAX_MODES)
        );
        assert_eq!(
            deserialize("invalid type: floating point `1.5`, expected a sequence", Some("initial.theta")),
            "must be an array (like [0.1, 0.4]), found the number 1.5"
        );
        assert_eq!(
            deserialize("invalid type: string \"big\", expected a number", Some("surface.radius")),
            "must be a number (like 0.5 or 2), found the text \"big\""
        );
        assert_eq!(
            deserialize("unknown field `radus`, expected one of `shape`, `radius`, `side`", Some("surface.radus")),
            "unknown key `radus`: did you mean `radius`? The valid keys here are `shape`, `radius`, `side`"
        );
        assert_eq!(
            deserialize("unknown field `colour`, expected one of `name`, `arm`", None),
            "unknown key `colour`: the valid keys here are `name`, `arm`"
        );
        assert_eq!(deserialize("something else", None), "something else");
    }

    #[test]
    fn syntax_errors_are_explained() {
        assert!(syntax("invalid float, expected nothing").starts_with("this is not a number"));
        assert!(syntax("invalid mantissa, expected digits").starts_with("this is not a number"));
        assert!(syntax("unclosed table, expected `]`").starts_with("a table header is not closed"));
        assert!(syntax("extra `=`, expected nothing").starts_with("text after the value"));
        assert!(syntax("duplicate key").starts_with("a key or a table is written twice"));
        assert_eq!(syntax("something new"), "something new (TOML syntax)");
    }

    #[test]
    fn integers_outside_their_types_range_name_the_range() {
        assert_eq!(
            deserialize("invalid value: integer `18446744073709551615`, expected i64", None),
            "must be an integer in -9223372036854775808..=9223372036854775807 (TOML's integers are 64-bit signed), found the number 18446744073709551615"
        );
        assert_eq!(
            deserialize("invalid value: integer `-1`, expected usize", None),
            "must be an integer in 0..=9223372036854775807, found the number -1"
        );
        assert_eq!(
            deserialize("invalid value: integer `-3`, expected usize", Some("arm.link2.modes")),
            "must be an integer in 1..=20, found the number -3"
        );
        // Other invalid values keep serde's words.
        assert_eq!(deserialize("invalid value: string \"x\", expected y", None), "invalid value: string \"x\", expected y");
    }
}
