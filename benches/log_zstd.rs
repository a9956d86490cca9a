//! What zstd's parameters do to the log's chunks: the paper case's chunks as
//! `flexarm run` makes them (`examples/choi1998.toml`, 7501 rows, protobuf, chunks of
//! 1 s, written by `flexarm_log::LogWriter` uncompressed into memory and cut out of
//! that file), each compressed in one call of zstd's bulk API with a reused context
//! (as `write/mcap_file.rs` does) at the level and advanced parameters of each case,
//! the cases interleaved round by round; and, on the same chunks, the CRC-32 the
//! chunk records carry (crc32fast) and a plain copy, the floor of anything that
//! touches every byte once.
//!
//! Times are the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), medians over the
//! rounds; sizes are the compressed chunks' sum (the file adds the records' headers,
//! the message indexes, about 0.48 MB here, and the summary, all uncompressed).
//! Ratios are against the writer's default (level -1, minimum match 4) in the same
//! run. `cargo bench --bench log_zstd [-- ROUNDS]`. Numbers: docs/performance.md,
//! "The writer's floor".

use flexarm::sim::Simulator;
use flexarm::Scenario;
use flexarm_log::write::ChunkOptions;
use flexarm_log::{Encoding, LogWriter};
use std::hint::black_box;
use zstd::zstd_safe::{CParameter, Strategy};

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// CPU time of the calling thread, s.
fn cpu() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given and nothing else.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The records of every chunk of an MCAP file with uncompressed chunks (MCAP spec:
/// magic, then records of opcode u8, length u64, body; a chunk's body is start,
/// end, uncompressed size (u64 each), CRC u32, compression string, records length
/// u64, records).
fn chunks(file: &[u8]) -> Vec<Vec<u8>> {
    let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    let mut out = Vec::new();
    let mut i = 8;
    while i + 9 <= file.len() {
        let (op, len) = (file[i], u64_at(file, i + 1));
        let body = &file[i + 9..i + 9 + len];
        match op {
            0x06 => {
                let name = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
                assert_eq!(name, 0, "the chunks must be uncompressed");
                let n = u64_at(body, 32);
                out.push(body[40..40 + n].to_vec());
            }
            0x0F => break, // DataEnd
            _ => {}
        }
        i += 9 + len;
    }
    out
}

fn main() {
    let rounds: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(15);
    let scenario = Scenario::parse(PAPER, None).unwrap();
    let mut sim = Simulator::new(&scenario).unwrap();
    sim.run().unwrap();
    let model = sim.model().clone();
    let log = sim.take_log();
    let options = ChunkOptions { compression: None, ..ChunkOptions::default() };
    let mut w = LogWriter::with_options(Vec::new(), &scenario, &model, Encoding::Protobuf, options).unwrap();
    w.write_new_rows(&model, &log).unwrap();
    let (file, _) = w.finish().unwrap();
    let chunks = chunks(&file);
    let total: usize = chunks.iter().map(Vec::len).sum();

    let mm4 = CParameter::MinMatch(4);
    let mut cases: Vec<(String, i32, Vec<CParameter>)> = vec![
        ("level -1, min match 4 (the default)".into(), -1, vec![mm4]),
        ("level -1, its min match (5)".into(), -1, vec![]),
        ("level -1, min match 3".into(), -1, vec![CParameter::MinMatch(3)]),
        ("level -1, min match 4, no checksum, no content size, no dict id".into(), -1,
         vec![mm4, CParameter::ChecksumFlag(false), CParameter::ContentSizeFlag(false), CParameter::DictIdFlag(false)]),
        ("level 1, min match 4".into(), 1, vec![mm4]),
    ];
    for level in [-2, -3, -4] {
        cases.push((format!("level {level}, min match 4"), level, vec![mm4]));
    }
    // The fast strategy's one table: its size (hash log; the level's own is 12 for
    // chunks of 128 to 256 KB) against its acceleration (the target length of a
    // negative level).
    for hash_log in [10, 11, 14, 16] {
        for level in [-1, -2, -3] {
            cases.push((format!("level {level}, min match 4, hash log {hash_log}"), level, vec![mm4, CParameter::HashLog(hash_log)]));
        }
    }
    for window_log in [16, 17] {
        cases.push((format!("level -1, min match 4, window log {window_log}"), -1, vec![mm4, CParameter::WindowLog(window_log)]));
    }
    cases.push(("level -1, min match 4, target length 1, strategy dfast (hash 13, chain 12)".into(), -1,
                vec![mm4, CParameter::Strategy(Strategy::ZSTD_dfast), CParameter::HashLog(13), CParameter::ChainLog(12)]));

    let mut compressors: Vec<zstd::bulk::Compressor> = cases
        .iter()
        .map(|(_, level, params)| {
            let mut c = zstd::bulk::Compressor::new(*level).unwrap();
            for p in params {
                c.set_parameter(p.clone()).unwrap();
            }
            c
        })
        .collect();
    let largest = chunks.iter().map(Vec::len).max().unwrap_or(0);
    let mut out = Vec::with_capacity(zstd::zstd_safe::compress_bound(largest));
    let mut times = vec![Vec::with_capacity(rounds); cases.len() + 2];
    let mut sizes = vec![0usize; cases.len()];
    for _ in 0..rounds {
        for (k, c) in compressors.iter_mut().enumerate() {
            let t0 = cpu();
            let mut n = 0;
            for chunk in &chunks {
                out.clear();
                n += c.compress_to_buffer(chunk, &mut out).unwrap();
            }
            times[k].push(cpu() - t0);
            sizes[k] = n;
        }
        let t0 = cpu();
        let mut crc = 0;
        for chunk in &chunks {
            crc ^= crc32fast::hash(chunk);
        }
        black_box(crc);
        times[cases.len()].push(cpu() - t0);
        let t0 = cpu();
        for chunk in &chunks {
            out.clear();
            out.extend_from_slice(chunk);
            black_box(&out);
        }
        times[cases.len() + 1].push(cpu() - t0);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let base = median(&mut times[0].clone());
    println!("{} chunks, {total} bytes of records; medians of {rounds} interleaved rounds, thread CPU time", chunks.len());
    println!("| zstd | time, ms | / default | compressed, B | / default |");
    println!("| --- | --- | --- | --- | --- |");
    for (k, (name, _, _)) in cases.iter().enumerate() {
        let t = median(&mut times[k]);
        println!("| {name} | {:.3} | {:.3} | {} | {:.4} |", t * 1e3, t / base, sizes[k], sizes[k] as f64 / sizes[0] as f64);
    }
    let crc = median(&mut times[cases.len()]);
    let copy = median(&mut times[cases.len() + 1]);
    println!("| CRC-32 of the records (crc32fast) | {:.3} | {:.3} | | |", crc * 1e3, crc / base);
    println!("| a copy of the records | {:.3} | {:.3} | | |", copy * 1e3, copy / base);
}
