//! Tests of the torque files: parsing and its errors, the schedule built from rows,
//! loading, the bit-exact round trip through `to_csv`, the hold rule of `at`, and
//! `check_covers`.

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
    assert_eq!(s.holds_last(0.0, 1.0, 0.001), None);
    // A run longer than the file: the last row holds to its end (zero-order hold),
    // and `holds_last` says so when the last row comes before the last period.
    // A duration that is not a multiple: the last (short) period starts at 1 s.
    s.check_covers(0.0, 1.0005, 0.001).unwrap();
    assert_eq!(s.holds_last(0.0, 1.0005, 0.001), Some((0.999, 1.0005)));
    s.check_covers(0.0, 2.0, 0.001).unwrap();
    assert_eq!(s.holds_last(0.0, 2.0, 0.001), Some((0.999, 2.0)));
    let mut cursor = 0;
    assert_eq!(s.at(1.9995, &mut cursor), [0.0; 2]);
    // A row at the duration holds to the end.
    let s = parse(&format!("{HEADER}0,1,1\n1,1,1\n")).unwrap();
    s.check_covers(0.0, 1.0, 0.001).unwrap();
    s.check_covers(0.0, 1.0, 0.3).unwrap();
    // One period.
    parse(&format!("{HEADER}0,1,1\n")).unwrap().check_covers(0.0, 0.5, 1.0).unwrap();
    // A last row 1e-10 s before the last period start is within the tolerance.
    let s = parse(&format!("{HEADER}0,0,0\n0.9989999999,0,0\n")).unwrap();
    s.check_covers(0.0, 1.0, 0.001).unwrap();
    assert_eq!(s.holds_last(0.0, 1.0, 0.001), None);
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
    s.check_covers(0.5, 2.0, 0.001).unwrap();
    assert_eq!(s.holds_last(0.5, 2.0, 0.001), Some((1.0, 2.0)));
    let e = s.check_covers(0.0, 2.0, 0.001).unwrap_err().with_file("run.csv");
    assert!(e.to_string().starts_with("run.csv:3:4: the file starts at t = 0.5 s"), "{e}");
    let e = on_grid(2, 0.5).check_covers(-1.0, 2.0, 0.5).unwrap_err();
    assert_eq!((e.line, e.column), (None, None), "{e}");
    // Invalid runs are errors, not panics.
    for (a, b, p) in [(0.0, 1.0, 0.0), (0.0, 1.0, f64::NAN), (1.0, 1.0, 0.1), (0.0, f64::INFINITY, 0.1), (0.0, 1e10, 1e-9)] {
        assert!(s.check_covers(a, b, p).is_err(), "{a} {b} {p}");
    }
}
