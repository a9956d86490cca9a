//! The MCAP log of a flexarm run, as the command line writes it (README.md,
//! "Command line": the topics and their fields), shared by the command line (which writes and reads it), the Python
//! module (`flexarm.read_log`, which reads it) and any other user of the library:
//! the topic names, the encodings, the protobuf form of the messages ([`proto`]),
//! writing a log from the core's [`flexarm_core::sim::Log`] rows ([`mod@write`]: the
//! channels and schemas, both encodings, the Foxglove scene, a writer thread) and
//! reading one back into a `Log` ([`mod@read`]). The core stays free of I/O.

#![warn(missing_docs)]

pub mod proto;
pub mod read;
pub mod recover;
pub mod scan;
pub mod write;

#[cfg(test)]
mod recovery_tests;

pub use read::{parse, read, LogError, LogFile, Recovery};
pub use write::thread::{HandOver, LogThread, WriterTimes};
pub use write::{log_time_ns, ChannelSpec, Compression, LogCounts, LogWriter, Tee};

/// Topic of the arm's state, one message per log row (`flexarm.State`).
pub const STATE_TOPIC: &str = "/arm/state";
/// Topic of the torques and references, one message per row (`flexarm.Control`).
pub const CONTROL_TOPIC: &str = "/arm/control";
/// Topic of the contact, one message per row with a surface (`flexarm.Contact`).
pub const CONTACT_TOPIC: &str = "/arm/contact";
/// Topic of the rigid contact's events, one message per impact or stick impulse
/// (`flexarm.Impact`): a channel only when the surface is rigid (`contact.model =
/// "rigid"`, the only law with impulses). Logs written before it have none.
pub const IMPACT_TOPIC: &str = "/arm/impact";
/// Topic of the energy balance, one message per row (`flexarm.Energy`). Logs
/// written before the balance was recorded have no such channel.
pub const ENERGY_TOPIC: &str = "/arm/energy";
/// Topic of the measured signals, one message per row of a run with `[sensors]`
/// (`flexarm.Sensors`): what the law read. Absent from an ideal run's log.
pub const SENSORS_TOPIC: &str = "/arm/sensors";
/// Topic of the Foxglove 3D scene: the bent arm (`foxglove.SceneUpdate`).
pub const SCENE_TOPIC: &str = "/arm/scene";
/// Topic of the surface's drawing in the Foxglove 3D scene (`foxglove.SceneUpdate`),
/// once a second of simulated time. Logs written before it have the surface as an
/// entity of every `/arm/scene` message instead.
pub const SURFACE_TOPIC: &str = "/arm/surface";

/// How the messages of a log are encoded. Both are read natively by Foxglove.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// Protobuf messages with protobuf schemas (`FileDescriptorSet`s): our
    /// messages from [`proto`], the scene as the Foxglove SDK's
    /// `foxglove.SceneUpdate`. The default: smaller than the JSON log and written
    /// with a fraction of its CPU time (docs/performance.md, "The log").
    #[default]
    Protobuf,
    /// JSON messages with JSON Schemas (the format of flexarm 0.1 before the
    /// protobuf encoding, kept bit for bit).
    Json,
}

impl Encoding {
    /// The MCAP message encoding of the channels ("protobuf" or "json").
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::Protobuf => "protobuf",
            Encoding::Json => "json",
        }
    }

    /// The MCAP schema encoding of the channels' schemas ("protobuf" or
    /// "jsonschema").
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Encoding::Protobuf => "protobuf",
            Encoding::Json => "jsonschema",
        }
    }
}
