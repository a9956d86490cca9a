//! The protobuf form of flexarm's own messages (`flexarm.State`, `flexarm.Control`,
//! `flexarm.Contact`, `flexarm.Energy`): the very fields, names and meanings of the JSON messages
//! (README.md, "Command line": the topics and their fields), so that Foxglove's Plot panel finds a field by the
//! same path (`/arm/state.q[1]`) in either encoding.
//!
//! The structs are written by hand with `#[derive(prost::Message)]`, and their
//! schemas, the `FileDescriptorSet` an MCAP channel of schema encoding "protobuf"
//! carries, are built from the same table of fields ([`FIELDS`]) with prost-types.
//! That needs no `.proto` file, no `protoc` and no build script; a unit test checks
//! that the descriptor and the derive agree field by field (name, number, type),
//! by encoding a message and decoding it with the descriptor's numbering.
//!
//! Numbers are proto3 `double` (8 bytes, exact: a log read back holds the very
//! f64s written); arrays are packed `repeated double`. `radius_error` is a proto3
//! `optional double`, absent on a line, as in JSON.

use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet, OneofDescriptorProto};

/// A `/arm/state` message: the arm's state at one sample instant.
#[derive(Clone, PartialEq, prost::Message)]
pub struct State {
    /// Simulation time, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// Joint angles [theta1, theta2], rad.
    #[prost(double, repeated, tag = "2")]
    pub theta: Vec<f64>,
    /// Joint rates, rad/s.
    #[prost(double, repeated, tag = "3")]
    pub theta_dot: Vec<f64>,
    /// Modal amplitudes of link 2, m (n of them).
    #[prost(double, repeated, tag = "4")]
    pub q: Vec<f64>,
    /// Modal rates of link 2, m/s.
    #[prost(double, repeated, tag = "5")]
    pub q_dot: Vec<f64>,
    /// Tip position [X, Y] in the base frame, m.
    #[prost(double, repeated, tag = "6")]
    pub tip: Vec<f64>,
    /// Tip deflection in link 2's rotating frame, m.
    #[prost(double, tag = "7")]
    pub tip_deflection: f64,
    /// Free Hamiltonian H(a, p), J.
    #[prost(double, tag = "8")]
    pub energy: f64,
    /// Strain-gauge deflection angle of link 2, `(l2/3) w''(x_g)`, rad (unfiltered);
    /// always written, absent in logs from before it existed (read as NaN).
    #[prost(double, optional, tag = "9")]
    pub strain_gauge_angle: Option<f64>,
    /// Strain-gauge deflection angle of a flexible link 1, `((l1 - x_g1)/3)
    /// w1''(x_g1)`, rad (unfiltered); written only when link 1 is flexible, absent
    /// (read as 0, link 1 does not bend) otherwise.
    #[prost(double, optional, tag = "10")]
    pub link1_strain_gauge_angle: Option<f64>,
}

/// A `/arm/control` message: the torques applied and the controller's references.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Control {
    /// Simulation time, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// Joint torques held over the control period, N m, 2.
    #[prost(double, repeated, tag = "2")]
    pub tau: Vec<f64>,
    /// Desired joint angles, rad, 2.
    #[prost(double, repeated, tag = "3")]
    pub theta_desired: Vec<f64>,
    /// Contact multipliers, 2.
    #[prost(double, repeated, tag = "4")]
    pub lambda: Vec<f64>,
    /// Desired multipliers, 2.
    #[prost(double, repeated, tag = "5")]
    pub lambda_desired: Vec<f64>,
    /// "free", "approach" or "contact".
    #[prost(string, tag = "6")]
    pub phase: String,
    /// The law's set normal force, N (absent: a law with none).
    #[prost(double, optional, tag = "7")]
    pub force_desired: Option<f64>,
    /// The torques the law commanded, before the actuators, N m, 2; written only
    /// where they differ from `tau` (absent: equal, as in every ideal run).
    #[prost(double, repeated, tag = "8")]
    pub tau_cmd: Vec<f64>,
    /// Joint 1's command was clipped by its current limit.
    #[prost(bool, tag = "9")]
    pub saturated_1: bool,
    /// Joint 2's command was clipped by its current limit.
    #[prost(bool, tag = "10")]
    pub saturated_2: bool,
}

/// A `/arm/sensors` message (a run with `[sensors]` only): what the sensors
/// reported at the sample the law read for the period holding the row.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Sensors {
    /// Simulation time, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// Measured joint angles, rad, 2.
    #[prost(double, repeated, tag = "2")]
    pub theta: Vec<f64>,
    /// Measured joint rates, rad/s, 2.
    #[prost(double, repeated, tag = "3")]
    pub theta_dot: Vec<f64>,
    /// Measured gauge angle of link 2, rad.
    #[prost(double, tag = "4")]
    pub strain_gauge_angle: f64,
    /// Measured gauge angle of a flexible link 1, rad (written only then).
    #[prost(double, optional, tag = "5")]
    pub link1_strain_gauge_angle: Option<f64>,
    /// Measured normal force, N.
    #[prost(double, tag = "6")]
    pub normal_force: f64,
}

/// A `/arm/contact` message: the tip against the surface.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Contact {
    /// Simulation time, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// The tip touches the surface.
    #[prost(bool, tag = "2")]
    pub in_contact: bool,
    /// Normal force, N (>= 0 pushes the tip out of the surface).
    #[prost(double, tag = "3")]
    pub normal_force: f64,
    /// On a circle only: |tip - center| minus the radius, m.
    #[prost(double, optional, tag = "4")]
    pub radius_error: Option<f64>,
    /// Signed distance of the tip from the surface, m.
    #[prost(double, tag = "5")]
    pub gap: f64,
    /// Friction force along the surface tangent, N.
    #[prost(double, tag = "6")]
    pub tangential_force: f64,
    /// Tip speed along the surface tangent, m/s.
    #[prost(double, tag = "7")]
    pub slip_speed: f64,
    /// The contact sticks.
    #[prost(bool, tag = "8")]
    pub stick: bool,
}

/// A `/arm/impact` message: one impulsive event of a rigid contact (the impact
/// map at a touch, or the impulse at a stick's end), at its located time, not at
/// a log row's. The same struct is the JSON encoding's message (serde, fields in
/// this order), as for [`Energy`].
#[derive(Clone, PartialEq, prost::Message, serde::Serialize, serde::Deserialize)]
pub struct Impact {
    /// Simulation time of the event, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// Normal impulse, N s, along the surface normal into the free side (> 0
    /// pushes the tip out).
    #[prost(double, tag = "2")]
    pub normal_impulse: f64,
    /// Tangential impulse along the surface tangent, N s (the stick impulse; 0
    /// at a plain impact).
    #[prost(double, tag = "3")]
    pub tangential_impulse: f64,
    /// "impact" or "stick".
    #[prost(string, tag = "4")]
    pub kind: String,
    /// What the event takes out of the free Hamiltonian, H- - H+, J (the
    /// increment of `/arm/energy`'s `dissipation_impact` at this event).
    #[prost(double, tag = "5")]
    pub energy_loss: f64,
}

/// A `/arm/energy` message: the energy balance of the run, cumulative from the
/// first row, J (flexarm_core::energy; docs/model.md, "Energy balance"). The same
/// struct is the JSON encoding's message (serde, fields in this order), so the
/// writer and the reader of both encodings share one definition.
#[derive(Clone, PartialEq, prost::Message, serde::Serialize, serde::Deserialize)]
pub struct Energy {
    /// Simulation time, s.
    #[prost(double, tag = "1")]
    pub t: f64,
    /// H - H0, the change of the free Hamiltonian, J.
    #[prost(double, tag = "2")]
    pub energy_change: f64,
    /// Work of the joint torques on the arm, J.
    #[prost(double, tag = "3")]
    pub work_torque: f64,
    /// Energy dissipated by the modal damping, J.
    #[prost(double, tag = "4")]
    pub dissipation_modal: f64,
    /// Energy dissipated by friction, J.
    #[prost(double, tag = "5")]
    pub dissipation_friction: f64,
    /// Energy lost in impacts (the jumps of H at contact events), J.
    #[prost(double, tag = "6")]
    pub dissipation_impact: f64,
    /// Spring energy stored in a compliant surface, J.
    #[prost(double, tag = "7")]
    pub contact_potential: f64,
    /// Energy dissipated by a compliant surface, J.
    #[prost(double, tag = "8")]
    pub dissipation_contact: f64,
    /// What the terms leave unexplained: the integrator's error, J.
    #[prost(double, tag = "9")]
    pub residual: f64,
}

/// The kind of a field in [`FIELDS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `double`.
    Double,
    /// `repeated double` (packed).
    Doubles,
    /// `optional double` (proto3 explicit presence).
    OptionalDouble,
    /// `bool`.
    Bool,
    /// `string`.
    String,
}

/// The fields of each message, in field-number order (number = position + 1):
/// `(schema name, [(field, kind)])`. The JSON schemas have the same names.
pub const FIELDS: [(&str, &[(&str, Kind)]); 6] = [
    (
        "flexarm.State",
        &[
            ("t", Kind::Double),
            ("theta", Kind::Doubles),
            ("theta_dot", Kind::Doubles),
            ("q", Kind::Doubles),
            ("q_dot", Kind::Doubles),
            ("tip", Kind::Doubles),
            ("tip_deflection", Kind::Double),
            ("energy", Kind::Double),
            ("strain_gauge_angle", Kind::OptionalDouble),
            ("link1_strain_gauge_angle", Kind::OptionalDouble),
        ],
    ),
    (
        "flexarm.Control",
        &[
            ("t", Kind::Double),
            ("tau", Kind::Doubles),
            ("theta_desired", Kind::Doubles),
            ("lambda", Kind::Doubles),
            ("lambda_desired", Kind::Doubles),
            ("phase", Kind::String),
            ("force_desired", Kind::OptionalDouble),
            ("tau_cmd", Kind::Doubles),
            ("saturated_1", Kind::Bool),
            ("saturated_2", Kind::Bool),
        ],
    ),
    (
        "flexarm.Sensors",
        &[
            ("t", Kind::Double),
            ("theta", Kind::Doubles),
            ("theta_dot", Kind::Doubles),
            ("strain_gauge_angle", Kind::Double),
            ("link1_strain_gauge_angle", Kind::OptionalDouble),
            ("normal_force", Kind::Double),
        ],
    ),
    (
        "flexarm.Contact",
        &[
            ("t", Kind::Double),
            ("in_contact", Kind::Bool),
            ("normal_force", Kind::Double),
            ("radius_error", Kind::OptionalDouble),
            ("gap", Kind::Double),
            ("tangential_force", Kind::Double),
            ("slip_speed", Kind::Double),
            ("stick", Kind::Bool),
        ],
    ),
    (
        "flexarm.Energy",
        &[
            ("t", Kind::Double),
            ("energy_change", Kind::Double),
            ("work_torque", Kind::Double),
            ("dissipation_modal", Kind::Double),
            ("dissipation_friction", Kind::Double),
            ("dissipation_impact", Kind::Double),
            ("contact_potential", Kind::Double),
            ("dissipation_contact", Kind::Double),
            ("residual", Kind::Double),
        ],
    ),
    (
        "flexarm.Impact",
        &[
            ("t", Kind::Double),
            ("normal_impulse", Kind::Double),
            ("tangential_impulse", Kind::Double),
            ("kind", Kind::String),
            ("energy_loss", Kind::Double),
        ],
    ),
];

/// The encoded `FileDescriptorSet` of the message `schema_name` ("flexarm.State",
/// "flexarm.Control", "flexarm.Contact", "flexarm.Energy", "flexarm.Impact", ...): one file, package `flexarm`, proto3,
/// the message alone (it imports nothing). `None` for another name.
pub fn file_descriptor_set(schema_name: &str) -> Option<Vec<u8>> {
    use prost::Message;
    let (_, fields) = FIELDS.iter().find(|(name, _)| *name == schema_name)?;
    let message = schema_name.strip_prefix("flexarm.")?;
    let mut oneofs = Vec::new();
    let field = fields
        .iter()
        .enumerate()
        .map(|(i, &(name, kind))| {
            let (label, ty) = match kind {
                Kind::Double | Kind::OptionalDouble => (Label::Optional, Type::Double),
                Kind::Doubles => (Label::Repeated, Type::Double),
                Kind::Bool => (Label::Optional, Type::Bool),
                Kind::String => (Label::Optional, Type::String),
            };
            // proto3 `optional`: a synthetic one-field oneof named `_<field>`.
            let oneof_index = (kind == Kind::OptionalDouble).then(|| {
                oneofs.push(OneofDescriptorProto { name: Some(format!("_{name}")), options: None });
                oneofs.len() as i32 - 1
            });
            FieldDescriptorProto {
                name: Some(name.to_string()),
                number: Some(i as i32 + 1),
                label: Some(label as i32),
                r#type: Some(ty as i32),
                json_name: Some(name.to_string()),
                oneof_index,
                proto3_optional: oneof_index.map(|_| true),
                ..Default::default()
            }
        })
        .collect();
    let file = FileDescriptorProto {
        name: Some(format!("flexarm/{message}.proto")),
        package: Some("flexarm".to_string()),
        message_type: vec![DescriptorProto {
            name: Some(message.to_string()),
            field,
            oneof_decl: oneofs,
            ..Default::default()
        }],
        syntax: Some("proto3".to_string()),
        ..Default::default()
    };
    Some(FileDescriptorSet { file: vec![file] }.encode_to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::encoding::{decode_key, WireType};
    use prost::Message;

    /// (field number, wire type) of each field of an encoded message, in order.
    fn keys(mut bytes: &[u8]) -> Vec<(u32, WireType)> {
        let mut out = Vec::new();
        while !bytes.is_empty() {
            let (tag, wire) = decode_key(&mut bytes).unwrap();
            out.push((tag, wire));
            let skip = match wire {
                WireType::SixtyFourBit => 8,
                WireType::Varint => {
                    let v = prost::encoding::decode_varint(&mut bytes).unwrap();
                    let _ = v;
                    0
                }
                WireType::LengthDelimited => prost::encoding::decode_varint(&mut bytes).unwrap() as usize,
                w => panic!("unexpected wire type {w:?}"),
            };
            bytes = &bytes[skip..];
        }
        out
    }

    /// The wire type the descriptor's kind implies.
    fn wire(kind: Kind) -> WireType {
        match kind {
            Kind::Double | Kind::OptionalDouble => WireType::SixtyFourBit,
            Kind::Doubles | Kind::String => WireType::LengthDelimited,
            Kind::Bool => WireType::Varint,
        }
    }

    #[test]
    fn the_descriptors_number_and_type_the_fields_as_the_structs_encode_them() {
        // Every field set to a non-default value, so that each is on the wire.
        let state = State {
            t: 1.0,
            theta: vec![1.0, 2.0],
            theta_dot: vec![3.0, 4.0],
            q: vec![5.0],
            q_dot: vec![6.0],
            tip: vec![7.0, 8.0],
            tip_deflection: 9.0,
            energy: 10.0,
            strain_gauge_angle: Some(11.0),
            link1_strain_gauge_angle: Some(12.0),
        }
        .encode_to_vec();
        let control = Control {
            t: 1.0,
            tau: vec![1.0, 2.0],
            theta_desired: vec![3.0, 4.0],
            lambda: vec![5.0, 6.0],
            lambda_desired: vec![7.0, 8.0],
            phase: "contact".into(),
            force_desired: Some(2.5),
            tau_cmd: vec![9.0, 10.0],
            saturated_1: true,
            saturated_2: true,
        }
        .encode_to_vec();
        let sensors = Sensors {
            t: 1.0,
            theta: vec![1.0, 2.0],
            theta_dot: vec![3.0, 4.0],
            strain_gauge_angle: 5.0,
            link1_strain_gauge_angle: Some(6.0),
            normal_force: 7.0,
        }
        .encode_to_vec();
        let contact = Contact {
            t: 1.0,
            in_contact: true,
            normal_force: 2.0,
            radius_error: Some(0.0),
            gap: 3.0,
            tangential_force: 4.0,
            slip_speed: 5.0,
            stick: true,
        }
        .encode_to_vec();
        let energy = Energy {
            t: 1.0,
            energy_change: 2.0,
            work_torque: 3.0,
            dissipation_modal: 4.0,
            dissipation_friction: 5.0,
            dissipation_impact: 6.0,
            contact_potential: 7.0,
            dissipation_contact: 8.0,
            residual: 9.0,
        }
        .encode_to_vec();
        for ((name, fields), bytes) in FIELDS.iter().zip([state, control, sensors, contact, energy]) {
            let want: Vec<(u32, WireType)> =
                fields.iter().enumerate().map(|(i, &(_, k))| (i as u32 + 1, wire(k))).collect();
            assert_eq!(keys(&bytes), want, "{name}");
            // The descriptor names the same fields with the same numbers.
            let set = FileDescriptorSet::decode(&file_descriptor_set(name).unwrap()[..]).unwrap();
            let message = &set.file[0].message_type[0];
            assert_eq!(format!("{}.{}", set.file[0].package(), message.name()), *name);
            let described: Vec<(&str, i32)> = message.field.iter().map(|f| (f.name(), f.number())).collect();
            let listed: Vec<(&str, i32)> = fields.iter().enumerate().map(|(i, &(n, _))| (n, i as i32 + 1)).collect();
            assert_eq!(described, listed, "{name}");
        }
        assert!(file_descriptor_set("foxglove.SceneUpdate").is_none());
    }

    #[test]
    fn an_absent_radius_error_is_not_on_the_wire() {
        let on_line = Contact { radius_error: None, in_contact: true, ..Default::default() }.encode_to_vec();
        assert!(keys(&on_line).iter().all(|&(n, _)| n != 4));
        assert_eq!(Contact::decode(&on_line[..]).unwrap().radius_error, None);
        // A zero radius error is present (explicit presence), unlike a zero gap.
        let zero = Contact { radius_error: Some(0.0), ..Default::default() }.encode_to_vec();
        assert_eq!(keys(&zero), vec![(4, WireType::SixtyFourBit)]);
    }
}
