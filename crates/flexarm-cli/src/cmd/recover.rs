//! `flexarm recover LOG.mcap.partial [-o LOG.mcap] [--force]`: the log of a run
//! that was killed (or any log that ends early: cut short, its summary or last
//! chunk missing) written as a closed, indexed log, which every reader takes
//! (`flexarm_log::recover`; docs/reliability.md, "Recovering a killed run").
//!
//! The output defaults to the input without its `.partial`; an existing output is
//! never overwritten without `--force`. It is written to `OUTPUT.recovering` and
//! renamed when complete. Exit status 2 for bad input: an unreadable input, one
//! that is no flexarm log, is damaged, or is closed already (nothing to recover).

use crate::error::CliError;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Arguments of `flexarm recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The log that ends early (`LOG.mcap.partial`, left by a killed `flexarm run`).
    pub log: PathBuf,
    /// The closed log to write [default: the input without `.partial`].
    #[arg(short = 'o', long = "output", value_name = "LOG.mcap")]
    pub output: Option<PathBuf>,
    /// Overwrite the output if it exists.
    #[arg(long)]
    pub force: bool,
}

/// `path` with `suffix` appended.
fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(suffix);
    PathBuf::from(p)
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let input = &args.log;
    let output = match &args.output {
        Some(o) => o.clone(),
        None => match input.to_str().and_then(|s| s.strip_suffix(".partial")) {
            Some(stem) if !stem.is_empty() => PathBuf::from(stem),
            _ => {
                return Err(CliError::Input(format!(
                    "{}: name the closed log to write with -o LOG.mcap (the default drops a `.partial` suffix, which this name has not)",
                    input.display()
                )))
            }
        },
    };
    if output == *input {
        return Err(CliError::Input(format!("-o {}: the output would overwrite the log it recovers", output.display())));
    }
    if output.exists() && !args.force {
        return Err(CliError::Input(format!(
            "{}: the output exists already; pass --force to overwrite it, or choose another with -o",
            output.display()
        )));
    }
    let bytes = std::fs::read(input).map_err(|e| CliError::Input(format!("{}: cannot read the log: {e}", input.display())))?;

    // Written beside the output, renamed when closed: a recovery that fails leaves
    // nothing at the output's name.
    let temp = with_suffix(&output, ".recovering");
    let file = File::create(&temp).map_err(|e| CliError::Input(format!("{}: cannot create the output: {e}", temp.display())))?;
    let result = flexarm_log::recover::recover(&bytes, &input.display().to_string(), BufWriter::new(file));
    let recovered = match result {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_file(&temp);
            return Err(match e {
                flexarm_log::LogError::Invalid(m) => CliError::Input(m),
                flexarm_log::LogError::Io { message, .. } => CliError::Output(io::Error::other(message)),
            });
        }
    };
    std::fs::rename(&temp, &output).map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        CliError::Output(io::Error::other(format!("cannot rename {} to {}: {e}", temp.display(), output.display())))
    })?;
    let size = std::fs::metadata(&output).map(|m| m.len()).unwrap_or(0);
    let mut out = io::stdout().lock();
    writeln!(out, "{}: {}", input.display(), recovered.recovery.message())?;
    writeln!(out, "wrote {} ({size} bytes, {} messages): closed, with its summary and indexes", output.display(), recovered.messages)?;
    Ok(())
}
