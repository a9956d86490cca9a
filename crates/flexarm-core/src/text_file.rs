//! Reading the text files flexarm is given (scenarios, torque and angle files,
//! sweep files) within bounds, whatever the file holds:
//!
//! - **Size.** A regular file larger than the limit is refused from its size,
//!   before anything is read; anything else (a pipe, a device such as
//!   `/dev/zero`) is read up to the limit and refused past it. So a read takes at
//!   most `limit` bytes of memory and the time to read them, and never allocates
//!   more than the file holds.
//! - **UTF-8** is checked as the bytes arrive, and a **NUL byte** (a binary file,
//!   or `/dev/zero`) is refused at once: neither waits for the whole file. Both
//!   errors say where (1-based line, and character column counted as the parsers
//!   count them).
//!
//! The limits of each kind of file are the constants below (docs/reliability.md,
//! "Hostile files").

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Largest scenario file, bytes (16 MiB: the examples are 1 to 3 kB; a
/// state-space controller's matrices of 100 x 100 entries are about 200 kB).
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// Largest torque or angle file, bytes (1 GiB): about 20 million rows as
/// `--record-torques` writes them, a run of 5.5 hours at 1 kHz. Held in memory
/// with its rows (24 bytes a row), so a file at the limit takes at most about
/// 5 GiB, and the rows `--record-torques` writes about 1.5 GiB.
pub const MAX_TABLE_BYTES: u64 = 1 << 30;

/// Largest sweep file (`flexarm sweep`), bytes (16 MiB).
pub const MAX_SWEEP_BYTES: u64 = 16 << 20;

/// Why a text file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The file cannot be opened or read (missing, a directory, no permission).
    Io(std::io::Error),
    /// The file is larger than `limit` bytes; `size` is its size when known (a
    /// regular file), `None` when it was read past the limit (a pipe, a device).
    TooLarge {
        /// The limit, bytes.
        limit: u64,
        /// The file's size, bytes, if known.
        size: Option<u64>,
    },
    /// A byte sequence that is not UTF-8, at 1-based `line` and character `column`.
    NotUtf8 {
        /// 1-based line.
        line: usize,
        /// 1-based character column of the first invalid byte.
        column: usize,
        /// The first invalid byte.
        byte: u8,
    },
    /// A NUL byte at 1-based `line` and character `column`: no text file holds one.
    Nul {
        /// 1-based line.
        line: usize,
        /// 1-based character column.
        column: usize,
    },
}

impl ReadError {
    /// The 1-based (line, column) of a UTF-8 or NUL error.
    pub fn location(&self) -> Option<(usize, usize)> {
        match *self {
            ReadError::NotUtf8 { line, column, .. } | ReadError::Nul { line, column } => Some((line, column)),
            _ => None,
        }
    }
}

impl fmt::Display for ReadError {
    /// Without the location (the callers put it in front, `FILE:LINE:COL: `).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "cannot read the file: {e}"),
            ReadError::TooLarge { limit, size: Some(size) } => {
                write!(f, "the file is {}, larger than the limit of {}", bytes(*size), bytes(*limit))
            }
            ReadError::TooLarge { limit, size: None } => {
                write!(f, "the file goes on past the limit of {} (a pipe or a device?)", bytes(*limit))
            }
            ReadError::NotUtf8 { byte, .. } => write!(f, "not UTF-8 text: byte 0x{byte:02x}"),
            ReadError::Nul { .. } => f.write_str("a NUL byte: this is a binary file, not text"),
        }
    }
}

impl std::error::Error for ReadError {}

/// `1 GiB`, `1.5 MiB (1572864 bytes)`, `100 bytes`: a size for messages.
fn bytes(n: u64) -> String {
    const UNITS: [(u64, &str); 3] = [(1 << 30, "GiB"), (1 << 20, "MiB"), (1 << 10, "KiB")];
    match UNITS.iter().find(|(unit, _)| n >= *unit) {
        Some((unit, name)) if n.is_multiple_of(*unit) => format!("{} {name}", n / unit),
        Some((unit, name)) => format!("{:.1} {name} ({n} bytes)", n as f64 / *unit as f64),
        None => format!("{n} bytes"),
    }
}

/// Bytes read at a time: the NUL and UTF-8 checks look at each piece as it comes.
const PIECE: usize = 64 << 10;

/// Reads the text file at `path`, at most `limit` bytes, checking UTF-8 and
/// refusing NUL bytes as it reads (module doc).
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    let mut file = std::fs::File::open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if meta.is_file() && meta.len() > limit {
        return Err(ReadError::TooLarge { limit, size: Some(meta.len()) });
    }
    // A regular file's own size bounds the buffer; other files grow it as they go.
    let expected = if meta.is_file() { meta.len() as usize } else { PIECE };
    let mut buf: Vec<u8> = Vec::with_capacity(expected.saturating_add(1));
    // buf[..checked] is valid UTF-8 without NUL bytes.
    let mut checked = 0;
    let mut reader = (&mut file).take(limit.saturating_add(1));
    // Read into a piece, then appended: `buf` grows only by what was read.
    let mut piece = vec![0; PIECE];
    loop {
        let n = match reader.read(&mut piece) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(ReadError::Io(e)),
        };
        if buf.len() as u64 + n as u64 > limit {
            return Err(ReadError::TooLarge { limit, size: None });
        }
        buf.extend_from_slice(&piece[..n]);
        checked = check(&buf, checked, n == 0)?;
        if n == 0 {
            break;
        }
    }
    buf.shrink_to_fit();
    String::from_utf8(buf).map_err(|e| {
        // `check` has validated every byte: not reached, but an error all the same.
        let at = e.utf8_error().valid_up_to();
        let (line, column) = line_col(&e.as_bytes()[..at]);
        ReadError::NotUtf8 { line, column, byte: e.as_bytes()[at] }
    })
}

/// Checks `buf[from..]` for NUL bytes and UTF-8, returning how far it is valid; a
/// character cut at the end of `buf` waits for the next piece unless `end`.
fn check(buf: &[u8], from: usize, end: bool) -> Result<usize, ReadError> {
    let (valid, invalid) = match std::str::from_utf8(&buf[from..]) {
        Ok(_) => (buf.len(), None),
        Err(e) => (from + e.valid_up_to(), e.error_len().map(|_| from + e.valid_up_to())),
    };
    if let Some(nul) = buf[from..valid].iter().position(|&b| b == 0) {
        let (line, column) = line_col(&buf[..from + nul]);
        return Err(ReadError::Nul { line, column });
    }
    // An invalid sequence, or a character cut by the end of the file.
    if let Some(at) = invalid.or((end && valid < buf.len()).then_some(valid)) {
        let (line, column) = line_col(&buf[..at]);
        return Err(ReadError::NotUtf8 { line, column, byte: buf[at] });
    }
    Ok(valid)
}

/// 1-based line and character column just after `before` (valid UTF-8).
fn line_col(before: &[u8]) -> (usize, usize) {
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let last = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let column = std::str::from_utf8(&before[last..]).map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn temp(name: &str, content: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("flexarm-text-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::File::create(&path).unwrap().write_all(content).unwrap();
        path
    }

    #[test]
    fn reads_text_and_locates_bad_bytes() {
        let p = temp("ok.txt", "t,é\n1,2\n".as_bytes());
        assert_eq!(read_text(&p, 100).unwrap(), "t,é\n1,2\n");
        let p = temp("bad.txt", b"ab\n\xc3\xa9x\xff\n");
        let e = read_text(&p, 100).unwrap_err();
        assert!(matches!(e, ReadError::NotUtf8 { line: 2, column: 3, byte: 0xff }), "{e:?}");
        assert_eq!(e.to_string(), "not UTF-8 text: byte 0xff");
        let p = temp("nul.txt", b"ab\ncd\0");
        let e = read_text(&p, 100).unwrap_err();
        assert!(matches!(e, ReadError::Nul { line: 2, column: 3 }), "{e:?}");
        // A character cut by the end of the file.
        let p = temp("cut.txt", b"ab\xc3");
        assert!(matches!(read_text(&p, 100).unwrap_err(), ReadError::NotUtf8 { line: 1, column: 3, byte: 0xc3 }));
    }

    #[test]
    fn a_character_across_two_pieces_is_read_whole() {
        let mut text = vec![b'a'; PIECE - 1];
        text.extend("é\n".as_bytes());
        let p = temp("across.txt", &text);
        assert_eq!(read_text(&p, 1 << 20).unwrap().len(), text.len());
    }

    #[test]
    fn the_limit_is_checked_from_the_size_and_while_reading() {
        let p = temp("big.txt", &[b'x'; 101]);
        let e = read_text(&p, 100).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { limit: 100, size: Some(101) }), "{e:?}");
        assert_eq!(e.to_string(), "the file is 101 bytes, larger than the limit of 100 bytes");
        assert!(read_text(&p, 101).is_ok());
        // /dev/zero: refused at its first piece (NUL), not read to the limit.
        let e = read_text(Path::new("/dev/zero"), MAX_TABLE_BYTES).unwrap_err();
        assert!(matches!(e, ReadError::Nul { line: 1, column: 1 }), "{e:?}");
        let e = read_text(Path::new("/nonexistent/x.csv"), 100).unwrap_err();
        assert!(e.to_string().starts_with("cannot read the file: "), "{e}");
        assert_eq!(bytes(1 << 30), "1 GiB");
        assert_eq!(bytes(3 << 19), "1.5 MiB (1572864 bytes)");
    }
}
