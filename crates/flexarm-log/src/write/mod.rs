//! Writing the MCAP log of a run (the format `flexarm run` writes and [`mod@crate::read`]
//! reads back), for the command line and any other user of the library: the
//! channels and their schemas, the messages in either encoding, the Foxglove
//! scene, and a writer thread ([`thread`]).
//!
//! Two encodings ([`Encoding`], `flexarm run --encoding`), both read natively by
//! Foxglove, with the same topics, schema names, fields and meanings:
//!
//! - `protobuf` (the default): protobuf messages, each channel's schema a
//!   `FileDescriptorSet` (schema encoding "protobuf"). Our messages are
//!   [`crate::proto`]'s, the scene the Foxglove SDK's `foxglove.SceneUpdate`, both
//!   encoded by hand straight into the open chunk (`pb.rs`, `scene_into`: prost's
//!   bytes, checked by the unit tests). A fraction of the JSON log's size and of
//!   its CPU time (docs/performance.md, "The log").
//! - `json`: JSON with a JSON Schema ([`schema`]; no `$ref`: Foxglove does not
//!   follow references), the format written before the protobuf encoding, bit for
//!   bit.
//!
//! Log time and publish time are the simulation time in nanoseconds. Topics:
//!
//! - `/arm/state` (`flexarm.State`): one message per row of the core's [`Log`].
//! - `/arm/control` (`flexarm.Control`): one message per row. Without a controller
//!   `phase` is "free" and the desired values and multipliers are zero.
//! - `/arm/contact` (`flexarm.Contact`): a channel only when `surface.shape != "none"`,
//!   one message per logged row: `in_contact`, `normal_force`, `gap` (the tip's signed
//!   distance from the surface, every shape), `tangential_force`, `slip_speed`,
//!   `stick`, and on a circle `radius_error` (|tip - c| - R; left out on a line,
//!   where it has no meaning).
//! - `/arm/energy` (`flexarm.Energy`): one message per row, the energy balance
//!   (flexarm_core::energy): `energy_change` (H - H0), the cumulative
//!   `work_torque`, `dissipation_modal`, `dissipation_friction`,
//!   `dissipation_impact`, `contact_potential`, `dissipation_contact` and the
//!   `residual`, J.
//! - `/arm/impact` (`flexarm.Impact`): a channel only when the surface is rigid
//!   (`contact.model = "rigid"`: the only law whose events are impulses; a run
//!   without one writes the very file it wrote before the topic), one message per
//!   event of the core log's `impacts` column, at the event's own time (between
//!   rows): `t`, `normal_impulse` and `tangential_impulse` (N s), `kind`
//!   ("impact" at a touch, "stick" at a stick's end) and `energy_loss` (J, the
//!   event's increment of `dissipation_impact`).
//! - `/arm/scene` (`foxglove.SceneUpdate`): the bent arm as a line strip every k-th
//!   row, k chosen for about [`SCENE_RATE_HZ`], to keep the log small.
//! - `/arm/surface` (`foxglove.SceneUpdate`): a channel only with a surface, its
//!   drawing (a circle as a line loop about its centre, a line as a segment across
//!   the arm's reach), entity lifetime 0 (shown until replaced), once every
//!   [`SURFACE_PERIOD_S`] of simulated time from the first row: the surface never
//!   changes, and a viewer that seeks or connects late draws it within that time.
//!   (It was an entity of every `/arm/scene` message before: 45 % of the file.)
//!
//! The metadata record `scenario` holds the scenario text; the scenario file is also
//! an attachment; both, the schemas and the channels come before the first message.
//! The file's records, chunks, indexes and summary section are [`ChunkOptions`]'s
//! and `mcap_file`'s: the layout of the mcap crate's writer, each chunk compressed
//! in one call, closed between rows at 1 s of simulated time or 1 MiB.

mod json;
pub(crate) mod mcap_file;
mod pb;
mod scene;
pub mod schema;
pub mod thread;

use crate::proto;
use crate::Encoding;
use crate::{CONTACT_TOPIC, CONTROL_TOPIC, ENERGY_TOPIC, IMPACT_TOPIC, SCENE_TOPIC, SENSORS_TOPIC, STATE_TOPIC, SURFACE_TOPIC};
use flexarm_core::sim::Log;
use flexarm_core::{Model, Scenario};
use foxglove::messages as fox;
use foxglove::Encode as _;
use json::{ContactMsg, ControlMsg, ImpactMsg, Point3, SensorsMsg, StateMsg};
use mcap_file::McapFile;
use scene::{scene_into, surface_drawing, ArmDrawing, ARM_LINE, SURFACE_LINE};
use schema::{contact_schema, control_schema, energy_schema, impact_schema, scene_update_schema, sensors_schema, state_schema};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{self, Write};

pub use mcap_file::{ChunkOptions, Compression, CHUNK_BYTES, CHUNK_SPAN_NS};

/// Target rate of `/arm/scene` messages, Hz (Foxglove's 3D panel needs no more).
pub const SCENE_RATE_HZ: f64 = 50.0;
/// Simulated time between two `/arm/surface` messages, s.
pub const SURFACE_PERIOD_S: f64 = 1.0;
/// zstd's level for the chunks under `Compression::Zstd`: -1, its first fast
/// level, with [`ZSTD_MIN_MATCH`] (chosen by measurement, docs/performance.md,
/// "The log": 0.80 of level 1's compression time, and with the shorter matches a
/// file 0.98 of level 1's and 0.96 of the earlier writer's).
pub const ZSTD_LEVEL: i32 = -1;
/// zstd's shortest match under `Compression::Zstd`, bytes: 4 instead of the
/// level's 5 finds the repeats of the message headers and of the doubles' leading
/// bytes.
pub const ZSTD_MIN_MATCH: u32 = 4;

/// Where a copy of every message goes as it is written (the live view): the topic,
/// the log time (ns) and the bytes written to the file, in the log's encoding (see
/// [`LogWriter::channels`] for each topic's encoding and schema).
pub trait Tee: Send {
    /// One message.
    fn publish(&mut self, topic: &'static str, log_time: u64, data: &[u8]);
}

/// A channel of the log as the writer registered it: what the live view
/// advertises, so that its channels are the file's (same encoding, same schema).
#[derive(Clone, Debug)]
pub struct ChannelSpec {
    /// The topic (`/arm/state`, ...).
    pub topic: &'static str,
    /// The schema's name (`flexarm.State`, ...).
    pub schema_name: &'static str,
    /// The schema's encoding ("protobuf" or "jsonschema").
    pub schema_encoding: &'static str,
    /// The schema's data: a `FileDescriptorSet` or a JSON Schema.
    pub schema: Vec<u8>,
    /// The messages' encoding ("protobuf" or "json").
    pub message_encoding: &'static str,
}

/// Simulation time `t` (s) as MCAP log time, ns (negative or non-finite times clamp
/// to 0; a run starts at t = 0).
pub fn log_time_ns(t: f64) -> u64 {
    let ns = (t * 1e9).round();
    if ns.is_finite() && ns > 0.0 {
        ns as u64
    } else {
        0
    }
}

/// Writes a run's MCAP log to `W`, row by row as the simulator produces them.
///
/// The writer holds no row: [`LogWriter::write_new_rows`] writes the rows of the
/// core's [`Log`] it has not written yet; a caller that streams (`flexarm run`)
/// then empties the core's log ([`flexarm_core::sim::Simulator::clear_log`]) and
/// says so with [`LogWriter::log_cleared`], so that memory stays bounded whatever
/// the duration. Messages go to the open MCAP chunk, which closes (is compressed,
/// written and flushed) at the end of the row that fills it ([`ChunkOptions`]:
/// 256 KiB or 1 s of simulated time by default) and on [`LogWriter::flush`]: a row's
/// messages are never split between two chunks, and a run killed at any moment
/// leaves every row of its closed chunks readable (docs/reliability.md).
pub struct LogWriter<W: Write> {
    file: McapFile<W>,
    encoding: Encoding,
    state_channel: u16,
    control_channel: u16,
    scene_channel: u16,
    contact_channel: Option<u16>,
    energy_channel: u16,
    surface_channel: Option<u16>,
    /// `/arm/sensors`, with `[sensors]` only.
    sensors_channel: Option<u16>,
    /// `/arm/impact`, with a rigid surface only.
    impact_channel: Option<u16>,
    /// Events of the core's log's `impacts` (as it is now) already written.
    impacts_written: usize,
    /// The channels as registered, in the order of `new`.
    channels: Vec<ChannelSpec>,
    /// A copy of every message, if any.
    tee: Option<Box<dyn Tee>>,
    /// H of the run's first row, J (the origin of `/arm/energy`'s
    /// `energy_change`; kept here, since a streaming caller empties the core's log).
    energy_first: Option<f64>,
    /// Rows of the core's log (as it is now) already written.
    rows_written: usize,
    /// Rows written since the start, the core's log cleared or not.
    rows_total: u64,
    /// A scene message every this many rows (>= 1).
    scene_every: usize,
    /// A surface message every this many rows (>= 1).
    surface_every: usize,
    /// The surface is a circle: `/arm/contact` carries `radius_error`.
    circle: bool,
    /// Link 1 is flexible: `/arm/state` carries `link1_strain_gauge_angle`.
    link1_flexible: bool,
    /// The arm's drawing: where its points are, for a configuration.
    drawing: ArmDrawing,
    /// Reused configuration `a` of a scene row, 2 + n.
    a: Vec<f64>,
    /// Reused scene points: base, then link 2 from joint 2 to the tip (m, base frame).
    arm_points: Vec<Point3>,
    /// The surface's drawing, m, base frame: a circle's vertices (a line loop) or
    /// a line's two ends (a line strip); empty without a surface.
    surface_points: Vec<Point3>,
    /// Line type of `surface_points`: 1 line loop (circle), 0 line strip (line).
    surface_kind: u8,
}

/// Counts of what a finished log holds.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LogCounts {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
}

impl<W: Write> LogWriter<W> {
    /// Starts the log on `w`: header, schemas, channels, the `scenario` metadata
    /// record and the scenario file attachment (named after `scenario.path`), all
    /// before the first chunk. `encoding` chooses the messages' encoding for every
    /// channel; the chunks are zstd's (see [`LogWriter::with_compression`]).
    pub fn new(w: W, scenario: &Scenario, model: &Model, encoding: Encoding) -> io::Result<Self> {
        Self::with_compression(w, scenario, model, encoding, Some(Compression::Zstd))
    }

    /// [`LogWriter::new`] with the chunks' compression chosen (`flexarm run
    /// --compression`): zstd (the default, at [`ZSTD_LEVEL`] for protobuf, level
    /// 1 for JSON), lz4, or none.
    pub fn with_compression(
        w: W,
        scenario: &Scenario,
        model: &Model,
        encoding: Encoding,
        compression: Option<Compression>,
    ) -> io::Result<Self> {
        let (level, min_match) = match (compression, encoding) {
            (Some(Compression::Zstd), Encoding::Protobuf) => (ZSTD_LEVEL, ZSTD_MIN_MATCH),
            // JSON text compresses far better at zstd's level 1, as before (-1
            // made the paper case's file 1.33 times larger, min_match 4 1.20
            // times, level 2 1.04 times).
            (Some(Compression::Zstd), Encoding::Json) => (1, 0),
            _ => (0, 0),
        };
        Self::with_options(w, scenario, model, encoding, ChunkOptions { compression, level, min_match, ..ChunkOptions::default() })
    }

    /// [`LogWriter::new`] with every chunk option chosen.
    pub fn with_options(
        w: W,
        scenario: &Scenario,
        model: &Model,
        encoding: Encoding,
        options: ChunkOptions,
    ) -> io::Result<Self> {
        let mut file = McapFile::new(w, options)?;
        let n = model.modes();
        let no_meta = BTreeMap::new();
        // The schema of each channel: a JSON Schema, or a protobuf FileDescriptorSet
        // (ours from flexarm_log::proto, the scene's from the Foxglove SDK).
        let mut channels = Vec::new();
        let add = |file: &mut McapFile<W>,
                   channels: &mut Vec<ChannelSpec>,
                   name: &'static str,
                   json_schema: fn(usize) -> Value,
                   topic: &'static str|
         -> io::Result<u16> {
            let bytes = match encoding {
                Encoding::Json => serde_json::to_vec(&json_schema(n)).expect("a JSON value serialises"),
                Encoding::Protobuf if name == "foxglove.SceneUpdate" => {
                    fox::SceneUpdate::get_schema().expect("the SDK's messages have schemas").data.into_owned()
                }
                Encoding::Protobuf => proto::file_descriptor_set(name).expect("flexarm's messages have descriptors"),
            };
            let id = file.add_schema(name, encoding.schema_encoding(), &bytes)?;
            let channel = file.add_channel(id, topic, encoding.message_encoding(), &no_meta)?;
            channels.push(ChannelSpec {
                topic,
                schema_name: name,
                schema_encoding: encoding.schema_encoding(),
                schema: bytes,
                message_encoding: encoding.message_encoding(),
            });
            Ok(channel)
        };
        let state_channel = add(&mut file, &mut channels, "flexarm.State", state_schema, STATE_TOPIC)?;
        let control_channel = add(&mut file, &mut channels, "flexarm.Control", |_| control_schema(), CONTROL_TOPIC)?;
        let scene_channel =
            add(&mut file, &mut channels, "foxglove.SceneUpdate", |_| scene_update_schema(), SCENE_TOPIC)?;
        let energy_channel = add(&mut file, &mut channels, "flexarm.Energy", |_| energy_schema(), ENERGY_TOPIC)?;
        let surface = &scenario.file.surface;
        let (contact_channel, surface_channel) = if surface.shape != flexarm_core::scenario::ShapeKind::None {
            (
                Some(add(&mut file, &mut channels, "flexarm.Contact", |_| contact_schema(), CONTACT_TOPIC)?),
                Some(add(&mut file, &mut channels, "foxglove.SceneUpdate", |_| scene_update_schema(), SURFACE_TOPIC)?),
            )
        } else {
            (None, None)
        };
        let sensors_channel = match scenario.experiment.sensors {
            Some(_) => Some(add(&mut file, &mut channels, "flexarm.Sensors", |_| sensors_schema(), SENSORS_TOPIC)?),
            None => None,
        };
        // Declared after every earlier channel (their ids unchanged), and only
        // with a rigid surface: a log without one is byte for byte the earlier
        // writer's.
        let rigid = surface.shape != flexarm_core::scenario::ShapeKind::None
            && scenario.file.contact.model == flexarm_core::scenario::ContactModel::Rigid;
        let impact_channel = match rigid {
            true => Some(add(&mut file, &mut channels, "flexarm.Impact", |_| impact_schema(), IMPACT_TOPIC)?),
            false => None,
        };

        // The scenario: its text as metadata, its file as an attachment.
        let file_name = scenario
            .path
            .as_deref()
            .and_then(|p| std::path::Path::new(p).file_name())
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| format!("{}.toml", scenario.file.name));
        let mut meta = BTreeMap::new();
        meta.insert("name".to_string(), scenario.file.name.clone());
        meta.insert("file".to_string(), scenario.path.clone().unwrap_or_default());
        meta.insert("text".to_string(), scenario.text.clone());
        meta.insert("flexarm_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        file.write_metadata("scenario", &meta)?;
        file.attach(0, 0, &file_name, "application/toml", scenario.text.as_bytes())?;
        // On disk before the first message: a run killed at once still leaves its
        // channels and scenario.
        file.flush()?;

        let log_rate = scenario.file.sim.log_rate_hz;
        let scene_every = (log_rate / SCENE_RATE_HZ).round().max(1.0) as usize;
        let surface_every = (log_rate * SURFACE_PERIOD_S).round().max(1.0) as usize;
        let surface = surface.surface();
        let circle = surface.is_some_and(|s| s.radius().is_some());
        let reach = model.params.link1.length + model.params.link2.length;
        let (surface_points, surface_kind) = match surface {
            None => (Vec::new(), 0),
            Some(s) => surface_drawing(&s, reach),
        };
        let drawing = ArmDrawing::new(model);
        let scene_points = drawing.points();
        Ok(Self {
            file,
            encoding,
            state_channel,
            control_channel,
            scene_channel,
            contact_channel,
            energy_channel,
            surface_channel,
            sensors_channel,
            impact_channel,
            impacts_written: 0,
            channels,
            tee: None,
            energy_first: None,
            rows_written: 0,
            rows_total: 0,
            scene_every,
            surface_every,
            circle,
            link1_flexible: model.link1_modes() > 0,
            drawing,
            a: vec![0.0; 2 + n],
            arm_points: vec![Point3 { x: 0.0, y: 0.0, z: 0.0 }; scene_points],
            surface_points,
            surface_kind,
        })
    }

    /// The log's channels as registered: topic, schema and encodings (the live
    /// view advertises the very same).
    pub fn channels(&self) -> &[ChannelSpec] {
        &self.channels
    }

    /// Sends a copy of every message written from now on to `tee` (the live view).
    pub fn set_tee(&mut self, tee: Box<dyn Tee>) {
        self.tee = Some(tee);
    }

    /// The caller has emptied the core's log (every row of it written): the next
    /// [`LogWriter::write_new_rows`] starts at its first row.
    pub fn log_cleared(&mut self) {
        self.rows_written = 0;
        self.impacts_written = 0;
    }

    /// Writes the rows of `log` not written yet (`/arm/state`, `/arm/control`, with a
    /// surface `/arm/contact`, `/arm/energy`, every k-th row since the start
    /// `/arm/scene`, and with a surface `/arm/surface` once per [`SURFACE_PERIOD_S`]).
    pub fn write_new_rows(&mut self, model: &Model, log: &Log) -> io::Result<()> {
        let n = log.modes;
        if self.a.len() != 2 + n {
            self.a.resize(2 + n, 0.0);
        }
        for i in self.rows_written..log.len() {
            let t = log.t[i];
            // The events before this row first, so that log times rise.
            self.write_impacts(log, Some(t))?;
            let time = log_time_ns(t);
            match self.encoding {
                Encoding::Json => self.write_json_row(log, i, time)?,
                Encoding::Protobuf => self.write_proto_row(log, i, time)?,
            }
            if self.rows_total % self.scene_every as u64 == 0 {
                self.a[..2].copy_from_slice(&log.theta[2 * i..2 * i + 2]);
                self.a[2..].copy_from_slice(&log.q[n * i..n * i + n]);
                self.write_scene(model, time)?;
            }
            if self.surface_channel.is_some() && self.rows_total % self.surface_every as u64 == 0 {
                self.write_surface(time)?;
            }
            self.rows_written = i + 1;
            self.rows_total += 1;
            // Chunks close between rows, never inside one.
            if self.file.chunk_full() {
                self.file.close_chunk()?;
            }
        }
        // The events after the last row (the log holds them already: the next
        // rows, or the cleared log, come after them).
        self.write_impacts(log, None)
    }

    /// The `/arm/impact` messages of the events of `log` not written yet, up to
    /// (and not after) time `until` (s; `None`: every one).
    fn write_impacts(&mut self, log: &Log, until: Option<f64>) -> io::Result<()> {
        let Some(channel) = self.impact_channel else {
            return Ok(());
        };
        while let Some(e) = log.impacts.get(self.impacts_written) {
            if until.is_some_and(|t| e.t > t) {
                break;
            }
            let time = log_time_ns(e.t);
            match self.encoding {
                Encoding::Json => self.write(channel, IMPACT_TOPIC, time, |b| json_into(b, &ImpactMsg::from(e)))?,
                Encoding::Protobuf => self.write(channel, IMPACT_TOPIC, time, |b| pb::impact(b, e))?,
            }
            self.impacts_written += 1;
        }
        Ok(())
    }

    /// Row `i` of `log` as JSON messages.
    fn write_json_row(&mut self, log: &Log, i: usize, time: u64) -> io::Result<()> {
        let n = log.modes;
        let t = log.t[i];
        let state = StateMsg {
            t,
            theta: &log.theta[2 * i..2 * i + 2],
            theta_dot: &log.theta_dot[2 * i..2 * i + 2],
            q: &log.q[n * i..n * i + n],
            q_dot: &log.q_dot[n * i..n * i + n],
            tip: &log.tip[2 * i..2 * i + 2],
            tip_deflection: log.tip_deflection[i],
            energy: log.energy[i],
            strain_gauge_angle: log.strain_gauge_angle[i],
            link1_strain_gauge_angle: self.link1_flexible.then(|| log.link1_strain_gauge_angle[i]),
        };
        self.write(self.state_channel, STATE_TOPIC, time, |b| json_into(b, &state))?;
        let control = ControlMsg {
            t,
            tau: &log.tau[2 * i..2 * i + 2],
            theta_desired: &log.theta_desired[2 * i..2 * i + 2],
            lambda: &log.lambda[2 * i..2 * i + 2],
            lambda_desired: &log.lambda_desired[2 * i..2 * i + 2],
            phase: log.phase[i].name(),
            force_desired: Some(log.force_desired[i]).filter(|f| !f.is_nan()),
            tau_cmd: pb::tau_cmd(log, i),
            saturated_1: log.saturated.get(2 * i).copied().unwrap_or(false),
            saturated_2: log.saturated.get(2 * i + 1).copied().unwrap_or(false),
        };
        self.write(self.control_channel, CONTROL_TOPIC, time, |b| json_into(b, &control))?;
        if let Some(channel) = self.contact_channel {
            let contact = ContactMsg {
                t,
                in_contact: log.in_contact[i],
                normal_force: log.normal_force[i],
                radius_error: self.circle.then(|| log.radius_error[i]),
                gap: log.gap[i],
                tangential_force: log.tangential_force[i],
                slip_speed: log.slip_speed[i],
                stick: log.stick[i],
            };
            self.write(channel, CONTACT_TOPIC, time, |b| json_into(b, &contact))?;
        }
        if let Some(channel) = self.sensors_channel.filter(|_| i < log.normal_force_measured.len()) {
            let sensors = SensorsMsg {
                t,
                theta: &log.theta_measured[2 * i..2 * i + 2],
                theta_dot: &log.theta_dot_measured[2 * i..2 * i + 2],
                strain_gauge_angle: log.strain_gauge_angle_measured[i],
                link1_strain_gauge_angle: self.link1_flexible.then(|| log.link1_strain_gauge_angle_measured[i]),
                normal_force: log.normal_force_measured[i],
            };
            self.write(channel, SENSORS_TOPIC, time, |b| json_into(b, &sensors))?;
        }
        if let Some(energy) = self.energy_row(log, i) {
            self.write(self.energy_channel, ENERGY_TOPIC, time, |b| json_into(b, &energy))?;
        }
        Ok(())
    }

    /// Row `i`'s `/arm/energy` message, `None` for a log without the balance's
    /// columns (one read back from a file written before them). `energy_change`
    /// is from the run's first row, which the writer remembers: a streaming caller
    /// has dropped it from the core's log.
    fn energy_row(&mut self, log: &Log, i: usize) -> Option<proto::Energy> {
        if i >= log.residual.len() {
            return None;
        }
        let h0 = *self.energy_first.get_or_insert(log.energy[i]);
        Some(energy_message(log, i, h0))
    }

    /// Row `i` of `log` as protobuf messages (the same fields as JSON), encoded
    /// straight into the open chunk ([`pb`]).
    fn write_proto_row(&mut self, log: &Log, i: usize, time: u64) -> io::Result<()> {
        let link1 = self.link1_flexible;
        self.write(self.state_channel, STATE_TOPIC, time, |b| pb::state(b, log, i, link1))?;
        self.write(self.control_channel, CONTROL_TOPIC, time, |b| pb::control(b, log, i))?;
        if let Some(channel) = self.contact_channel {
            let circle = self.circle;
            self.write(channel, CONTACT_TOPIC, time, |b| pb::contact(b, log, i, circle))?;
        }
        if let Some(channel) = self.sensors_channel.filter(|_| i < log.normal_force_measured.len()) {
            self.write(channel, SENSORS_TOPIC, time, |b| pb::sensors(b, log, i, link1))?;
        }
        if let Some(energy) = self.energy_row(log, i) {
            self.write(self.energy_channel, ENERGY_TOPIC, time, |b| pb::energy(b, &energy))?;
        }
        Ok(())
    }

    /// Writes a metadata record `name` with `metadata` (after the rows written so
    /// far; the summary section indexes it): what a run learns only as it goes,
    /// such as the network loop's counts (`remote_controller`).
    pub fn write_metadata(&mut self, name: &str, metadata: &BTreeMap<String, String>) -> io::Result<()> {
        self.file.write_metadata(name, metadata)
    }

    /// Closes the open chunk and flushes the file, so that a streaming reader can
    /// recover everything written so far should the process be killed.
    pub fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }

    /// Writes the summary section and footer and returns the underlying writer and
    /// the message counts.
    pub fn finish(self) -> io::Result<(W, LogCounts)> {
        let (w, summary) = self.file.finish()?;
        let messages = summary.channels.into_iter().collect();
        Ok((w, LogCounts { messages }))
    }

    /// The bent arm at `self.a` as a line strip from the base through joint 2
    /// along link 2, at log time `ns`.
    fn write_scene(&mut self, model: &Model, ns: u64) -> io::Result<()> {
        self.drawing.points_into(model, &self.a, &mut self.arm_points);
        match self.encoding {
            Encoding::Protobuf => {
                let points = &self.arm_points;
                put(&mut self.file, &mut self.tee, self.scene_channel, SCENE_TOPIC, ns, |b| {
                    scene_into(b, ns, "arm", 0, points, ARM_LINE)
                })
            }
            Encoding::Json => {
                let update = json::json_scene(ns, "arm", 0, &self.arm_points, ARM_LINE);
                put(&mut self.file, &mut self.tee, self.scene_channel, SCENE_TOPIC, ns, |b| json_into(b, &update))
            }
        }
    }

    /// The surface's drawing (a circle as a line loop, a line as a segment) at log
    /// time `ns`.
    fn write_surface(&mut self, ns: u64) -> io::Result<()> {
        let Some(channel) = self.surface_channel else {
            return Ok(());
        };
        match self.encoding {
            Encoding::Protobuf => {
                let (points, kind) = (&self.surface_points, self.surface_kind);
                put(&mut self.file, &mut self.tee, channel, SURFACE_TOPIC, ns, |b| {
                    scene_into(b, ns, "surface", kind, points, SURFACE_LINE)
                })
            }
            Encoding::Json => {
                let update = json::json_scene(ns, "surface", self.surface_kind, &self.surface_points, SURFACE_LINE);
                put(&mut self.file, &mut self.tee, channel, SURFACE_TOPIC, ns, |b| json_into(b, &update))
            }
        }
    }

    /// Writes a message on `channel` (of `topic`) at log time `time`, its data
    /// encoded by `encode` into the open chunk, and hands a copy to the tee.
    fn write(&mut self, channel: u16, topic: &'static str, time: u64, encode: impl FnOnce(&mut Vec<u8>)) -> io::Result<()> {
        put(&mut self.file, &mut self.tee, channel, topic, time, encode)
    }
}

/// [`LogWriter::write`] on the writer's parts (so that `encode` may borrow the
/// others).
fn put<W: Write>(
    file: &mut McapFile<W>,
    tee: &mut Option<Box<dyn Tee>>,
    channel: u16,
    topic: &'static str,
    time: u64,
    encode: impl FnOnce(&mut Vec<u8>),
) -> io::Result<()> {
    let data = file.write_message(channel, time, encode)?;
    if let Some(tee) = tee {
        tee.publish(topic, time, data);
    }
    Ok(())
}

/// Row `i` of `log` (with the balance's columns) as an `/arm/energy` message,
/// `energy_change` from the first row's H `h0` (J).
fn energy_message(log: &Log, i: usize, h0: f64) -> proto::Energy {
    proto::Energy {
        t: log.t[i],
        energy_change: log.energy[i] - h0,
        work_torque: log.work_torque[i],
        dissipation_modal: log.dissipation_modal[i],
        dissipation_friction: log.dissipation_friction[i],
        dissipation_impact: log.dissipation_impact[i],
        contact_potential: log.contact_potential[i],
        dissipation_contact: log.dissipation_contact[i],
        residual: log.residual[i],
    }
}

/// Serialises `msg` as JSON at the end of `buf`. Serialising these plain structs
/// cannot fail (non-finite floats become null).
fn json_into<T: Serialize>(buf: &mut Vec<u8>, msg: &T) {
    serde_json::to_writer(buf, msg).expect("a message serialises");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_time_is_nanoseconds() {
        assert_eq!(log_time_ns(0.0), 0);
        assert_eq!(log_time_ns(0.002), 2_000_000);
        assert_eq!(log_time_ns(5.0), 5_000_000_000);
        assert_eq!(log_time_ns(-1.0), 0);
        assert_eq!(log_time_ns(f64::NAN), 0);
    }
}
