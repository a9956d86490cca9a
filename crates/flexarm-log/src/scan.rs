//! A bounded, hostile-proof reading of an MCAP file's records, in file order, that
//! tells a log that ends early (the `.partial` file of a killed run, a file cut
//! short) from a damaged one.
//!
//! Every length the file declares is checked against the bytes that are really
//! there before anything is sliced or allocated: a record, string, map or
//! attachment whose declared length runs past its record or the file is found
//! out, never trusted. A chunk is decompressed into a buffer that grows with what
//! the decompressor really produces, up to the chunk's declared size (at most
//! [`Limits::chunk_bytes`], and at most [`Limits::chunk_ratio`] times its
//! compressed size), and must produce exactly that size and match its CRC; all
//! chunks together may decompress to at most [`Limits::total_ratio`] times the
//! file (zip bombs). zstd's window is capped at 8 MiB (a flexarm chunk needs at
//! most 2 MiB). Time is linear in the file and what it decompresses to.
//!
//! How it ends ([`Ending`]):
//! - **closed**: the file ends with a footer and the closing magic, and every
//!   record before it reads. A closed file with any record that does not read is
//!   **damaged** (an error): nothing is guessed.
//! - **cut short**: the file does not end so, and the first record that does not
//!   read is the last thing in it (it runs past the end of the file, or only zero
//!   bytes follow it: a write torn by a kill or a power cut). Everything before it
//!   is kept; that record is dropped.
//! - A record that does not read followed by more data in a file that is not
//!   closed is damage too.

use mcap_file::op;
use std::collections::BTreeMap;
use std::io::Read;

use crate::write::mcap_file;

/// Bounds on what a file may make the reader allocate.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Largest decompressed chunk, bytes (flexarm's are about 1 MiB at most).
    pub chunk_bytes: u64,
    /// Largest ratio of a chunk's decompressed size to its compressed size.
    pub chunk_ratio: u64,
    /// Largest ratio of all chunks' decompressed size to the file's size.
    pub total_ratio: u64,
}

impl Default for Limits {
    /// 64 MiB a chunk, 256 : 1 a chunk and 64 : 1 in all: flexarm's logs
    /// decompress to 2 to 6 times their size, their chunks to at most 1.1 MiB.
    fn default() -> Self {
        Self { chunk_bytes: 64 << 20, chunk_ratio: 256, total_ratio: 64 }
    }
}

/// A record of the data section, as read (strings and maps copied, bytes
/// borrowed from the file or the chunk they are in).
#[derive(Debug)]
pub enum Item<'a> {
    /// A schema.
    Schema {
        /// Its id (> 0).
        id: u16,
        /// Its name (`flexarm.State`, ...).
        name: String,
        /// Its encoding ("protobuf", "jsonschema", ...).
        encoding: String,
        /// Its data (a `FileDescriptorSet`, a JSON Schema, ...).
        data: &'a [u8],
    },
    /// A channel.
    Channel {
        /// Its id.
        id: u16,
        /// Its schema's id (0: none).
        schema_id: u16,
        /// Its topic.
        topic: String,
        /// Its messages' encoding.
        message_encoding: String,
        /// Its metadata.
        metadata: BTreeMap<String, String>,
    },
    /// A message.
    Message {
        /// Its channel's id.
        channel_id: u16,
        /// Its sequence number.
        sequence: u32,
        /// Its log time, ns.
        log_time: u64,
        /// Its publish time, ns.
        publish_time: u64,
        /// Its data.
        data: &'a [u8],
    },
    /// A metadata record.
    Metadata {
        /// Its name (`scenario`, ...).
        name: String,
        /// Its key-value pairs.
        metadata: BTreeMap<String, String>,
    },
    /// An attachment (its CRC checked).
    Attachment {
        /// Its log time, ns.
        log_time: u64,
        /// Its creation time, ns.
        create_time: u64,
        /// Its name (a file name).
        name: String,
        /// Its media type.
        media_type: String,
        /// Its data.
        data: &'a [u8],
    },
}

/// Why a record was not taken: it does not read (`Parse`: perhaps the torn end of
/// a file cut short), or the visitor refused what it holds (`Visit`: damage, a
/// message that does not decode in a record that reads).
enum Refused {
    Parse(String),
    Visit(String),
}

impl From<String> for Refused {
    fn from(s: String) -> Self {
        Refused::Parse(s)
    }
}

/// How a file ends.
#[derive(Clone, Debug, PartialEq)]
pub enum Ending {
    /// With its summary, footer and closing magic.
    Closed,
    /// Cut short: the records up to byte `valid` (exclusive) read; from there on,
    /// `what` (a description of the dropped bytes) did not.
    CutShort {
        /// Bytes of the file that were read (every record before them whole).
        valid: u64,
        /// The file's size, bytes.
        size: u64,
        /// What was dropped: "an unfinished chunk", ...
        what: String,
    },
}

/// Why a file cannot be read: it is no MCAP file, or it is damaged (the message
/// says where and how, without the file's name).
#[derive(Debug)]
pub struct Damaged(pub String);

/// A cursor over one record's body: every read checks the bytes left.
struct Body<'a> {
    b: &'a [u8],
    what: &'static str,
}

impl<'a> Body<'a> {
    fn take(&mut self, n: u64) -> Result<&'a [u8], String> {
        if n > self.b.len() as u64 {
            return Err(format!("{} declares {n} bytes where {} are left in the record", self.what, self.b.len()));
        }
        let (a, rest) = self.b.split_at(n as usize);
        self.b = rest;
        Ok(a)
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()?;
        let bytes = self.take(u64::from(n))?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{}: a string that is not UTF-8", self.what))
    }
    fn bytes32(&mut self) -> Result<&'a [u8], String> {
        let n = self.u32()?;
        self.take(u64::from(n))
    }
    fn string_map(&mut self) -> Result<BTreeMap<String, String>, String> {
        let n = self.u32()?;
        let mut inner = Body { b: self.take(u64::from(n))?, what: self.what };
        let mut map = BTreeMap::new();
        while !inner.b.is_empty() {
            let k = inner.string()?;
            let v = inner.string()?;
            map.insert(k, v);
        }
        Ok(map)
    }
}

/// Whether `bytes` ends as a closed MCAP file does: a footer record (opcode,
/// length 20, 20 bytes) right before the closing magic.
fn looks_closed(bytes: &[u8]) -> bool {
    let n = bytes.len();
    n >= 8 + 29 + 8
        && bytes[n - 8..] == mcap_file::MAGIC[..]
        && bytes[n - 37] == op::FOOTER
        && bytes[n - 36..n - 28] == 20u64.to_le_bytes()
}

/// Reads `bytes` as an MCAP file, record by record, handing each schema,
/// channel, message, metadata and attachment to `visit` (messages of a chunk
/// after the chunk has been checked whole), then says how the file ends. An
/// error of `visit` stops the reading and is returned as damage.
pub fn scan<'f>(bytes: &'f [u8], limits: Limits, visit: &mut dyn FnMut(Item<'_>) -> Result<(), String>) -> Result<Ending, Damaged> {
    if bytes.len() < 8 && mcap_file::MAGIC.starts_with(bytes) {
        return Err(Damaged(format!(
            "the log ends after {} bytes, before its first record: nothing was written (the log was not closed)",
            bytes.len()
        )));
    }
    if bytes.len() < 8 || bytes[..8] != mcap_file::MAGIC[..] {
        return Err(Damaged("not an MCAP file (it does not start with the MCAP magic)".into()));
    }
    let closed = looks_closed(bytes);
    let size = bytes.len() as u64;
    let mut pos = 8usize;
    let mut decompressed_total = 0u64;
    let mut chunk = Vec::new();
    // The reason the record at `at` does not read: damage, unless the file is cut
    // short there.
    let stop = |at: usize, why: String, runs_past_end: bool| -> Result<Ending, Damaged> {
        let tail_is_zeros = at < bytes.len() && bytes[at..].iter().all(|&b| b == 0);
        if !closed && (runs_past_end || tail_is_zeros) {
            let what = if tail_is_zeros { "zero bytes: the file's end was never written, as after a power cut".to_string() } else { why };
            return Ok(Ending::CutShort { valid: at as u64, size, what });
        }
        Err(Damaged(format!("at byte {at}: {why}")))
    };
    loop {
        if pos == bytes.len() {
            // Records end exactly at the end of the file, without a footer.
            return stop(pos, "nothing: the file ends between records, without its summary".into(), true);
        }
        if bytes.len() - pos < 9 {
            return stop(pos, format!("a record cut off after {} of its first 9 bytes", bytes.len() - pos), true);
        }
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let left = (bytes.len() - pos - 9) as u64;
        if len > left {
            let what = match opcode {
                op::CHUNK => "an unfinished chunk",
                op::MESSAGE_INDEX => "an unfinished message index",
                op::ATTACHMENT => "an unfinished attachment",
                _ => "an unfinished record",
            };
            return stop(pos, format!("{what} (record 0x{opcode:02x} of {len} bytes, {left} left in the file)"), true);
        }
        let body = &bytes[pos + 9..pos + 9 + len as usize];
        let next = pos + 9 + len as usize;
        let result = match opcode {
            op::FOOTER => {
                let rest = &bytes[next..];
                if closed && rest.len() == 8 {
                    return Ok(Ending::Closed);
                }
                // Everything but (part of) the closing magic: cut off at the very end.
                if rest.len() < 8 && mcap_file::MAGIC.starts_with(rest) {
                    let what = "the closing magic, cut off".to_string();
                    return Ok(Ending::CutShort { valid: next as u64, size, what });
                }
                Err(Refused::Parse("a footer before the end of the file".to_string()))
            }
            op::CHUNK => read_chunk(body, limits, &mut decompressed_total, size, &mut chunk, visit),
            _ => read_record(opcode, body, visit),
        };
        match result {
            Ok(()) => {}
            // A record that is whole but does not read: the last one of a file
            // cut short (torn by a kill) is dropped, any other is damage.
            Err(Refused::Parse(why)) => {
                let last = next == bytes.len() || bytes[next..].iter().all(|&b| b == 0);
                return stop(pos, why, last);
            }
            // It reads, but what it holds is refused: damage wherever it is.
            Err(Refused::Visit(why)) => return Err(Damaged(format!("at byte {pos}: {why}"))),
        }
        pos = next;
    }
}

/// A record outside chunks (or, of the opcodes a chunk may hold, inside one).
fn read_record(opcode: u8, body: &[u8], visit: &mut dyn FnMut(Item<'_>) -> Result<(), String>) -> Result<(), Refused> {
    let item = parse_record(opcode, body)?;
    match item {
        Some(item) => visit(item).map_err(Refused::Visit),
        None => Ok(()),
    }
}

/// The item of a record (`None`: one with nothing to take).
fn parse_record(opcode: u8, body: &[u8]) -> Result<Option<Item<'_>>, String> {
    let item = match opcode {
        op::SCHEMA => {
            let mut b = Body { b: body, what: "a schema record" };
            let (id, name, encoding) = (b.u16()?, b.string()?, b.string()?);
            let data = b.bytes32()?;
            Item::Schema { id, name, encoding, data }
        }
        op::CHANNEL => {
            let mut b = Body { b: body, what: "a channel record" };
            let (id, schema_id, topic, message_encoding) = (b.u16()?, b.u16()?, b.string()?, b.string()?);
            let metadata = b.string_map()?;
            Item::Channel { id, schema_id, topic, message_encoding, metadata }
        }
        op::MESSAGE => {
            let mut b = Body { b: body, what: "a message record" };
            let (channel_id, sequence, log_time, publish_time) = (b.u16()?, b.u32()?, b.u64()?, b.u64()?);
            Item::Message { channel_id, sequence, log_time, publish_time, data: b.b }
        }
        op::METADATA => {
            let mut b = Body { b: body, what: "a metadata record" };
            let name = b.string()?;
            let metadata = b.string_map()?;
            Item::Metadata { name, metadata }
        }
        op::ATTACHMENT => {
            let mut b = Body { b: body, what: "an attachment" };
            let (log_time, create_time, name, media_type) = (b.u64()?, b.u64()?, b.string()?, b.string()?);
            let n = b.u64()?;
            let data = b.take(n)?;
            let crc = b.u32()?;
            let want = crc32fast::hash(&body[..body.len() - 4]);
            if crc != 0 && crc != want {
                return Err(format!("attachment {name:?}: CRC {crc:08x} where its bytes give {want:08x}"));
            }
            Item::Attachment { log_time, create_time, name, media_type, data }
        }
        // Unknown opcodes are to be skipped (MCAP spec); 0x00 is none.
        0x00 => return Err("opcode 0x00, which no record has".to_string()),
        // The header, message indexes, the data end and the summary section
        // (which repeats what the data section has): nothing to take.
        _ => return Ok(None),
    };
    Ok(Some(item))
}

/// A chunk: decompressed (bounded), its size and CRC checked, then its records.
fn read_chunk(
    body: &[u8],
    limits: Limits,
    total: &mut u64,
    file_size: u64,
    out: &mut Vec<u8>,
    visit: &mut dyn FnMut(Item<'_>) -> Result<(), String>,
) -> Result<(), Refused> {
    let mut b = Body { b: body, what: "a chunk" };
    let (_start, _end, declared, crc) = (b.u64()?, b.u64()?, b.u64()?, b.u32()?);
    let compression = b.string()?;
    let n = b.u64()?;
    let data = b.take(n)?;
    // Bounds before any allocation.
    let ratio_cap = limits.chunk_ratio.saturating_mul(data.len() as u64).saturating_add(64 << 10);
    if declared > limits.chunk_bytes || declared > ratio_cap {
        return Err(Refused::Parse(format!(
            "a chunk declares {declared} bytes decompressed from {} (more than the {} bytes and {} : 1 a chunk may have)",
            data.len(),
            limits.chunk_bytes,
            limits.chunk_ratio
        )));
    }
    *total += declared;
    if *total > limits.total_ratio.saturating_mul(file_size).saturating_add(64 << 20) {
        return Err(Refused::Parse(format!("the chunks decompress to more than {} times the file", limits.total_ratio)));
    }
    out.clear();
    match compression.as_str() {
        "" => out.extend_from_slice(data),
        "zstd" => {
            let mut d = zstd::stream::read::Decoder::with_buffer(data).map_err(|e| format!("zstd: {e}"))?;
            d.window_log_max(23).map_err(|e| format!("zstd: {e}"))?;
            out.reserve(declared.min(16 * data.len() as u64 + 4096) as usize);
            d.take(declared + 1).read_to_end(out).map_err(|e| format!("a zstd chunk that does not decompress: {e}"))?;
        }
        "lz4" => {
            let d = lz4::Decoder::new(data).map_err(|e| format!("lz4: {e}"))?;
            out.reserve(declared.min(16 * data.len() as u64 + 4096) as usize);
            d.take(declared + 1).read_to_end(out).map_err(|e| format!("an lz4 chunk that does not decompress: {e}"))?;
        }
        other => return Err(Refused::Parse(format!("a chunk compressed with {other:?}, which is none of zstd, lz4 and none"))),
    }
    if out.len() as u64 != declared {
        let got = if out.len() as u64 > declared { format!("more than {declared}") } else { out.len().to_string() };
        return Err(Refused::Parse(format!("a chunk that declares {declared} bytes decompresses to {got}")));
    }
    if crc != 0 && crc32fast::hash(out) != crc {
        return Err(Refused::Parse(format!("a chunk whose CRC {crc:08x} is not its bytes' {:08x}", crc32fast::hash(out))));
    }
    // Its records, each checked against the chunk's bytes, all of them before
    // the first is handed on: a chunk is taken whole or not at all.
    let mut items = Vec::new();
    let mut p = 0usize;
    while p < out.len() {
        if out.len() - p < 9 {
            return Err(Refused::Parse("a record cut off inside a chunk".into()));
        }
        let opcode = out[p];
        let len = u64::from_le_bytes(out[p + 1..p + 9].try_into().expect("8 bytes"));
        if len > (out.len() - p - 9) as u64 {
            return Err(Refused::Parse(format!("a record inside a chunk declares {len} bytes where {} are left", out.len() - p - 9)));
        }
        let body = &out[p + 9..p + 9 + len as usize];
        if let op::SCHEMA | op::CHANNEL | op::MESSAGE = opcode {
            if let Some(item) = parse_record(opcode, body)? {
                items.push(item);
            }
        }
        p += 9 + len as usize;
    }
    for item in items {
        visit(item).map_err(Refused::Visit)?;
    }
    Ok(())
}
