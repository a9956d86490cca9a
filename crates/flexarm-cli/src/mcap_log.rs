//! The MCAP log of a run (interfaces.md, "MCAP log"), kept in the CLI so that the
//! core stays free of I/O.
//!
//! Two encodings ([`Encoding`], `flexarm run --encoding`), both read natively by
//! Foxglove, with the same topics, schema names, fields and meanings:
//!
//! - `protobuf` (the default): protobuf messages, each channel's schema a
//!   `FileDescriptorSet` (schema encoding "protobuf"). Our messages are
//!   [`flexarm_log::proto`]'s; the scene is the Foxglove SDK's typed
//!   `foxglove::messages::SceneUpdate`. With zstd chunks 0.89 of the JSON log's
//!   size, written with 0.56 of its CPU time (docs/performance.md, "The log").
//! - `json`: JSON with a JSON Schema (no `$ref`: Foxglove does not follow
//!   references), the format written before the protobuf encoding, bit for bit.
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
//! an attachment. The summary section and its indexes are the mcap writer's default.

use flexarm_core::constraint::{Shape, Surface};
use flexarm_core::sim::Log;
use flexarm_core::{Model, Scenario};
use flexarm_log::proto;
pub use flexarm_log::Encoding;
use foxglove::messages as fox;
use foxglove::Encode as _;
use mcap::records::{MessageHeader, Metadata};
pub use mcap::Compression;
use mcap::{Attachment, WriteOptions, Writer};
use prost::Message as _;
use serde::Serialize;
use serde_json::{json, Value};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Target rate of `/arm/scene` messages, Hz (Foxglove's 3D panel needs no more).
pub const SCENE_RATE_HZ: f64 = 50.0;
/// Simulated time between two `/arm/surface` messages, s.
pub const SURFACE_PERIOD_S: f64 = 1.0;
/// Points of the line strip along link 2 (joint 2 to the tip, inclusive).
const LINK2_POINTS: usize = 20;
/// Points drawn along a flexible link 1 between the base and joint 2 (exclusive of
/// both): a rigid link 1 is the straight segment base - joint 2.
const LINK1_POINTS: usize = 10;
/// Vertices of the surface circle's line loop.
const CIRCLE_POINTS: usize = 72;

pub use flexarm_log::{CONTACT_TOPIC, CONTROL_TOPIC, ENERGY_TOPIC, SCENE_TOPIC, STATE_TOPIC, SURFACE_TOPIC};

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
#[cfg_attr(not(feature = "live"), allow(dead_code))]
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

/// A `/arm/state` message.
#[derive(Serialize)]
struct StateMsg<'a> {
    t: f64,
    theta: &'a [f64],
    theta_dot: &'a [f64],
    q: &'a [f64],
    q_dot: &'a [f64],
    tip: &'a [f64],
    tip_deflection: f64,
    energy: f64,
    strain_gauge_angle: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    link1_strain_gauge_angle: Option<f64>,
}

/// A `/arm/control` message.
#[derive(Serialize)]
struct ControlMsg<'a> {
    t: f64,
    tau: &'a [f64],
    theta_desired: &'a [f64],
    lambda: &'a [f64],
    lambda_desired: &'a [f64],
    phase: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    force_desired: Option<f64>,
}

/// A `/arm/contact` message.
#[derive(Serialize)]
struct ContactMsg {
    t: f64,
    in_contact: bool,
    normal_force: f64,
    /// On a circle only.
    #[serde(skip_serializing_if = "Option::is_none")]
    radius_error: Option<f64>,
    gap: f64,
    tangential_force: f64,
    slip_speed: f64,
    stick: bool,
}

// foxglove.SceneUpdate and the parts of it used here (foxglove-sdk
// schemas/jsonschema/SceneUpdate.json); every field is written, empty where unused.

#[derive(Serialize)]
struct Time {
    sec: u32,
    nsec: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Point3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct Pose {
    position: Point3,
    orientation: Quaternion,
}

#[derive(Serialize)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

#[derive(Serialize)]
struct LinePrimitive<'a> {
    /// 0 line strip, 1 line loop, 2 line list.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    /// Line width, m (not scale invariant).
    thickness: f64,
    scale_invariant: bool,
    points: &'a [Point3],
    color: Color,
    colors: [Color; 0],
    indices: [u32; 0],
}

#[derive(Serialize)]
struct SceneEntity<'a> {
    timestamp: Time,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [(); 0],
    arrows: [(); 0],
    cubes: [(); 0],
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Vec<LinePrimitive<'a>>,
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

#[derive(Serialize)]
struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: Vec<SceneEntity<'a>>,
}

/// Frame of every scene entity: the base frame, joint 1 at the origin, x-y the plane
/// of motion.
const FRAME_ID: &str = "base";

/// Writes a run's MCAP log to `W`, row by row as the simulator produces them.
///
/// The writer holds no row: [`LogWriter::write_new_rows`] writes the rows of the
/// core's [`Log`] it has not written yet; a caller that streams (`flexarm run`)
/// then empties the core's log ([`flexarm_core::sim::Simulator::clear_log`]) and
/// says so with [`LogWriter::log_cleared`], so that memory stays bounded whatever
/// the duration. Messages go to the current MCAP chunk; [`LogWriter::flush`]
/// closes it.
pub struct LogWriter<W: Write + Seek> {
    writer: Writer<W>,
    encoding: Encoding,
    state_channel: u16,
    control_channel: u16,
    scene_channel: u16,
    contact_channel: Option<u16>,
    energy_channel: u16,
    surface_channel: Option<u16>,
    /// Next sequence number per channel: state, control, scene, contact, energy,
    /// surface.
    sequence: [u32; 6],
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
    /// Reused serialisation buffer.
    buf: Vec<u8>,
    /// Reused scene points: base, then link 2 from joint 2 to the tip (m, base frame).
    arm_points: Vec<Point3>,
    /// The surface's drawing, m, base frame: a circle's vertices (a line loop) or
    /// a line's two ends (a line strip); empty without a surface.
    surface_points: Vec<Point3>,
    /// Line type of `surface_points`: 1 line loop (circle), 0 line strip (line).
    surface_kind: u8,
    /// Protobuf only: the messages, refilled in place for each row (their vectors
    /// keep their capacity: nothing is allocated per row).
    pb_state: proto::State,
    pb_control: proto::Control,
    pb_contact: proto::Contact,
    /// Protobuf only: the scene, built once; each row changes its stamps and the
    /// arm's points.
    pb_scene: fox::SceneUpdate,
    /// Protobuf only: the surface's scene, built once (its stamps change).
    pb_surface: fox::SceneUpdate,
}

/// Counts of what a finished log holds.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LogCounts {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts the log on `w`: header, schemas, channels, the `scenario` metadata
    /// record and the scenario file attachment (named after `scenario.path`).
    /// `encoding` chooses the messages' encoding for every channel.
    pub fn new(w: W, scenario: &Scenario, model: &Model, encoding: Encoding) -> mcap::McapResult<Self> {
        Self::with_compression(w, scenario, model, encoding, Some(Compression::Zstd))
    }

    /// [`LogWriter::new`] with the chunks' compression chosen (`flexarm run
    /// --compression`): zstd level 1 (the default), lz4, or none.
    pub fn with_compression(
        w: W,
        scenario: &Scenario,
        model: &Model,
        encoding: Encoding,
        compression: Option<Compression>,
    ) -> mcap::McapResult<Self> {
        let mut writer = WriteOptions::new()
            .compression(compression)
            // zstd level 1: 0.88 of lz4's file for about a quarter more writing;
            // level 3 (zstd's default) saves 3 % more for 2.5 times the writing
            // (docs/performance.md, "The log"). On one thread: `flexarm run`
            // writes on a thread of its own already, and zstd's workers would
            // compete with the simulation for the cores.
            .compression_level(if matches!(compression, Some(Compression::Zstd)) { 1 } else { 0 })
            .compression_threads(0)
            .profile("")
            .create(w)?;
        let n = model.modes();
        let no_meta = BTreeMap::new();
        // The schema of each channel: a JSON Schema, or a protobuf FileDescriptorSet
        // (ours from flexarm_log::proto, the scene's from the Foxglove SDK).
        let mut channels = Vec::new();
        let add = |writer: &mut Writer<W>,
                   channels: &mut Vec<ChannelSpec>,
                   name: &'static str,
                   json_schema: fn(usize) -> Value,
                   topic: &'static str|
         -> mcap::McapResult<u16> {
            let bytes = match encoding {
                Encoding::Json => serde_json::to_vec(&json_schema(n)).expect("a JSON value serialises"),
                Encoding::Protobuf if name == "foxglove.SceneUpdate" => {
                    fox::SceneUpdate::get_schema().expect("the SDK's messages have schemas").data.into_owned()
                }
                Encoding::Protobuf => proto::file_descriptor_set(name).expect("flexarm's messages have descriptors"),
            };
            let id = writer.add_schema(name, encoding.schema_encoding(), &bytes)?;
            let channel = writer.add_channel(id, topic, encoding.message_encoding(), &no_meta)?;
            channels.push(ChannelSpec {
                topic,
                schema_name: name,
                schema_encoding: encoding.schema_encoding(),
                schema: bytes,
                message_encoding: encoding.message_encoding(),
            });
            Ok(channel)
        };
        let state_channel = add(&mut writer, &mut channels, "flexarm.State", state_schema, STATE_TOPIC)?;
        let control_channel = add(&mut writer, &mut channels, "flexarm.Control", |_| control_schema(), CONTROL_TOPIC)?;
        let scene_channel =
            add(&mut writer, &mut channels, "foxglove.SceneUpdate", |_| scene_update_schema(), SCENE_TOPIC)?;
        let energy_channel = add(&mut writer, &mut channels, "flexarm.Energy", |_| energy_schema(), ENERGY_TOPIC)?;
        let surface = &scenario.file.surface;
        let (contact_channel, surface_channel) = if surface.shape != flexarm_core::scenario::ShapeKind::None {
            (
                Some(add(&mut writer, &mut channels, "flexarm.Contact", |_| contact_schema(), CONTACT_TOPIC)?),
                Some(add(
                    &mut writer,
                    &mut channels,
                    "foxglove.SceneUpdate",
                    |_| scene_update_schema(),
                    SURFACE_TOPIC,
                )?),
            )
        } else {
            (None, None)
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
        writer.write_metadata(&Metadata { name: "scenario".into(), metadata: meta })?;
        writer.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: file_name,
            media_type: "application/toml".into(),
            data: Cow::Borrowed(scenario.text.as_bytes()),
        })?;

        let log_rate = scenario.file.sim.log_rate_hz;
        let scene_every = (log_rate / SCENE_RATE_HZ).round().max(1.0) as usize;
        let surface_every = (log_rate * SURFACE_PERIOD_S).round().max(1.0) as usize;
        let surface = surface.surface();
        let circle = matches!(surface.map(|s| s.shape), Some(Shape::Circle { .. }));
        let reach = model.params.link1.length + model.params.link2.length;
        let (surface_points, surface_kind) = match surface {
            None => (Vec::new(), 0),
            Some(s) => surface_drawing(&s, reach),
        };
        let link1_points = if model.link1_modes() > 0 { LINK1_POINTS } else { 0 };
        let scene_points = 1 + link1_points + LINK2_POINTS;
        let pb_scene = proto_scene("arm", 0, vec![fox::Point3 { x: 0.0, y: 0.0, z: 0.0 }; scene_points], ARM_LINE);
        let pb_points = surface_points.iter().map(|p| fox::Point3 { x: p.x, y: p.y, z: p.z }).collect();
        let pb_surface = proto_scene("surface", surface_kind, pb_points, SURFACE_LINE);
        Ok(Self {
            writer,
            encoding,
            state_channel,
            control_channel,
            scene_channel,
            contact_channel,
            energy_channel,
            surface_channel,
            sequence: [0; 6],
            channels,
            tee: None,
            energy_first: None,
            rows_written: 0,
            rows_total: 0,
            scene_every,
            surface_every,
            circle,
            link1_flexible: model.link1_modes() > 0,
            buf: Vec::with_capacity(1024),
            arm_points: vec![Point3 { x: 0.0, y: 0.0, z: 0.0 }; scene_points],
            surface_points,
            surface_kind,
            pb_state: proto::State::default(),
            pb_control: proto::Control::default(),
            pb_contact: proto::Contact::default(),
            pb_scene,
            pb_surface,
        })
    }

    /// The log's channels as registered: topic, schema and encodings (the live
    /// view advertises the very same).
    #[cfg_attr(not(feature = "live"), allow(dead_code))]
    pub fn channels(&self) -> &[ChannelSpec] {
        &self.channels
    }

    /// Sends a copy of every message written from now on to `tee` (the live view).
    #[cfg_attr(not(feature = "live"), allow(dead_code))]
    pub fn set_tee(&mut self, tee: Box<dyn Tee>) {
        self.tee = Some(tee);
    }

    /// The caller has emptied the core's log (every row of it written): the next
    /// [`LogWriter::write_new_rows`] starts at its first row.
    pub fn log_cleared(&mut self) {
        self.rows_written = 0;
    }

    /// Writes the rows of `log` not written yet (`/arm/state`, `/arm/control`, with a
    /// surface `/arm/contact`, `/arm/energy`, every k-th row since the start
    /// `/arm/scene`, and with a surface `/arm/surface` once per [`SURFACE_PERIOD_S`]).
    pub fn write_new_rows(&mut self, model: &Model, log: &Log) -> mcap::McapResult<()> {
        let n = log.modes;
        let mut a = vec![0.0; 2 + n];
        for i in self.rows_written..log.len() {
            let t = log.t[i];
            let time = log_time_ns(t);
            match self.encoding {
                Encoding::Json => self.write_json_row(log, i, time)?,
                Encoding::Protobuf => self.write_proto_row(log, i, time)?,
            }
            if self.rows_total % self.scene_every as u64 == 0 {
                a[..2].copy_from_slice(&log.theta[2 * i..2 * i + 2]);
                a[2..].copy_from_slice(&log.q[n * i..n * i + n]);
                self.write_scene(model, t, &a)?;
            }
            if self.surface_channel.is_some() && self.rows_total % self.surface_every as u64 == 0 {
                self.write_surface(time)?;
            }
            self.rows_written = i + 1;
            self.rows_total += 1;
        }
        Ok(())
    }

    /// Row `i` of `log` as JSON messages.
    fn write_json_row(&mut self, log: &Log, i: usize, time: u64) -> mcap::McapResult<()> {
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
        self.write_json(0, time, &state)?;
        let control = ControlMsg {
            t,
            tau: &log.tau[2 * i..2 * i + 2],
            theta_desired: &log.theta_desired[2 * i..2 * i + 2],
            lambda: &log.lambda[2 * i..2 * i + 2],
            lambda_desired: &log.lambda_desired[2 * i..2 * i + 2],
            phase: log.phase[i].name(),
            force_desired: Some(log.force_desired[i]).filter(|f| !f.is_nan()),
        };
        self.write_json(1, time, &control)?;
        if self.contact_channel.is_some() {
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
            self.write_json(3, time, &contact)?;
        }
        if let Some(energy) = self.energy_row(log, i) {
            self.write_json(4, time, &energy)?;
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
        Some(proto::Energy {
            t: log.t[i],
            energy_change: log.energy[i] - h0,
            work_torque: log.work_torque[i],
            dissipation_modal: log.dissipation_modal[i],
            dissipation_friction: log.dissipation_friction[i],
            dissipation_impact: log.dissipation_impact[i],
            contact_potential: log.contact_potential[i],
            dissipation_contact: log.dissipation_contact[i],
            residual: log.residual[i],
        })
    }

    /// Row `i` of `log` as protobuf messages (the same fields as JSON).
    fn write_proto_row(&mut self, log: &Log, i: usize, time: u64) -> mcap::McapResult<()> {
        let n = log.modes;
        let t = log.t[i];
        let set = |v: &mut Vec<f64>, from: &[f64]| {
            v.clear();
            v.extend_from_slice(from);
        };
        let s = &mut self.pb_state;
        s.t = t;
        set(&mut s.theta, &log.theta[2 * i..2 * i + 2]);
        set(&mut s.theta_dot, &log.theta_dot[2 * i..2 * i + 2]);
        set(&mut s.q, &log.q[n * i..n * i + n]);
        set(&mut s.q_dot, &log.q_dot[n * i..n * i + n]);
        set(&mut s.tip, &log.tip[2 * i..2 * i + 2]);
        s.tip_deflection = log.tip_deflection[i];
        s.energy = log.energy[i];
        s.strain_gauge_angle = Some(log.strain_gauge_angle[i]);
        s.link1_strain_gauge_angle = self.link1_flexible.then(|| log.link1_strain_gauge_angle[i]);
        self.buf.clear();
        self.pb_state.encode_raw(&mut self.buf);
        self.write_buf(0, time)?;

        let c = &mut self.pb_control;
        c.t = t;
        set(&mut c.tau, &log.tau[2 * i..2 * i + 2]);
        set(&mut c.theta_desired, &log.theta_desired[2 * i..2 * i + 2]);
        set(&mut c.lambda, &log.lambda[2 * i..2 * i + 2]);
        set(&mut c.lambda_desired, &log.lambda_desired[2 * i..2 * i + 2]);
        c.phase.clear();
        c.phase.push_str(log.phase[i].name());
        c.force_desired = Some(log.force_desired[i]).filter(|f| !f.is_nan());
        self.buf.clear();
        self.pb_control.encode_raw(&mut self.buf);
        self.write_buf(1, time)?;

        if self.contact_channel.is_some() {
            self.pb_contact = proto::Contact {
                t,
                in_contact: log.in_contact[i],
                normal_force: log.normal_force[i],
                radius_error: self.circle.then(|| log.radius_error[i]),
                gap: log.gap[i],
                tangential_force: log.tangential_force[i],
                slip_speed: log.slip_speed[i],
                stick: log.stick[i],
            };
            self.buf.clear();
            self.pb_contact.encode_raw(&mut self.buf);
            self.write_buf(3, time)?;
        }
        if let Some(energy) = self.energy_row(log, i) {
            self.buf.clear();
            energy.encode_raw(&mut self.buf);
            self.write_buf(4, time)?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file, so that a streaming reader can
    /// recover everything written so far should the process be killed.
    pub fn flush(&mut self) -> mcap::McapResult<()> {
        self.writer.flush()
    }

    /// Writes the summary section and footer and returns the underlying writer and
    /// the message counts.
    pub fn finish(mut self) -> mcap::McapResult<(W, LogCounts)> {
        let summary = self.writer.finish()?;
        let mut counts = LogCounts::default();
        if let Some(stats) = &summary.stats {
            for (id, channel) in &summary.channels {
                let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                counts.messages.insert(channel.topic.clone(), count);
            }
        }
        Ok((self.writer.into_inner(), counts))
    }

    /// The bent arm at `a` as a line strip from the base through joint 2 along link 2.
    fn write_scene(&mut self, model: &Model, t: f64, a: &[f64]) -> mcap::McapResult<()> {
        let l2 = model.params.link2.length;
        // arm_points[0] stays at the base (joint 1); a flexible link 1's points
        // follow (its bent line); point_position(a, 0) is joint 2.
        let k1 = self.arm_points.len() - 1 - LINK2_POINTS;
        let l1 = model.params.link1.length;
        for (k, p) in self.arm_points[1..1 + k1].iter_mut().enumerate() {
            let [px, py] = model.link1_point_position(a, l1 * (k + 1) as f64 / (k1 + 1) as f64);
            *p = Point3 { x: px, y: py, z: 0.0 };
        }
        for (k, p) in self.arm_points[1 + k1..].iter_mut().enumerate() {
            let x = l2 * k as f64 / (LINK2_POINTS - 1) as f64;
            let [px, py] = model.point_position(a, x);
            *p = Point3 { x: px, y: py, z: 0.0 };
        }
        let ns = log_time_ns(t);
        self.buf.clear();
        match self.encoding {
            Encoding::Protobuf => {
                set_stamps(&mut self.pb_scene, ns);
                for (p, q) in self.pb_scene.entities[0].lines[0].points.iter_mut().zip(&self.arm_points) {
                    *p = fox::Point3 { x: q.x, y: q.y, z: q.z };
                }
                self.pb_scene.encode_raw(&mut self.buf);
            }
            Encoding::Json => {
                let update = json_scene(ns, "arm", 0, &self.arm_points, ARM_LINE);
                serde_json::to_writer(&mut self.buf, &update).expect("a scene serialises");
            }
        }
        self.write_buf(2, ns)
    }

    /// The surface's drawing (a circle as a line loop, a line as a segment) at log
    /// time `ns`.
    fn write_surface(&mut self, ns: u64) -> mcap::McapResult<()> {
        self.buf.clear();
        match self.encoding {
            Encoding::Protobuf => {
                set_stamps(&mut self.pb_surface, ns);
                self.pb_surface.encode_raw(&mut self.buf);
            }
            Encoding::Json => {
                let update = json_scene(ns, "surface", self.surface_kind, &self.surface_points, SURFACE_LINE);
                serde_json::to_writer(&mut self.buf, &update).expect("a scene serialises");
            }
        }
        self.write_buf(5, ns)
    }

    /// Serialises `msg` into the reused buffer and writes it on channel `which`
    /// (0 state, 1 control, 2 scene, 3 contact, 4 energy, 5 surface).
    fn write_json<T: Serialize>(&mut self, which: usize, time: u64, msg: &T) -> mcap::McapResult<()> {
        self.buf.clear();
        // Serialising these plain structs cannot fail (non-finite floats become null).
        serde_json::to_writer(&mut self.buf, msg).expect("a message serialises");
        self.write_buf(which, time)
    }

    /// Writes the reused buffer as a message on channel `which` (0 state, 1 control,
    /// 2 scene, 3 contact, 4 energy, 5 surface) at log time `time`, and hands a copy
    /// to the tee.
    fn write_buf(&mut self, which: usize, time: u64) -> mcap::McapResult<()> {
        let (channel_id, topic) = match which {
            0 => (self.state_channel, STATE_TOPIC),
            1 => (self.control_channel, CONTROL_TOPIC),
            2 => (self.scene_channel, SCENE_TOPIC),
            4 => (self.energy_channel, ENERGY_TOPIC),
            5 => match self.surface_channel {
                Some(id) => (id, SURFACE_TOPIC),
                None => return Ok(()),
            },
            _ => match self.contact_channel {
                Some(id) => (id, CONTACT_TOPIC),
                None => return Ok(()),
            },
        };
        let header = MessageHeader { channel_id, sequence: self.sequence[which], log_time: time, publish_time: time };
        self.sequence[which] += 1;
        self.writer.write_to_known_channel(&header, &self.buf)?;
        if let Some(tee) = &mut self.tee {
            tee.publish(topic, time, &self.buf);
        }
        Ok(())
    }
}

/// Thickness (m) and colour (RGBA) of a scene line.
type LineStyle = (f64, [f64; 4]);
/// The arm's line: 1 cm, blue.
const ARM_LINE: LineStyle = (0.01, [0.2, 0.5, 1.0, 1.0]);
/// The surface's line: 5 mm, grey.
const SURFACE_LINE: LineStyle = (0.005, [0.6, 0.6, 0.6, 1.0]);

/// Sets the stamps of every entity of `update` to log time `ns`.
fn set_stamps(update: &mut fox::SceneUpdate, ns: u64) {
    let stamp = fox::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
    for entity in &mut update.entities {
        entity.timestamp = Some(stamp.clone());
    }
}

/// A JSON `SceneUpdate` of one entity `id` at log time `ns`: one line of type
/// `kind` (0 line strip, 1 line loop) through `points`, in frame [`FRAME_ID`].
fn json_scene<'a>(
    ns: u64,
    id: &'a str,
    kind: u8,
    points: &'a [Point3],
    (thickness, [r, g, b, a]): LineStyle,
) -> SceneUpdate<'a> {
    let stamp = Time { sec: (ns / 1_000_000_000) as u32, nsec: (ns % 1_000_000_000) as u32 };
    let line = LinePrimitive {
        kind,
        pose: Pose {
            position: Point3 { x: 0.0, y: 0.0, z: 0.0 },
            orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
        },
        thickness,
        scale_invariant: false,
        points,
        color: Color { r, g, b, a },
        colors: [],
        indices: [],
    };
    let entity = SceneEntity {
        timestamp: stamp,
        frame_id: FRAME_ID,
        id,
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: [],
        arrows: [],
        cubes: [],
        spheres: [],
        cylinders: [],
        lines: vec![line],
        triangles: [],
        texts: [],
        models: [],
    };
    SceneUpdate { deletions: [], entities: vec![entity] }
}

/// The protobuf form of [`json_scene`] (stamps zero here, set per message by
/// [`set_stamps`]), with every field the JSON writes (empty lists are no bytes in
/// protobuf).
fn proto_scene(id: &str, kind: u8, points: Vec<fox::Point3>, (thickness, [r, g, b, a]): LineStyle) -> fox::SceneUpdate {
    let line = fox::LinePrimitive {
        r#type: i32::from(kind),
        pose: Some(fox::Pose {
            position: Some(fox::Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            orientation: Some(fox::Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
        thickness,
        scale_invariant: false,
        points,
        color: Some(fox::Color { r, g, b, a }),
        colors: Vec::new(),
        indices: Vec::new(),
    };
    let entity = fox::SceneEntity {
        timestamp: Some(fox::Timestamp::new(0, 0)),
        frame_id: FRAME_ID.to_string(),
        id: id.to_string(),
        lifetime: Some(fox::Duration::new(0, 0)),
        frame_locked: false,
        lines: vec![line],
        ..Default::default()
    };
    fox::SceneUpdate { deletions: Vec::new(), entities: vec![entity] }
}

/// The scene's drawing of `surface` for an arm of reach `reach` (l1 + l2, m): a
/// circle as [`CIRCLE_POINTS`] vertices about its centre (line loop, kind 1); a line
/// as the segment of it within 1.2 reach of joint 1, at least 0.2 reach long either
/// side of the foot of joint 1 (line strip of two points, kind 0), so that it spans
/// every point the tip can touch.
fn surface_drawing(surface: &Surface, reach: f64) -> (Vec<Point3>, u8) {
    match surface.shape {
        Shape::Circle { center, radius } => {
            let points = (0..CIRCLE_POINTS)
                .map(|k| {
                    let phi = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
                    Point3 { x: center[0] + radius * phi.cos(), y: center[1] + radius * phi.sin(), z: 0.0 }
                })
                .collect();
            (points, 1)
        }
        Shape::Line { point, normal } => {
            let (a, b) = line_segment(point, normal, 1.2 * reach, 0.2 * reach);
            (vec![Point3 { x: a[0], y: a[1], z: 0.0 }, Point3 { x: b[0], y: b[1], z: 0.0 }], 0)
        }
    }
}

/// The ends of the segment of the line through `point` with unit normal `normal`
/// that lies within `radius` (m) of the origin, at least `min_half` (m) either side
/// of the foot of the origin on the line.
pub fn line_segment(point: [f64; 2], normal: [f64; 2], radius: f64, min_half: f64) -> ([f64; 2], [f64; 2]) {
    let d = normal[0] * point[0] + normal[1] * point[1];
    let foot = [d * normal[0], d * normal[1]];
    let tangent = [-normal[1], normal[0]];
    let half = (radius * radius - d * d).max(0.0).sqrt().max(min_half);
    (
        [foot[0] - half * tangent[0], foot[1] - half * tangent[1]],
        [foot[0] + half * tangent[0], foot[1] + half * tangent[1]],
    )
}

/// `{"type": "array", "items": number, exactly len}` with a description.
fn numbers(len: usize, description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": len, "maxItems": len, "description": description})
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

/// Schema of `flexarm.State` for `n` modes.
pub fn state_schema(n: usize) -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.State",
        "description": "State of the flexible two-link arm at one sample instant",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "theta": numbers(2, "joint angles [theta1, theta2], rad"),
            "theta_dot": numbers(2, "joint rates, rad/s"),
            "q": numbers(n, "modal amplitudes of link 2, m"),
            "q_dot": numbers(n, "modal rates of link 2, m/s"),
            "tip": numbers(2, "tip position [X, Y] in the base frame, deflection included, m"),
            "tip_deflection": number("tip deflection in link 2's rotating frame, m"),
            "energy": number("free Hamiltonian H(a, p), J"),
            "strain_gauge_angle": number("strain-gauge deflection angle of link 2, ((l2 - x_g)/3) w''(x_g) at arm.link2.gauge_position, rad (unfiltered)"),
            "link1_strain_gauge_angle": number("strain-gauge deflection angle of a flexible link 1, ((l1 - x_g1)/3) w1''(x_g1) at arm.link1.gauge_position, rad (unfiltered; absent for a rigid link 1: 0)"),
        },
        "required": ["t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "energy", "strain_gauge_angle"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Control`. Without a controller the desired values and the
/// multipliers are zero and `phase` is "free".
pub fn control_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Control",
        "description": "Joint torques applied and the controller's references",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "tau": numbers(2, "joint torques held over the control period, N m"),
            "theta_desired": numbers(2, "desired joint angles, rad (with a controller)"),
            "lambda": numbers(2, "Lagrange multipliers of the contact constraint (with a controller)"),
            "lambda_desired": numbers(2, "desired multipliers (with a controller)"),
            "force_desired": number("the law's set normal force, N (absent for a law with none)"),
            "phase": {"type": "string", "enum": ["free", "approach", "contact"],
                      "description": "\"free\" without a controller; \"approach\" or \"contact\" with one"},
        },
        "required": ["t", "tau", "theta_desired", "lambda", "lambda_desired", "phase"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Energy`: the energy balance, cumulative from the first row
/// (flexarm_core::energy; docs/model.md, "Energy balance").
pub fn energy_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Energy",
        "description": "Energy balance of the run, cumulative from the first row: \
                        energy_change = work_torque - dissipation_modal - dissipation_friction - dissipation_impact \
                        - (contact_potential - its first value) - dissipation_contact + residual",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "energy_change": number("H - H0, the change of the free Hamiltonian, J"),
            "work_torque": number("work of the joint torques on the arm, J"),
            "dissipation_modal": number("energy dissipated by the modal damping, J"),
            "dissipation_friction": number("energy dissipated by friction, J"),
            "dissipation_impact": number("energy lost in impacts (the jumps of H at contact events), J"),
            "contact_potential": number("spring energy stored in a compliant surface, J"),
            "dissipation_contact": number("energy dissipated by a compliant surface, J"),
            "residual": number("what the terms leave unexplained: the integrator's error, J"),
        },
        "required": ["t", "energy_change", "work_torque", "dissipation_modal", "dissipation_friction",
                     "dissipation_impact", "contact_potential", "dissipation_contact", "residual"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Contact`. `radius_error` is written on a circle only.
pub fn contact_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Contact",
        "description": "Contact of the tip with the surface. `gap` is the signed distance on every shape; \
                        `radius_error` is written on a circle only (absent on a line, where a radius has no meaning)",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "in_contact": {"type": "boolean", "description": "the tip touches the surface"},
            "normal_force": number("normal force, N, >= 0 pushes the tip out of the surface"),
            "radius_error": number("circle only: |tip - center| minus the surface radius, m"),
            "gap": number("signed distance of the tip from the surface, m, >= 0 on the free side"),
            "tangential_force": number("friction force on the tip along the surface tangent (the outward normal turned by +90 degrees), N"),
            "slip_speed": number("tip speed along the surface tangent, m/s"),
            "stick": {"type": "boolean", "description": "the contact sticks (rigid contact with friction, no slip)"},
        },
        "required": ["t", "in_contact", "normal_force", "gap", "tangential_force", "slip_speed", "stick"],
        "additionalProperties": false
    })
}

/// Schema of `foxglove.SceneUpdate`, self-contained (no `$ref`), after foxglove-sdk's
/// `schemas/jsonschema/SceneUpdate.json`; the primitive kinds not written here are
/// arrays of objects.
pub fn scene_update_schema() -> Value {
    let time = json!({
        "type": "object",
        "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
        "required": ["sec", "nsec"]
    });
    let vector3 = json!({
        "type": "object",
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
        "required": ["x", "y", "z"]
    });
    let quaternion = json!({
        "type": "object",
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}},
        "required": ["x", "y", "z", "w"]
    });
    let color = json!({
        "type": "object",
        "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}},
        "required": ["r", "g", "b", "a"]
    });
    let pose = json!({
        "type": "object",
        "properties": {"position": vector3, "orientation": quaternion},
        "required": ["position", "orientation"]
    });
    let line = json!({
        "title": "foxglove.LinePrimitive",
        "type": "object",
        "properties": {
            "type": {"type": "integer", "enum": [0, 1, 2], "description": "0 line strip, 1 line loop, 2 line list"},
            "pose": pose,
            "thickness": {"type": "number", "minimum": 0},
            "scale_invariant": {"type": "boolean"},
            "points": {"type": "array", "items": vector3},
            "color": color,
            "colors": {"type": "array", "items": color},
            "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}}
        },
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"]
    });
    let objects = json!({"type": "array", "items": {"type": "object"}});
    let entity = json!({
        "title": "foxglove.SceneEntity",
        "type": "object",
        "properties": {
            "timestamp": time,
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": time,
            "frame_locked": {"type": "boolean"},
            "metadata": {"type": "array", "items": {
                "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
                "required": ["key", "value"]
            }},
            "arrows": objects,
            "cubes": objects,
            "spheres": objects,
            "cylinders": objects,
            "lines": {"type": "array", "items": line},
            "triangles": objects,
            "texts": objects,
            "models": objects
        },
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                     "spheres", "cylinders", "lines", "triangles", "texts", "models"]
    });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {
                "type": "object",
                "properties": {"timestamp": time, "type": {"type": "integer", "enum": [0, 1]}, "id": {"type": "string"}},
                "required": ["timestamp", "type", "id"]
            }},
            "entities": {"type": "array", "items": entity}
        },
        "required": ["deletions", "entities"]
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    #[test]
    fn log_time_is_nanoseconds() {
        assert_eq!(log_time_ns(0.0), 0);
        assert_eq!(log_time_ns(0.002), 2_000_000);
        assert_eq!(log_time_ns(5.0), 5_000_000_000);
        assert_eq!(log_time_ns(-1.0), 0);
        assert_eq!(log_time_ns(f64::NAN), 0);
    }

    #[test]
    fn a_line_is_drawn_across_the_reach() {
        // The wall X = 0.7 m, reach 1 m: the segment within 1.2 m of joint 1.
        let (a, b) = line_segment([0.7, 0.3], [1.0, 0.0], 1.2, 0.2);
        let half = (1.2f64 * 1.2 - 0.7 * 0.7).sqrt();
        assert_eq!((a[0], b[0]), (0.7, 0.7));
        assert!((a[1] + half).abs() < 1e-12 && (b[1] - half).abs() < 1e-12, "{a:?} {b:?}");
        // A line beyond the radius still gets the minimum half-length.
        let (a, b) = line_segment([0.0, 2.0], [0.0, -1.0], 1.0, 0.2);
        assert!((a[1] - 2.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12);
        assert!(((a[0] - b[0]).abs() - 0.4).abs() < 1e-12);
    }

    #[test]
    fn contact_schema_requires_the_gap_not_the_radius_error() {
        let s = contact_schema();
        let required: Vec<&str> = s["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        for k in ["gap", "tangential_force", "slip_speed", "stick"] {
            assert!(required.contains(&k) && s["properties"].get(k).is_some(), "{k}");
        }
        assert!(!required.contains(&"radius_error") && s["properties"].get("radius_error").is_some());
    }

    #[test]
    fn the_protobuf_messages_have_the_json_schemas_fields() {
        // Foxglove's Plot panel finds a field by its path in either encoding.
        let json = [
            ("flexarm.State", state_schema(2)),
            ("flexarm.Control", control_schema()),
            ("flexarm.Contact", contact_schema()),
            ("flexarm.Energy", energy_schema()),
        ];
        assert_eq!(json.len(), proto::FIELDS.len());
        for ((name, schema), (proto_name, fields)) in json.iter().zip(proto::FIELDS) {
            assert_eq!(*name, proto_name);
            let mut want: Vec<&str> = schema["properties"].as_object().unwrap().keys().map(String::as_str).collect();
            let mut got: Vec<&str> = fields.iter().map(|(f, _)| *f).collect();
            want.sort_unstable();
            got.sort_unstable();
            assert_eq!(got, want, "{name}");
        }
    }

    #[test]
    fn the_scene_schema_is_the_sdks() {
        let schema = fox::SceneUpdate::get_schema().unwrap();
        assert_eq!((schema.name.as_str(), schema.encoding.as_str()), ("foxglove.SceneUpdate", "protobuf"));
        let points = vec![fox::Point3 { x: 1.0, y: 0.0, z: 0.0 }; 3];
        let mut scene = proto_scene("surface", 1, points, SURFACE_LINE);
        set_stamps(&mut scene, 2_500_000_000);
        let back = fox::SceneUpdate::decode(&scene.encode_to_vec()[..]).unwrap();
        assert_eq!(back, scene);
        assert_eq!(back.entities.len(), 1);
        let entity = &back.entities[0];
        assert_eq!((entity.id.as_str(), entity.lines[0].r#type, entity.lines[0].points.len()), ("surface", 1, 3));
        assert_eq!(entity.timestamp, Some(fox::Timestamp::new(2, 500_000_000)));
        assert_eq!(entity.lifetime, Some(fox::Duration::new(0, 0)), "shown until replaced");
    }

    #[test]
    fn schemas_have_no_refs() {
        for s in [state_schema(2), control_schema(), contact_schema(), scene_update_schema(), energy_schema()] {
            assert!(!s.to_string().contains("$ref"));
        }
    }
}
