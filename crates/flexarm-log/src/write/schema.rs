//! The JSON Schemas of the log's channels under `--encoding json` (schema encoding
//! "jsonschema"), self-contained: no `$ref`, which Foxglove does not follow.

use serde_json::{json, Value};

/// `{"type": "array", "items": number, exactly len}` with a description.
fn numbers(len: usize, description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": len, "maxItems": len, "description": description})
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

/// Schema of `flexarm.State` for `n` modes.
pub fn state_schema(n: usize) -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.State",
        "description": "State of the flexible two-link arm at one sample instant",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "theta": numbers(2, "joint angles [theta1, theta2], rad"),
            "theta_dot": numbers(2, "joint rates, rad/s"),
            "q": numbers(n, "modal amplitudes of link 2, m"),
            "q_dot": numbers(n, "modal rates of link 2, m/s"),
            "tip": numbers(2, "tip position [X, Y] in the base frame, deflection included, m"),
            "tip_deflection": number("tip deflection in link 2's rotating frame, m"),
            "energy": number("free Hamiltonian H(a, p), J"),
            "strain_gauge_angle": number("strain-gauge deflection angle of link 2, ((l2 - x_g)/3) w''(x_g) at arm.link2.gauge_position, rad (unfiltered)"),
            "link1_strain_gauge_angle": number("strain-gauge deflection angle of a flexible link 1, ((l1 - x_g1)/3) w1''(x_g1) at arm.link1.gauge_position, rad (unfiltered; absent for a rigid link 1: 0)"),
        },
        "required": ["t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "energy", "strain_gauge_angle"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Control`. Without a controller the desired values and the
/// multipliers are zero and `phase` is "free".
pub fn control_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Control",
        "description": "Joint torques applied and the controller's references",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "tau": numbers(2, "joint torques held over the control period, N m"),
            "theta_desired": numbers(2, "desired joint angles, rad (with a controller)"),
            "lambda": numbers(2, "Lagrange multipliers of the contact constraint (with a controller)"),
            "lambda_desired": numbers(2, "desired multipliers (with a controller)"),
            "force_desired": number("the law's set normal force, N (absent for a law with none)"),
            "tau_cmd": numbers(2, "joint torques the law commanded, before the actuators (delay, current limit, lag, slew limit), N m; absent where equal to tau"),
            "saturated_1": {"type": "boolean", "description": "joint 1's command was clipped by its current limit (absent: false)"},
            "saturated_2": {"type": "boolean", "description": "joint 2's command was clipped by its current limit (absent: false)"},
            "phase": {"type": "string", "enum": ["free", "approach", "contact"],
                      "description": "\"free\" without a controller; \"approach\" or \"contact\" with one"},
        },
        "required": ["t", "tau", "theta_desired", "lambda", "lambda_desired", "phase"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Sensors`: the measured signals the law read (runs with
/// `[sensors]` only).
pub fn sensors_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Sensors",
        "description": "What the sensors reported at the sample the law read for the period holding the row",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "theta": numbers(2, "measured joint angles, rad (encoder counts plus bias)"),
            "theta_dot": numbers(2, "measured joint rates, rad/s"),
            "strain_gauge_angle": number("measured strain-gauge angle of link 2, rad"),
            "link1_strain_gauge_angle": number("measured strain-gauge angle of a flexible link 1, rad (only then)"),
            "normal_force": number("measured normal force, N"),
        },
        "required": ["t", "theta", "theta_dot", "strain_gauge_angle", "normal_force"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Energy`: the energy balance, cumulative from the first row
/// (flexarm_core::energy; docs/model.md, "Energy balance").
pub fn energy_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Energy",
        "description": "Energy balance of the run, cumulative from the first row: \
                        energy_change = work_torque - dissipation_modal - dissipation_friction - dissipation_impact \
                        - (contact_potential - its first value) - dissipation_contact + residual",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "energy_change": number("H - H0, the change of the free Hamiltonian, J"),
            "work_torque": number("work of the joint torques on the arm, J"),
            "dissipation_modal": number("energy dissipated by the modal damping, J"),
            "dissipation_friction": number("energy dissipated by friction, J"),
            "dissipation_impact": number("energy lost in impacts (the jumps of H at contact events), J"),
            "contact_potential": number("spring energy stored in a compliant surface, J"),
            "dissipation_contact": number("energy dissipated by a compliant surface, J"),
            "residual": number("what the terms leave unexplained: the integrator's error, J"),
        },
        "required": ["t", "energy_change", "work_torque", "dissipation_modal", "dissipation_friction",
                     "dissipation_impact", "contact_potential", "dissipation_contact", "residual"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Impact`: one impulsive event of a rigid contact.
pub fn impact_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Impact",
        "description": "An impulsive event of the rigid contact at its located time: the impact map at a touch \
                        (kind \"impact\", a normal impulse only) or the impulse at a stick's end (kind \"stick\")",
        "type": "object",
        "properties": {
            "t": number("simulation time of the event, s"),
            "normal_impulse": number("normal impulse, N s, along the surface normal into the free side (> 0 pushes the tip out)"),
            "tangential_impulse": number("tangential impulse along the surface tangent, N s (0 at a plain impact)"),
            "kind": {"type": "string", "enum": ["impact", "stick"], "description": "impact (at a touch) or stick (at a stick's end)"},
            "energy_loss": number("what the event takes out of the free Hamiltonian, H- - H+, J (the increment of dissipation_impact)"),
        },
        "required": ["t", "normal_impulse", "tangential_impulse", "kind", "energy_loss"],
        "additionalProperties": false
    })
}

/// Schema of `flexarm.Contact`. `radius_error` is written on a circle only.
pub fn contact_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flexarm.Contact",
        "description": "Contact of the tip with the surface. `gap` is the signed distance on every shape; \
                        `radius_error` is written on a circle only (absent on a line, where a radius has no meaning)",
        "type": "object",
        "properties": {
            "t": number("simulation time, s"),
            "in_contact": {"type": "boolean", "description": "the tip touches the surface"},
            "normal_force": number("normal force, N, >= 0 pushes the tip out of the surface"),
            "radius_error": number("circle only: |tip - center| minus the surface radius, m"),
            "gap": number("signed distance of the tip from the surface, m, >= 0 on the free side"),
            "tangential_force": number("friction force on the tip along the surface tangent (the outward normal turned by +90 degrees), N"),
            "slip_speed": number("tip speed along the surface tangent, m/s"),
            "stick": {"type": "boolean", "description": "the contact sticks (rigid contact with friction, no slip)"},
        },
        "required": ["t", "in_contact", "normal_force", "gap", "tangential_force", "slip_speed", "stick"],
        "additionalProperties": false
    })
}

/// Schema of `foxglove.SceneUpdate`, self-contained (no `$ref`), after foxglove-sdk's
/// `schemas/jsonschema/SceneUpdate.json`; the primitive kinds not written here are
/// arrays of objects.
pub fn scene_update_schema() -> Value {
    let time = json!({
        "type": "object",
        "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
        "required": ["sec", "nsec"]
    });
    let vector3 = json!({
        "type": "object",
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
        "required": ["x", "y", "z"]
    });
    let quaternion = json!({
        "type": "object",
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}},
        "required": ["x", "y", "z", "w"]
    });
    let color = json!({
        "type": "object",
        "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}},
        "required": ["r", "g", "b", "a"]
    });
    let pose = json!({
        "type": "object",
        "properties": {"position": vector3, "orientation": quaternion},
        "required": ["position", "orientation"]
    });
    let line = json!({
        "title": "foxglove.LinePrimitive",
        "type": "object",
        "properties": {
            "type": {"type": "integer", "enum": [0, 1, 2], "description": "0 line strip, 1 line loop, 2 line list"},
            "pose": pose,
            "thickness": {"type": "number", "minimum": 0},
            "scale_invariant": {"type": "boolean"},
            "points": {"type": "array", "items": vector3},
            "color": color,
            "colors": {"type": "array", "items": color},
            "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}}
        },
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"]
    });
    let objects = json!({"type": "array", "items": {"type": "object"}});
    let entity = json!({
        "title": "foxglove.SceneEntity",
        "type": "object",
        "properties": {
            "timestamp": time,
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": time,
            "frame_locked": {"type": "boolean"},
            "metadata": {"type": "array", "items": {
                "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
                "required": ["key", "value"]
            }},
            "arrows": objects,
            "cubes": objects,
            "spheres": objects,
            "cylinders": objects,
            "lines": {"type": "array", "items": line},
            "triangles": objects,
            "texts": objects,
            "models": objects
        },
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                     "spheres", "cylinders", "lines", "triangles", "texts", "models"]
    });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {
                "type": "object",
                "properties": {"timestamp": time, "type": {"type": "integer", "enum": [0, 1]}, "id": {"type": "string"}},
                "required": ["timestamp", "type", "id"]
            }},
            "entities": {"type": "array", "items": entity}
        },
        "required": ["deletions", "entities"]
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto;

    #[test]
    fn contact_schema_requires_the_gap_not_the_radius_error() {
        let s = contact_schema();
        let required: Vec<&str> = s["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        for k in ["gap", "tangential_force", "slip_speed", "stick"] {
            assert!(required.contains(&k) && s["properties"].get(k).is_some(), "{k}");
        }
        assert!(!required.contains(&"radius_error") && s["properties"].get("radius_error").is_some());
    }

    #[test]
    fn the_protobuf_messages_have_the_json_schemas_fields() {
        // Foxglove's Plot panel finds a field by its path in either encoding.
        let json = [
            ("flexarm.State", state_schema(2)),
            ("flexarm.Control", control_schema()),
            ("flexarm.Sensors", sensors_schema()),
            ("flexarm.Contact", contact_schema()),
            ("flexarm.Energy", energy_schema()),
            ("flexarm.Impact", impact_schema()),
        ];
        assert_eq!(json.len(), proto::FIELDS.len());
        for ((name, schema), (proto_name, fields)) in json.iter().zip(proto::FIELDS) {
            assert_eq!(*name, proto_name);
            let mut want: Vec<&str> = schema["properties"].as_object().unwrap().keys().map(String::as_str).collect();
            let mut got: Vec<&str> = fields.iter().map(|(f, _)| *f).collect();
            want.sort_unstable();
            got.sort_unstable();
            assert_eq!(got, want, "{name}");
        }
    }

    #[test]
    fn schemas_have_no_refs() {
        for s in [state_schema(2), control_schema(), contact_schema(), scene_update_schema(), energy_schema(), sensors_schema()] {
            assert!(!s.to_string().contains("$ref"));
        }
    }
}
