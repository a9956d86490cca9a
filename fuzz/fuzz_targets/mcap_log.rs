//! Fuzz target: the MCAP log reader (`flexarm_log::parse`, what `flexarm export`,
//! `flexarm plot` and `flexarm.read_log` read: logs a colleague sends) and the
//! recovery of a log that ends early (`flexarm_log::recover::recover`, what
//! `flexarm recover` writes).
//!
//! Any panic, and any allocation beyond libFuzzer's limit, is a bug. Beyond that
//! it asserts the contract (docs/reliability.md, "Fuzzing"):
//!
//! - refused: the error names the file;
//! - accepted: one flag of each kind per row; a closed log has no recovery, one
//!   that ends early says how many rows it recovered, within the file's bytes;
//! - recovered: `recover` refuses a closed log; from one that ends early it
//!   writes a closed log that reads back with no recovery and the same rows,
//!   time for time, to the bit.
#![no_main]

use flexarm_log::recover::recover;
use flexarm_log::{parse, LogError};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse(data, "fuzz.mcap") {
        Err(e) => assert!(e.to_string().starts_with("fuzz.mcap"), "{e}"),
        Ok(file) => {
            let n = file.log.t.len();
            assert_eq!((file.has_control.len(), file.has_contact.len()), (n, n));
            let mut out = Vec::new();
            match (&file.recovery, recover(data, "fuzz.mcap", &mut out)) {
                (None, Err(LogError::Invalid(m))) => assert!(m.contains("closed already"), "{m}"),
                (None, r) => panic!("a closed log recovered: {r:?}"),
                (Some(rec), Ok(done)) => {
                    assert_eq!(rec.rows, n);
                    assert!(rec.valid_bytes <= rec.file_bytes && rec.file_bytes == data.len() as u64, "{rec:?}");
                    let back = parse(&out, "recovered.mcap").expect("a recovered log reads back");
                    assert!(back.recovery.is_none(), "the recovered log is closed");
                    assert_eq!(done.recovery.rows, n);
                    let bits = |t: &[f64]| t.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&back.log.t), bits(&file.log.t), "the same rows read back");
                }
                (Some(_), Err(e)) => assert!(e.to_string().starts_with("fuzz.mcap"), "{e}"),
            }
        }
    }
});
