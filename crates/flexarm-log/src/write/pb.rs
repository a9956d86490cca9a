//! The protobuf encoding of flexarm's own messages ([`crate::proto`]'s
//! `State`, `Control`, `Contact`, `Energy`), written straight from a row of the
//! core's [`Log`] into the open chunk: no message struct is filled, nothing is
//! allocated, each field is a tag and its bytes.
//!
//! The bytes are prost's for the same message (field order, packed repeated
//! doubles, proto3's omission of default values), with one difference: a double
//! field equal to -0.0 is written, where prost omits it as equal to the default
//! 0.0 and a reader then gets +0.0. Written, it reads back as the very -0.0 the
//! simulator logged, so that a log read back equals the run to the bit, sign of
//! zero included. The unit tests check both against prost.

use crate::proto;
use flexarm_core::sim::{ImpactEvent, Log};

/// Wire types (protobuf encoding guide).
const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LEN: u8 = 2;

/// The key of field `field` (< 16: one byte) of wire type `wire`.
#[inline]
fn key(buf: &mut Vec<u8>, field: u8, wire: u8) {
    debug_assert!(field < 16);
    buf.push((field << 3) | wire);
}

#[inline]
fn varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// The key of length-delimited field `field` and the length `len` that follows it.
#[inline]
pub(super) fn len_key(buf: &mut Vec<u8>, field: u8, len: usize) {
    key(buf, field, LEN);
    varint(buf, len as u64);
}

/// A proto3 `uint32` / `uint64` / enum (non-negative): omitted when 0.
#[inline]
pub(super) fn uint(buf: &mut Vec<u8>, field: u8, v: u64) {
    if v != 0 {
        key(buf, field, VARINT);
        varint(buf, v);
    }
}

/// A proto3 `double`: omitted when +0.0 (the default), written otherwise.
#[inline]
pub(super) fn double(buf: &mut Vec<u8>, field: u8, v: f64) {
    if v.to_bits() != 0 {
        key(buf, field, FIXED64);
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// A proto3 `optional double`: written whenever present.
#[inline]
fn optional_double(buf: &mut Vec<u8>, field: u8, v: Option<f64>) {
    if let Some(v) = v {
        key(buf, field, FIXED64);
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// A packed `repeated double`: omitted when empty.
#[inline]
fn doubles(buf: &mut Vec<u8>, field: u8, v: &[f64]) {
    if !v.is_empty() {
        key(buf, field, LEN);
        varint(buf, 8 * v.len() as u64);
        for x in v {
            buf.extend_from_slice(&x.to_le_bytes());
        }
    }
}

#[inline]
fn boolean(buf: &mut Vec<u8>, field: u8, v: bool) {
    if v {
        key(buf, field, VARINT);
        buf.push(1);
    }
}

#[inline]
fn string(buf: &mut Vec<u8>, field: u8, s: &str) {
    if !s.is_empty() {
        key(buf, field, LEN);
        varint(buf, s.len() as u64);
        buf.extend_from_slice(s.as_bytes());
    }
}

/// Row `i` of `log` as a `flexarm.State`; `link1` writes the flexible link 1's
/// gauge.
pub(super) fn state(buf: &mut Vec<u8>, log: &Log, i: usize, link1: bool) {
    let n = log.modes;
    double(buf, 1, log.t[i]);
    doubles(buf, 2, &log.theta[2 * i..2 * i + 2]);
    doubles(buf, 3, &log.theta_dot[2 * i..2 * i + 2]);
    doubles(buf, 4, &log.q[n * i..n * i + n]);
    doubles(buf, 5, &log.q_dot[n * i..n * i + n]);
    doubles(buf, 6, &log.tip[2 * i..2 * i + 2]);
    double(buf, 7, log.tip_deflection[i]);
    double(buf, 8, log.energy[i]);
    optional_double(buf, 9, Some(log.strain_gauge_angle[i]));
    optional_double(buf, 10, link1.then(|| log.link1_strain_gauge_angle[i]));
}

/// Row `i` of `log` as a `flexarm.Control`.
pub(super) fn control(buf: &mut Vec<u8>, log: &Log, i: usize) {
    double(buf, 1, log.t[i]);
    doubles(buf, 2, &log.tau[2 * i..2 * i + 2]);
    doubles(buf, 3, &log.theta_desired[2 * i..2 * i + 2]);
    doubles(buf, 4, &log.lambda[2 * i..2 * i + 2]);
    doubles(buf, 5, &log.lambda_desired[2 * i..2 * i + 2]);
    string(buf, 6, log.phase[i].name());
    // Absent for a law with no set force (NaN in the core's log).
    optional_double(buf, 7, Some(log.force_desired[i]).filter(|f| !f.is_nan()));
    if let Some(cmd) = tau_cmd(log, i) {
        doubles(buf, 8, cmd);
    }
    if let Some(s) = log.saturated.get(2 * i..2 * i + 2) {
        boolean(buf, 9, s[0]);
        boolean(buf, 10, s[1]);
    }
}

/// Row `i`'s commanded torques where they differ from the applied ones (bit for
/// bit); `None` where equal or not logged.
pub(super) fn tau_cmd(log: &Log, i: usize) -> Option<&[f64]> {
    let cmd = log.tau_cmd.get(2 * i..2 * i + 2)?;
    let tau = &log.tau[2 * i..2 * i + 2];
    (cmd[0].to_bits() != tau[0].to_bits() || cmd[1].to_bits() != tau[1].to_bits()).then_some(cmd)
}

/// Row `i` of `log` as a `flexarm.Sensors` (the log has the measured columns);
/// `link1` writes the flexible link 1's gauge.
pub(super) fn sensors(buf: &mut Vec<u8>, log: &Log, i: usize, link1: bool) {
    double(buf, 1, log.t[i]);
    doubles(buf, 2, &log.theta_measured[2 * i..2 * i + 2]);
    doubles(buf, 3, &log.theta_dot_measured[2 * i..2 * i + 2]);
    double(buf, 4, log.strain_gauge_angle_measured[i]);
    optional_double(buf, 5, link1.then(|| log.link1_strain_gauge_angle_measured[i]));
    double(buf, 6, log.normal_force_measured[i]);
}

/// Row `i` of `log` as a `flexarm.Contact`; `circle` writes `radius_error`.
pub(super) fn contact(buf: &mut Vec<u8>, log: &Log, i: usize, circle: bool) {
    double(buf, 1, log.t[i]);
    boolean(buf, 2, log.in_contact[i]);
    double(buf, 3, log.normal_force[i]);
    optional_double(buf, 4, circle.then(|| log.radius_error[i]));
    double(buf, 5, log.gap[i]);
    double(buf, 6, log.tangential_force[i]);
    double(buf, 7, log.slip_speed[i]);
    boolean(buf, 8, log.stick[i]);
}

/// A `flexarm.Energy`.
pub(super) fn energy(buf: &mut Vec<u8>, e: &proto::Energy) {
    double(buf, 1, e.t);
    double(buf, 2, e.energy_change);
    double(buf, 3, e.work_torque);
    double(buf, 4, e.dissipation_modal);
    double(buf, 5, e.dissipation_friction);
    double(buf, 6, e.dissipation_impact);
    double(buf, 7, e.contact_potential);
    double(buf, 8, e.dissipation_contact);
    double(buf, 9, e.residual);
}

/// A `flexarm.Impact`: the core log's event `e`.
pub(super) fn impact(buf: &mut Vec<u8>, e: &ImpactEvent) {
    double(buf, 1, e.t);
    double(buf, 2, e.normal_impulse);
    double(buf, 3, e.tangential_impulse);
    string(buf, 4, e.kind.name());
    double(buf, 5, e.energy_loss);
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexarm_core::sim::Phase;
    use prost::Message;

    /// A two-row log with every field set from `values` (cycled), 3 modes.
    fn log(values: &[f64]) -> Log {
        let mut k = 0;
        let mut next = |len: usize| -> Vec<f64> {
            (0..len)
                .map(|_| {
                    k += 1;
                    values[k % values.len()]
                })
                .collect()
        };
        let mut l = Log { modes: 3, ..Log::default() };
        l.t = next(2);
        l.theta = next(4);
        l.theta_dot = next(4);
        l.q = next(6);
        l.q_dot = next(6);
        l.tip = next(4);
        l.tip_deflection = next(2);
        l.strain_gauge_angle = next(2);
        l.link1_strain_gauge_angle = next(2);
        l.energy = next(2);
        l.tau = next(4);
        l.theta_desired = next(4);
        l.lambda = next(4);
        l.lambda_desired = next(4);
        // One row with a set force, one without (NaN: the field is absent).
        l.force_desired = vec![next(1)[0], f64::NAN];
        l.phase = vec![Phase::Approach, Phase::Free];
        l.in_contact = vec![true, false];
        l.normal_force = next(2);
        l.radius_error = next(2);
        l.gap = next(2);
        l.tangential_force = next(2);
        l.slip_speed = next(2);
        l.stick = vec![false, true];
        l.work_torque = next(2);
        l.dissipation_modal = next(2);
        l.dissipation_friction = next(2);
        l.dissipation_impact = next(2);
        l.contact_potential = next(2);
        l.dissipation_contact = next(2);
        l.residual = next(2);
        l
    }

    /// The prost messages of row `i`, filled as the writer did before.
    fn prost_row(l: &Log, i: usize, link1: bool, circle: bool) -> (proto::State, proto::Control, proto::Contact) {
        let n = l.modes;
        let state = proto::State {
            t: l.t[i],
            theta: l.theta[2 * i..2 * i + 2].to_vec(),
            theta_dot: l.theta_dot[2 * i..2 * i + 2].to_vec(),
            q: l.q[n * i..n * i + n].to_vec(),
            q_dot: l.q_dot[n * i..n * i + n].to_vec(),
            tip: l.tip[2 * i..2 * i + 2].to_vec(),
            tip_deflection: l.tip_deflection[i],
            energy: l.energy[i],
            strain_gauge_angle: Some(l.strain_gauge_angle[i]),
            link1_strain_gauge_angle: link1.then(|| l.link1_strain_gauge_angle[i]),
        };
        let control = proto::Control {
            t: l.t[i],
            tau: l.tau[2 * i..2 * i + 2].to_vec(),
            theta_desired: l.theta_desired[2 * i..2 * i + 2].to_vec(),
            lambda: l.lambda[2 * i..2 * i + 2].to_vec(),
            lambda_desired: l.lambda_desired[2 * i..2 * i + 2].to_vec(),
            phase: l.phase[i].name().to_string(),
            force_desired: Some(l.force_desired[i]).filter(|f| !f.is_nan()),
            tau_cmd: Vec::new(),
            saturated_1: false,
            saturated_2: false,
        };
        let contact = proto::Contact {
            t: l.t[i],
            in_contact: l.in_contact[i],
            normal_force: l.normal_force[i],
            radius_error: circle.then(|| l.radius_error[i]),
            gap: l.gap[i],
            tangential_force: l.tangential_force[i],
            slip_speed: l.slip_speed[i],
            stick: l.stick[i],
        };
        (state, control, contact)
    }

    fn energy_of(l: &Log, i: usize) -> proto::Energy {
        super::super::energy_message(l, i, 0.25)
    }

    #[test]
    fn the_bytes_are_prosts_where_no_field_is_minus_zero() {
        // Values with exact zeros (omitted), NaN, infinities, subnormals, large and
        // small magnitudes.
        let values = [0.0, 1.5, -2.25e-300, f64::NAN, f64::INFINITY, 5e-324, -1e300, 0.1, 3.0, 0.0, -7.0];
        let l = log(&values);
        for i in 0..2 {
            for (link1, circle) in [(false, false), (true, true), (false, true)] {
                let (s, c, k) = prost_row(&l, i, link1, circle);
                let mut buf = Vec::new();
                state(&mut buf, &l, i, link1);
                assert_eq!(buf, s.encode_to_vec(), "state row {i}");
                buf.clear();
                control(&mut buf, &l, i);
                assert_eq!(buf, c.encode_to_vec(), "control row {i}");
                buf.clear();
                contact(&mut buf, &l, i, circle);
                assert_eq!(buf, k.encode_to_vec(), "contact row {i}");
            }
            let e = energy_of(&l, i);
            let mut buf = Vec::new();
            energy(&mut buf, &e);
            assert_eq!(buf, e.encode_to_vec(), "energy row {i}");
        }
    }

    #[test]
    fn an_impact_is_prosts_bytes_and_reads_back() {
        use flexarm_core::sim::ImpactKind;
        let events = [
            ImpactEvent { t: 3.625, kind: ImpactKind::Impact, normal_impulse: 7.3e-4, tangential_impulse: 0.0, energy_loss: 9.1e-3 },
            ImpactEvent { t: 0.1, kind: ImpactKind::Stick, normal_impulse: 2.5e-300, tangential_impulse: -1.5, energy_loss: -9e-13 },
            ImpactEvent { t: 0.0, kind: ImpactKind::Impact, normal_impulse: f64::NAN, tangential_impulse: 5e-324, energy_loss: 0.0 },
        ];
        for e in events {
            let mut buf = Vec::new();
            impact(&mut buf, &e);
            let want = proto::Impact {
                t: e.t,
                normal_impulse: e.normal_impulse,
                tangential_impulse: e.tangential_impulse,
                kind: e.kind.name().to_string(),
                energy_loss: e.energy_loss,
            };
            assert_eq!(buf, want.encode_to_vec(), "{e:?}");
            let back = proto::Impact::decode(&buf[..]).unwrap();
            assert_eq!(back.kind, e.kind.name());
            assert_eq!(ImpactKind::from_name(&back.kind), Some(e.kind));
            for (got, want) in [(back.t, e.t), (back.normal_impulse, e.normal_impulse), (back.tangential_impulse, e.tangential_impulse), (back.energy_loss, e.energy_loss)] {
                assert_eq!(got.to_bits(), want.to_bits(), "{e:?}");
            }
        }
    }

    #[test]
    fn minus_zero_reads_back_as_minus_zero() {
        let l = log(&[-0.0, 2.0, -0.0, 0.0]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for i in 0..2 {
            let mut buf = Vec::new();
            state(&mut buf, &l, i, true);
            let back = proto::State::decode(&buf[..]).unwrap();
            let (want, ..) = prost_row(&l, i, true, true);
            assert_eq!(back.t.to_bits(), want.t.to_bits(), "row {i}");
            assert_eq!(bits(&back.q), bits(&want.q));
            assert_eq!(back.tip_deflection.to_bits(), want.tip_deflection.to_bits());
            assert_eq!(back.energy.to_bits(), want.energy.to_bits());
            buf.clear();
            contact(&mut buf, &l, i, true);
            let back = proto::Contact::decode(&buf[..]).unwrap();
            for (got, want) in [(back.normal_force, l.normal_force[i]), (back.gap, l.gap[i]), (back.slip_speed, l.slip_speed[i])] {
                assert_eq!(got.to_bits(), want.to_bits(), "row {i}");
            }
            let e = energy_of(&l, i);
            buf.clear();
            energy(&mut buf, &e);
            let back = proto::Energy::decode(&buf[..]).unwrap();
            assert_eq!(back.residual.to_bits(), e.residual.to_bits());
            assert_eq!(back.work_torque.to_bits(), e.work_torque.to_bits());
        }
        // And one of them is -0.0 indeed (else the test tests nothing).
        assert!(l.t.iter().chain(&l.q).any(|x| x.to_bits() == (-0.0f64).to_bits()));
    }
}
