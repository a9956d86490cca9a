//! Helpers shared by the CLI's integration tests: the examples, running the binary in
//! a directory, temporary directories, edited copies of examples, CSV and PNG
//! reading.
#![allow(dead_code)] // each test file uses a part

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The repository's `examples/` folder.
pub fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

pub fn example(name: &str) -> PathBuf {
    examples().join(name)
}

/// Every `examples/*.toml`, sorted.
pub fn example_scenarios() -> Vec<PathBuf> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(examples())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    names
}

/// Runs `flexarm ARGS` in `dir` with `RUST_BACKTRACE=1`, as this environment sets it.
pub fn flexarm_in<S: AsRef<std::ffi::OsStr>>(dir: &Path, args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("the flexarm binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts exit status 2 and one `error:` line naming all of `needles`, no panic.
pub fn assert_input_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.starts_with("error: ") && err.lines().count() == 1, "{err}");
    assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
}

/// An empty directory under the temporary directory, unique to this process and
/// call, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("flexarm-cli-test-{}-{n}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Self(path)
    }
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    pub fn entries(&self) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(&self.0).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `text` with the one line starting with `old` replaced by `new` (the line must
/// exist exactly once, so that a changed example fails loudly here).
pub fn replace_line(text: &str, old: &str, new: &str) -> String {
    let hits = text.lines().filter(|l| l.trim_start().starts_with(old)).count();
    assert_eq!(hits, 1, "expected one line starting with {old:?}");
    text.lines()
        .map(|l| if l.trim_start().starts_with(old) { new.to_string() } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// The example's text with each line starting with `old` replaced by `new`.
pub fn example_with(name: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(example(name)).unwrap();
    for (old, new) in edits {
        text = replace_line(&text, old, new);
    }
    text
}

/// Scenario `text` with `sim.duration` set to `duration` s: the `duration =` line
/// replaced, or one added to `[sim]` (or a `[sim]` table added).
pub fn with_duration(text: &str, duration: f64) -> String {
    let line = format!("duration = {duration:?}");
    let mut out = Vec::new();
    let (mut in_sim, mut done) = (false, false);
    for l in text.lines() {
        let trimmed = l.trim_start();
        if trimmed.starts_with('[') {
            in_sim = trimmed.starts_with("[sim]");
            out.push(l.to_string());
            if in_sim {
                out.push(line.clone());
                done = true;
            }
            continue;
        }
        if in_sim && trimmed.starts_with("duration") {
            continue;
        }
        out.push(l.to_string());
    }
    let mut text = out.join("\n") + "\n";
    if !done {
        text.push_str(&format!("\n[sim]\n{line}\n"));
    }
    text
}

/// The CSV of `export`: header and rows of cells as text.
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().expect("a header").split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            let row: Vec<String> = l.split(',').map(String::from).collect();
            assert_eq!(row.len(), header.len(), "row {l:?}");
            row
        })
        .collect();
    (header, rows)
}

pub fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// A CSV cell as a number (an empty or non-numeric cell fails the test).
pub fn number(cell: &str) -> f64 {
    cell.parse::<f64>().unwrap_or_else(|_| panic!("cell {cell:?} is not a number"))
}

/// Width and height of a PNG file from its IHDR chunk; fails the test if `bytes`
/// is not a PNG.
pub fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() > 24 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR", "the first chunk is IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}
