//! Reading back the MCAP log written by `flexarm run` (see [`crate::mcap_log`]), for
//! `flexarm export` and `flexarm plot`.
//!
//! The log's rows are the `/arm/state` messages in file order (the order they were
//! written, by log time); the `/arm/control` and `/arm/contact` messages are matched
//! to them by log time. The signals are gathered into the core's [`Log`], so that a
//! log read back compares field by field with the simulator's. Numbers are parsed to
//! the nearest f64 (serde_json's `float_roundtrip`), so that they are the very values
//! written.

use crate::error::CliError;
use crate::mcap_log::{CONTACT_TOPIC, CONTROL_TOPIC, STATE_TOPIC};
use flexarm_core::sim::{Log, Phase};
use mcap::records::Record;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

/// A flexarm log as read back.
#[derive(Debug)]
pub struct LogFile {
    /// The signals, one row per `/arm/state` message. Where a row has no control
    /// (contact) message, its control (contact) fields are zero, "free" and false, as
    /// without a controller (surface); see `has_control` and `has_contact`.
    pub log: Log,
    /// Per row: an `/arm/control` message was logged at its time.
    pub has_control: Vec<bool>,
    /// Per row: an `/arm/contact` message was logged at its time (never, when the
    /// scenario has no surface: the log then has no `/arm/contact` channel).
    pub has_contact: Vec<bool>,
    /// The log has an `/arm/contact` channel (the scenario has a surface).
    pub contact_channel: bool,
    /// The scenario text of the `scenario` metadata record, if present.
    pub scenario_text: Option<String>,
}

/// A `/arm/state` message.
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

/// A `/arm/control` message.
#[derive(Debug, Deserialize)]
struct Control {
    tau: [f64; 2],
    theta_desired: [f64; 2],
    lambda: [f64; 2],
    lambda_desired: [f64; 2],
    phase: String,
}

/// A `/arm/contact` message.
#[derive(Debug, Deserialize)]
struct Contact {
    in_contact: bool,
    normal_force: f64,
    /// NaN on a line, which JSON writes as `null`.
    #[serde(deserialize_with = "number_or_nan")]
    radius_error: f64,
}

/// A number, or `null` (how JSON writes a NaN) as NaN.
fn number_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The phase named `name` in a log.
fn phase(name: &str) -> Option<Phase> {
    [Phase::Free, Phase::Approach, Phase::Contact].into_iter().find(|p| p.name() == name)
}

/// Reads the log at `path`. A missing or unreadable file, a file that is not MCAP
/// and an MCAP file that is not a flexarm log are bad input ([`CliError::Input`],
/// naming the file).
pub fn read(path: &Path) -> Result<LogFile, CliError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CliError::Input(format!("{name}: cannot read the log: {e}")))?;
    parse(&bytes, &name)
}

/// Parses the bytes of a log; `name` names it in errors.
pub fn parse(bytes: &[u8], name: &str) -> Result<LogFile, CliError> {
    let bad = |what: String| CliError::Input(format!("{name}: not a valid flexarm MCAP log: {what}"));

    // Top-level records: the scenario metadata, and the channels of the summary
    // section (a log with no state message still names its channels there).
    let mut scenario_text = None;
    let mut topics: Vec<String> = Vec::new();
    let records = mcap::read::LinearReader::new(bytes).map_err(|e| bad(e.to_string()))?;
    for record in records {
        match record.map_err(|e| bad(e.to_string()))? {
            Record::Metadata(m) if m.name == "scenario" => scenario_text = m.metadata.get("text").cloned(),
            Record::Channel(c) => topics.push(c.topic),
            _ => {}
        }
    }

    // Messages, state rows in file order, the others by log time.
    let mut states: Vec<(u64, State)> = Vec::new();
    let mut controls: HashMap<u64, Control> = HashMap::new();
    let mut contacts: HashMap<u64, Contact> = HashMap::new();
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad(e.to_string()))?;
    for message in stream {
        let message = message.map_err(|e| bad(e.to_string()))?;
        let topic = message.channel.topic.as_str();
        let what = |e: serde_json::Error| bad(format!("{topic} message {}: {e}", message.sequence));
        match topic {
            STATE_TOPIC => states.push((message.log_time, serde_json::from_slice(&message.data).map_err(what)?)),
            CONTROL_TOPIC => {
                controls.insert(message.log_time, serde_json::from_slice(&message.data).map_err(what)?);
            }
            CONTACT_TOPIC => {
                contacts.insert(message.log_time, serde_json::from_slice(&message.data).map_err(what)?);
            }
            _ => continue,
        }
        if !topics.iter().any(|t| t == topic) {
            topics.push(topic.to_string());
        }
    }
    if !topics.iter().any(|t| t == STATE_TOPIC) {
        return Err(CliError::Input(format!(
            "{name}: not a flexarm log: it has no {STATE_TOPIC} channel (logs are written by `flexarm run`)"
        )));
    }

    // The rows.
    let n = states.first().map_or(0, |(_, s)| s.q.len());
    let mut log = Log { modes: n, ..Log::default() };
    let (mut has_control, mut has_contact) = (Vec::with_capacity(states.len()), Vec::with_capacity(states.len()));
    for (time, s) in &states {
        if s.q.len() != n || s.q_dot.len() != n {
            return Err(bad(format!("{STATE_TOPIC} at log time {time} ns has a different number of modes")));
        }
        log.t.push(s.t);
        log.theta.extend(s.theta);
        log.theta_dot.extend(s.theta_dot);
        log.q.extend(&s.q);
        log.q_dot.extend(&s.q_dot);
        log.tip.extend(s.tip);
        log.tip_deflection.push(s.tip_deflection);
        log.energy.push(s.energy);
        match controls.get(time) {
            Some(c) => {
                let p = phase(&c.phase).ok_or_else(|| {
                    bad(format!(
                        "{CONTROL_TOPIC} at log time {time} ns: phase \"{}\" is none of \"free\", \"approach\", \"contact\"",
                        c.phase
                    ))
                })?;
                log.tau.extend(c.tau);
                log.theta_desired.extend(c.theta_desired);
                log.lambda.extend(c.lambda);
                log.lambda_desired.extend(c.lambda_desired);
                log.phase.push(p);
            }
            None => {
                for v in [&mut log.tau, &mut log.theta_desired, &mut log.lambda, &mut log.lambda_desired] {
                    v.extend([0.0; 2]);
                }
                log.phase.push(Phase::Free);
            }
        }
        has_control.push(controls.contains_key(time));
        match contacts.get(time) {
            Some(c) => {
                log.in_contact.push(c.in_contact);
                log.normal_force.push(c.normal_force);
                log.radius_error.push(c.radius_error);
            }
            None => {
                log.in_contact.push(false);
                log.normal_force.push(0.0);
                log.radius_error.push(0.0);
            }
        }
        has_contact.push(contacts.contains_key(time));
    }
    let contact_channel = topics.iter().any(|t| t == CONTACT_TOPIC);
    Ok(LogFile { log, has_control, has_contact, contact_channel, scenario_text })
}
