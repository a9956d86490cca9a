//! The packet: one UDP datagram, a 32-byte header and little-endian doubles.
//!
//! | bytes  | field    | type        | meaning                                              |
//! |--------|----------|-------------|------------------------------------------------------|
//! | 0..4   | magic    | 4 bytes     | `FXNL` (0x46 0x58 0x4E 0x4C)                         |
//! | 4..6   | version  | u16 LE      | [`VERSION`] (1)                                      |
//! | 6..8   | kind     | u16 LE      | [`Kind`]                                             |
//! | 8..16  | sequence | u64 LE      | the request's number; an answer repeats it           |
//! | 16..24 | time     | f64 LE      | simulated time of the sample, s                      |
//! | 24..28 | count    | u32 LE      | number of values that follow, at most [`MAX_VALUES`] |
//! | 28..32 | reserved | u32 LE      | 0 (ignored on reading)                               |
//! | 32..   | values   | count x f64 LE | per kind (below)                                  |
//!
//! A datagram is exactly `32 + 8 count` bytes long: any other length, another
//! magic or version, an unknown kind, or a value a kind does not allow
//! (non-finite, except a report's force set point, which is NaN for a law
//! without one) is refused by [`decode_into`] and dropped by the loops, which
//! count it.
//!
//! The values of each kind (d = 2 + n, the model's coordinates):
//!
//! - [`Kind::Hello`] (simulator to controller) and [`Kind::Welcome`] (the answer):
//!   `[d, period_s]`: the two ends check they run the same model and period.
//! - [`Kind::Sensors`]: `[dt, a (d), a_dot (d), tip_x, tip_y, tip_deflection,
//!   strain_gauge_angle, link1_strain_gauge_angle, normal_force, in_contact]`
//!   (2 d + 8 values; `in_contact` 1 or 0): every field of
//!   `flexarm_core::control::Sensors`, so that a remote law reads what an
//!   in-process one reads, to the bit.
//! - [`Kind::Torque`]: `[tau_1, tau_2]`, N m, the answer to a sensor packet.
//! - [`Kind::ReportRequest`]: `a` (d values) at `time`: what the log asks a law at
//!   each logged instant (its references, desired multipliers, phase).
//! - [`Kind::Report`]: `[theta1_desired, theta2_desired, lambda1_desired,
//!   lambda2_desired, lambda_form, phase, force_desired]` (`lambda_form` 0 joint, 1
//!   cartesian; `phase` 0 free, 1 approach, 2 contact).
//! - [`Kind::End`]: no values: the sender is stopping (its run ended, or Ctrl-C).

/// The first four bytes of every packet.
pub const MAGIC: [u8; 4] = *b"FXNL";
/// The protocol version this code speaks.
pub const VERSION: u16 = 1;
/// The header's length, bytes.
pub const HEADER_LEN: usize = 32;
/// The most values a packet carries (a sensor packet of a model with up to 124
/// modes).
pub const MAX_VALUES: usize = 256;
/// The longest packet, bytes.
pub const MAX_PACKET: usize = HEADER_LEN + 8 * MAX_VALUES;
/// Values of a sensor packet beside `a` and `a_dot`.
pub const SENSOR_EXTRA: usize = 8;
/// Values of a report packet.
pub const REPORT_LEN: usize = 7;

/// What a packet is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u16)]
pub enum Kind {
    /// Opens a session: `[d, period_s]`.
    Hello = 1,
    /// The controller's answer to a hello: `[d, period_s]` of its scenario.
    Welcome = 2,
    /// A sensor sample.
    Sensors = 3,
    /// The torques answering a sensor sample.
    Torque = 4,
    /// A request for the law's report at `(time, a)`.
    ReportRequest = 5,
    /// The law's report.
    Report = 6,
    /// The sender stops.
    End = 7,
}

impl Kind {
    /// The kind numbered `k`, if any.
    pub fn from_u16(k: u16) -> Option<Self> {
        Some(match k {
            1 => Kind::Hello,
            2 => Kind::Welcome,
            3 => Kind::Sensors,
            4 => Kind::Torque,
            5 => Kind::ReportRequest,
            6 => Kind::Report,
            7 => Kind::End,
            _ => return None,
        })
    }
}

/// A decoded header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    /// What the packet is.
    pub kind: Kind,
    /// The request's number.
    pub seq: u64,
    /// Simulated time, s.
    pub t: f64,
    /// How many values follow (in the buffer given to [`decode_into`]).
    pub count: usize,
}

/// Why a datagram was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// Shorter than the header.
    TooShort(usize),
    /// Not `FXNL`.
    Magic,
    /// Another protocol version.
    Version(u16),
    /// An unknown kind.
    Kind(u16),
    /// More values than [`MAX_VALUES`] (or than the caller's buffer holds).
    TooMany(u32),
    /// The length is not `32 + 8 count`.
    Size {
        /// The datagram's length, bytes.
        len: usize,
        /// The count in its header.
        count: u32,
    },
    /// A value the kind does not allow (NaN or infinite), at this index.
    NonFinite(usize),
    /// The time is not finite.
    Time,
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecodeError::TooShort(n) => write!(f, "{n} bytes, shorter than the {HEADER_LEN}-byte header"),
            DecodeError::Magic => write!(f, "not a flexarm packet (magic)"),
            DecodeError::Version(v) => write!(f, "protocol version {v}, this end speaks {VERSION}"),
            DecodeError::Kind(k) => write!(f, "unknown packet kind {k}"),
            DecodeError::TooMany(c) => write!(f, "{c} values, more than the {MAX_VALUES} a packet may carry"),
            DecodeError::Size { len, count } => write!(f, "{len} bytes for {count} values (expected {})", HEADER_LEN + 8 * *count as usize),
            DecodeError::NonFinite(i) => write!(f, "value {i} is not finite"),
            DecodeError::Time => write!(f, "the time is not finite"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// Writes a packet into `buf` (at least `32 + 8 values.len()` bytes) and returns
/// its length. Panics if `values` has more than [`MAX_VALUES`] values or `buf`
/// is too short (the callers size both).
pub fn encode_into(buf: &mut [u8], kind: Kind, seq: u64, t: f64, values: &[f64]) -> usize {
    assert!(values.len() <= MAX_VALUES, "a packet carries at most {MAX_VALUES} values");
    let len = HEADER_LEN + 8 * values.len();
    let buf = &mut buf[..len];
    buf[0..4].copy_from_slice(&MAGIC);
    buf[4..6].copy_from_slice(&VERSION.to_le_bytes());
    buf[6..8].copy_from_slice(&(kind as u16).to_le_bytes());
    buf[8..16].copy_from_slice(&seq.to_le_bytes());
    buf[16..24].copy_from_slice(&t.to_le_bytes());
    buf[24..28].copy_from_slice(&(values.len() as u32).to_le_bytes());
    buf[28..32].copy_from_slice(&0u32.to_le_bytes());
    for (chunk, v) in buf[HEADER_LEN..].chunks_exact_mut(8).zip(values) {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
    len
}

/// Reads the packet `bytes` (one datagram, whole): its header, its values into
/// `values[..count]`. Refuses every malformed datagram (see [`DecodeError`]);
/// never panics, whatever the bytes.
pub fn decode_into(bytes: &[u8], values: &mut [f64]) -> Result<Header, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::TooShort(bytes.len()));
    }
    if bytes[0..4] != MAGIC {
        return Err(DecodeError::Magic);
    }
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let version = u16_at(4);
    if version != VERSION {
        return Err(DecodeError::Version(version));
    }
    let k = u16_at(6);
    let kind = Kind::from_u16(k).ok_or(DecodeError::Kind(k))?;
    let seq = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let t = f64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    let count = u32::from_le_bytes(bytes[24..28].try_into().expect("4 bytes"));
    if count as usize > MAX_VALUES || count as usize > values.len() {
        return Err(DecodeError::TooMany(count));
    }
    let n = count as usize;
    if bytes.len() != HEADER_LEN + 8 * n {
        return Err(DecodeError::Size { len: bytes.len(), count });
    }
    if !t.is_finite() {
        return Err(DecodeError::Time);
    }
    for (i, (chunk, v)) in bytes[HEADER_LEN..].chunks_exact(8).zip(values.iter_mut()).enumerate() {
        *v = f64::from_le_bytes(chunk.try_into().expect("8 bytes"));
        // A report's force set point (its last value) is NaN for a law without one.
        let may_be_nan = kind == Kind::Report && i == REPORT_LEN - 1 && v.is_nan();
        if !v.is_finite() && !may_be_nan {
            return Err(DecodeError::NonFinite(i));
        }
    }
    Ok(Header { kind, seq, t, count: n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_packet_reads_back_to_the_bit() {
        let mut buf = [0u8; MAX_PACKET];
        let values = [1.0, -0.0, f64::MIN_POSITIVE, 1e300, std::f64::consts::PI];
        let len = encode_into(&mut buf, Kind::Sensors, 42, 0.125, &values);
        assert_eq!(len, 32 + 40);
        assert_eq!(&buf[0..4], b"FXNL");
        assert_eq!(buf[4..8], [1, 0, 3, 0]);
        let mut out = [0.0; MAX_VALUES];
        let h = decode_into(&buf[..len], &mut out).unwrap();
        assert_eq!(h, Header { kind: Kind::Sensors, seq: 42, t: 0.125, count: 5 });
        for (a, b) in values.iter().zip(&out) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn malformed_packets_are_refused_with_their_reason() {
        let mut buf = [0u8; MAX_PACKET];
        let mut out = [0.0; MAX_VALUES];
        let len = encode_into(&mut buf, Kind::Torque, 1, 0.0, &[1.0, 2.0]);
        assert_eq!(decode_into(&buf[..10], &mut out), Err(DecodeError::TooShort(10)));
        assert_eq!(decode_into(&buf[..len - 1], &mut out), Err(DecodeError::Size { len: len - 1, count: 2 }));
        let mut bad = buf;
        bad[0] = b'X';
        assert_eq!(decode_into(&bad[..len], &mut out), Err(DecodeError::Magic));
        let mut bad = buf;
        bad[4] = 2;
        assert_eq!(decode_into(&bad[..len], &mut out), Err(DecodeError::Version(2)));
        let mut bad = buf;
        bad[6] = 99;
        assert_eq!(decode_into(&bad[..len], &mut out), Err(DecodeError::Kind(99)));
        let mut bad = buf;
        bad[24..28].copy_from_slice(&1000u32.to_le_bytes());
        assert_eq!(decode_into(&bad[..len], &mut out), Err(DecodeError::TooMany(1000)));
        let len = encode_into(&mut buf, Kind::Torque, 1, 0.0, &[1.0, f64::NAN]);
        assert_eq!(decode_into(&buf[..len], &mut out), Err(DecodeError::NonFinite(1)));
        let len = encode_into(&mut buf, Kind::Torque, 1, f64::INFINITY, &[1.0, 2.0]);
        assert_eq!(decode_into(&buf[..len], &mut out), Err(DecodeError::Time));
        // A report's force set point may be NaN (a law without one), nothing else.
        let mut report = [0.0; REPORT_LEN];
        report[REPORT_LEN - 1] = f64::NAN;
        let len = encode_into(&mut buf, Kind::Report, 1, 0.0, &report);
        assert!(decode_into(&buf[..len], &mut out).unwrap().count == REPORT_LEN && out[REPORT_LEN - 1].is_nan());
        report[0] = f64::NAN;
        let len = encode_into(&mut buf, Kind::Report, 1, 0.0, &report);
        assert_eq!(decode_into(&buf[..len], &mut out), Err(DecodeError::NonFinite(0)));
    }
}
