//! `flexarm run --live`: the running simulation served to the Foxglove app over the
//! Foxglove WebSocket protocol, by the Foxglove SDK's server (the `foxglove` crate,
//! which implements the protocol: the handshake, the channel advertisements,
//! subscriptions and the binary message frames). The SDK 0.30 server negotiates the
//! subprotocol `foxglove.sdk.v1` (or `v1.1`), the current name of the protocol once
//! called `foxglove.websocket.v1`; a client offering only the old name gets a 400.
//!
//! The live channels are the log's: the same topics, message encoding and schemas
//! as the MCAP file ([`flexarm_log::LogWriter::channels`]: protobuf messages
//! with `FileDescriptorSet` schemas by default, JSON with JSON Schemas under
//! `--encoding json`), each message published as the very bytes written to the
//! file (a [`Tee`]), so that one Foxglove layout serves both. The SDK sends a
//! protobuf schema base64-encoded in the channel advertisement, as the protocol
//! asks for binary schema encodings. The
//! server also has the `time` capability and broadcasts the simulation time, so the
//! app's clock follows the simulation.
//!
//! Pacing (`--speed`) is the run loop's (`cmd/run.rs`, `Pacing`): the rows of
//! simulation time t (from the run's start t0) are handed to the log writer, and
//! so published here, no earlier than `(t - t0) / speed` of wall time after the
//! run started; a simulation slower than that publishes as fast as it goes. The
//! writer thread never sleeps, and the run's summary books the wait as pacing.

use crate::error::CliError;
use flexarm_log::{ChannelSpec, Tee};
use flexarm_core::Scenario;
use foxglove::websocket::Capability;
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Wall time between two broadcasts of the simulation time (the app's clock).
const TIME_EVERY: Duration = Duration::from_millis(20);

/// The Foxglove WebSocket server of a live run.
pub struct LiveServer {
    server: Option<WebSocketServerHandle>,
    /// The channels' context: the server and the channels hold it weakly only.
    _context: Arc<Context>,
    /// The channels by topic.
    channels: Vec<(&'static str, Arc<RawChannel>)>,
    /// Wall time of the last time broadcast.
    last_time: Option<Instant>,
    /// The address the server listens on.
    pub address: SocketAddr,
}

impl LiveServer {
    /// Starts the server on `bind:port` (port 0: any free port) with the channels
    /// `specs` of `scenario`'s log (as its writer registered them). A port in use or
    /// an address this host does not have is bad input (exit status 2).
    pub fn start(bind: IpAddr, port: u16, scenario: &Scenario, specs: &[ChannelSpec]) -> Result<Self, CliError> {
        let context = Context::new();
        let mut channels = Vec::with_capacity(specs.len());
        for spec in specs {
            let topic = spec.topic;
            let channel = ChannelBuilder::new(topic)
                .schema(Schema::new(spec.schema_name, spec.schema_encoding, spec.schema.clone()))
                .message_encoding(spec.message_encoding)
                .context(&context)
                .build_raw()
                .map_err(|e| CliError::Output(std::io::Error::other(format!("live view: channel {topic}: {e}"))))?;
            channels.push((topic, channel));
        }
        let server = WebSocketServer::new()
            .name(format!("flexarm {}", scenario.file.name))
            .bind(bind.to_string(), port)
            .capabilities([Capability::Time])
            .context(&context)
            .start_blocking()
            .map_err(|e| {
                CliError::Input(format!(
                    "--bind {bind} --port {port}: cannot start the live view's WebSocket server: {e} \
                     (choose another --port, 0 for any free one, or an address of this host for --bind)"
                ))
            })?;
        let address = SocketAddr::new(bind, server.port());
        Ok(Self { server: Some(server), _context: context, channels, last_time: None, address })
    }
}

impl Tee for LiveServer {
    fn publish(&mut self, topic: &'static str, log_time: u64, data: &[u8]) {
        // No pacing here: the run loop hands rows over only when they are due
        // (cmd/run.rs, `Pacing`), so the writer thread never waits for the clock.
        if let Some((_, channel)) = self.channels.iter().find(|(t, _)| *t == topic) {
            channel.log_with_meta(data, PartialMetadata::with_log_time(log_time));
        }
        // The clock, at most every TIME_EVERY of wall time: time messages share the
        // server's control queue, whose overflow drops the client.
        if topic == flexarm_log::STATE_TOPIC && self.last_time.is_none_or(|l| l.elapsed() >= TIME_EVERY) {
            if let Some(server) = &self.server {
                server.broadcast_time(log_time);
                self.last_time = Some(Instant::now());
            }
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
    }
}
