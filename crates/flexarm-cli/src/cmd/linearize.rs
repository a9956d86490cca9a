//! `flexarm linearize SCENARIO [--at T] [--json]`: the scenario's closed loop
//! linearised over one control period at time T (`flexarm_core::analysis::
//! sampled_map`): the map's multipliers, their moduli, and the equivalent
//! continuous-time rates, frequencies and damping ratios. With
//! `controller.kind = "none"` (no law, no periods): the open-loop plant's
//! continuous-time `A, B, C, D` at the state reached at T
//! (`flexarm_core::analysis::linearize`), free motion only.

use crate::error::CliError;
use crate::output::{self, sig, Table};
use flexarm_core::analysis::{self, Linearization, SampledMap};
use flexarm_core::sim::{ContactMode, Simulator};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `flexarm linearize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Time at which to linearise, s: the run goes to the first control period
    /// starting at or after it (0 <= T < sim.duration; default 0, the initial state).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub at: f64,
    /// Print the map as JSON on stdout (state names, operating point, matrix rows,
    /// multipliers) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One multiplier as `--json` prints it (null for the infinite rate of a
/// multiplier 0).
#[derive(Debug, Serialize)]
struct MultiplierJson {
    re: f64,
    im: f64,
    modulus: f64,
    rate_re: f64,
    rate_im: f64,
    frequency_hz: f64,
    damping_ratio: f64,
}

/// The `--json` document.
#[derive(Debug, Serialize)]
struct MapJson<'a> {
    scenario: &'a str,
    controller: &'a str,
    t: f64,
    period: f64,
    contact: &'static str,
    eliminated: Option<&'static str>,
    names: &'a [String],
    x: &'a [f64],
    matrix: Vec<&'a [f64]>,
    multipliers: Vec<MultiplierJson>,
    frozen: &'a [String],
    spectral_radius: f64,
    stable: bool,
}

fn contact_name(mode: ContactMode) -> &'static str {
    match mode {
        ContactMode::Free => "free",
        ContactMode::Rigid => "rigid",
        ContactMode::Compliant => "compliant",
    }
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let (scenario, _) = super::load(&args.scenario)?;
    let duration = scenario.file.sim.duration;
    if !(args.at.is_finite() && args.at >= 0.0 && args.at < duration) {
        return Err(CliError::Input(format!(
            "{}: --at must be a time in 0 <= T < sim.duration = {duration} s, got {}",
            args.scenario.display(),
            args.at
        )));
    }
    let mut sim = Simulator::new(&scenario)?;
    if sim.free_running() {
        return run_open_loop(args, &scenario.file.name, sim);
    }
    while sim.t() < args.at - 1e-9 * sim.period() && !sim.finished() {
        sim.step().map_err(|e| {
            CliError::Simulation(format!("{}: the run failed before --at {} s: {e}", args.scenario.display(), args.at))
        })?;
    }
    if sim.finished() {
        return Err(CliError::Input(format!(
            "{}: no control period starts at or after --at {} s before the run's end ({duration} s)",
            args.scenario.display(),
            args.at
        )));
    }
    let map = analysis::sampled_map(&sim)
        .map_err(|e| CliError::Simulation(format!("{}: {e}", args.scenario.display())))?;
    let controller = scenario.experiment.controller.kind.name();
    if args.json {
        return print_json(&scenario.file.name, controller, &map);
    }
    output::print(&render(&scenario.file.name, controller, &map))
}

fn print_json(name: &str, controller: &str, map: &SampledMap) -> Result<(), CliError> {
    let n = map.names.len();
    let multipliers = map
        .modes()
        .iter()
        .map(|m| MultiplierJson {
            re: m.multiplier.0,
            im: m.multiplier.1,
            modulus: m.modulus,
            rate_re: m.rate.0,
            rate_im: m.rate.1,
            frequency_hz: m.frequency_hz,
            damping_ratio: m.damping_ratio,
        })
        .collect();
    let rho = map.spectral_radius();
    output::print_json(&MapJson {
        scenario: name,
        controller,
        t: map.t,
        period: map.period,
        contact: contact_name(map.mode),
        eliminated: map.eliminated.map(|k| if k == 0 { "theta1" } else { "theta2" }),
        names: &map.names,
        x: &map.x,
        matrix: map.matrix.chunks(n).collect(),
        multipliers,
        frozen: &map.frozen,
        spectral_radius: rho,
        stable: rho < 1.0,
    })
}

fn render(name: &str, controller: &str, map: &SampledMap) -> String {
    let rho = map.spectral_radius();
    let mut text = format!(
        "{name}: the {controller} loop over one period ({} s) at t = {} s, contact {}{}\n",
        sig(map.period, 4),
        sig(map.t, 7),
        contact_name(map.mode),
        match map.eliminated {
            Some(k) => format!(" (theta{} eliminated by the constraint)", k + 1),
            None => String::new(),
        }
    );
    text.push_str(&format!("state ({}): {}\n", map.names.len(), map.names.join(", ")));
    if !map.frozen.is_empty() {
        text.push_str(&format!("frozen (multiplier 1, acting on nothing): {}\n", map.frozen.join(", ")));
    }
    text.push_str(&format!(
        "spectral radius {}: {}\n\n",
        sig(rho, 9),
        if rho < 1.0 { "every multiplier inside the unit circle (locally stable)" } else { "a multiplier on or outside the unit circle (not asymptotically stable)" }
    ));
    let mut table = Table::new(&["|mu|", "mu", "lambda = ln(mu)/T (1/s)", "f (Hz)", "zeta"]);
    for m in map.modes().iter().filter(|m| m.multiplier.1 >= 0.0) {
        let pair = if m.multiplier.1 > 0.0 { " (pair)" } else { "" };
        let complex = |re: f64, im: f64| {
            if im == 0.0 {
                sig(re, 6)
            } else {
                format!("{} {} {}i", sig(re, 6), if im < 0.0 { "-" } else { "+" }, sig(im.abs(), 6))
            }
        };
        let (rate, f, zeta) = if m.modulus > 0.0 {
            (complex(m.rate.0, m.rate.1), sig(m.frequency_hz, 5), sig(m.damping_ratio, 4))
        } else {
            ("-inf".to_string(), "-".to_string(), "-".to_string())
        };
        table.row(vec![sig(m.modulus, 7), format!("{}{pair}", complex(m.multiplier.0, m.multiplier.1)), rate, f, zeta]);
    }
    text.push_str(&table.render(2));
    text
}

/// One eigenvalue as `--json` prints it.
#[derive(Debug, Serialize)]
struct EigenJson {
    re: f64,
    im: f64,
}

/// One oscillatory pair as `--json` prints it.
#[derive(Debug, Serialize)]
struct PairJson {
    re: f64,
    im: f64,
    frequency_hz: f64,
    damped_frequency_hz: f64,
    damping_ratio: f64,
}

/// The `--json` document of the open-loop plant.
#[derive(Debug, Serialize)]
struct PlantJson<'a> {
    scenario: &'a str,
    controller: &'static str,
    kind: &'static str,
    t: f64,
    contact: &'static str,
    states: &'a [String],
    inputs: [&'static str; 2],
    outputs: &'a [String],
    /// In rigid contact: the joint angle eliminated on the constraint manifold.
    eliminated: Option<&'static str>,
    x: &'a [f64],
    tau: [f64; 2],
    a: Vec<&'a [f64]>,
    b: Vec<&'a [f64]>,
    c: Vec<&'a [f64]>,
    d: Vec<&'a [f64]>,
    eigenvalues: Vec<EigenJson>,
    oscillatory: Vec<PairJson>,
}

/// `controller.kind = "none"`: the open-loop plant at the first integrator step
/// ending at or after T, in free motion.
fn run_open_loop(args: &Args, name: &str, mut sim: Simulator) -> Result<(), CliError> {
    while sim.t() < args.at && !sim.finished() {
        sim.step().map_err(|e| {
            CliError::Simulation(format!("{}: the run failed before --at {} s: {e}", args.scenario.display(), args.at))
        })?;
    }
    let mode = sim.plant().mode;
    let lin = analysis::linearize_at(&mut sim).map_err(|e| CliError::Simulation(format!("{}: {e}", args.scenario.display())))?;
    if args.json {
        let nx = lin.states();
        return output::print_json(&PlantJson {
            scenario: name,
            controller: "none",
            kind: "continuous",
            t: sim.t(),
            contact: contact_name(mode),
            states: &lin.names,
            inputs: ["tau1", "tau2"],
            outputs: &lin.outputs,
            eliminated: lin.eliminated.map(|k| ["theta1", "theta2"][k]),
            x: &lin.x,
            tau: lin.tau,
            a: lin.a.chunks(nx).collect(),
            b: lin.b.chunks(2).collect(),
            c: lin.c.chunks(nx).collect(),
            d: lin.d.chunks(2).collect(),
            eigenvalues: lin.eigenvalues.iter().map(|&(re, im)| EigenJson { re, im }).collect(),
            oscillatory: lin
                .oscillatory
                .iter()
                .map(|o| PairJson {
                    re: o.eigenvalue.0,
                    im: o.eigenvalue.1,
                    frequency_hz: o.frequency_hz,
                    damped_frequency_hz: o.damped_frequency_hz,
                    damping_ratio: o.damping_ratio,
                })
                .collect(),
        });
    }
    output::print(&render_plant(name, sim.t(), contact_name(mode), &lin))
}

fn render_plant(name: &str, t: f64, contact: &str, lin: &Linearization) -> String {
    let manifold = match lin.eliminated {
        Some(k) => format!(
            " contact, on the constraint manifold (g = 0, g_dot = 0; {} eliminated)",
            ["theta1", "theta2"][k]
        ),
        None if contact == "free" => " motion".to_string(),
        None => " contact".to_string(),
    };
    let mut text = format!(
        "{name}: the open-loop plant (controller.kind = \"none\") linearised at t = {} s, {contact}{manifold}\n\
         x_dot = A x + B tau, y = C x + D tau: state ({}): {}\n\
         outputs: {}\n\n",
        sig(t, 7),
        lin.states(),
        lin.names.join(", "),
        lin.outputs.join(", ")
    );
    let mut table = Table::new(&["pair", "lambda (1/s)", "f (Hz)", "f damped (Hz)", "zeta"]);
    for (k, o) in lin.oscillatory.iter().enumerate() {
        table.row(vec![
            (k + 1).to_string(),
            format!("{} +- {}i", sig(o.eigenvalue.0, 6), sig(o.eigenvalue.1, 6)),
            sig(o.frequency_hz, 7),
            sig(o.damped_frequency_hz, 7),
            sig(o.damping_ratio, 4),
        ]);
    }
    text.push_str(&table.render(2));
    let rest = lin.eigenvalues.len() - 2 * lin.oscillatory.len();
    text.push_str(&format!(
        "\n{rest} further eigenvalues (real, or near 0: the joints' rigid-body motion without torque); `--json` gives A, B, C, D\n"
    ));
    text
}
