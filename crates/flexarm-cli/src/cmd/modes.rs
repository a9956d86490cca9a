//! `flexarm modes SCENARIO [--json]`: eigenvalues beta*l and natural frequencies of
//! link 2's eigenproblem, per mode (see `flexarm_core::beam`).

use crate::error::CliError;
use crate::output::{self, sig, Table};
use flexarm_core::beam::Boundary;
use flexarm_core::Model;
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::PathBuf;

/// Arguments of `flexarm modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Print `{"modes": [{"index", "beta_l", "omega_rad_s", "hz"}, ...]}` on stdout
    /// instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One mode as `--json` prints it.
#[derive(Debug, Serialize)]
struct ModeRow {
    /// Mode number, from 1.
    index: usize,
    /// Dimensionless eigenvalue beta*l.
    beta_l: f64,
    /// Natural frequency, rad/s.
    omega_rad_s: f64,
    /// Natural frequency, Hz.
    hz: f64,
}

/// The `--json` document.
#[derive(Debug, Serialize)]
struct ModesJson {
    modes: Vec<ModeRow>,
}

fn rows(model: &Model) -> Vec<ModeRow> {
    model
        .beam
        .modes
        .iter()
        .enumerate()
        .map(|(j, m)| ModeRow { index: j + 1, beta_l: m.beta_l, omega_rad_s: m.omega, hz: m.omega / TAU })
        .collect()
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let (scenario, model) = super::load(&args.scenario)?;
    let rows = rows(&model);
    if args.json {
        return output::print_json(&ModesJson { modes: rows });
    }

    let b = &model.params.link2;
    let boundary = match b.boundary {
        Boundary::ClampedMass if b.tip_inertia != 0.0 => {
            format!("{}: tip mass {} kg and tip inertia {} kg m^2 in the eigenproblem", b.boundary.name(), b.tip_mass, b.tip_inertia)
        }
        Boundary::ClampedMass => format!("{}: tip mass {} kg in the eigenproblem", b.boundary.name(), b.tip_mass),
        Boundary::ClampedFree => {
            format!(
                "{}: tip mass {} kg left out of the eigenproblem (kept in the dynamics)",
                b.boundary.name(),
                b.tip_mass
            )
        }
    };
    let mut table = Table::new(&["mode", "beta*l", "omega (rad/s)", "f (Hz)"]);
    for r in &rows {
        table.row(vec![r.index.to_string(), sig(r.beta_l, 7), sig(r.omega_rad_s, 7), sig(r.hz, 7)]);
    }
    let mut text = format!(
        "{}: link 2, {} mode{}, boundary {boundary}\n",
        scenario.file.name,
        rows.len(),
        if rows.len() == 1 { "" } else { "s" }
    );
    text.push_str(&table.render(2));
    output::print(&text)
}
