//! The Foxglove 3D scene of the log (`/arm/scene`, `/arm/surface`): the line
//! styles, the protobuf `foxglove.SceneUpdate` built once and restamped per message,
//! and the surface's drawing.

use super::json::Point3;
use flexarm_core::constraint::{Shape, Surface};
use foxglove::messages as fox;

/// Points of the line strip along link 2 (joint 2 to the tip, inclusive).
pub(super) const LINK2_POINTS: usize = 20;
/// Points drawn along a flexible link 1 between the base and joint 2 (exclusive of
/// both): a rigid link 1 is the straight segment base - joint 2.
pub(super) const LINK1_POINTS: usize = 10;
/// Vertices of the surface circle's line loop.
const CIRCLE_POINTS: usize = 72;

/// Frame of every scene entity: the base frame, joint 1 at the origin, x-y the plane
/// of motion.
pub(super) const FRAME_ID: &str = "base";

/// Thickness (m) and colour (RGBA) of a scene line.
pub(super) type LineStyle = (f64, [f64; 4]);
/// The arm's line: 1 cm, blue.
pub(super) const ARM_LINE: LineStyle = (0.01, [0.2, 0.5, 1.0, 1.0]);
/// The surface's line: 5 mm, grey.
pub(super) const SURFACE_LINE: LineStyle = (0.005, [0.6, 0.6, 0.6, 1.0]);

/// Sets the stamps of every entity of `update` to log time `ns`.
pub(super) fn set_stamps(update: &mut fox::SceneUpdate, ns: u64) {
    let stamp = fox::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
    for entity in &mut update.entities {
        entity.timestamp = Some(stamp.clone());
    }
}

/// The protobuf form of [`json_scene`] (stamps zero here, set per message by
/// [`set_stamps`]), with every field the JSON writes (empty lists are no bytes in
/// protobuf).
pub(super) fn proto_scene(id: &str, kind: u8, points: Vec<fox::Point3>, (thickness, [r, g, b, a]): LineStyle) -> fox::SceneUpdate {
    let line = fox::LinePrimitive {
        r#type: i32::from(kind),
        pose: Some(fox::Pose {
            position: Some(fox::Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            orientation: Some(fox::Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
        thickness,
        scale_invariant: false,
        points,
        color: Some(fox::Color { r, g, b, a }),
        colors: Vec::new(),
        indices: Vec::new(),
    };
    let entity = fox::SceneEntity {
        timestamp: Some(fox::Timestamp::new(0, 0)),
        frame_id: FRAME_ID.to_string(),
        id: id.to_string(),
        lifetime: Some(fox::Duration::new(0, 0)),
        frame_locked: false,
        lines: vec![line],
        ..Default::default()
    };
    fox::SceneUpdate { deletions: Vec::new(), entities: vec![entity] }
}

/// The scene's drawing of `surface` for an arm of reach `reach` (l1 + l2, m): a
/// circle as [`CIRCLE_POINTS`] vertices about its centre (line loop, kind 1); a line
/// as the segment of it within 1.2 reach of joint 1, at least 0.2 reach long either
/// side of the foot of joint 1 (line strip of two points, kind 0), so that it spans
/// every point the tip can touch.
pub(super) fn surface_drawing(surface: &Surface, reach: f64) -> (Vec<Point3>, u8) {
    match surface.shape {
        Shape::Circle { center, radius } => {
            let points = (0..CIRCLE_POINTS)
                .map(|k| {
                    let phi = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
                    Point3 { x: center[0] + radius * phi.cos(), y: center[1] + radius * phi.sin(), z: 0.0 }
                })
                .collect();
            (points, 1)
        }
        Shape::Line { point, normal } => {
            let (a, b) = line_segment(point, normal, 1.2 * reach, 0.2 * reach);
            (vec![Point3 { x: a[0], y: a[1], z: 0.0 }, Point3 { x: b[0], y: b[1], z: 0.0 }], 0)
        }
    }
}

/// The ends of the segment of the line through `point` with unit normal `normal`
/// that lies within `radius` (m) of the origin, at least `min_half` (m) either side
/// of the foot of the origin on the line.
pub fn line_segment(point: [f64; 2], normal: [f64; 2], radius: f64, min_half: f64) -> ([f64; 2], [f64; 2]) {
    let d = normal[0] * point[0] + normal[1] * point[1];
    let foot = [d * normal[0], d * normal[1]];
    let tangent = [-normal[1], normal[0]];
    let half = (radius * radius - d * d).max(0.0).sqrt().max(min_half);
    (
        [foot[0] - half * tangent[0], foot[1] - half * tangent[1]],
        [foot[0] + half * tangent[0], foot[1] + half * tangent[1]],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Encode as _;
    use prost::Message;

    #[test]
    fn a_line_is_drawn_across_the_reach() {
        // The wall X = 0.7 m, reach 1 m: the segment within 1.2 m of joint 1.
        let (a, b) = line_segment([0.7, 0.3], [1.0, 0.0], 1.2, 0.2);
        let half = (1.2f64 * 1.2 - 0.7 * 0.7).sqrt();
        assert_eq!((a[0], b[0]), (0.7, 0.7));
        assert!((a[1] + half).abs() < 1e-12 && (b[1] - half).abs() < 1e-12, "{a:?} {b:?}");
        // A line beyond the radius still gets the minimum half-length.
        let (a, b) = line_segment([0.0, 2.0], [0.0, -1.0], 1.0, 0.2);
        assert!((a[1] - 2.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12);
        assert!(((a[0] - b[0]).abs() - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_scene_schema_is_the_sdks() {
        let schema = fox::SceneUpdate::get_schema().unwrap();
        assert_eq!((schema.name.as_str(), schema.encoding.as_str()), ("foxglove.SceneUpdate", "protobuf"));
        let points = vec![fox::Point3 { x: 1.0, y: 0.0, z: 0.0 }; 3];
        let mut scene = proto_scene("surface", 1, points, SURFACE_LINE);
        set_stamps(&mut scene, 2_500_000_000);
        let back = fox::SceneUpdate::decode(&scene.encode_to_vec()[..]).unwrap();
        assert_eq!(back, scene);
        assert_eq!(back.entities.len(), 1);
        let entity = &back.entities[0];
        assert_eq!((entity.id.as_str(), entity.lines[0].r#type, entity.lines[0].points.len()), ("surface", 1, 3));
        assert_eq!(entity.timestamp, Some(fox::Timestamp::new(2, 500_000_000)));
        assert_eq!(entity.lifetime, Some(fox::Duration::new(0, 0)), "shown until replaced");
    }
}
