//! Reading logs that end early, and hostile files: the paper case's log cut at
//! seeded random bytes (every recovered row the full log's to the bit, exactly the
//! rows of the chunks that are whole, counted by the mcap crate's indexed reader
//! of the whole file), and crafted files (absurd lengths, lying sizes,
//! schemas that do not parse, a zip bomb, flipped bytes): an error naming what is
//! wrong, never a panic, never an allocation the file does not justify.

use crate::read::{parse, LogError, LogFile};
use crate::write::mcap_file::{op, ChunkOptions, Compression, McapFile, MAGIC};
use crate::{Encoding, LogWriter, STATE_TOPIC};
use flexarm_core::sim::{Log, Simulator};
use flexarm_core::Scenario;
use std::collections::BTreeMap;
use std::io::Write;

/// `example`'s scenario with `sim.duration = seconds`, its run's log and the
/// bytes of that log written by `LogWriter` (`encoding`, `compression`).
fn logged(example: &str, seconds: f64, encoding: Encoding, compression: Option<Compression>) -> (Log, Vec<u8>) {
    let text = std::fs::read_to_string(format!("{}/../../examples/{example}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let text: String = text
        .lines()
        .map(|l| if l.trim_start().starts_with("duration =") { format!("duration = {seconds:?}") } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n");
    let scenario = Scenario::parse(&text, Some(example.to_string())).unwrap();
    let mut sim = Simulator::new(&scenario).unwrap();
    sim.run().unwrap();
    let model = sim.model().clone();
    let log = sim.take_log();
    let mut w = LogWriter::with_compression(Vec::new(), &scenario, &model, encoding, compression).unwrap();
    w.write_new_rows(&model, &log).unwrap();
    (log, w.finish().unwrap().0)
}

/// The bits of row `i` of `log`, every column of the rows `read` fills.
fn row_bits(log: &Log, i: usize) -> Vec<u64> {
    let n = log.modes;
    let mut v: Vec<f64> = vec![log.t[i], log.tip_deflection[i], log.energy[i], log.strain_gauge_angle[i]];
    for (col, w) in [(&log.theta, 2), (&log.theta_dot, 2), (&log.q, n), (&log.q_dot, n), (&log.tip, 2), (&log.tau, 2)] {
        v.extend(&col[w * i..w * i + w]);
    }
    for (col, w) in [(&log.theta_desired, 2), (&log.lambda, 2), (&log.lambda_desired, 2)] {
        v.extend(&col[w * i..w * i + w]);
    }
    v.extend([log.normal_force[i], log.radius_error[i], log.gap[i], log.tangential_force[i], log.slip_speed[i]]);
    v.extend([log.work_torque[i], log.dissipation_modal[i], log.residual[i], log.contact_potential[i]]);
    let mut bits: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
    bits.extend([log.phase[i] as u64, u64::from(log.in_contact[i]), u64::from(log.stick[i])]);
    bits
}

/// Rows on /arm/state in the chunks of `full` (a closed log) that lie whole in its
/// first `cut` bytes, by the mcap crate's indexed reader of the whole file
/// (independent of flexarm's reader, and of the cut: the mcap crate's streaming
/// reader also hands out the messages of a chunk whose end is missing, unchecked).
fn state_rows_in_whole_chunks(full: &[u8], cut: usize) -> usize {
    let summary = mcap::Summary::read(full).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .filter(|c| c.chunk_start_offset + c.chunk_length <= cut as u64)
        .map(|c| summary.stream_chunk(full, c).unwrap().filter(|m| m.as_ref().unwrap().channel.topic == STATE_TOPIC).count())
        .sum()
}

#[test]
fn a_log_cut_anywhere_reads_every_whole_chunks_rows_to_the_bit() {
    for (encoding, compression) in [(Encoding::Protobuf, Some(Compression::Zstd)), (Encoding::Json, Some(Compression::Lz4))] {
        let (log, bytes) = logged("choi1998.toml", 5.0, encoding, compression);
        let full = parse(&bytes, "full.mcap").unwrap();
        assert!(full.recovery.is_none(), "a closed log");
        assert_eq!(full.log.len(), log.len());
        // Cut points: seeded random bytes, and around every chunk's end.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut cuts: Vec<usize> = Vec::new();
        for c in &summary.chunk_indexes {
            let end = (c.chunk_start_offset + c.chunk_length) as usize;
            cuts.extend([end - 1, end, end + 1, end + 20]);
        }
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..40 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            cuts.push((seed % bytes.len() as u64) as usize);
        }
        cuts.push(bytes.len() - 1);
        let mut recovered_some = 0;
        for cut in cuts {
            let part = &bytes[..cut];
            let want = state_rows_in_whole_chunks(&bytes, cut);
            match parse(part, "cut.mcap") {
                Ok(LogFile { log: back, recovery, .. }) => {
                    let r = recovery.unwrap_or_else(|| panic!("cut at {cut}: a log cut short is not closed"));
                    assert!(r.valid_bytes <= cut as u64 && r.file_bytes == cut as u64, "{r:?}");
                    assert_eq!(back.len(), want, "cut at {cut} of {}: rows", bytes.len());
                    assert_eq!((r.rows, r.dropped_rows), (want, 0), "flexarm's writer never splits a row");
                    for i in 0..back.len() {
                        assert_eq!(row_bits(&back, i), row_bits(&log, i), "cut at {cut}, row {i}");
                    }
                    assert!(r.message().contains("the log was not closed"), "{}", r.message());
                    recovered_some += usize::from(want > 0);
                }
                // Before the channels are whole: nothing to read rows from.
                Err(LogError::Invalid(e)) => {
                    assert_eq!(want, 0, "cut at {cut}: {e}");
                    assert!(e.contains("cut.mcap") && e.contains("not closed"), "{e}");
                }
                Err(e) => panic!("cut at {cut}: {e}"),
            }
        }
        assert!(recovered_some > 20, "{recovered_some}");
    }
}

#[test]
fn a_torn_or_zero_filled_tail_is_dropped_and_damage_before_the_end_is_refused() {
    let (log, bytes) = logged("free-vibration.toml", 3.0, Encoding::Protobuf, Some(Compression::Zstd));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let second = &summary.chunk_indexes[2];
    let end = (second.chunk_start_offset + second.chunk_length) as usize;
    let rows = state_rows_in_whole_chunks(&bytes, end);
    // A power cut: the file's last pages hold zeros.
    let mut zeros = bytes[..end + 5000].to_vec();
    zeros[end..].iter_mut().for_each(|b| *b = 0);
    let f = parse(&zeros, "zeros.mcap").unwrap();
    assert_eq!(f.log.len(), rows);
    assert!(f.recovery.unwrap().dropped.contains("zero"));
    // A chunk whose bytes are zeros inside (its length whole): its CRC fails; as
    // the last record it is dropped, followed by a whole chunk it is damage.
    let third = &summary.chunk_indexes[3];
    let (a, b) = (third.chunk_start_offset as usize, (third.chunk_start_offset + third.chunk_length) as usize);
    let mut torn = bytes[..b].to_vec();
    torn[a + 100..b - 10].iter_mut().for_each(|x| *x = 0);
    assert_eq!(parse(&torn, "torn.mcap").unwrap().log.len(), state_rows_in_whole_chunks(&bytes, a));
    let mut damaged = bytes.clone();
    damaged[a + 100..b - 10].iter_mut().for_each(|x| *x = 0);
    let e = parse(&damaged, "damaged.mcap").unwrap_err().to_string();
    assert!(e.contains("damaged.mcap") && e.contains(&format!("at byte {a}")), "{e}");
    assert_eq!(log.len(), parse(&bytes, "x").unwrap().log.len());
}

/// Offset of the first record of opcode `opcode` after the magic, walking
/// records (a closed file).
fn record_at(bytes: &[u8], opcode: u8) -> usize {
    let mut p = 8;
    loop {
        let len = u64::from_le_bytes(bytes[p + 1..p + 9].try_into().unwrap()) as usize;
        if bytes[p] == opcode {
            return p;
        }
        p += 9 + len;
    }
}

/// `bytes` with the u64 at `at` set to `v`.
fn with_u64(bytes: &[u8], at: usize, v: u64) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    b
}

fn refused(bytes: &[u8], needles: &[&str]) {
    match parse(bytes, "hostile.mcap") {
        Err(LogError::Invalid(e)) => {
            for n in needles {
                assert!(e.contains(n), "{n:?} not in {e}");
            }
            assert!(e.contains("hostile.mcap"), "{e}");
        }
        other => panic!("not refused: {:?}", other.map(|f| f.log.len())),
    }
}

#[test]
fn absurd_lengths_and_lying_sizes_are_refused_without_trusting_them() {
    let (_, bytes) = logged("free-vibration.toml", 1.0, Encoding::Protobuf, Some(Compression::Zstd));
    let huge = 1u64 << 62;
    // A chunk, a metadata record, an attachment record: their record lengths.
    for opcode in [op::CHUNK, op::METADATA, op::ATTACHMENT] {
        let at = record_at(&bytes, opcode);
        refused(&with_u64(&bytes, at + 1, huge), &[&format!("at byte {at}"), "left in the file"]);
    }
    // An attachment whose data length (after two times and two strings) runs past
    // its record.
    let at = record_at(&bytes, op::ATTACHMENT);
    let mut p = at + 9 + 16;
    for _ in 0..2 {
        p += 4 + u32::from_le_bytes(bytes[p..p + 4].try_into().unwrap()) as usize;
    }
    refused(&with_u64(&bytes, p, huge), &["an attachment declares", "left in the record"]);
    // A chunk whose declared decompressed size is absurd, one byte short, one byte
    // over, and one whose compressed data length runs past its record.
    let chunk = record_at(&bytes, op::CHUNK);
    let declared = u64::from_le_bytes(bytes[chunk + 25..chunk + 33].try_into().unwrap());
    refused(&with_u64(&bytes, chunk + 25, huge), &["declares", "a chunk may have"]);
    refused(&with_u64(&bytes, chunk + 25, declared - 1), &["decompresses to more than"]);
    refused(&with_u64(&bytes, chunk + 25, declared + 1), &[&format!("declares {} bytes decompresses to {declared}", declared + 1)]);
    let name_len = u32::from_le_bytes(bytes[chunk + 37..chunk + 41].try_into().unwrap()) as usize;
    refused(&with_u64(&bytes, chunk + 41 + name_len, huge), &["a chunk declares", "left in the record"]);
}

/// A closed file made by `build` on flexarm's writer.
fn file(build: impl FnOnce(&mut McapFile<Vec<u8>>)) -> Vec<u8> {
    let mut f = McapFile::new(Vec::new(), ChunkOptions::default()).unwrap();
    build(&mut f);
    f.finish().unwrap().0
}

#[test]
fn a_schema_that_does_not_parse_is_refused() {
    let state = crate::proto::State { t: 0.5, theta: vec![1.0, 2.0], tip: vec![0.0, 1.0], ..Default::default() };
    for (encoding, schema, message) in [
        ("protobuf", &b"\xff\xff not a FileDescriptorSet"[..], prost::Message::encode_to_vec(&state)),
        ("jsonschema", &b"{ not json"[..], br#"{"t":0.5,"theta":[1,2],"theta_dot":[0,0],"q":[],"q_dot":[],"tip":[0,1],"tip_deflection":0,"energy":0}"#.to_vec()),
    ] {
        let message_encoding = if encoding == "protobuf" { "protobuf" } else { "json" };
        let bytes = file(|f| {
            let s = f.add_schema("flexarm.State", encoding, schema).unwrap();
            let c = f.add_channel(s, STATE_TOPIC, message_encoding, &BTreeMap::new()).unwrap();
            f.write_message(c, 500_000_000, |b| b.extend_from_slice(&message)).unwrap();
        });
        refused(&bytes, &["schema \"flexarm.State\"", "does not parse"]);
    }
}

/// `n` zero bytes as one zstd frame, made in 1 MiB pieces (the test holds no
/// more than that).
fn zstd_zeros(n: usize) -> Vec<u8> {
    let mut e = zstd::stream::write::Encoder::new(Vec::new(), 3).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..n >> 20 {
        e.write_all(&zeros).unwrap();
    }
    e.finish().unwrap()
}

/// A closed-looking file of one chunk (`compression`, declaring `declared`
/// bytes decompressed) holding `data`.
fn one_chunk(compression: &str, declared: u64, data: &[u8]) -> Vec<u8> {
    let mut b = MAGIC.to_vec();
    let mut body = Vec::new();
    body.extend(0u64.to_le_bytes());
    body.extend(0u64.to_le_bytes());
    body.extend(declared.to_le_bytes());
    body.extend(0u32.to_le_bytes());
    body.extend((compression.len() as u32).to_le_bytes());
    body.extend(compression.as_bytes());
    body.extend((data.len() as u64).to_le_bytes());
    body.extend(data);
    b.push(op::CHUNK);
    b.extend((body.len() as u64).to_le_bytes());
    b.extend(body);
    b.push(op::FOOTER);
    b.extend(20u64.to_le_bytes());
    b.extend([0u8; 20]);
    b.extend(MAGIC);
    b
}

#[test]
fn a_zip_bomb_is_refused_whatever_size_it_declares() {
    // 256 MiB of zeros in about 8 kB.
    let bomb = zstd_zeros(256 << 20);
    assert!(bomb.len() < 64 << 10, "{}", bomb.len());
    // Declared honestly: over the chunk limit (64 MiB) and ratio (256 : 1), refused
    // before anything is decompressed.
    refused(&one_chunk("zstd", 256 << 20, &bomb), &["declares 268435456 bytes", "a chunk may have"]);
    // Declared small (a lie): decompressed no further than one byte past it.
    let t0 = std::time::Instant::now();
    refused(&one_chunk("zstd", 1 << 20, &bomb), &["decompresses to more than 1048576"]);
    assert!(t0.elapsed() < std::time::Duration::from_secs(5), "bounded time: {:?}", t0.elapsed());
    // Not a zstd frame at all, and an unknown compression.
    refused(&one_chunk("zstd", 100, b"garbage that is no frame"), &["does not decompress"]);
    refused(&one_chunk("brotli", 100, b"x"), &["\"brotli\""]);
    refused(&one_chunk("lz4", 100, b"garbage that is no frame"), &["lz4"]);
}

#[test]
fn flipped_bytes_never_panic() {
    let (_, bytes) = logged("wall.toml", 1.0, Encoding::Protobuf, Some(Compression::Zstd));
    let mut seed = 0x9e37_79b9u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let (mut ok, mut refused) = (0, 0);
    for _ in 0..300 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 4 {
            let at = (next() % b.len() as u64) as usize;
            b[at] ^= 1 << (next() % 8);
        }
        if next() % 3 == 0 {
            b.truncate((next() % b.len() as u64) as usize);
        }
        match parse(&b, "flipped.mcap") {
            Ok(_) => ok += 1,
            Err(_) => refused += 1,
        }
    }
    assert!(ok > 0 && refused > 0, "{ok} read, {refused} refused");
}

