//! The JSON encoding of the log's messages (`--encoding json`): serde structs of
//! `/arm/state`, `/arm/control`, `/arm/contact` and of the parts of
//! `foxglove.SceneUpdate` written here, serialised into the writer's reused buffer.

use super::scene::{LineStyle, FRAME_ID};
use serde::Serialize;

/// A `/arm/state` message.
#[derive(Serialize)]
pub(super) struct StateMsg<'a> {
    pub(super) t: f64,
    pub(super) theta: &'a [f64],
    pub(super) theta_dot: &'a [f64],
    pub(super) q: &'a [f64],
    pub(super) q_dot: &'a [f64],
    pub(super) tip: &'a [f64],
    pub(super) tip_deflection: f64,
    pub(super) energy: f64,
    pub(super) strain_gauge_angle: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) link1_strain_gauge_angle: Option<f64>,
}

/// A `/arm/control` message.
#[derive(Serialize)]
pub(super) struct ControlMsg<'a> {
    pub(super) t: f64,
    pub(super) tau: &'a [f64],
    pub(super) theta_desired: &'a [f64],
    pub(super) lambda: &'a [f64],
    pub(super) lambda_desired: &'a [f64],
    pub(super) phase: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) force_desired: Option<f64>,
    /// Where it differs from `tau` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) tau_cmd: Option<&'a [f64]>,
    #[serde(skip_serializing_if = "is_false")]
    pub(super) saturated_1: bool,
    #[serde(skip_serializing_if = "is_false")]
    pub(super) saturated_2: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// A `/arm/sensors` message.
#[derive(Serialize)]
pub(super) struct SensorsMsg<'a> {
    pub(super) t: f64,
    pub(super) theta: &'a [f64],
    pub(super) theta_dot: &'a [f64],
    pub(super) strain_gauge_angle: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) link1_strain_gauge_angle: Option<f64>,
    pub(super) normal_force: f64,
}

/// A `/arm/contact` message.
#[derive(Serialize)]
pub(super) struct ContactMsg {
    pub(super) t: f64,
    pub(super) in_contact: bool,
    pub(super) normal_force: f64,
    /// On a circle only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) radius_error: Option<f64>,
    pub(super) gap: f64,
    pub(super) tangential_force: f64,
    pub(super) slip_speed: f64,
    pub(super) stick: bool,
}

/// A `/arm/impact` message (the fields of [`crate::proto::Impact`], in its order).
#[derive(Serialize)]
pub(super) struct ImpactMsg {
    pub(super) t: f64,
    pub(super) normal_impulse: f64,
    pub(super) tangential_impulse: f64,
    pub(super) kind: &'static str,
    pub(super) energy_loss: f64,
}

impl From<&flexarm_core::sim::ImpactEvent> for ImpactMsg {
    fn from(e: &flexarm_core::sim::ImpactEvent) -> Self {
        ImpactMsg {
            t: e.t,
            normal_impulse: e.normal_impulse,
            tangential_impulse: e.tangential_impulse,
            kind: e.kind.name(),
            energy_loss: e.energy_loss,
        }
    }
}

// foxglove.SceneUpdate and the parts of it used here (foxglove-sdk
// schemas/jsonschema/SceneUpdate.json); every field is written, empty where unused.

#[derive(Serialize)]
struct Time {
    sec: u32,
    nsec: u32,
}

#[derive(Serialize, Clone, Copy)]
pub(super) struct Point3 {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) z: f64,
}

#[derive(Serialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct Pose {
    position: Point3,
    orientation: Quaternion,
}

#[derive(Serialize)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

#[derive(Serialize)]
struct LinePrimitive<'a> {
    /// 0 line strip, 1 line loop, 2 line list.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    /// Line width, m (not scale invariant).
    thickness: f64,
    scale_invariant: bool,
    points: &'a [Point3],
    color: Color,
    colors: [Color; 0],
    indices: [u32; 0],
}

#[derive(Serialize)]
struct SceneEntity<'a> {
    timestamp: Time,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [(); 0],
    arrows: [(); 0],
    cubes: [(); 0],
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Vec<LinePrimitive<'a>>,
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

#[derive(Serialize)]
pub(super) struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: Vec<SceneEntity<'a>>,
}

/// A JSON `SceneUpdate` of one entity `id` at log time `ns`: one line of type
/// `kind` (0 line strip, 1 line loop) through `points`, in frame [`FRAME_ID`].
pub(super) fn json_scene<'a>(
    ns: u64,
    id: &'a str,
    kind: u8,
    points: &'a [Point3],
    (thickness, [r, g, b, a]): LineStyle,
) -> SceneUpdate<'a> {
    let stamp = Time { sec: (ns / 1_000_000_000) as u32, nsec: (ns % 1_000_000_000) as u32 };
    let line = LinePrimitive {
        kind,
        pose: Pose {
            position: Point3 { x: 0.0, y: 0.0, z: 0.0 },
            orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
        },
        thickness,
        scale_invariant: false,
        points,
        color: Color { r, g, b, a },
        colors: [],
        indices: [],
    };
    let entity = SceneEntity {
        timestamp: stamp,
        frame_id: FRAME_ID,
        id,
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: [],
        arrows: [],
        cubes: [],
        spheres: [],
        cylinders: [],
        lines: vec![line],
        triangles: [],
        texts: [],
        models: [],
    };
    SceneUpdate { deletions: [], entities: vec![entity] }
}
