//! Cost of writing the MCAP log, apart from the simulation: the 15 s paper case's
//! 7501 rows (`examples/choi1998.toml`, 500 Hz, simulated once beforehand) written
//! by `flexarm_log::LogWriter` into memory, as `flexarm run`'s writer thread writes
//! them, in the default encoding (protobuf) with each chunk compression, and as
//! JSON. No file and no thread: the encoding, the chunks and their compression
//! alone. The whole command, threads and file included, is `benches/log_cost.py`'s.
//!
//! `cargo bench --bench log_write` (`-- --quick` for a short run;
//! `FLEXARM_BENCH_CLOCK=cpu` for the thread's CPU time on a busy machine). Numbers:
//! docs/performance.md, "The log".

use criterion::{criterion_group, criterion_main, Criterion};
use flexarm::sim::Simulator;
use flexarm::Scenario;
use flexarm_log::write::{ChunkOptions, Compression};
use flexarm_log::{Encoding, LogWriter};
use std::hint::black_box;
use std::time::Duration;

mod common;

const PAPER: &str = include_str!("../examples/choi1998.toml");

fn log_write(c: &mut Criterion) {
    let scenario = Scenario::parse(PAPER, None).unwrap();
    let mut sim = Simulator::new(&scenario).unwrap();
    sim.run().unwrap();
    let model = sim.model().clone();
    let log = sim.take_log();
    let mut g = c.benchmark_group("log_write");
    g.sample_size(20).measurement_time(Duration::from_secs(4));
    // The writer's own choices (`LogWriter::with_compression`): protobuf at
    // ChunkOptions::default(), JSON at zstd's level 1.
    let zstd = ChunkOptions::default();
    let zstd_at = |level, min_match| ChunkOptions { level, min_match, ..zstd };
    let lz4 = ChunkOptions { compression: Some(Compression::Lz4), level: 0, min_match: 0, ..zstd };
    let none = ChunkOptions { compression: None, ..lz4 };
    let mut cases = vec![
        ("protobuf_zstd".to_string(), Encoding::Protobuf, zstd),
        ("protobuf_lz4".to_string(), Encoding::Protobuf, lz4),
        ("protobuf_none".to_string(), Encoding::Protobuf, none),
        ("json_zstd".to_string(), Encoding::Json, zstd_at(1, 0)),
    ];
    // The alternatives the default zstd level was chosen from (FLEXARM_BENCH_LEVELS=1).
    if std::env::var_os("FLEXARM_BENCH_LEVELS").is_some() {
        for (level, min_match) in [(3, 0), (1, 0), (1, 4), (-1, 0), (-1, 4), (-2, 4), (-3, 4), (-5, 0)] {
            cases.push((
                format!("protobuf_zstd_level{level}_min_match{min_match}"),
                Encoding::Protobuf,
                zstd_at(level, min_match),
            ));
        }
    }
    for (name, encoding, options) in cases {
        let mut out = Vec::with_capacity(8 << 20);
        let write = |out: &mut Vec<u8>| {
            out.clear();
            let mut w = LogWriter::with_options(&mut *out, &scenario, &model, encoding, options).unwrap();
            w.write_new_rows(&model, &log).unwrap();
            w.finish().unwrap().1
        };
        write(&mut out);
        eprintln!("{name}: {} bytes", out.len());
        g.bench_function(&name, |b| common::iter(b, || black_box(write(&mut out))));
    }
    g.finish();
}

criterion_group!(benches, log_write);
criterion_main!(benches);
