//! Hostile torque, angle, sweep and scenario files stay harmless: refused (or
//! read) with a message that names the place, in memory bounded by the file's own
//! size and in time linear in it (docs/reliability.md, "Hostile files"). Each
//! input is crafted here, small; the limits are reached through sparse files,
//! `/dev/zero`, a pipe fed forever, or counts written in a few bytes.
//!
//! Memory is measured with a global allocator that tracks the bytes each thread
//! holds and their peak.

use flexarm_core::angle_file::AngleHistory;
use flexarm_core::sweep_file::{SweepFile, MAX_KEYS, MAX_RUNS, MAX_VALUES};
use flexarm_core::text_file::{read_text, ReadError, MAX_SCENARIO_BYTES, MAX_SWEEP_BYTES, MAX_TABLE_BYTES};
use flexarm_core::torque_file::TorqueSchedule;
use flexarm_core::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn track(delta: isize) {
    let _ = LIVE.try_with(|live| {
        live.set(live.get() + delta);
        let _ = PEAK.try_with(|p| p.set(p.get().max(live.get())));
    });
}

struct Peak;

// SAFETY: forwards every call unchanged to the system allocator.
unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        track(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        track(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        track(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        track(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// `f()` with the most bytes this thread held at once beyond what it held before,
/// and the wall time it took.
fn measured<T>(f: impl FnOnce() -> T) -> (T, usize, Duration) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let start = Instant::now();
    let out = f();
    let took = start.elapsed();
    (out, (PEAK.with(Cell::get) - base).max(0) as usize, took)
}

/// A fresh directory under the system's temporary directory.
fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sparse file of `len` bytes (no disk used): a file over a limit, made at once.
fn sparse(path: &Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

const KB: usize = 1 << 10;
const MB: usize = 1 << 20;

#[test]
fn a_comment_of_a_million_commas_costs_no_memory_for_its_fields() {
    // Found by review of the parser (docs/reliability.md): a comment line was split
    // into all its fields, collected and sorted to see whether it looked like a
    // header, 16 bytes per comma.
    let text = format!("# {}\nt,tau_1,tau_2\n0,0,0\n", ",".repeat(MB));
    let (parsed, peak, _) = measured(|| TorqueSchedule::parse_csv(&text, "c.csv"));
    assert_eq!(parsed.unwrap().len(), 1);
    assert!(peak < 64 * KB, "{peak} bytes for a comment of 1 MiB");
}

#[test]
fn a_row_of_a_million_fields_is_refused_at_its_fourth_in_linear_time_and_no_memory() {
    let text = format!("t,tau_1,tau_2\n0,0,0{}\n", ",1".repeat(MB));
    let (e, peak, took) = measured(|| TorqueSchedule::parse_csv(&text, "w.csv").unwrap_err());
    assert_eq!((e.line, e.column), (Some(2), Some(7)), "{e}");
    assert!(e.message.starts_with(&format!("{} fields, expected 3", MB + 3)), "{e}");
    assert!(peak < 64 * KB && took < Duration::from_secs(2), "{peak} bytes, {took:?}");
    // A header of a million columns: refused at the first one too many.
    let text = format!("t,tau_1,tau_2{}\n", ",t".repeat(MB));
    let (e, peak, _) = measured(|| TorqueSchedule::parse_csv(&text, "h.csv").unwrap_err());
    assert_eq!((e.line, e.column), (Some(1), Some(15)), "{e}");
    assert!(peak < 64 * KB, "{peak} bytes");
}

#[test]
fn text_of_the_file_quoted_in_an_error_is_escaped_and_short() {
    // A field of a million digits, and one that writes terminal escapes.
    let text = format!("t,tau_1,tau_2\n0,{},0\n", "9".repeat(MB) + "x");
    let e = TorqueSchedule::parse_csv(&text, "d.csv").unwrap_err();
    assert!(e.to_string().len() < 200 && e.message.contains(&format!("({} characters)", MB + 1)), "{e}");
    let e = TorqueSchedule::parse_csv("t,tau_1,tau_2\n0,\x1b[2J\x07,0\n", "esc.csv").unwrap_err();
    assert_eq!(e.to_string(), "esc.csv:2:3: column `tau_1`: must be a finite number, found \"\\u{1b}[2J\\u{7}\"");
    let e = TorqueSchedule::parse_csv("t,tau_1,\x1b[31m\n", "hdr.csv").unwrap_err();
    assert!(e.message.starts_with("unknown column \"\\u{1b}[31m\""), "{e}");
    assert!(!e.to_string().chars().any(char::is_control), "{e}");
}

#[test]
fn many_rows_take_memory_in_proportion_to_the_rows() {
    // 200,000 rows: the rows themselves are 24 bytes each (time and two torques).
    let rows = 200_000;
    let mut text = String::from("t,tau_1,tau_2\n");
    for k in 0..rows {
        text += &format!("{k},1,-1\n");
    }
    let (s, peak, _) = measured(|| TorqueSchedule::parse_csv(&text, "r.csv").unwrap());
    assert_eq!(s.len(), rows);
    // Two vectors grown by doubling: at most twice their size, and the copy of a
    // reallocation.
    assert!(peak <= 3 * 24 * rows + 64 * KB, "{peak} bytes for {rows} rows ({} bytes of text)", text.len());
}

#[test]
fn fuzz_angle_history_whose_interpolant_overflows_is_refused_at_the_row() {
    // Angles changing by 1e300 rad within 1e-300 s: the rate (and so the servo's
    // reference) was infinite; now refused at the row.
    let e = AngleHistory::parse_csv("t,theta1,theta2\n0,0,0\n1e-300,1e300,0\n1,0,0\n", "o.csv").unwrap_err();
    assert_eq!((e.line, e.column), (Some(3), Some(1)), "{e}");
    assert!(e.message.contains("is not a finite number") && e.message.contains("overflows"), "{e}");
    // Times a whole f64 range apart: their difference overflows.
    let e = AngleHistory::parse_csv("t,theta1,theta2\n-1e308,0,0\n\n1e308,0,0\n", "w.csv").unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    // Large but representable histories are kept, and their reference is finite.
    let h = AngleHistory::parse_csv("t,theta1,theta2\n0,1e300,0\n1,-1e300,0\n2,1e300,5\n", "big.csv").unwrap();
    let mut c = 0;
    for i in 0..=40 {
        let (th, w) = h.at(i as f64 / 20.0, &mut c);
        assert!(th.iter().chain(&w).all(|v| v.is_finite()), "{th:?} {w:?}");
    }
}

#[test]
fn a_table_file_over_the_limit_is_refused_from_its_size_without_reading_it() {
    let d = dir("big-table");
    let path = d.join("big.csv");
    sparse(&path, MAX_TABLE_BYTES + 1);
    let (e, peak, took) = measured(|| TorqueSchedule::load(&path).unwrap_err());
    assert!(e.message.starts_with("the file is 1.0 GiB (1073741825 bytes), larger than the limit of 1 GiB"), "{e}");
    assert!(e.message.contains("a torque file holds at most 1 GiB"), "{e}");
    assert!(peak < 64 * KB && took < Duration::from_secs(1), "{peak} bytes, {took:?}");
    let e = AngleHistory::load(&path).unwrap_err();
    assert!(e.message.contains("larger than the limit") && e.message.contains("an angle history holds"), "{e}");
    // At the limit exactly it is read (and refused as text: it is all NUL bytes,
    // found in the first piece read, so not read to its end).
    sparse(&path, MAX_TABLE_BYTES);
    let (e, peak, took) = measured(|| TorqueSchedule::load(&path).unwrap_err());
    assert_eq!((e.line, e.column), (Some(1), Some(1)), "{e}");
    assert!(e.message.starts_with("a NUL byte"), "{e}");
    // The buffer is sized from the file's length (its own size), nothing more.
    assert!(peak <= MAX_TABLE_BYTES as usize + MB && took < Duration::from_secs(5), "{peak} bytes, {took:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn dev_zero_is_refused_at_its_first_byte() {
    let path = "/dev/zero";
    let (e, peak, took) = measured(|| TorqueSchedule::load(Path::new(path)).unwrap_err());
    assert_eq!(e.to_string(), format!("{path}:1:1: a NUL byte: this is a binary file, not text: a torque file is a readable UTF-8 text file, CSV with the columns t, tau_1, tau_2"));
    assert!(peak < MB && took < Duration::from_secs(1), "{peak} bytes, {took:?}");
    let e = Scenario::load(path).unwrap_err();
    assert_eq!((e.line, e.column), (Some(1), Some(1)), "{e}");
    let e = SweepFile::load(Path::new(path)).unwrap_err();
    assert_eq!(e.to_string(), format!("{path}:1:1: a NUL byte: this is a binary file, not text: a sweep file is a TOML text file"));
    // Random bytes: refused as not UTF-8 at once.
    let (e, peak, _) = measured(|| TorqueSchedule::load(Path::new("/dev/urandom")).unwrap_err());
    assert!(e.message.contains("not UTF-8 text") || e.message.starts_with("a NUL byte"), "{e}");
    assert!(e.line.is_some() && peak < MB, "{e}: {peak} bytes");
}

#[test]
fn a_pipe_that_never_ends_is_refused_at_the_limit() {
    // A FIFO fed valid rows forever: read up to the limit, then refused.
    let d = dir("fifo");
    let fifo = d.join("rows.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("no mkfifo: skipped");
        return;
    }
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            use std::io::Write;
            let mut w = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
            let _ = w.write_all(b"t,tau_1,tau_2\n");
            // Ends when the reader closes its end (EPIPE).
            for k in 0u64.. {
                if w.write_all(format!("{k},0,0\n").as_bytes()).is_err() {
                    break;
                }
            }
        })
    };
    let limit = MB as u64;
    let (e, peak, took) = measured(|| read_text(&fifo, limit).unwrap_err());
    assert!(matches!(e, ReadError::TooLarge { limit: l, size: None } if l == limit), "{e:?}");
    assert_eq!(e.to_string(), "the file goes on past the limit of 1 MiB (a pipe or a device?)");
    assert!(peak < 3 * MB && took < Duration::from_secs(10), "{peak} bytes, {took:?}");
    writer.join().unwrap();
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn scenario_and_sweep_files_over_their_limits_are_refused_from_their_size() {
    let d = dir("big-files");
    let path = d.join("big.toml");
    sparse(&path, MAX_SCENARIO_BYTES + 1);
    let e = Scenario::load(&path).unwrap_err();
    assert!(e.message.contains("larger than the limit of 16 MiB"), "{e}");
    sparse(&path, MAX_SWEEP_BYTES + 1);
    let e = SweepFile::load(&path).unwrap_err();
    assert!(e.to_string().contains("larger than the limit of 16 MiB: a sweep file is a TOML text file"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `SweepFile::parse` of `body` after a `scenario` line: its error, with the peak
/// memory and time of the parse.
fn sweep_error(body: &str) -> (String, usize, Duration) {
    let text = format!("scenario = \"base.toml\"\n{body}");
    let (e, peak, took) = measured(|| SweepFile::parse(&text, "s.toml").map(|_| ()).unwrap_err());
    (e.to_string(), peak, took)
}

#[test]
fn sweeps_with_absurd_counts_are_refused_from_their_counts() {
    // Twenty axes of ten values: 1e20 runs, refused before anything is built.
    let axes: String = (0..20).map(|i| format!("\"k{i:02}\" = [0,1,2,3,4,5,6,7,8,9]\n")).collect();
    let (e, peak, took) = sweep_error(&format!("[grid]\n{axes}"));
    assert!(e.starts_with(&format!("s.toml: 1e20 grid points: 1e20 runs, more than the {MAX_RUNS} a sweep may have")), "{e}");
    assert!(peak < MB && took < Duration::from_secs(1), "{peak} bytes, {took:?}");
    // A count that would not fit in memory, written in a few bytes.
    let (e, peak, _) =
        sweep_error("samples = 1000000000000000000\nseed = 1\n[sample]\n\"surface.radius\" = { uniform = [0.4, 0.5] }\n");
    assert!(e.contains("1000000000000000000 draws: 1e18 runs, more than the"), "{e}");
    assert!(peak < MB, "{peak} bytes");
    // Grid times draws past the limit, each within it.
    let axis: Vec<String> = (1..=1001).map(|i| format!("{i}")).collect();
    let (e, _, _) = sweep_error(&format!(
        "samples = 1000\nseed = 1\n[grid]\n\"sim.duration\" = [{}]\n[sample]\n\"surface.radius\" = {{ uniform = [0.4, 0.5] }}\n",
        axis.join(", ")
    ));
    assert!(e.starts_with("s.toml: 1001 grid points times 1000 draws: 1001000 runs, more than the"), "{e}");
    // Too many keys, and too many values in all.
    let keys: String = (0..=MAX_KEYS).map(|i| format!("\"k{i}\" = [0]\n")).collect();
    let (e, _, _) = sweep_error(&format!("[grid]\n{keys}"));
    assert!(e.contains(&format!("{} keys to sweep, more than the {MAX_KEYS}", MAX_KEYS + 1)), "{e}");
    let draws: String = (0..20).map(|i| format!("\"k{i}\" = {{ uniform = [0, 1] }}\n")).collect();
    let (e, _, _) = sweep_error(&format!("samples = {}\nseed = 1\n[sample]\n{draws}", MAX_RUNS));
    assert!(e.contains(&format!("{MAX_RUNS} runs of 20 keys: 20000000 values, more than the {MAX_VALUES}")), "{e}");
}

#[test]
fn sweep_draws_that_would_not_be_finite_are_refused() {
    let with = |d: &str| sweep_error(&format!("samples = 3\nseed = 1\n[sample]\n\"surface.radius\" = {d}\n")).0;
    let e = with("{ uniform = [-1e308, 1e308] }");
    assert!(e.starts_with("s.toml:5:32: key `sample.surface.radius.uniform`: high - low = inf overflows"), "{e}");
    let e = with("{ normal = [0, 1e308] }");
    assert!(e.contains("key `sample.surface.radius.normal`: |mean| + 9 std overflows"), "{e}");
    let e = with("{ normal = [1.7976931348623157e308, 1e300] }");
    assert!(e.contains("|mean| + 9 std overflows"), "{e}");
}

#[test]
fn deep_nesting_and_long_keys_in_a_sweep_file_are_refused_with_a_message() {
    // Arrays nested 100,000 deep: the TOML parser's depth limit, not a stack
    // overflow.
    let deep = format!("[grid]\n\"sim.duration\" = {}0{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let (e, _, took) = sweep_error(&deep);
    assert!(e.starts_with("s.toml:"), "{e}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    // Inline tables nested deep, and a dotted key of 100,000 parts.
    let deep = format!("[grid]\nk = [{}1{}]\n", "{a=".repeat(100_000), "}".repeat(100_000));
    assert!(sweep_error(&deep).0.starts_with("s.toml:"));
    let dotted = format!("[grid]\n{} = [1]\n", vec!["a"; 100_000].join("."));
    assert!(sweep_error(&dotted).0.starts_with("s.toml:"));
    // A metric named twice; one quoted with control characters.
    let (e, _, _) = sweep_error("metrics = [\"steps\", \"steps\"]\n[grid]\n\"sim.duration\" = [0.1]\n");
    assert_eq!(e, "s.toml:2:11: key `metrics`: `steps` is named twice: name each metric once");
    let (e, _, _) = sweep_error("metrics = [\"\\u001b[2J\"]\n[grid]\n\"sim.duration\" = [0.1]\n");
    assert!(e.contains("no metric \"\\u{1b}[2J\"") && !e.chars().any(char::is_control), "{e}");
}
