//! `flexarm export LOG.mcap [--csv FILE]`: the logged signals as CSV, one row per
//! logged instant (`/arm/state` message), a column per field:
//!
//! `t, theta_1, theta_2, theta_dot_1, theta_dot_2, q_1..q_n, q_dot_1..q_dot_n, tip_x,
//! tip_y, tip_deflection, energy, strain_gauge_angle, link1_strain_gauge_angle` from
//! `/arm/state` (the last 0 for a rigid link 1, whose log leaves it out); `tau_1, tau_2, theta_desired_1,
//! theta_desired_2, lambda_1, lambda_2, lambda_desired_1, lambda_desired_2, phase,
//! force_desired` from the `/arm/control` message at the same log time
//! (`force_desired` empty for a law with no set force); and, when the log has an
//! `/arm/contact` channel (the scenario has a surface), `in_contact, normal_force,
//! radius_error, gap, tangential_force, slip_speed, stick`. A row with no message of a
//! topic at its time has empty cells there; so has `radius_error` on a line (the
//! message leaves it out) and `slip_speed` of a log written before it was recorded.
//! `phase` is `free`, `approach` or `contact`; `in_contact` and `stick` are `true` or
//! `false`. When the log has the energy balance (`/arm/energy`), the columns
//! `work_torque, dissipation_modal, dissipation_friction, dissipation_impact,
//! contact_potential, dissipation_contact, residual` (J) follow.
//! Numbers are written in the shortest form that reads back to the same f64, so the
//! CSV holds exactly the values of the log.

use crate::error::CliError;
use crate::log_file::{self, LogFile};
use std::fmt::Write as _;
use std::io::{self, BufWriter, Write};
use std::path::PathBuf;

/// Arguments of `flexarm export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP log written by `flexarm run`.
    pub log: PathBuf,
    /// Write the CSV to this file instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let file = log_file::read(&args.log)?;
    let text = csv(&file);
    match &args.csv {
        None => crate::output::print(&text),
        Some(path) => {
            let fail = |e: io::Error| CliError::Output(io::Error::other(format!("{}: {e}", path.display())));
            let mut out = BufWriter::new(std::fs::File::create(path).map_err(fail)?);
            out.write_all(text.as_bytes()).map_err(fail)?;
            out.flush().map_err(fail)
        }
    }
}

/// The energy balance's columns (`/arm/energy`, less `energy_change`).
pub const ENERGY_COLUMNS: [&str; 7] =
    ["work_torque", "dissipation_modal", "dissipation_friction", "dissipation_impact", "contact_potential", "dissipation_contact", "residual"];

/// The column names of a log with `n` modes (and the contact, energy balance and
/// measured-signal columns or not).
pub fn header(n: usize, contact: bool, energy: bool, sensors: bool) -> Vec<String> {
    let mut h: Vec<String> = ["t", "theta_1", "theta_2", "theta_dot_1", "theta_dot_2"].map(String::from).to_vec();
    h.extend((1..=n).map(|j| format!("q_{j}")));
    h.extend((1..=n).map(|j| format!("q_dot_{j}")));
    h.extend(
        [
            "tip_x",
            "tip_y",
            "tip_deflection",
            "energy",
            "strain_gauge_angle",
            "link1_strain_gauge_angle",
            "tau_1",
            "tau_2",
            "theta_desired_1",
            "theta_desired_2",
            "lambda_1",
            "lambda_2",
            "lambda_desired_1",
            "lambda_desired_2",
            "phase",
            "force_desired",
        ]
        .map(String::from),
    );
    if contact {
        h.extend(
            ["in_contact", "normal_force", "radius_error", "gap", "tangential_force", "slip_speed", "stick"]
                .map(String::from),
        );
    }
    if energy {
        h.extend(ENERGY_COLUMNS.map(String::from));
    }
    h.extend(["tau_cmd_1", "tau_cmd_2", "saturated_1", "saturated_2"].map(String::from));
    if sensors {
        h.extend(SENSOR_COLUMNS.map(String::from));
    }
    h
}

/// The measured signals' columns (a log with `/arm/sensors`).
const SENSOR_COLUMNS: [&str; 7] = [
    "theta_1_measured",
    "theta_2_measured",
    "theta_dot_1_measured",
    "theta_dot_2_measured",
    "strain_gauge_angle_measured",
    "link1_strain_gauge_angle_measured",
    "normal_force_measured",
];

/// The CSV text of a log read back.
fn csv(file: &LogFile) -> String {
    let log = &file.log;
    let n = log.modes;
    let sensors = !log.normal_force_measured.is_empty();
    let columns = header(n, file.contact_channel, file.energy_channel, sensors);
    let mut text = String::with_capacity((log.len() + 1) * columns.len() * 12);
    text.push_str(&columns.join(","));
    text.push('\n');
    let number = |text: &mut String, x: f64| {
        let _ = write!(text, ",{x:?}");
    };
    for i in 0..log.len() {
        let _ = write!(text, "{:?}", log.t[i]);
        let two = |v: &[f64]| [v[2 * i], v[2 * i + 1]];
        for x in two(&log.theta).into_iter().chain(two(&log.theta_dot)) {
            number(&mut text, x);
        }
        for x in log.q[n * i..n * i + n].iter().chain(&log.q_dot[n * i..n * i + n]) {
            number(&mut text, *x);
        }
        for x in two(&log.tip).into_iter().chain([log.tip_deflection[i], log.energy[i]]) {
            number(&mut text, x);
        }
        // NaN: a log written before the strain gauge (not recorded).
        if log.strain_gauge_angle[i].is_nan() {
            text.push(',');
        } else {
            number(&mut text, log.strain_gauge_angle[i]);
        }
        number(&mut text, log.link1_strain_gauge_angle[i]);
        if file.has_control[i] {
            for v in [&log.tau, &log.theta_desired, &log.lambda, &log.lambda_desired] {
                for x in two(v) {
                    number(&mut text, x);
                }
            }
            let _ = write!(text, ",{}", log.phase[i].name());
            // Empty for a law with no set force (and in logs older than the field).
            match log.force_desired.get(i).filter(|f| !f.is_nan()) {
                Some(&f) => number(&mut text, f),
                None => text.push(','),
            }
        } else {
            text.push_str(&",".repeat(10));
        }
        if file.contact_channel {
            if file.has_contact[i] {
                let _ = write!(text, ",{},{:?}", log.in_contact[i], log.normal_force[i]);
                // NaN: the field is absent from the log (radius_error on a line).
                for x in [log.radius_error[i], log.gap[i], log.tangential_force[i], log.slip_speed[i]] {
                    if x.is_nan() {
                        text.push(',');
                    } else {
                        number(&mut text, x);
                    }
                }
                let _ = write!(text, ",{}", log.stick[i]);
            } else {
                text.push_str(&",".repeat(7));
            }
        }
        if file.energy_channel {
            for v in [
                &log.work_torque,
                &log.dissipation_modal,
                &log.dissipation_friction,
                &log.dissipation_impact,
                &log.contact_potential,
                &log.dissipation_contact,
                &log.residual,
            ] {
                // NaN: the row has no /arm/energy message.
                if v[i].is_nan() {
                    text.push(',');
                } else {
                    number(&mut text, v[i]);
                }
            }
        }
        if file.has_control[i] {
            for x in two(&log.tau_cmd) {
                number(&mut text, x);
            }
            let _ = write!(text, ",{},{}", log.saturated[2 * i], log.saturated[2 * i + 1]);
        } else {
            text.push_str(&",".repeat(4));
        }
        if sensors {
            let m = [
                log.theta_measured[2 * i],
                log.theta_measured[2 * i + 1],
                log.theta_dot_measured[2 * i],
                log.theta_dot_measured[2 * i + 1],
                log.strain_gauge_angle_measured[i],
                log.link1_strain_gauge_angle_measured[i],
                log.normal_force_measured[i],
            ];
            for x in m {
                // NaN: the row has no /arm/sensors message.
                if x.is_nan() {
                    text.push(',');
                } else {
                    number(&mut text, x);
                }
            }
        }
        text.push('\n');
    }
    text
}
