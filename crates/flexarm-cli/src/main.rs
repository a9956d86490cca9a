//! `flexarm`: the command line of the flexible two-link arm simulator.
//!
//! One module per command under [`cmd`]; [`output`] renders tables and JSON;
//! [`error`] maps every failure to a message and an exit status (README.md,
//! "Command line"): 0 success, 2 bad input, 1 a failure after the input was accepted,
//! 130 / 143 a run interrupted by SIGINT / SIGTERM (its log closed, see [`interrupt`]).
//! Errors print as `error: <message>` on stderr, never as a panic or a backtrace,
//! whatever `RUST_BACKTRACE` says.

mod cmd;
mod error;
mod interrupt;
#[cfg(feature = "live")]
mod live;
mod log_file;
mod output;

use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

/// Simulator of a flexible two-link robot arm in contact with a surface
/// (Choi, Lee and Thompson 1998).
#[derive(Debug, Parser)]
#[command(name = "flexarm", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a scenario file and its physics (reachability, singularities, step size)
    /// without simulating.
    Check(cmd::check::Args),
    /// Natural frequencies and eigenvalues beta*l of the flexible link, per mode.
    Modes(cmd::modes::Args),
    /// Simulate a scenario and write its MCAP log.
    Run(cmd::run::Args),
    /// Run a scenario once per controller kind, in parallel, and compare them: a
    /// table, comparison.csv, comparison.json, one MCAP log per controller and
    /// overlay figures.
    Compare(cmd::compare::Args),
    /// Run a scenario many times over a grid or random draws of its keys, on the
    /// local cores, and write one CSV row of metrics per run (docs/sweeps.md).
    Sweep(cmd::sweep::Args),
    /// Write the signals of an MCAP log as CSV.
    Export(cmd::export::Args),
    /// Write an FMI 2.0 co-simulation unit (FMU) of the scenario's plant or
    /// controller, for Simulink, OpenModelica, FMPy and other FMI tools (docs/fmi.md).
    Fmu(cmd::fmu::Args),
    /// Linearise the scenario's closed loop over one control period at a time of
    /// its run: multipliers, rates, frequencies, damping ratios.
    Linearize(cmd::linearize::Args),
    /// Draw PNG figures of an MCAP log: joint angles, tip path, contact force, tip
    /// deflection, torques.
    Plot(cmd::plot::Args),
    /// Write the log of a killed run (LOG.mcap.partial, or any log that ends
    /// early) as a closed, indexed log that every reader takes.
    Recover(cmd::recover::Args),
    /// Serve the scenario's law over UDP to `flexarm run --remote-controller`, one
    /// torque packet per sensor packet (docs/network.md).
    ServeController(cmd::remote::Args),
}

fn main() -> ExitCode {
    install_panic_hook();
    // Usage errors: clap prints its own message and exits with status 2; --help and
    // --version print on stdout and exit 0.
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Modes(args) => cmd::modes::run(args),
        Command::Run(args) => cmd::run::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Export(args) => cmd::export::run(args),
        Command::Fmu(args) => cmd::fmu::run(args),
        Command::Linearize(args) => cmd::linearize::run(args),
        Command::Plot(args) => cmd::plot::run(args),
        Command::Recover(args) => cmd::recover::run(args),
        Command::ServeController(args) => cmd::remote::serve(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => e.report(),
    }
}

/// A panic is a bug, never the answer to user input; should one happen anyway, say
/// so in one line instead of the default "thread 'main' panicked" and backtrace.
fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<&str>()
            .copied()
            .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
            .unwrap_or("unknown cause");
        let place = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        let _ = writeln!(
            std::io::stderr(),
            "error: internal error{place}: {message} (a bug in flexarm: please report it with the scenario file)"
        );
    }));
}
