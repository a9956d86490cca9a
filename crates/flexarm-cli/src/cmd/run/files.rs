//! The files `flexarm run` writes besides the summary: where the log goes (the
//! `.partial` file renamed at the end, or memory copied to a non-seekable output)
//! and the `--record-torques` file.

use crate::error::CliError;
use flexarm_core::control::external::TorqueSchedule;
use flexarm_core::Scenario;
use std::fs::File;
use std::io::{self, BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::Args;

/// The `--record-torques` file: written to `FILE.partial` as the run goes and
/// renamed when the run ends (finished, failed or interrupted), like the log. A
/// recorder dropped without [`TorqueRecorder::finish`] (the log could not be
/// created or written) removes its partial file: bad input leaves nothing behind.
pub(super) struct TorqueRecorder {
    path: PathBuf,
    partial: PathBuf,
    out: BufWriter<File>,
    error: Option<io::Error>,
    finished: bool,
    /// One row's text (kept, so that writing a row allocates nothing).
    line: String,
}

impl TorqueRecorder {
    pub(super) fn create(path: &Path, force: bool) -> Result<Self, CliError> {
        if path.exists() && !force {
            return Err(CliError::Input(format!(
                "{}: the torque file exists already; pass --force to overwrite it",
                path.display()
            )));
        }
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = File::create(&partial)
            .map_err(|e| CliError::Input(format!("{}: cannot create the torque file: {e}", partial.display())))?;
        let mut out = BufWriter::new(file);
        let error = writeln!(out, "t,tau_1,tau_2").err();
        Ok(Self { path: path.to_path_buf(), partial, out, error, finished: false, line: String::with_capacity(80) })
    }

    /// One period's torques, held from `t` (s); numbers in their shortest
    /// round-trip form (the core's torque-file writer), so that the file replays
    /// bit for bit.
    pub(super) fn push(&mut self, t: f64, tau: [f64; 2]) {
        if self.error.is_none() {
            self.line.clear();
            // Writing to a String cannot fail.
            let _ = TorqueSchedule::write_row(&mut self.line, t, tau);
            self.error = self.out.write_all(self.line.as_bytes()).err();
        }
    }

    pub(super) fn finish(mut self) -> Result<(), CliError> {
        self.finished = true;
        let flushed = self.out.flush();
        if let Some(e) = self.error.take().or(flushed.err()) {
            let _ = std::fs::remove_file(&self.partial);
            return Err(CliError::Output(io::Error::other(format!("{}: {e}", self.partial.display()))));
        }
        std::fs::rename(&self.partial, &self.path).map_err(|e| {
            CliError::Output(io::Error::other(format!(
                "cannot rename {} to {}: {e}",
                self.partial.display(),
                self.path.display()
            )))
        })
    }
}

impl Drop for TorqueRecorder {
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// What the log is written to: a (buffered) regular file, or memory copied to a
/// non-seekable output at the end.
pub(super) enum Sink {
    File(BufWriter<File>),
    Memory(File, Cursor<Vec<u8>>),
}

impl Sink {
    /// Flushes the file, or copies the memory to the output.
    pub(super) fn close(self) -> io::Result<()> {
        match self {
            Sink::File(w) => w.into_inner().map_err(|e| e.into_error()).map(drop),
            Sink::Memory(mut f, c) => f.write_all(c.get_ref()).and_then(|()| f.flush()),
        }
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Sink::File(w) => w.write(buf),
            Sink::Memory(_, c) => c.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self {
            Sink::File(w) => w.flush(),
            Sink::Memory(..) => Ok(()),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        match self {
            Sink::File(w) => w.seek(pos),
            Sink::Memory(_, c) => c.seek(pos),
        }
    }
}

/// Where the log goes: the final path, and the `.partial` file written first when
/// the final path is (to be) a regular file.
pub(super) struct Target {
    pub(super) path: PathBuf,
    pub(super) partial: Option<PathBuf>,
}

impl Target {
    /// The output path of `args`, checked against overwriting.
    pub(super) fn choose(args: &Args, scenario: &Scenario) -> Result<Self, CliError> {
        let path = match &args.output {
            Some(p) => p.clone(),
            None => {
                // The name becomes a file name in the current directory.
                let name: String = scenario
                    .file
                    .name
                    .chars()
                    .map(|c| if std::path::is_separator(c) || c == '\0' { '_' } else { c })
                    .collect();
                PathBuf::from(format!("{name}.mcap"))
            }
        };
        match std::fs::metadata(&path) {
            // A device or pipe (`-o /dev/null`): written in place, nothing overwritten.
            Ok(m) if !m.is_file() => Ok(Self { path, partial: None }),
            Ok(_) if !args.force => Err(CliError::Input(format!(
                "{}: the log exists already; pass --force to overwrite it, or choose another with -o",
                path.display()
            ))),
            _ => {
                let mut partial = path.clone().into_os_string();
                partial.push(".partial");
                Ok(Self { path, partial: Some(PathBuf::from(partial)) })
            }
        }
    }

    /// The file written while the run goes on.
    pub(super) fn write_path(&self) -> &Path {
        self.partial.as_deref().unwrap_or(&self.path)
    }

    /// Moves the closed log to its final name.
    pub(super) fn commit(&self) -> Result<(), CliError> {
        if let Some(partial) = &self.partial {
            std::fs::rename(partial, &self.path).map_err(|e| {
                CliError::Output(io::Error::other(format!(
                    "cannot rename {} to {}: {e}",
                    partial.display(),
                    self.path.display()
                )))
            })?;
        }
        Ok(())
    }

    /// Removes the partial file after a write error (the log is unusable then) and
    /// passes the error on.
    pub(super) fn abandon(&self, e: CliError) -> CliError {
        if let Some(partial) = &self.partial {
            let _ = std::fs::remove_file(partial);
        }
        e
    }
}

