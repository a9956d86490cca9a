//! Tests of `mcap_file`: the files it writes read back by the mcap crate.

use super::*;
use mcap::read::{LinearReader, Options};
use mcap::records::Record;

/// A file of two channels (one schema shared, one not), metadata, an
/// attachment and `rows` rows of two messages each, closed into chunks by
/// `options` at row boundaries as the log writer does.
fn file(options: ChunkOptions, rows: u64) -> Vec<u8> {
    let mut f = McapFile::new(Vec::new(), options).unwrap();
    let s1 = f.add_schema("a.A", "protobuf", b"schema a").unwrap();
    assert_eq!(f.add_schema("a.A", "protobuf", b"schema a").unwrap(), s1, "the same schema is reused");
    let s2 = f.add_schema("b.B", "jsonschema", b"{}").unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("k".to_string(), "v".to_string());
    let c1 = f.add_channel(s1, "/one", "protobuf", &meta).unwrap();
    let c2 = f.add_channel(s2, "/two", "json", &BTreeMap::new()).unwrap();
    f.write_metadata("scenario", &meta).unwrap();
    f.attach(5, 6, "s.toml", "application/toml", b"name = \"x\"\n").unwrap();
    for i in 0..rows {
        let t = 1_000 + i * 2_000_000;
        f.write_message(c1, t, |b| b.extend_from_slice(&i.to_le_bytes())).unwrap();
        f.write_message(c2, t, |b| b.extend_from_slice(format!("{{\"i\":{i}}}").as_bytes())).unwrap();
        if f.chunk_full() {
            f.close_chunk().unwrap();
        }
    }
    f.finish().unwrap().0
}

fn options(compression: Option<Compression>) -> ChunkOptions {
    ChunkOptions { compression, level: 1, min_match: 4, max_bytes: 4096, max_span_ns: 100_000_000 }
}

#[test]
fn the_mcap_crate_reads_every_record_index_and_crc() {
    for compression in [Some(Compression::Zstd), Some(Compression::Lz4), None] {
        let rows = 700;
        let bytes = file(options(compression), rows);
        assert_eq!(&bytes[..8], MAGIC);
        assert_eq!(&bytes[bytes.len() - 8..], MAGIC);
        // Every record (the attachment's CRC checked), then every record in the
        // chunks, their CRCs checked.
        let mut chunks = 0;
        for r in LinearReader::new(&bytes).unwrap() {
            if let Record::Chunk { .. } = r.unwrap() {
                chunks += 1;
            }
        }
        let inner = mcap::read::ChunkFlattener::new_with_options(&bytes, Options::ValidateChunkCrcs.into()).unwrap();
        assert_eq!(inner.map(Result::unwrap).filter(|r| matches!(r, Record::Message { .. })).count() as u64, 2 * rows);
        // The summary: statistics, schemas, channels, indexes.
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 2 * rows, "{compression:?}");
        assert_eq!((stats.schema_count, stats.channel_count), (2, 2));
        assert_eq!((stats.attachment_count, stats.metadata_count), (1, 1));
        assert_eq!(stats.chunk_count as usize, chunks);
        assert!(chunks > 10, "closed by size and time: {chunks}");
        assert_eq!((stats.message_start_time, stats.message_end_time), (1_000, 1_000 + (rows - 1) * 2_000_000));
        assert_eq!(stats.channel_message_counts.values().sum::<u64>(), 2 * rows);
        assert_eq!(summary.channels[&1].topic, "/one");
        assert_eq!(summary.channels[&1].metadata["k"], "v");
        assert_eq!(summary.channels[&2].schema.as_ref().unwrap().name, "b.B");
        // Each message found through its chunk's message index, seeked to.
        let mut seen = 0;
        for index in &summary.chunk_indexes {
            if index.message_index_offsets.is_empty() {
                assert_eq!(index.message_start_time, 0, "the schemas' chunk");
                continue;
            }
            for (channel, entries) in summary.read_message_indexes(&bytes, index).unwrap() {
                for entry in entries {
                    let m = summary.seek_message(&bytes, index, &entry).unwrap();
                    assert_eq!((m.channel.id, m.log_time, m.publish_time), (channel.id, entry.log_time, entry.log_time));
                    assert!(index.message_start_time <= m.log_time && m.log_time <= index.message_end_time);
                    seen += 1;
                }
            }
        }
        assert_eq!(seen, 2 * rows);
        // The streaming reader: every message, in order, with its sequence.
        let messages: Vec<_> = mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap).collect();
        assert_eq!(messages.len() as u64, 2 * rows);
        for (k, m) in messages.iter().enumerate() {
            let i = (k / 2) as u64;
            assert_eq!((m.sequence, m.log_time), (i as u32, 1_000 + i * 2_000_000));
            match k % 2 {
                0 => assert_eq!(&m.data[..], &i.to_le_bytes()),
                _ => assert_eq!(&m.data[..], format!("{{\"i\":{i}}}").as_bytes()),
            }
        }
        // Metadata and attachment through their indexes.
        let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!((meta.name.as_str(), meta.metadata["k"].as_str()), ("scenario", "v"));
        let att = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
        assert_eq!((att.name.as_str(), att.log_time, att.create_time, &att.data[..]), ("s.toml", 5, 6, &b"name = \"x\"\n"[..]));
    }
}

#[test]
fn a_corrupt_chunk_fails_its_crc() {
    let bytes = file(options(None), 50);
    // Flip one byte of row 7's data (uncompressed chunks: the bytes are there).
    let at = bytes.windows(8).position(|w| w == 7u64.to_le_bytes()).unwrap();
    let mut bad = bytes.clone();
    bad[at] ^= 0x40;
    let check = |b: &[u8]| {
        mcap::read::ChunkFlattener::new_with_options(b, Options::ValidateChunkCrcs.into()).unwrap().filter(Result::is_err).count()
    };
    assert!(check(&bad) > 0, "the flipped byte at {at} went unnoticed");
    assert_eq!(check(&bytes), 0);
}

#[test]
fn the_summary_crc_and_data_crc_are_the_specs() {
    let bytes = file(options(Some(Compression::Zstd)), 20);
    // Footer: summary_start, summary_offset_start, summary_crc, then magic.
    let footer = &bytes[bytes.len() - 8 - 20..bytes.len() - 8];
    let summary_start = u64::from_le_bytes(footer[..8].try_into().unwrap()) as usize;
    let crc = u32::from_le_bytes(footer[16..20].try_into().unwrap());
    assert_eq!(crc, crc32fast::hash(&bytes[summary_start..bytes.len() - 8 - 4]));
    // Data end, just before the summary: the CRC of everything before it.
    let data_end = summary_start - 13;
    assert_eq!(bytes[data_end], op::DATA_END);
    let data_crc = u32::from_le_bytes(bytes[data_end + 9..data_end + 13].try_into().unwrap());
    assert_eq!(data_crc, crc32fast::hash(&bytes[..data_end]));
}

#[test]
fn the_lz4_frame_is_lz4s() {
    use std::io::{Read, Write};
    // The header is the one the lz4 library writes for the same settings.
    let mut encoder = lz4::EncoderBuilder::new()
        .block_size(lz4::BlockSize::Max256KB)
        .block_mode(lz4::BlockMode::Independent)
        .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
        .checksum(lz4::ContentChecksum::NoChecksum)
        .build(Vec::new())
        .unwrap();
    encoder.write_all(b"x").unwrap();
    let (theirs, done) = encoder.finish();
    done.unwrap();
    assert_eq!(theirs[..7], LZ4_FRAME_HEADER);
    // Frames of 0, 1 and 3 blocks, compressible and not, read back by lz4's
    // frame decoder.
    let mut seed = 1u32;
    let noise: Vec<u8> = (0..300_000)
        .map(|_| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 24) as u8
        })
        .collect();
    let text: Vec<u8> = b"flexarm ".iter().copied().cycle().take(3 * LZ4_BLOCK - 5).collect();
    for input in [&b""[..], b"a", &noise, &text] {
        let mut frame = Vec::new();
        lz4_frame(input, &mut frame).unwrap();
        let mut back = Vec::new();
        lz4::Decoder::new(&frame[..]).unwrap().read_to_end(&mut back).unwrap();
        assert_eq!(back, input, "{} bytes", input.len());
    }
}
