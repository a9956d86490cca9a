//! Reading back the MCAP log written by `flexarm run`, in either encoding, for
//! `flexarm export` and `flexarm plot`: the reader is `flexarm-log`'s (shared with
//! Python's `flexarm.read_log`); here its errors become bad input.

use crate::error::CliError;
use std::path::Path;

pub use flexarm_log::LogFile;

/// Reads the log at `path`. A missing or unreadable file, a file that is not MCAP
/// and an MCAP file that is not a flexarm log are bad input ([`CliError::Input`],
/// naming the file).
pub fn read(path: &Path) -> Result<LogFile, CliError> {
    flexarm_log::read(path).map_err(|e| CliError::Input(e.to_string()))
}
