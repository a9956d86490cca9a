//! `flexarm recover`: a closed, indexed log made from one that ends early (the
//! `.partial` file of a killed run, a log cut short), which every reader takes,
//! Foxglove's and the mcap libraries' seeking readers included.
//!
//! The records are read as [`crate::read`] reads them ([`crate::scan`]: bounded,
//! hostile-proof, every complete record up to the first one that does not read)
//! and written anew by flexarm's own writer: the schemas, channels, metadata
//! (the scenario among them) and attachments (the scenario file), then every
//! message of the rows that [`crate::read`] recovers (a last instant that lacks
//! some of its messages is left out, so that the log reads back as the same rows)
//! in their order, with their sequence numbers and times, in chunks as `flexarm
//! run` makes them, and the summary section with its indexes. A metadata record
//! `recovery` says where the log came from and what was dropped.

use crate::read::{parse, LogError, Recovery};
use crate::scan::{scan, Damaged, Ending, Item, Limits};
use crate::write::mcap_file::{ChunkOptions, Compression, McapFile};
use crate::{Encoding, STATE_TOPIC};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;

/// What [`recover`] wrote.
#[derive(Clone, Debug)]
pub struct Recovered {
    /// What was recovered (the rows, the times, the bytes dropped).
    pub recovery: Recovery,
    /// Messages written.
    pub messages: u64,
}

/// Writes to `out` a closed log of what `bytes` (a log that ends early, named
/// `name` in messages) holds. A log that is closed already, one that is damaged
/// and one that is no flexarm log are [`LogError::Invalid`]; a failure of `out`
/// is [`LogError::Io`].
pub fn recover<W: Write>(bytes: &[u8], name: &str, out: W) -> Result<Recovered, LogError> {
    // The rows that read back: their last instant bounds the messages copied.
    let file = parse(bytes, name)?;
    let Some(recovery) = file.recovery else {
        return Err(LogError::Invalid(format!("{name}: the log is closed already (it has its summary): there is nothing to recover")));
    };
    let last_time = file.log.t.last().map(|&t| crate::log_time_ns(t));

    // The records again, now written: the compression of the log's chunks, the
    // encoding of its /arm/state channel for the level.
    let bad = |why: String| LogError::Invalid(format!("{name}: not a valid flexarm MCAP log: {why}"));
    let io = |e: std::io::Error| LogError::Io { message: format!("{name}: writing the recovered log: {e}"), kind: e.kind() };
    let mut compression = None;
    let mut encoding = Encoding::Protobuf;
    probe(bytes, &mut compression, &mut encoding).map_err(|Damaged(why)| bad(why))?;
    let mut options = ChunkOptions { compression, ..ChunkOptions::default() };
    if compression != Some(Compression::Zstd) || encoding == Encoding::Json {
        // As `LogWriter::with_compression` chooses them.
        (options.level, options.min_match) = if compression == Some(Compression::Zstd) { (1, 0) } else { (0, 0) };
    }
    let mut w = McapFile::new(out, options).map_err(io)?;
    let mut schemas: HashMap<u16, u16> = HashMap::new();
    let mut channels: HashMap<u16, u16> = HashMap::new();
    let mut messages = 0u64;
    let mut previous_time = None;
    let mut error: Option<std::io::Error> = None;
    let mut visit = |item: Item<'_>| -> Result<(), String> {
        let done = match item {
            // The summary section (of a log cut inside it) repeats them.
            Item::Schema { id, name, encoding, data } => match schemas.contains_key(&id) {
                true => Ok(()),
                false => w.add_schema(&name, &encoding, data).map(|new| {
                    schemas.insert(id, new);
                }),
            },
            Item::Channel { id, .. } if channels.contains_key(&id) => Ok(()),
            Item::Channel { id, schema_id, topic, message_encoding, metadata } => {
                let schema = if schema_id == 0 { Some(0) } else { schemas.get(&schema_id).copied() };
                let Some(schema) = schema else {
                    return Err(format!("channel {topic} names schema {schema_id}, which comes nowhere before it"));
                };
                w.add_channel(schema, &topic, &message_encoding, &metadata).map(|new| {
                    channels.insert(id, new);
                })
            }
            Item::Metadata { name, metadata } => w.write_metadata(&name, &metadata),
            Item::Attachment { log_time, create_time, name, media_type, data } => {
                w.attach(log_time, create_time, &name, &media_type, data)
            }
            Item::Message { channel_id, log_time, data, .. } => {
                if last_time.is_none_or(|last| log_time > last) {
                    return Ok(());
                }
                let Some(&channel) = channels.get(&channel_id) else {
                    return Err(format!("a message on channel {channel_id}, which comes nowhere before it"));
                };
                // Chunks close between instants, as `flexarm run` closes them
                // between rows.
                let closed = if previous_time != Some(log_time) && w.chunk_full() { w.close_chunk() } else { Ok(()) };
                previous_time = Some(log_time);
                messages += 1;
                closed.and_then(|()| w.write_message(channel, log_time, |b| b.extend_from_slice(data)).map(drop))
            }
        };
        done.map_err(|e| {
            let text = e.to_string();
            error = Some(e);
            text
        })
    };
    let scanned = scan(bytes, Limits::default(), &mut visit);
    if let Some(e) = error {
        return Err(io(e));
    }
    match scanned.map_err(|Damaged(why)| bad(why))? {
        Ending::CutShort { .. } => {}
        Ending::Closed => unreachable!("parse found the log not closed"),
    }
    let mut meta = BTreeMap::new();
    meta.insert("from".to_string(), name.to_string());
    meta.insert("message".to_string(), recovery.message());
    meta.insert("rows".to_string(), recovery.rows.to_string());
    meta.insert("t_last".to_string(), format!("{}", recovery.t_last));
    w.write_metadata("recovery", &meta).map_err(io)?;
    w.finish().map_err(io)?;
    Ok(Recovered { recovery, messages })
}

/// The compression of the log's first message chunk and the encoding of its
/// /arm/state channel.
fn probe(bytes: &[u8], compression: &mut Option<Compression>, encoding: &mut Encoding) -> Result<(), Damaged> {
    // The chunks' compression is in their headers, which the scanner does not
    // hand on: the first chunk record after the header says it.
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        if len > (bytes.len() - pos - 9) as u64 {
            break;
        }
        if bytes[pos] == crate::write::mcap_file::op::CHUNK && len >= 32 {
            let body = &bytes[pos + 9..pos + 9 + len as usize];
            let n = u32::from_le_bytes(body[28..32].try_into().expect("4 bytes")) as usize;
            *compression = match body.get(32..32 + n) {
                Some(b"zstd") => Some(Compression::Zstd),
                Some(b"lz4") => Some(Compression::Lz4),
                _ => None,
            };
            if *compression == Some(Compression::Zstd) || *compression == Some(Compression::Lz4) || n == 0 {
                break;
            }
        }
        pos += 9 + len as usize;
    }
    let mut visit = |item: Item<'_>| {
        if let Item::Channel { topic, message_encoding, .. } = item {
            if topic == STATE_TOPIC && message_encoding == "json" {
                *encoding = Encoding::Json;
            }
        }
        Ok(())
    };
    scan(bytes, Limits::default(), &mut visit).map(drop)
}
