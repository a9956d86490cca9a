//! Runs killed outright (SIGKILL) and their recovery (docs/reliability.md,
//! "Recovering a killed run"), and hostile logs.
//!
//! The paper case set to 600 s is killed at seeded moments, once its partial file
//! has reached a seeded size (up to 1.2 MB, and a seeded few hundred microseconds
//! after): every
//! row `flexarm export` reads from the partial file is the same row of an
//! uninterrupted run (the CSV's shortest round-trip numbers: equal text is equal
//! bits), there are at least as many as the chunks the writer had finished hold
//! (counted by the mcap crate's own reader of the partial file's whole chunks),
//! and `flexarm recover` writes a closed log that the mcap crate's seeking reader
//! takes (its chunk and message indexes: every message indexed, seeks landing on
//! them), and that exports to the same rows. Hostile logs (a zip bomb, an absurd attachment length, a schema that does
//! not parse) exit with status 2 and a message, under a 1 GiB address-space limit.
#![cfg(unix)]

mod common;

use common::{example_with, flexarm_in, stderr, stdout, with_duration, TempDir};
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Every wait of this test is bounded by this.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The rows (lines after the header) of `flexarm export LOG`, and its stderr.
fn export(dir: &Path, log: &str) -> (Vec<String>, String) {
    let out = flexarm_in(dir, &["export", log]);
    assert_eq!(out.status.code(), Some(0), "export {log}: {}", stderr(&out));
    let rows = stdout(&out).lines().skip(1).map(str::to_string).collect();
    (rows, stderr(&out))
}

/// /arm/state messages in the whole chunks of `bytes` (a partial file), read by
/// the mcap crate: its linear reader up to the first record it cannot read, each
/// chunk's records by its chunk reader.
fn state_messages_in_whole_chunks(bytes: &[u8]) -> usize {
    let mut state = None;
    let mut count = 0;
    for record in mcap::read::LinearReader::new(bytes).unwrap() {
        let Ok(mcap::records::Record::Chunk { header, data }) = record else {
            if record.is_err() {
                break;
            }
            continue;
        };
        for r in mcap::read::ChunkReader::new(header, &data).unwrap() {
            match r.unwrap() {
                mcap::records::Record::Channel(c) if c.topic == "/arm/state" => state = Some(c.id),
                mcap::records::Record::Message { header, .. } if Some(header.channel_id) == state => count += 1,
                _ => {}
            }
        }
    }
    count
}

/// Starts `flexarm run long.toml -o long.mcap` in `dir` and kills it (SIGKILL)
/// `extra` after its partial file has reached `bytes` bytes; the partial file.
fn killed_at(dir: &TempDir, bytes: u64, extra: Duration) -> Vec<u8> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["run", "long.toml", "-o", "long.mcap", "--force"])
        .current_dir(&dir.0)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let partial = dir.join("long.mcap.partial");
    let started = Instant::now();
    loop {
        assert!(started.elapsed() < TIMEOUT, "the partial file never reached {bytes} bytes");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was killed");
        if std::fs::metadata(&partial).is_ok_and(|m| m.len() >= bytes) {
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    std::thread::sleep(extra);
    child.kill().unwrap(); // SIGKILL
    assert_eq!(child.wait().unwrap().code(), None, "killed by a signal");
    std::fs::read(&partial).unwrap()
}

#[test]
fn a_run_killed_at_any_moment_is_recovered_row_for_row() {
    let dir = TempDir::new("killed");
    let paper = example_with("choi1998.toml", &[]);
    // The uninterrupted run: 20 s, longer than any killed run gets (they are
    // killed within 1.2 MB of log, about 9 s); a shorter run's rows are the
    // longer one's first rows.
    std::fs::write(dir.join("ref.toml"), with_duration(&paper, 20.0)).unwrap();
    let out = flexarm_in(&dir.0, &["run", "ref.toml", "-o", "ref.mcap"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (reference, _) = export(&dir.0, "ref.mcap");
    std::fs::write(dir.join("long.toml"), with_duration(&paper, 600.0)).unwrap();

    // Seeded moments: a size the partial file reaches (0: at once), then a few
    // hundred microseconds more.
    let mut seed = 0x5eed_2026u64;
    let mut next = |n: u64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed % n
    };
    let mut moments = vec![(0, 0)];
    for _ in 0..4 {
        moments.push((next(1_200_000), next(900)));
    }
    let mut with_rows = 0;
    for (bytes, micros) in moments {
        let partial = killed_at(&dir, bytes, Duration::from_micros(micros));
        let whole = state_messages_in_whole_chunks(&partial);
        let at = format!("killed at {bytes} B + {micros} us ({} B written)", partial.len());
        // Killed before the channels were on disk: nothing to read, and it says so.
        let out = flexarm_in(&dir.0, &["export", "long.mcap.partial"]);
        if out.status.code() == Some(2) {
            assert_eq!(whole, 0, "{at}: {}", stderr(&out));
            assert!(stderr(&out).contains("not closed"), "{at}: {}", stderr(&out));
            continue;
        }
        let (rows, err) = export(&dir.0, "long.mcap.partial");
        assert!(err.contains("warning: long.mcap.partial: recovered ") && err.contains("the log was not closed"), "{at}: {err}");
        assert!(err.contains("of the 600 s the scenario asked for"), "{at}: {err}");
        assert!(rows.len() >= whole, "{at}: {} rows, the finished chunks hold {whole}", rows.len());
        assert!(rows.len() <= reference.len(), "{at}: {} rows, more than the 20 s reference", rows.len());
        for (i, row) in rows.iter().enumerate() {
            assert_eq!(row, &reference[i], "{at}: row {i}");
        }
        with_rows += usize::from(!rows.is_empty());

        // A closed, indexed log of it: the seeking reader finds every message.
        let out = flexarm_in(&dir.0, &["recover", "long.mcap.partial", "--force"]);
        assert!(out.status.success(), "{at}: {}", stderr(&out));
        assert!(stdout(&out).contains("wrote long.mcap"), "{}", stdout(&out));
        let closed = std::fs::read(dir.join("long.mcap")).unwrap();
        let summary = mcap::Summary::read(&closed).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().unwrap();
        // (Each chunk streamed once: its messages are its index's entries, and the
        // first and last entry of each channel seek to their message.)
        let mut seen = 0;
        for index in summary.chunk_indexes.iter().filter(|c| !c.message_index_offsets.is_empty()) {
            let streamed: Vec<(u16, u64)> =
                summary.stream_chunk(&closed, index).unwrap().map(|m| m.map(|m| (m.channel.id, m.log_time)).unwrap()).collect();
            for (channel, entries) in summary.read_message_indexes(&closed, index).unwrap() {
                let times: Vec<u64> = streamed.iter().filter(|(c, _)| *c == channel.id).map(|&(_, t)| t).collect();
                assert_eq!(entries.iter().map(|e| e.log_time).collect::<Vec<_>>(), times, "{at}: {}", channel.topic);
                for e in [entries.first(), entries.last()].into_iter().flatten() {
                    let m = summary.seek_message(&closed, index, e).unwrap();
                    assert_eq!((m.channel.id, m.log_time), (channel.id, e.log_time), "{at}");
                }
                seen += entries.len() as u64;
            }
        }
        assert_eq!(seen, stats.message_count, "{at}");
        assert!(summary.attachment_indexes.len() == 1 && summary.metadata_indexes.len() == 2, "{at}");
        let (again, err) = export(&dir.0, "long.mcap");
        assert!(err.is_empty(), "{at}: a closed log reads without a warning: {err}");
        assert_eq!(again, rows, "{at}");
    }
    assert!(with_rows >= 3, "most kills came after some chunks: {with_rows}");
}

/// `flexarm ARGS` in `dir` with its address space limited to 1 GiB.
fn flexarm_bounded(dir: &Path, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_flexarm"));
    cmd.args(args).current_dir(dir);
    // SAFETY: setrlimit(2) only, between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let limit = libc::rlimit { rlim_cur: 1 << 30, rlim_max: 1 << 30 };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    cmd.output().unwrap()
}

/// `export`, `plot` and `recover` of `name` exit with status 2, each with one
/// `error:` line naming the file and `needle`, in bounded time.
fn refused(dir: &TempDir, name: &str, needle: &str) {
    for args in [vec!["export", name], vec!["plot", name, "-o", "figs"], vec!["recover", name, "-o", "out.mcap"]] {
        let t0 = Instant::now();
        let out = flexarm_bounded(&dir.0, &args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with(&format!("error: {name}: ")) && err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked") && err.lines().count() == 1, "{args:?}: {err}");
        assert!(t0.elapsed() < Duration::from_secs(20), "{args:?}: {:?}", t0.elapsed());
    }
    assert!(!dir.join("out.mcap").exists() && !dir.join("out.mcap.recovering").exists());
}

#[test]
fn hostile_logs_exit_2_in_bounded_memory() {
    let dir = TempDir::new("hostile");
    // A zip bomb: one chunk of 256 MiB of zeros in a few kB of zstd, declaring 1 MiB.
    let mut e = zstd::stream::write::Encoder::new(Vec::new(), 3).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..256 {
        e.write_all(&zeros).unwrap();
    }
    let bomb = e.finish().unwrap();
    let mut chunk = Vec::new();
    for v in [0u64, 0, 1 << 20] {
        chunk.extend(v.to_le_bytes());
    }
    chunk.extend(0u32.to_le_bytes());
    chunk.extend(4u32.to_le_bytes());
    chunk.extend(b"zstd");
    chunk.extend((bomb.len() as u64).to_le_bytes());
    chunk.extend(&bomb);
    let mut file = b"\x89MCAP0\r\n".to_vec();
    file.push(0x06);
    file.extend((chunk.len() as u64).to_le_bytes());
    file.extend(chunk);
    // A footer and the closing magic: a closed file, so that any damage is refused
    // (as the torn end of an unclosed one, the chunk would be dropped instead).
    file.push(0x02);
    file.extend(20u64.to_le_bytes());
    file.extend([0u8; 20]);
    file.extend(b"\x89MCAP0\r\n");
    std::fs::write(dir.join("bomb.mcap"), &file).unwrap();
    refused(&dir, "bomb.mcap", "decompresses to more than 1048576");

    // A log of flexarm's, uncompressed, then spoilt.
    std::fs::write(dir.join("s.toml"), example_with("free-vibration.toml", &[("duration =", "duration = 0.5")])).unwrap();
    let out = flexarm_in(&dir.0, &["run", "s.toml", "-o", "s.mcap", "--compression", "none"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let log = std::fs::read(dir.join("s.mcap")).unwrap();
    // Its attachment's data length: absurd.
    let name = b"s.toml";
    let media = b"application/toml";
    let mut at = log.windows(media.len()).position(|w| w == media).unwrap() + media.len();
    assert_eq!(&log[at - media.len() - 4 - name.len()..at - media.len() - 4], name);
    let mut absurd = log.clone();
    absurd[at..at + 8].copy_from_slice(&(1u64 << 61).to_le_bytes());
    std::fs::write(dir.join("absurd.mcap"), &absurd).unwrap();
    refused(&dir, "absurd.mcap", "an attachment declares 2305843009213693952 bytes");
    // The /arm/state schema's data: garbage (the chunk's CRC set to 0, "none").
    let schema = b"flexarm.State";
    at = log.windows(schema.len()).position(|w| w == schema).unwrap() + schema.len() + 4 + b"protobuf".len();
    let len = u32::from_le_bytes(log[at..at + 4].try_into().unwrap()) as usize;
    let mut spoilt = log.clone();
    spoilt[at + 4..at + 4 + len].iter_mut().for_each(|b| *b = 0xff);
    let chunk = 8 + 9 + u64::from_le_bytes(log[9..17].try_into().unwrap()) as usize;
    assert_eq!(spoilt[chunk], 0x06, "the first chunk follows the header");
    spoilt[chunk + 33..chunk + 37].copy_from_slice(&[0; 4]);
    std::fs::write(dir.join("schema.mcap"), &spoilt).unwrap();
    refused(&dir, "schema.mcap", "schema \"flexarm.State\" of /arm/state does not parse");

    // recover: a closed log has nothing to recover; a name without .partial needs -o.
    let out = flexarm_in(&dir.0, &["recover", "s.mcap", "-o", "t.mcap"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("closed already"), "{}", stderr(&out));
    let out = flexarm_in(&dir.0, &["recover", "s.mcap"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("-o LOG.mcap"), "{}", stderr(&out));
}
