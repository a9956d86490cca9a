//! Reading back the MCAP log written by `flexarm run`, in either encoding, for
//! `flexarm export` and `flexarm plot`: the reader is `flexarm-log`'s (shared with
//! Python's `flexarm.read_log`); here its errors become bad input, and a log that
//! ends early (a killed run's `.partial` file) is read up to its last complete
//! record with a warning on stderr.

use crate::error::CliError;
use std::io::Write;
use std::path::Path;

pub use flexarm_log::LogFile;

/// Reads the log at `path`. A missing or unreadable file, a file that is not MCAP,
/// a damaged one and an MCAP file that is not a flexarm log are bad input
/// ([`CliError::Input`], naming the file). A log that ends early is read as far as
/// it goes, and `warning: FILE: recovered ... s of the ... s the scenario asked
/// for; the log was not closed: ...` goes to stderr.
pub fn read(path: &Path) -> Result<LogFile, CliError> {
    let file = flexarm_log::read(path).map_err(|e| CliError::Input(e.to_string()))?;
    if let Some(r) = &file.recovery {
        let _ = writeln!(
            std::io::stderr(),
            "warning: {}: {} (`flexarm recover {}` writes it as a closed log)",
            path.display(),
            r.message(),
            path.display()
        );
    }
    Ok(file)
}
