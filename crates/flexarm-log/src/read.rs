//! Reading back the MCAP log written by `flexarm run` ([`mod@crate::write`]),
//! for `flexarm export`, `flexarm plot` and Python's `flexarm.read_log`, in either
//! encoding it writes ([`crate::Encoding`]: each channel says its own).
//!
//! The log's rows are the `/arm/state` messages in file order (the order they were
//! written, by log time); the `/arm/control` and `/arm/contact` messages are matched
//! to them by log time. The signals are gathered into the core's [`Log`], so that a
//! log read back compares field by field with the simulator's. JSON numbers are
//! parsed to the nearest f64 (serde_json's `float_roundtrip`), protobuf doubles are
//! the 8 bytes written: either way they are the very values written.
//!
//! `/arm/state`'s `strain_gauge_angle`, absent in logs written before it, reads as
//! NaN (not recorded). `/arm/contact` fields a message lacks: `radius_error` (left out on a line) reads
//! as NaN. Logs written before the general surfaces (only the circle about joint 1,
//! no `gap`, no friction) still read: their `gap` is `s radius_error`, with `s` = +1
//! for `surface.side = "outside"` and -1 for `"inside"` taken from the scenario text
//! in the log's metadata (the very definition of the gap on that circle; NaN when the
//! side cannot be read), `tangential_force` is 0 and `stick` false (frictionless, as
//! every run was then), and `slip_speed` NaN (not recorded).
//!
//! The rigid contact's events (`/arm/impact`, either encoding) fill the log's
//! `impacts` column, one entry per message in file order (their own times, not
//! the rows'); a log without the channel (no rigid surface, or written before
//! the topic) has none (see [`LogFile::impact_channel`]).
//!
//! The energy balance (`/arm/energy`, either encoding) fills the log's balance
//! columns, one entry per row (NaN where a row has no message); a log written
//! before the balance was recorded has no `/arm/energy` channel, and those columns
//! stay empty (see [`LogFile::energy_channel`]).

use crate::proto;
use crate::scan::{scan, Damaged, Ending, Item, Limits};
use crate::{CONTACT_TOPIC, CONTROL_TOPIC, ENERGY_TOPIC, IMPACT_TOPIC, SENSORS_TOPIC, STATE_TOPIC};
use flexarm_core::sim::{ImpactEvent, ImpactKind, Log, Phase};
use prost::Message as _;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

/// Why a log could not be read. The message names the file.
#[derive(Debug)]
pub enum LogError {
    /// The file could not be read (missing, unreadable).
    Io {
        /// `FILE: cannot read the log: <the system's reason>`.
        message: String,
        /// The error's kind (`NotFound`, `PermissionDenied`, ...).
        kind: std::io::ErrorKind,
    },
    /// The file is no MCAP file, a truncated or corrupt one, or an MCAP file that
    /// is not a flexarm log.
    Invalid(String),
}

impl std::fmt::Display for LogError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LogError::Io { message, .. } | LogError::Invalid(message) => f.write_str(message),
        }
    }
}

impl std::error::Error for LogError {}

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
    /// The log has an `/arm/energy` channel (the energy balance): the log's balance
    /// columns have one entry per row. Older logs have none, and those columns are
    /// empty.
    pub energy_channel: bool,
    /// The log has an `/arm/impact` channel (the surface is rigid): the log's
    /// `impacts` are its messages. Without one, `impacts` is empty.
    pub impact_channel: bool,
    /// The scenario text of the `scenario` metadata record, if present.
    pub scenario_text: Option<String>,
    /// `None` for a closed log; for one that ends early (a `.partial` file of a
    /// killed run, a file cut short), what was recovered: every row up to the
    /// last one whose messages are all there.
    pub recovery: Option<Recovery>,
}

/// What was read of a log that ends early.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovery {
    /// Simulated time of the first row recovered, s (NaN without rows).
    pub t_first: f64,
    /// Simulated time of the last row recovered, s (NaN without rows).
    pub t_last: f64,
    /// `sim.duration` of the scenario in the log's metadata, s, if it says.
    pub duration: Option<f64>,
    /// Rows recovered.
    pub rows: usize,
    /// Rows at the end dropped for lacking some of their messages.
    pub dropped_rows: usize,
    /// Bytes of the file read (every record before them whole).
    pub valid_bytes: u64,
    /// The file's size, bytes.
    pub file_bytes: u64,
    /// What the dropped bytes were ("an unfinished chunk (record 0x06 of ...)").
    pub dropped: String,
}

impl Recovery {
    fn new(file: &LogFile, valid_bytes: u64, file_bytes: u64, dropped: String, dropped_rows: usize) -> Self {
        let t = &file.log.t;
        Self {
            t_first: t.first().copied().unwrap_or(f64::NAN),
            t_last: t.last().copied().unwrap_or(f64::NAN),
            duration: file.scenario_text.as_deref().and_then(scenario_duration),
            rows: t.len(),
            dropped_rows,
            valid_bytes,
            file_bytes,
            dropped,
        }
    }

    /// `recovered 41.2 s of the 600 s the scenario asked for; the log was not
    /// closed` and what was dropped.
    pub fn message(&self) -> String {
        let span = if self.rows > 0 { self.t_last - self.t_first } else { 0.0 };
        let of = match self.duration {
            Some(d) => format!(" of the {} s the scenario asked for", seconds(d)),
            None => String::new(),
        };
        let rows = match self.dropped_rows {
            0 => String::new(),
            1 => ", and its last row for lacking some of its messages".to_string(),
            n => format!(", and its last {n} rows for lacking some of their messages"),
        };
        let end = if self.valid_bytes == self.file_bytes {
            "the log was not closed (it ends after a whole record, without its summary)".to_string()
        } else {
            format!(
                "the log was not closed: its last {} of {} bytes ({}) were dropped",
                self.file_bytes - self.valid_bytes,
                self.file_bytes,
                self.dropped
            )
        };
        format!(
            "recovered {} s{of} ({} rows, to t = {} s); {end}{rows}",
            seconds(span),
            self.rows,
            seconds(if self.rows > 0 { self.t_last } else { 0.0 })
        )
    }
}

/// `x` s with at most 4 significant digits and no trailing zeros ("41.2", "600").
fn seconds(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `sim.duration` of a scenario's text (s), if it has one.
fn scenario_duration(text: &str) -> Option<f64> {
    let table = text.parse::<toml::Table>().ok()?;
    let d = table.get("sim")?.get("duration")?;
    d.as_float().or_else(|| d.as_integer().map(|i| i as f64))
}

/// The topics whose messages become rows, whose schemas must parse.
const READ_TOPICS: [&str; 6] = [STATE_TOPIC, CONTROL_TOPIC, CONTACT_TOPIC, ENERGY_TOPIC, SENSORS_TOPIC, IMPACT_TOPIC];

/// Whether a schema's data parses in its encoding: a protobuf
/// `FileDescriptorSet` with a file, or a JSON document (an empty encoding: no
/// schema, nothing to parse).
fn schema_parses(encoding: &str, data: &[u8]) -> bool {
    match encoding {
        "protobuf" => prost_types::FileDescriptorSet::decode(data).is_ok_and(|set| !set.file.is_empty()),
        "jsonschema" => serde_json::from_slice::<serde_json::Value>(data).is_ok(),
        _ => true,
    }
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
    /// Absent in logs written before the strain gauge: NaN (not recorded).
    strain_gauge_angle: Option<f64>,
    /// Written only with a flexible link 1: absent reads 0 (a rigid link 1).
    #[serde(default)]
    link1_strain_gauge_angle: Option<f64>,
}

/// A `/arm/control` message.
#[derive(Debug, Deserialize)]
struct Control {
    tau: [f64; 2],
    theta_desired: [f64; 2],
    lambda: [f64; 2],
    lambda_desired: [f64; 2],
    phase: String,
    /// Absent for a law with no set force and in logs older than the field.
    #[serde(default)]
    force_desired: Option<f64>,
    /// Written where it differs from `tau` (absent: equal).
    #[serde(default)]
    tau_cmd: Option<[f64; 2]>,
    #[serde(default)]
    saturated_1: bool,
    #[serde(default)]
    saturated_2: bool,
}

/// A `/arm/sensors` message.
#[derive(Debug, Deserialize)]
struct SensorsRow {
    theta: [f64; 2],
    theta_dot: [f64; 2],
    strain_gauge_angle: f64,
    #[serde(default)]
    link1_strain_gauge_angle: Option<f64>,
    normal_force: f64,
}

impl TryFrom<proto::Sensors> for SensorsRow {
    type Error = String;
    fn try_from(s: proto::Sensors) -> Result<Self, String> {
        Ok(SensorsRow {
            theta: pair(&s.theta, "theta")?,
            theta_dot: pair(&s.theta_dot, "theta_dot")?,
            strain_gauge_angle: s.strain_gauge_angle,
            link1_strain_gauge_angle: s.link1_strain_gauge_angle,
            normal_force: s.normal_force,
        })
    }
}

/// A `/arm/contact` message (the optional fields: see the module's doc).
#[derive(Debug, Deserialize)]
struct Contact {
    in_contact: bool,
    normal_force: f64,
    radius_error: Option<f64>,
    gap: Option<f64>,
    tangential_force: Option<f64>,
    slip_speed: Option<f64>,
    stick: Option<bool>,
}

/// Sign of the gap against the radius error on the circle of a scenario `text`:
/// -1 for `surface.side = "inside"`, +1 otherwise (the default side, "outside");
/// NaN when the text is no TOML.
fn side_sign(text: Option<&str>) -> f64 {
    let Some(value) = text.and_then(|t| t.parse::<toml::Table>().ok()) else {
        return f64::NAN;
    };
    match value.get("surface").and_then(|s| s.get("side")).and_then(|s| s.as_str()) {
        Some("inside") => -1.0,
        _ => 1.0,
    }
}

/// The phase named `name` in a log.
fn phase(name: &str) -> Option<Phase> {
    [Phase::Free, Phase::Approach, Phase::Contact].into_iter().find(|p| p.name() == name)
}

/// Reads the log at `path`: a missing or unreadable file is [`LogError::Io`], a
/// file that is not MCAP and an MCAP file that is not a flexarm log are
/// [`LogError::Invalid`], each naming the file.
pub fn read(path: &Path) -> Result<LogFile, LogError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| LogError::Io { message: format!("{name}: cannot read the log: {e}"), kind: e.kind() })?;
    parse(&bytes, &name)
}

/// The pair of a protobuf array field that holds two numbers.
fn pair(v: &[f64], field: &str) -> Result<[f64; 2], String> {
    match v {
        &[a, b] => Ok([a, b]),
        _ => Err(format!("{field} has {} numbers, expected 2", v.len())),
    }
}

impl TryFrom<proto::State> for State {
    type Error = String;
    fn try_from(s: proto::State) -> Result<Self, String> {
        Ok(State {
            t: s.t,
            theta: pair(&s.theta, "theta")?,
            theta_dot: pair(&s.theta_dot, "theta_dot")?,
            q: s.q,
            q_dot: s.q_dot,
            tip: pair(&s.tip, "tip")?,
            tip_deflection: s.tip_deflection,
            energy: s.energy,
            strain_gauge_angle: s.strain_gauge_angle,
            link1_strain_gauge_angle: s.link1_strain_gauge_angle,
        })
    }
}

impl TryFrom<proto::Control> for Control {
    type Error = String;
    fn try_from(c: proto::Control) -> Result<Self, String> {
        Ok(Control {
            tau: pair(&c.tau, "tau")?,
            theta_desired: pair(&c.theta_desired, "theta_desired")?,
            lambda: pair(&c.lambda, "lambda")?,
            lambda_desired: pair(&c.lambda_desired, "lambda_desired")?,
            phase: c.phase,
            force_desired: c.force_desired,
            tau_cmd: if c.tau_cmd.is_empty() { None } else { Some(pair(&c.tau_cmd, "tau_cmd")?) },
            saturated_1: c.saturated_1,
            saturated_2: c.saturated_2,
        })
    }
}

impl From<proto::Contact> for Contact {
    fn from(c: proto::Contact) -> Self {
        Contact {
            in_contact: c.in_contact,
            normal_force: c.normal_force,
            radius_error: c.radius_error,
            gap: Some(c.gap),
            tangential_force: Some(c.tangential_force),
            slip_speed: Some(c.slip_speed),
            stick: Some(c.stick),
        }
    }
}

/// A message's data in its channel's `encoding`: JSON (serde) or protobuf (prost,
/// then converted to the JSON form by `convert`).
fn decode<J, P>(encoding: &str, data: &[u8], convert: impl FnOnce(P) -> Result<J, String>) -> Result<J, String>
where
    J: for<'de> Deserialize<'de>,
    P: prost::Message + Default,
{
    match encoding {
        "json" => serde_json::from_slice(data).map_err(|e| e.to_string()),
        "protobuf" => convert(P::decode(data).map_err(|e| e.to_string())?),
        other => Err(format!("message encoding \"{other}\" is none of \"json\", \"protobuf\"")),
    }
}

/// Parses the bytes of a log; `name` names it in errors.
pub fn parse(bytes: &[u8], name: &str) -> Result<LogFile, LogError> {
    let bad = |what: String| LogError::Invalid(format!("{name}: not a valid flexarm MCAP log: {what}"));

    // Every record in file order, bounded and checked (crate::scan): the scenario
    // metadata, the channels, and the messages, state rows in file order, the
    // others by log time.
    let mut scenario_text = None;
    let mut topics: Vec<String> = Vec::new();
    let mut schemas: HashMap<u16, (String, String, bool)> = HashMap::new();
    let mut channels: HashMap<u16, (String, String)> = HashMap::new();
    let mut states: Vec<(u64, State)> = Vec::new();
    let mut controls: HashMap<u64, Control> = HashMap::new();
    let mut contacts: HashMap<u64, Contact> = HashMap::new();
    let mut energies: HashMap<u64, proto::Energy> = HashMap::new();
    let mut sensors: HashMap<u64, SensorsRow> = HashMap::new();
    let mut impacts: Vec<ImpactEvent> = Vec::new();
    let mut visit = |item: Item<'_>| -> Result<(), String> {
        match item {
            Item::Metadata { name, mut metadata } if name == "scenario" => scenario_text = metadata.remove("text"),
            Item::Schema { id, name, encoding, data } => {
                let parses = schema_parses(&encoding, data);
                schemas.insert(id, (name, encoding, parses));
            }
            Item::Channel { id, schema_id, topic, message_encoding, .. } => {
                if READ_TOPICS.contains(&topic.as_str()) && schema_id != 0 {
                    match schemas.get(&schema_id) {
                        None => return Err(format!("channel {topic} names schema {schema_id}, which comes nowhere before it")),
                        Some((schema, encoding, false)) => {
                            return Err(format!("the {encoding} schema {schema:?} of {topic} does not parse"))
                        }
                        Some(_) => {}
                    }
                }
                if !topics.contains(&topic) {
                    topics.push(topic.clone());
                }
                channels.insert(id, (topic, message_encoding));
            }
            Item::Message { channel_id, sequence, log_time, data, .. } => {
                let Some((topic, encoding)) = channels.get(&channel_id) else {
                    return Err(format!("a message on channel {channel_id}, which comes nowhere before it"));
                };
                let what = |e: String| format!("{topic} message {sequence}: {e}");
                match topic.as_str() {
                    STATE_TOPIC => states
                        .push((log_time, decode(encoding, data, |p: proto::State| State::try_from(p)).map_err(what)?)),
                    CONTROL_TOPIC => {
                        let c = decode(encoding, data, |p: proto::Control| Control::try_from(p)).map_err(what)?;
                        controls.insert(log_time, c);
                    }
                    CONTACT_TOPIC => {
                        let c = decode(encoding, data, |p: proto::Contact| Ok(Contact::from(p))).map_err(what)?;
                        contacts.insert(log_time, c);
                    }
                    ENERGY_TOPIC => {
                        let e = decode(encoding, data, |p: proto::Energy| Ok(p)).map_err(what)?;
                        energies.insert(log_time, e);
                    }
                    SENSORS_TOPIC => {
                        let s = decode(encoding, data, |p: proto::Sensors| SensorsRow::try_from(p)).map_err(what)?;
                        sensors.insert(log_time, s);
                    }
                    IMPACT_TOPIC => {
                        let e = decode(encoding, data, |p: proto::Impact| Ok(p)).map_err(what)?;
                        let kind = ImpactKind::from_name(&e.kind)
                            .ok_or_else(|| what(format!("kind \"{}\" is none of \"impact\", \"stick\"", e.kind)))?;
                        impacts.push(ImpactEvent {
                            t: e.t,
                            kind,
                            normal_impulse: e.normal_impulse,
                            tangential_impulse: e.tangential_impulse,
                            energy_loss: e.energy_loss,
                        });
                    }
                    _ => {}
                }
            }
            _ => {}
        }
        Ok(())
    };
    let ending = scan(bytes, Limits::default(), &mut visit).map_err(|Damaged(why)| bad(why))?;
    if !topics.iter().any(|t| t == STATE_TOPIC) {
        let more = match &ending {
            Ending::Closed => String::new(),
            Ending::CutShort { valid, .. } => format!(" in its first {valid} bytes, which are all that read (the log was not closed)"),
        };
        return Err(LogError::Invalid(format!(
            "{name}: not a flexarm log: it has no {STATE_TOPIC} channel{more} (logs are written by `flexarm run`)"
        )));
    }

    // A log that ends early: its last rows may lack the messages of their instant
    // that the writer had not written yet (flexarm's writer never splits a row's
    // messages between chunks; the earlier one did): they are dropped.
    let mut dropped_rows = 0;
    if matches!(ending, Ending::CutShort { .. }) {
        let has = |t: &str| topics.iter().any(|x| x == t);
        let (control, contact, energy) = (has(CONTROL_TOPIC), has(CONTACT_TOPIC), has(ENERGY_TOPIC));
        while let Some((time, _)) = states.last() {
            let complete = (!control || controls.contains_key(time))
                && (!contact || contacts.contains_key(time))
                && (!energy || energies.contains_key(time));
            if complete {
                break;
            }
            states.pop();
            dropped_rows += 1;
        }
    }

    // The rows.
    let energy_channel = topics.iter().any(|t| t == ENERGY_TOPIC);
    let sensors_channel = topics.iter().any(|t| t == SENSORS_TOPIC);
    let mut sign = None;
    let n = states.first().map_or(0, |(_, s)| s.q.len());
    let mut log = Log { modes: n, impacts, ..Log::default() };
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
        log.strain_gauge_angle.push(s.strain_gauge_angle.unwrap_or(f64::NAN));
        log.link1_strain_gauge_angle.push(s.link1_strain_gauge_angle.unwrap_or(0.0));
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
                log.tau_cmd.extend(c.tau_cmd.unwrap_or(c.tau));
                log.saturated.extend([c.saturated_1, c.saturated_2]);
                log.theta_desired.extend(c.theta_desired);
                log.lambda.extend(c.lambda);
                log.lambda_desired.extend(c.lambda_desired);
                log.force_desired.push(c.force_desired.unwrap_or(f64::NAN));
                log.phase.push(p);
            }
            None => {
                for v in [&mut log.tau, &mut log.tau_cmd, &mut log.theta_desired, &mut log.lambda, &mut log.lambda_desired] {
                    v.extend([0.0; 2]);
                }
                log.saturated.extend([false; 2]);
                log.force_desired.push(f64::NAN);
                log.phase.push(Phase::Free);
            }
        }
        has_control.push(controls.contains_key(time));
        match contacts.get(time) {
            Some(c) => {
                let radius_error = c.radius_error.unwrap_or(f64::NAN);
                let gap = match c.gap {
                    Some(g) => g,
                    // An older log of the circle about joint 1: g = s (|tip| - R).
                    None => *sign.get_or_insert_with(|| side_sign(scenario_text.as_deref())) * radius_error,
                };
                log.in_contact.push(c.in_contact);
                log.normal_force.push(c.normal_force);
                log.radius_error.push(radius_error);
                log.gap.push(gap);
                log.tangential_force.push(c.tangential_force.unwrap_or(0.0));
                log.slip_speed.push(c.slip_speed.unwrap_or(f64::NAN));
                log.stick.push(c.stick.unwrap_or(false));
            }
            None => {
                log.in_contact.push(false);
                log.normal_force.push(0.0);
                log.radius_error.push(0.0);
                log.gap.push(0.0);
                log.tangential_force.push(0.0);
                log.slip_speed.push(0.0);
                log.stick.push(false);
            }
        }
        has_contact.push(contacts.contains_key(time));
        if sensors_channel {
            // A row without its message (a log cut short) reads NaN: not recorded.
            let s = sensors.get(time);
            let f = |x: fn(&SensorsRow) -> f64| s.map_or(f64::NAN, x);
            log.theta_measured.extend([f(|s| s.theta[0]), f(|s| s.theta[1])]);
            log.theta_dot_measured.extend([f(|s| s.theta_dot[0]), f(|s| s.theta_dot[1])]);
            log.strain_gauge_angle_measured.push(f(|s| s.strain_gauge_angle));
            log.link1_strain_gauge_angle_measured.push(s.map_or(f64::NAN, |s| s.link1_strain_gauge_angle.unwrap_or(0.0)));
            log.normal_force_measured.push(f(|s| s.normal_force));
        }
        if energy_channel {
            let e = energies.get(time);
            let f = |x: fn(&proto::Energy) -> f64| e.map_or(f64::NAN, x);
            log.work_torque.push(f(|e| e.work_torque));
            log.dissipation_modal.push(f(|e| e.dissipation_modal));
            log.dissipation_friction.push(f(|e| e.dissipation_friction));
            log.dissipation_impact.push(f(|e| e.dissipation_impact));
            log.contact_potential.push(f(|e| e.contact_potential));
            log.dissipation_contact.push(f(|e| e.dissipation_contact));
            log.residual.push(f(|e| e.residual));
        }
    }
    let contact_channel = topics.iter().any(|t| t == CONTACT_TOPIC);
    let impact_channel = topics.iter().any(|t| t == IMPACT_TOPIC);
    let mut file =
        LogFile { log, has_control, has_contact, contact_channel, energy_channel, impact_channel, scenario_text, recovery: None };
    if let Ending::CutShort { valid, size, what } = ending {
        file.recovery = Some(Recovery::new(&file, valid, size, what, dropped_rows));
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcap::records::MessageHeader;

    /// An MCAP file with one `/arm/state` and one `/arm/contact` message (`contact`,
    /// JSON) at t = 0, and the scenario text `scenario` as metadata.
    fn one_row(contact: &str, scenario: &str) -> Vec<u8> {
        let header = |channel_id| MessageHeader { channel_id, sequence: 0, log_time: 0, publish_time: 0 };
        let state = r#"{"t":0,"theta":[1,2],"theta_dot":[0,0],"q":[0],"q_dot":[0],"tip":[0.1,0.2],"tip_deflection":0,"energy":0}"#;
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new().compression(None).create(&mut buf).unwrap();
            let mut meta = std::collections::BTreeMap::new();
            meta.insert("text".to_string(), scenario.to_string());
            w.write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata: meta }).unwrap();
            let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
            let states = w.add_channel(schema, STATE_TOPIC, "json", &Default::default()).unwrap();
            let contacts = w.add_channel(schema, CONTACT_TOPIC, "json", &Default::default()).unwrap();
            w.write_to_known_channel(&header(states), state.as_bytes()).unwrap();
            w.write_to_known_channel(&header(contacts), contact.as_bytes()).unwrap();
            w.finish().unwrap();
        }
        buf.into_inner()
    }

    #[test]
    fn an_older_log_without_gap_reads_its_gap_from_the_radius_error() {
        let old = r#"{"t":0,"in_contact":false,"normal_force":0,"radius_error":0.25}"#;
        for (side, gap) in [("outside", 0.25), ("inside", -0.25)] {
            let text = format!("[surface]\nshape = \"circle\"\nside = \"{side}\"\n");
            let f = parse(&one_row(old, &text), "old.mcap").unwrap();
            assert_eq!(f.log.gap, [gap], "{side}");
            assert_eq!(f.log.radius_error, [0.25]);
            assert_eq!((f.log.tangential_force[0], f.log.stick[0]), (0.0, false));
            assert!(f.log.slip_speed[0].is_nan());
        }
    }

    /// A two-row log of free motion in `encoding` ("json" or "protobuf"), with an
    /// `/arm/energy` message at the first row only when `energy` (its data
    /// `energy_data` if given, else a valid message).
    fn two_rows(encoding: &str, energy: bool, energy_data: Option<&[u8]>) -> Vec<u8> {
        use prost::Message;
        let state = |t: f64| proto::State {
            t,
            theta: vec![1.0, 2.0],
            theta_dot: vec![0.0, 0.0],
            q: vec![0.0],
            q_dot: vec![0.0],
            tip: vec![0.1, 0.2],
            tip_deflection: 0.0,
            energy: 0.5,
            strain_gauge_angle: Some(0.0),
            link1_strain_gauge_angle: None,
        };
        let balance = proto::Energy {
            t: 0.0,
            energy_change: 0.0,
            work_torque: 0.125,
            dissipation_modal: 0.25,
            dissipation_friction: 0.375,
            dissipation_impact: 0.5,
            contact_potential: 0.625,
            dissipation_contact: 0.75,
            residual: -1e-12,
        };
        let json_state = |t: f64| {
            format!(r#"{{"t":{t},"theta":[1,2],"theta_dot":[0,0],"q":[0],"q_dot":[0],"tip":[0.1,0.2],"tip_deflection":0,"energy":0.5}}"#)
        };
        let json_energy = r#"{"t":0,"energy_change":0,"work_torque":0.125,"dissipation_modal":0.25,"dissipation_friction":0.375,"dissipation_impact":0.5,"contact_potential":0.625,"dissipation_contact":0.75,"residual":-1e-12}"#;
        let header = |channel_id, log_time| MessageHeader { channel_id, sequence: 0, log_time, publish_time: log_time };
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new().compression(None).create(&mut buf).unwrap();
            let (schema_encoding, data) = match encoding {
                "json" => ("jsonschema", b"{}".to_vec()),
                _ => ("protobuf", crate::proto::file_descriptor_set("flexarm.State").unwrap()),
            };
            let schema = w.add_schema("flexarm.State", schema_encoding, &data).unwrap();
            let states = w.add_channel(schema, STATE_TOPIC, encoding, &Default::default()).unwrap();
            let energies = energy.then(|| w.add_channel(schema, ENERGY_TOPIC, encoding, &Default::default()).unwrap());
            for (k, t) in [0.0, 0.002].into_iter().enumerate() {
                let time = k as u64 * 2_000_000;
                let bytes = match encoding {
                    "json" => json_state(t).into_bytes(),
                    _ => state(t).encode_to_vec(),
                };
                w.write_to_known_channel(&header(states, time), &bytes).unwrap();
            }
            if let Some(id) = energies {
                let bytes = match (energy_data, encoding) {
                    (Some(data), _) => data.to_vec(),
                    (None, "json") => json_energy.as_bytes().to_vec(),
                    (None, _) => balance.encode_to_vec(),
                };
                w.write_to_known_channel(&header(id, 0), &bytes).unwrap();
            }
            w.finish().unwrap();
        }
        buf.into_inner()
    }

    #[test]
    fn the_energy_balance_reads_from_either_encoding() {
        for encoding in ["json", "protobuf"] {
            let f = parse(&two_rows(encoding, true, None), "energy.mcap").unwrap();
            assert!(f.energy_channel, "{encoding}");
            let l = &f.log;
            assert_eq!(l.len(), 2, "{encoding}");
            let first = [
                l.work_torque[0],
                l.dissipation_modal[0],
                l.dissipation_friction[0],
                l.dissipation_impact[0],
                l.contact_potential[0],
                l.dissipation_contact[0],
                l.residual[0],
            ];
            assert_eq!(first, [0.125, 0.25, 0.375, 0.5, 0.625, 0.75, -1e-12], "{encoding}");
            // The second row has no /arm/energy message: NaN, one entry per row.
            for column in [&l.work_torque, &l.dissipation_modal, &l.contact_potential, &l.residual] {
                assert_eq!(column.len(), 2, "{encoding}");
                assert!(column[1].is_nan(), "{encoding}");
            }
        }
    }

    #[test]
    fn an_older_log_without_the_energy_balance_still_reads() {
        for encoding in ["json", "protobuf"] {
            let f = parse(&two_rows(encoding, false, None), "old.mcap").unwrap();
            assert!(!f.energy_channel, "{encoding}");
            assert_eq!(f.log.len(), 2);
            assert!(f.log.work_torque.is_empty() && f.log.residual.is_empty(), "{encoding}");
        }
    }

    #[test]
    fn a_corrupt_energy_message_is_an_error_naming_the_file() {
        for (encoding, data) in [("json", &br#"{"work_torque":"x"}"#[..]), ("protobuf", &[0x19, 0x01][..])] {
            let e = parse(&two_rows(encoding, true, Some(data)), "bad.mcap").unwrap_err();
            assert!(matches!(e, LogError::Invalid(_)), "{encoding}: {e:?}");
            let text = e.to_string();
            assert!(text.contains("bad.mcap") && text.contains(ENERGY_TOPIC), "{encoding}: {text}");
        }
    }

    #[test]
    fn a_line_log_has_no_radius_error() {
        let new = r#"{"t":0,"in_contact":true,"normal_force":2,"gap":0,"tangential_force":-0.5,"slip_speed":0.1,"stick":false}"#;
        let f = parse(&one_row(new, ""), "line.mcap").unwrap();
        assert!(f.log.radius_error[0].is_nan());
        assert_eq!((f.log.gap[0], f.log.tangential_force[0], f.log.slip_speed[0]), (0.0, -0.5, 0.1));
        assert!(f.log.in_contact[0] && !f.log.stick[0]);
    }
}
