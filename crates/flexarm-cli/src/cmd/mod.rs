//! One module per subcommand. Each has an `Args` (clap) and a `run(&Args)`.

pub mod check;
pub mod compare;
pub mod export;
pub mod fmu;
pub mod linearize;
pub mod modes;
pub mod plot;
pub mod recover;
pub mod remote;
pub mod run;
pub mod sweep;
mod sweep_parquet;

use crate::error::CliError;
use flexarm_core::{Model, Scenario};
use std::path::Path;

/// Reads and validates the scenario at `path` and builds its model.
pub fn load(path: &Path) -> Result<(Scenario, Model), CliError> {
    let scenario = Scenario::load(path)?;
    let model = scenario.model()?;
    Ok((scenario, model))
}
