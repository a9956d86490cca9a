//! `flexarm export LOG.mcap [--csv FILE]`: the logged signals as CSV, one row per
//! `/arm/state` message, a column per field (`t, theta_1, theta_2, theta_dot_1, ...,
//! q_1..q_n, q_dot_1..q_dot_n, tip_x, tip_y, tip_deflection, energy, tau_1, tau_2`).
//! The torques come from the `/arm/control` message at the same log time (empty
//! cells when there is none). Numbers are written in the shortest form that reads
//! back to the same f64.

use crate::error::CliError;
use crate::mcap_log::{CONTROL_TOPIC, STATE_TOPIC};
use serde::Deserialize;
use std::collections::HashMap;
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

/// A `/arm/state` message as read back.
#[derive(Debug, Deserialize)]
struct State {
    t: f64,
    theta: [f64; 2],
    theta_dot: [f64; 2],
    q: Vec<f64>,
    q_dot: Vec<f64>,
    tip: [f64; 2],
    tip_deflection: f64,
    energy: f64,
}

/// The part of a `/arm/control` message exported.
#[derive(Debug, Deserialize)]
struct Control {
    tau: [f64; 2],
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let name = args.log.display().to_string();
    let bytes = std::fs::read(&args.log).map_err(|e| CliError::Input(format!("{name}: cannot read the log: {e}")))?;
    let bad = |what: String| CliError::Input(format!("{name}: not a valid flexarm MCAP log: {what}"));

    // Messages in file order (the order they were written, by log time).
    let mut states: Vec<(u64, State)> = Vec::new();
    let mut tau: HashMap<u64, [f64; 2]> = HashMap::new();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))?;
    for message in stream {
        let message = message.map_err(|e| bad(e.to_string()))?;
        let topic = message.channel.topic.as_str();
        if topic == STATE_TOPIC {
            let s: State = serde_json::from_slice(&message.data)
                .map_err(|e| bad(format!("{STATE_TOPIC} message {}: {e}", message.sequence)))?;
            states.push((message.log_time, s));
        } else if topic == CONTROL_TOPIC {
            let c: Control = serde_json::from_slice(&message.data)
                .map_err(|e| bad(format!("{CONTROL_TOPIC} message {}: {e}", message.sequence)))?;
            tau.insert(message.log_time, c.tau);
        }
    }
    let n = states.first().map_or(0, |(_, s)| s.q.len());

    // Header, then one row per state message.
    let mut text = String::with_capacity(states.len() * 256);
    let mut header = vec!["t".to_string(), "theta_1".into(), "theta_2".into(), "theta_dot_1".into(), "theta_dot_2".into()];
    header.extend((1..=n).map(|j| format!("q_{j}")));
    header.extend((1..=n).map(|j| format!("q_dot_{j}")));
    header.extend(["tip_x", "tip_y", "tip_deflection", "energy", "tau_1", "tau_2"].map(String::from));
    text.push_str(&header.join(","));
    text.push('\n');
    for (time, s) in &states {
        if s.q.len() != n || s.q_dot.len() != n {
            return Err(bad(format!("{STATE_TOPIC} at log time {time} ns has a different number of modes")));
        }
        let mut cells: Vec<f64> = Vec::with_capacity(header.len());
        cells.extend([s.t, s.theta[0], s.theta[1], s.theta_dot[0], s.theta_dot[1]]);
        cells.extend(&s.q);
        cells.extend(&s.q_dot);
        cells.extend([s.tip[0], s.tip[1], s.tip_deflection, s.energy]);
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                text.push(',');
            }
            let _ = write!(text, "{c:?}");
        }
        match tau.get(time) {
            Some([t1, t2]) => {
                let _ = write!(text, ",{t1:?},{t2:?}");
            }
            None => text.push_str(",,"),
        }
        text.push('\n');
    }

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
