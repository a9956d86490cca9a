//! The MCAP container the log is written in (<https://mcap.dev/spec>): magic,
//! header, schemas, channels, metadata and attachments in the data section, the
//! messages in compressed chunks each followed by its message indexes, then the
//! summary section (schemas, channels, statistics, chunk, attachment and metadata
//! indexes, summary offsets) and the footer. The layout is the one the mcap crate's
//! writer produces, record for record; what differs is how a chunk is made.
//!
//! Why not the mcap crate's writer: it streams every message record into the
//! chunk's compressor in seven small writes (each a call into zstd's or lz4's
//! streaming API and a CRC update), which cost about two thirds of the log
//! writer's CPU time (docs/performance.md, "The log"). Here a message record is
//! built in place in the open chunk's buffer (its header copied in, its data
//! encoded straight after it, its length patched), and a chunk is compressed in
//! one call when it closes. Nothing is allocated per message: the chunk buffer, the
//! compressed buffer and the per-channel message indexes keep their capacity from
//! chunk to chunk.
//!
//! A chunk closes when [`McapFile::close_chunk`] is called (the log writer does it
//! at row boundaries once the chunk reaches its size or time span, and on every
//! flush); closing writes the chunk and its message indexes and flushes the
//! underlying writer, so that a process killed afterwards leaves every closed chunk
//! on disk for a streaming reader (or `flexarm recover`). Schemas and channels go
//! into the first chunk (compressed, as the mcap crate's writer does), the metadata
//! and the attachments after it, all before the first message: a file cut
//! anywhere after them still names its channels and holds its scenario.
//!
//! No seeking: every record is written once, in order, so any `Write` will do.

use std::collections::BTreeMap;
use std::io::{self, Write};

/// The 8 bytes that open and close an MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP spec, "Records").
pub(crate) mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Compression of the chunks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// Zstandard frames (MCAP compression "zstd").
    Zstd,
    /// LZ4 frames (MCAP compression "lz4").
    Lz4,
}

/// How chunks are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChunkOptions {
    /// Compression of each chunk (`None`: uncompressed chunks).
    pub compression: Option<Compression>,
    /// zstd's level (negative levels are its fast ones); lz4 has one, its default
    /// (fast) mode.
    pub level: i32,
    /// zstd's shortest match, bytes (`ZSTD_c_minMatch`, 3..=7; 0: the level's own,
    /// 5 or 6 at the fast levels).
    pub min_match: u32,
    /// A chunk is closed once its uncompressed records reach this many bytes (the
    /// log writer checks at row boundaries, so a chunk may exceed it by a row).
    pub max_bytes: usize,
    /// ... or once its messages span this much log time, ns.
    pub max_span_ns: u64,
}

/// Bytes a chunk holds at most before it closes, uncompressed (the log writer's
/// default; the mcap crate's too): with [`CHUNK_SPAN_NS`], what bounds a killed
/// run's loss (docs/reliability.md). The paper case's protobuf rows reach the time
/// span first (about 240 kB a second at 500 Hz), its JSON rows this.
pub const CHUNK_BYTES: usize = 1024 * 1024;

/// Log time a chunk spans at most before it closes, ns (1 s of simulated time).
pub const CHUNK_SPAN_NS: u64 = 1_000_000_000;

impl Default for ChunkOptions {
    fn default() -> Self {
        Self {
            compression: Some(Compression::Zstd),
            level: super::ZSTD_LEVEL,
            min_match: super::ZSTD_MIN_MATCH,
            max_bytes: CHUNK_BYTES,
            max_span_ns: CHUNK_SPAN_NS,
        }
    }
}

/// A channel as registered.
#[derive(Clone, Debug)]
pub(crate) struct ChannelInfo {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// A schema as registered.
#[derive(Clone, Debug)]
pub(crate) struct SchemaInfo {
    pub id: u16,
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// What a finished file holds: the channels and their message counts.
#[derive(Clone, Debug, Default)]
pub(crate) struct Summary {
    /// (topic, messages) per channel, in channel order.
    pub channels: Vec<(String, u64)>,
}

/// `A Chunk Index record` (MCAP spec), kept for the summary.
struct ChunkIndex {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// The chunks' compressor, made once and reused.
enum Codec {
    None,
    Zstd(Box<zstd::bulk::Compressor<'static>>),
    Lz4,
}

impl Codec {
    fn new(options: &ChunkOptions) -> io::Result<Self> {
        Ok(match options.compression {
            None => Codec::None,
            // One thread (no workers): the log already has a thread of its own, and
            // zstd's would compete with the simulation for the cores.
            Some(Compression::Zstd) => {
                let mut c = zstd::bulk::Compressor::new(options.level)?;
                if options.min_match > 0 {
                    c.set_parameter(zstd::zstd_safe::CParameter::MinMatch(options.min_match))?;
                }
                Codec::Zstd(Box::new(c))
            }
            Some(Compression::Lz4) => Codec::Lz4,
        })
    }

    /// The MCAP name of the compression ("" for none).
    fn name(&self) -> &'static str {
        match self {
            Codec::None => "",
            Codec::Zstd(_) => "zstd",
            Codec::Lz4 => "lz4",
        }
    }

    /// Compresses `input` into `out` (cleared first); `None`: leave it as it is.
    fn compress(&mut self, input: &[u8], out: &mut Vec<u8>) -> io::Result<bool> {
        out.clear();
        match self {
            Codec::None => Ok(false),
            Codec::Zstd(c) => {
                out.reserve(zstd::zstd_safe::compress_bound(input.len()));
                c.compress_to_buffer(input, out)?;
                Ok(true)
            }
            Codec::Lz4 => {
                lz4_frame(input, out)?;
                Ok(true)
            }
        }
    }
}

/// Largest block of an lz4 frame here (its frame descriptor's 256 KiB): a chunk of
/// the paper case is one or two.
const LZ4_BLOCK: usize = 256 * 1024;

/// The frame header of every lz4 frame here (lz4's `lz4_Frame_format.md`): magic,
/// FLG (version 01, independent blocks, no block checksum, no content size, no
/// content checksum, no dictionary: the chunk has its CRC), BD (blocks of at most
/// 256 KiB) and the header checksum, `(XXH32(FLG BD, 0) >> 8) & 0xFF`.
const LZ4_FRAME_HEADER: [u8; 7] = {
    let (flg, bd) = (0b0110_0000u8, 5u8 << 4);
    [0x04, 0x22, 0x4D, 0x18, flg, bd, (xxh32(&[flg, bd]) >> 8) as u8]
};

/// XXH32 with seed 0 of fewer than 16 bytes (the lz4 frame's header checksum).
const fn xxh32(data: &[u8]) -> u32 {
    const P1: u32 = 2_654_435_761;
    const P2: u32 = 2_246_822_519;
    const P3: u32 = 3_266_489_917;
    const P4: u32 = 668_265_263;
    const P5: u32 = 374_761_393;
    let mut h = P5.wrapping_add(data.len() as u32);
    let mut i = 0;
    while i + 4 <= data.len() {
        let k = u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
        h = h.wrapping_add(k.wrapping_mul(P3)).rotate_left(17).wrapping_mul(P4);
        i += 4;
    }
    while i < data.len() {
        h = h.wrapping_add((data[i] as u32).wrapping_mul(P5)).rotate_left(11).wrapping_mul(P1);
        i += 1;
    }
    h ^= h >> 15;
    h = h.wrapping_mul(P2);
    h ^= h >> 13;
    h = h.wrapping_mul(P3);
    h ^ (h >> 16)
}

/// `input` as one lz4 frame at the end of `out`: [`LZ4_FRAME_HEADER`], blocks of
/// at most [`LZ4_BLOCK`] bytes each compressed in one call of lz4's block API
/// (stored as they are when that does not make them smaller, as the format
/// allows), the end mark. By hand, since the lz4 crate's frame encoder allocates
/// a context and a block buffer for each frame, and compressing a chunk through
/// it cost twice as much.
fn lz4_frame(input: &[u8], out: &mut Vec<u8>) -> io::Result<()> {
    out.extend_from_slice(&LZ4_FRAME_HEADER);
    for block in input.chunks(LZ4_BLOCK) {
        let at = out.len();
        let bound = lz4::block::compress_bound(block.len())?;
        out.resize(at + 4 + bound, 0);
        let n = lz4::block::compress_to_buffer(block, None, false, &mut out[at + 4..])?;
        let size = if n < block.len() {
            out.truncate(at + 4 + n);
            n as u32
        } else {
            out.truncate(at + 4);
            out.extend_from_slice(block);
            block.len() as u32 | 0x8000_0000
        };
        out[at..at + 4].copy_from_slice(&size.to_le_bytes());
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    Ok(())
}

/// `W` with the count of the bytes written and their running CRC-32 (the data
/// section's, then the summary section's).
struct Counting<W> {
    inner: W,
    position: u64,
    crc: crc32fast::Hasher,
}

impl<W: Write> Counting<W> {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.inner.write_all(bytes)?;
        self.crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }
}

/// An MCAP file being written to `W`.
pub(crate) struct McapFile<W: Write> {
    out: Option<Counting<W>>,
    options: ChunkOptions,
    codec: Codec,
    schemas: Vec<SchemaInfo>,
    channels: Vec<ChannelInfo>,
    /// Per channel (by position in `channels`): the next sequence number and the
    /// messages written.
    sequence: Vec<u32>,
    counts: Vec<u64>,
    /// Records of the open chunk, uncompressed.
    chunk: Vec<u8>,
    /// The open chunk's first and last log time (no message yet: `None`).
    chunk_times: Option<(u64, u64)>,
    /// Per channel (by position): (log time, offset in `chunk`) of its messages in
    /// the open chunk.
    index: Vec<Vec<(u64, u64)>>,
    /// Reused: the compressed chunk, and one record's bytes.
    compressed: Vec<u8>,
    record: Vec<u8>,
    message_times: Option<(u64, u64)>,
    chunk_indexes: Vec<ChunkIndex>,
    /// (offset, length, log time, create time, data size, name, media type).
    attachment_indexes: Vec<(u64, u64, u64, u64, u64, String, String)>,
    /// (offset, length, name).
    metadata_indexes: Vec<(u64, u64, String)>,
    finished: bool,
}

/// Message-index entries each channel reserves when it is added.
const INDEX_RESERVED: usize = 64;

// Little-endian primitives of the MCAP records.
#[inline]
fn u16le(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}
#[inline]
fn u32le(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
#[inline]
fn u64le(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
/// A `String`: uint32 length, then UTF-8 bytes.
#[inline]
fn string(b: &mut Vec<u8>, s: &str) {
    u32le(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}
/// A `Map<string, string>`: uint32 length in bytes, then key-value pairs.
fn string_map(b: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    let at = b.len();
    u32le(b, 0);
    for (k, v) in map {
        string(b, k);
        string(b, v);
    }
    let len = (b.len() - at - 4) as u32;
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
}
/// Starts a record of opcode `op` in `b` (its length patched by [`end_record`]);
/// returns where it starts.
#[inline]
fn begin_record(b: &mut Vec<u8>, op: u8) -> usize {
    let at = b.len();
    b.push(op);
    u64le(b, 0);
    at
}
#[inline]
fn end_record(b: &mut [u8], at: usize) {
    let len = (b.len() - at - 9) as u64;
    b[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
}

impl<W: Write> McapFile<W> {
    /// Starts the file: magic and header (`profile` empty, `library` flexarm's).
    pub fn new(w: W, options: ChunkOptions) -> io::Result<Self> {
        let mut file = Self {
            out: Some(Counting { inner: w, position: 0, crc: crc32fast::Hasher::new() }),
            codec: Codec::new(&options)?,
            options,
            schemas: Vec::new(),
            channels: Vec::new(),
            sequence: Vec::new(),
            counts: Vec::new(),
            chunk: Vec::with_capacity(options.max_bytes + options.max_bytes / 4),
            chunk_times: None,
            index: Vec::new(),
            compressed: Vec::new(),
            record: Vec::with_capacity(256),
            message_times: None,
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            finished: false,
        };
        file.out()?.write_all(MAGIC)?;
        let mut r = std::mem::take(&mut file.record);
        r.clear();
        let at = begin_record(&mut r, op::HEADER);
        string(&mut r, "");
        string(&mut r, concat!("flexarm-log/", env!("CARGO_PKG_VERSION")));
        end_record(&mut r, at);
        file.out()?.write_all(&r)?;
        file.record = r;
        Ok(file)
    }

    fn out(&mut self) -> io::Result<&mut Counting<W>> {
        self.out.as_mut().ok_or_else(|| io::Error::other("the MCAP file is finished"))
    }

    /// Writes the record built by `body` into the data section, outside any chunk
    /// (the open one is closed first); returns its offset and length.
    fn write_record(&mut self, op: u8, body: impl FnOnce(&mut Vec<u8>)) -> io::Result<(u64, u64)> {
        self.close_chunk()?;
        let mut r = std::mem::take(&mut self.record);
        r.clear();
        let at = begin_record(&mut r, op);
        body(&mut r);
        end_record(&mut r, at);
        let out = self.out()?;
        let offset = out.position;
        let written = out.write_all(&r);
        let len = r.len() as u64;
        self.record = r;
        written.map(|()| (offset, len))
    }

    /// Registers a schema (one with the same name, encoding and data is reused)
    /// and returns its id.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        if let Some(s) = self.schemas.iter().find(|s| s.name == name && s.encoding == encoding && s.data == data) {
            return Ok(s.id);
        }
        let id = self.schemas.len() as u16 + 1;
        // Into the open chunk, as the mcap crate's writer does: compressed with the
        // channels (a protobuf schema is a few kB), and before any message.
        let at = begin_record(&mut self.chunk, op::SCHEMA);
        u16le(&mut self.chunk, id);
        string(&mut self.chunk, name);
        string(&mut self.chunk, encoding);
        u32le(&mut self.chunk, data.len() as u32);
        self.chunk.extend_from_slice(data);
        end_record(&mut self.chunk, at);
        self.schemas.push(SchemaInfo { id, name: name.into(), encoding: encoding.into(), data: data.into() });
        Ok(id)
    }

    /// Registers a channel of `topic` on schema `schema_id` and returns its id.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<u16> {
        let id = self.channels.len() as u16 + 1;
        let at = begin_record(&mut self.chunk, op::CHANNEL);
        u16le(&mut self.chunk, id);
        u16le(&mut self.chunk, schema_id);
        string(&mut self.chunk, topic);
        string(&mut self.chunk, message_encoding);
        string_map(&mut self.chunk, metadata);
        end_record(&mut self.chunk, at);
        self.channels.push(ChannelInfo {
            id,
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            metadata: metadata.clone(),
        });
        self.sequence.push(0);
        self.counts.push(0);
        // Room for a chunk's worth of a rare channel's entries (`/arm/impact`):
        // its first message, a run's first impact, does not allocate.
        self.index.push(Vec::with_capacity(INDEX_RESERVED));
        Ok(id)
    }

    /// Writes a metadata record.
    pub fn write_metadata(&mut self, name: &str, metadata: &BTreeMap<String, String>) -> io::Result<()> {
        let (offset, length) = self.write_record(op::METADATA, |r| {
            string(r, name);
            string_map(r, metadata);
        })?;
        self.metadata_indexes.push((offset, length, name.to_string()));
        Ok(())
    }

    /// Writes an attachment record (its CRC over the fields before it, as the spec
    /// says).
    pub fn attach(&mut self, log_time: u64, create_time: u64, name: &str, media_type: &str, data: &[u8]) -> io::Result<()> {
        let (offset, length) = self.write_record(op::ATTACHMENT, |r| {
            let from = r.len();
            u64le(r, log_time);
            u64le(r, create_time);
            string(r, name);
            string(r, media_type);
            u64le(r, data.len() as u64);
            r.extend_from_slice(data);
            let crc = crc32fast::hash(&r[from..]);
            u32le(r, crc);
        })?;
        self.attachment_indexes.push((
            offset,
            length,
            log_time,
            create_time,
            data.len() as u64,
            name.to_string(),
            media_type.to_string(),
        ));
        Ok(())
    }

    /// Appends a message on channel `channel` (an id from [`McapFile::add_channel`])
    /// at `log_time` (also its publish time) to the open chunk: `encode` writes its
    /// data after the record's header. Returns the data written.
    pub fn write_message(&mut self, channel: u16, log_time: u64, encode: impl FnOnce(&mut Vec<u8>)) -> io::Result<&[u8]> {
        let k = usize::from(channel).wrapping_sub(1);
        if k >= self.channels.len() {
            return Err(io::Error::other(format!("MCAP channel {channel} was never added")));
        }
        if self.out.is_none() {
            return Err(io::Error::other("the MCAP file is finished"));
        }
        let sequence = self.sequence[k];
        self.sequence[k] = sequence.wrapping_add(1);
        self.counts[k] += 1;
        let at = self.chunk.len();
        // Message: opcode, length, channel_id u16, sequence u32, log_time u64,
        // publish_time u64, data.
        let mut head = [0u8; 31];
        head[0] = op::MESSAGE;
        head[9..11].copy_from_slice(&channel.to_le_bytes());
        head[11..15].copy_from_slice(&sequence.to_le_bytes());
        head[15..23].copy_from_slice(&log_time.to_le_bytes());
        head[23..31].copy_from_slice(&log_time.to_le_bytes());
        self.chunk.extend_from_slice(&head);
        encode(&mut self.chunk);
        end_record(&mut self.chunk, at);
        self.index[k].push((log_time, at as u64));
        self.chunk_times = Some(match self.chunk_times {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        Ok(&self.chunk[at + 31..])
    }

    /// Whether the open chunk has reached its size or its time span.
    pub fn chunk_full(&self) -> bool {
        match self.chunk_times {
            None => false,
            Some((a, b)) => self.chunk.len() >= self.options.max_bytes || b - a >= self.options.max_span_ns,
        }
    }

    /// Closes the open chunk, if any: compresses it, writes it and its message
    /// indexes, and flushes the underlying writer.
    pub fn close_chunk(&mut self) -> io::Result<()> {
        if self.chunk.is_empty() {
            return Ok(());
        }
        // A chunk of schemas and channels only has no messages: times 0.
        let (start, end) = match self.chunk_times.take() {
            Some((start, end)) => {
                self.message_times = Some(match self.message_times {
                    None => (start, end),
                    Some((a, b)) => (a.min(start), b.max(end)),
                });
                (start, end)
            }
            None => (0, 0),
        };
        let crc = crc32fast::hash(&self.chunk);
        let compressed = self.codec.compress(&self.chunk, &mut self.compressed)?;
        let data: &[u8] = if compressed { &self.compressed } else { &self.chunk };
        // Chunk: message_start_time, message_end_time, uncompressed_size,
        // uncompressed_crc, compression, records (uint64 length, bytes).
        let mut r = std::mem::take(&mut self.record);
        r.clear();
        let at = begin_record(&mut r, op::CHUNK);
        u64le(&mut r, start);
        u64le(&mut r, end);
        u64le(&mut r, self.chunk.len() as u64);
        u32le(&mut r, crc);
        string(&mut r, self.codec.name());
        u64le(&mut r, data.len() as u64);
        let head_len = r.len();
        let record_len = (head_len - at - 9 + data.len()) as u64;
        r[at + 1..at + 9].copy_from_slice(&record_len.to_le_bytes());
        let out = self.out.as_mut().ok_or_else(|| io::Error::other("the MCAP file is finished"))?;
        let offset = out.position;
        out.write_all(&r)?;
        out.write_all(data)?;
        let length = out.position - offset;
        // Its message indexes, one record per channel that has messages in it
        // (channel order): channel_id, then (log_time, offset) pairs.
        let mut message_index_offsets = Vec::new();
        r.clear();
        for (k, entries) in self.index.iter_mut().enumerate() {
            if entries.is_empty() {
                continue;
            }
            message_index_offsets.push((self.channels[k].id, out.position + r.len() as u64));
            let at = begin_record(&mut r, op::MESSAGE_INDEX);
            u16le(&mut r, self.channels[k].id);
            u32le(&mut r, (entries.len() * 16) as u32);
            for &(time, offset) in entries.iter() {
                u64le(&mut r, time);
                u64le(&mut r, offset);
            }
            end_record(&mut r, at);
            entries.clear();
        }
        out.write_all(&r)?;
        out.inner.flush()?;
        self.chunk_indexes.push(ChunkIndex {
            start,
            end,
            offset,
            length,
            message_index_offsets,
            message_index_length: r.len() as u64,
            compressed_size: data.len() as u64,
            uncompressed_size: self.chunk.len() as u64,
        });
        self.record = r;
        self.chunk.clear();
        Ok(())
    }

    /// Closes the open chunk and flushes the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        self.out()?.inner.flush()
    }

    /// The channels and their message counts so far.
    pub fn summary(&self) -> Summary {
        Summary {
            channels: self.channels.iter().zip(&self.counts).map(|(c, &n)| (c.topic.clone(), n)).collect(),
        }
    }

    /// Closes the open chunk and writes the data end, the summary section, the
    /// footer and the closing magic; returns the underlying writer and the summary.
    /// After an error the file is left as it is (a streaming reader still reads
    /// its closed chunks).
    pub fn finish(mut self) -> io::Result<(W, Summary)> {
        self.finish_in_place()?;
        let summary = self.summary();
        let out = self.out.take().ok_or_else(|| io::Error::other("the MCAP file is finished"))?;
        Ok((out.inner, summary))
    }

    fn finish_in_place(&mut self) -> io::Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        self.close_chunk()?;
        // Data End: the CRC of every byte before it.
        let data_crc = self.out()?.crc.clone().finalize();
        self.write_record(op::DATA_END, |r| u32le(r, data_crc))?;
        let summary_start = self.out()?.position;
        self.out()?.crc = crc32fast::Hasher::new();

        // The summary's groups, each remembered for the summary offsets.
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut r = std::mem::take(&mut self.record);
        let mut group = |file: &mut Self, r: &mut Vec<u8>, opcode: u8| -> io::Result<()> {
            if r.is_empty() {
                return Ok(());
            }
            let out = file.out()?;
            let start = out.position;
            out.write_all(r)?;
            groups.push((opcode, start, r.len() as u64));
            r.clear();
            Ok(())
        };
        r.clear();
        for s in &self.schemas {
            let at = begin_record(&mut r, op::SCHEMA);
            u16le(&mut r, s.id);
            string(&mut r, &s.name);
            string(&mut r, &s.encoding);
            u32le(&mut r, s.data.len() as u32);
            r.extend_from_slice(&s.data);
            end_record(&mut r, at);
        }
        group(self, &mut r, op::SCHEMA)?;
        for c in &self.channels {
            let at = begin_record(&mut r, op::CHANNEL);
            u16le(&mut r, c.id);
            u16le(&mut r, c.schema_id);
            string(&mut r, &c.topic);
            string(&mut r, &c.message_encoding);
            string_map(&mut r, &c.metadata);
            end_record(&mut r, at);
        }
        group(self, &mut r, op::CHANNEL)?;
        // Statistics: counts, the messages' time range, messages per channel
        // (channels that have any).
        let (t0, t1) = self.message_times.unwrap_or((0, 0));
        let at = begin_record(&mut r, op::STATISTICS);
        u64le(&mut r, self.counts.iter().sum());
        u16le(&mut r, self.schemas.len() as u16);
        u32le(&mut r, self.channels.len() as u32);
        u32le(&mut r, self.attachment_indexes.len() as u32);
        u32le(&mut r, self.metadata_indexes.len() as u32);
        u32le(&mut r, self.chunk_indexes.len() as u32);
        u64le(&mut r, t0);
        u64le(&mut r, t1);
        let with_messages: Vec<(u16, u64)> =
            self.channels.iter().zip(&self.counts).filter(|(_, &n)| n > 0).map(|(c, &n)| (c.id, n)).collect();
        u32le(&mut r, (with_messages.len() * 10) as u32);
        for (id, n) in with_messages {
            u16le(&mut r, id);
            u64le(&mut r, n);
        }
        end_record(&mut r, at);
        group(self, &mut r, op::STATISTICS)?;
        for c in &self.chunk_indexes {
            let at = begin_record(&mut r, op::CHUNK_INDEX);
            u64le(&mut r, c.start);
            u64le(&mut r, c.end);
            u64le(&mut r, c.offset);
            u64le(&mut r, c.length);
            u32le(&mut r, (c.message_index_offsets.len() * 10) as u32);
            for &(id, offset) in &c.message_index_offsets {
                u16le(&mut r, id);
                u64le(&mut r, offset);
            }
            u64le(&mut r, c.message_index_length);
            string(&mut r, self.codec.name());
            u64le(&mut r, c.compressed_size);
            u64le(&mut r, c.uncompressed_size);
            end_record(&mut r, at);
        }
        group(self, &mut r, op::CHUNK_INDEX)?;
        for (offset, length, log_time, create_time, size, name, media_type) in &self.attachment_indexes {
            let at = begin_record(&mut r, op::ATTACHMENT_INDEX);
            u64le(&mut r, *offset);
            u64le(&mut r, *length);
            u64le(&mut r, *log_time);
            u64le(&mut r, *create_time);
            u64le(&mut r, *size);
            string(&mut r, name);
            string(&mut r, media_type);
            end_record(&mut r, at);
        }
        group(self, &mut r, op::ATTACHMENT_INDEX)?;
        for (offset, length, name) in &self.metadata_indexes {
            let at = begin_record(&mut r, op::METADATA_INDEX);
            u64le(&mut r, *offset);
            u64le(&mut r, *length);
            string(&mut r, name);
            end_record(&mut r, at);
        }
        group(self, &mut r, op::METADATA_INDEX)?;
        let summary_offset_start = self.out()?.position;
        for &(opcode, start, length) in &groups {
            let at = begin_record(&mut r, op::SUMMARY_OFFSET);
            r.push(opcode);
            u64le(&mut r, start);
            u64le(&mut r, length);
            end_record(&mut r, at);
        }
        // Footer: summary_start, summary_offset_start, summary_crc (of the summary
        // section up to and including the footer's first two fields), then magic.
        let at = begin_record(&mut r, op::FOOTER);
        r[at + 1..at + 9].copy_from_slice(&20u64.to_le_bytes());
        u64le(&mut r, summary_start);
        u64le(&mut r, summary_offset_start);
        let out = self.out()?;
        out.write_all(&r)?;
        let summary_crc = out.crc.clone().finalize();
        out.write_all(&summary_crc.to_le_bytes())?;
        out.write_all(MAGIC)?;
        out.inner.flush()?;
        self.record = r;
        Ok(())
    }
}

impl<W: Write> Drop for McapFile<W> {
    /// A file dropped without [`McapFile::finish`] (an early return, a panic's
    /// unwind) is finished all the same, errors ignored, as the mcap crate's
    /// writer does.
    fn drop(&mut self) {
        if self.out.is_some() {
            let _ = self.finish_in_place();
        }
    }
}

#[cfg(test)]
#[path = "mcap_file_tests.rs"]
mod tests;
