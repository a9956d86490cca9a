//! Fuzz target: the network loop's packet decoder (`flexarm_net::packet::decode_into`,
//! what `flexarm serve-controller` and `flexarm run --remote-controller` read from
//! every datagram).
//!
//! Any panic is a bug. Beyond that it asserts the contract (docs/network.md,
//! docs/reliability.md "Fuzzing"):
//!
//! - accepted: the magic and version are this end's, the length is exactly
//!   `32 + 8 count`, `count <= MAX_VALUES`, the time is finite, every value is
//!   finite but a report's force set point (NaN allowed); encoding the header
//!   and values again gives the same bytes (but the reserved field, ignored on
//!   reading, written as zero), and so decodes to the same bits;
//! - refused: the reason is consistent with the bytes (too short only below 32
//!   bytes, a size mismatch only when the length is not `32 + 8 count`).
#![no_main]

use flexarm_net::packet::{decode_into, encode_into, DecodeError, Kind, HEADER_LEN, MAGIC, MAX_PACKET, MAX_VALUES, REPORT_LEN, VERSION};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut values = [0.0; MAX_VALUES];
    match decode_into(data, &mut values) {
        Ok(h) => {
            assert!(h.count <= MAX_VALUES && data.len() == HEADER_LEN + 8 * h.count);
            assert_eq!(data[0..4], MAGIC);
            assert_eq!(u16::from_le_bytes([data[4], data[5]]), VERSION);
            assert!(h.t.is_finite());
            for (i, v) in values[..h.count].iter().enumerate() {
                assert!(v.is_finite() || (h.kind == Kind::Report && i == REPORT_LEN - 1 && v.is_nan()), "value {i}: {v}");
            }
            let mut buf = [0u8; MAX_PACKET];
            let len = encode_into(&mut buf, h.kind, h.seq, h.t, &values[..h.count]);
            assert_eq!(len, data.len());
            assert_eq!(buf[..28], data[..28]);
            assert_eq!(buf[32..len], data[32..]);
            let mut again = [0.0; MAX_VALUES];
            let h2 = decode_into(&buf[..len], &mut again).expect("a packet encoded reads back");
            assert_eq!((h2.kind, h2.seq, h2.t.to_bits(), h2.count), (h.kind, h.seq, h.t.to_bits(), h.count));
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&again[..h.count]), bits(&values[..h.count]));
        }
        Err(DecodeError::TooShort(n)) => assert!(n == data.len() && n < HEADER_LEN),
        Err(DecodeError::Size { len, count }) => {
            assert!(len == data.len() && count as usize <= MAX_VALUES && len != HEADER_LEN + 8 * count as usize)
        }
        Err(DecodeError::TooMany(count)) => assert!(count as usize > MAX_VALUES),
        Err(DecodeError::Magic) => assert_ne!(data[0..4], MAGIC),
        Err(DecodeError::Version(v)) => assert_ne!(v, VERSION),
        Err(DecodeError::Kind(k)) => assert!(Kind::from_u16(k).is_none()),
        Err(DecodeError::NonFinite(i)) => assert!(i < MAX_VALUES),
        Err(DecodeError::Time) => {}
    }
});
