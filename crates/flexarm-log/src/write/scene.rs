//! The Foxglove 3D scene of the log (`/arm/scene`, `/arm/surface`): the line
//! styles, the protobuf `foxglove.SceneUpdate` built once and restamped per message,
//! and the surface's drawing.

use super::json::Point3;
use super::pb;
use flexarm_core::constraint::{Region, Surface};
use flexarm_core::Model;

/// Points of the line strip along link 2 (joint 2 to the tip, inclusive).
const LINK2_POINTS: usize = 20;
/// Points drawn along a flexible link 1 between the base and joint 2 (exclusive of
/// both): a rigid link 1 is the straight segment base - joint 2.
const LINK1_POINTS: usize = 10;
/// Vertices of the surface circle's line loop.
const CIRCLE_POINTS: usize = 72;

/// Where the drawing's points are for a configuration `a` = [theta1, theta2, q...]:
/// the base (joint 1), a flexible link 1's [`LINK1_POINTS`] points, then
/// [`LINK2_POINTS`] points along link 2 from joint 2 to the tip, each the model's
/// `point_position` (m, base frame).
///
/// With a rigid link 1 the abscissae along link 2 and their mode shapes
/// `phi_j(x_k)` never change: they are evaluated once here, and each drawing is the
/// arithmetic of `Model::point_position` (paper eq. 12 at x instead of l2) on them,
/// term for term, with one `sin_cos` pair for all points instead of one a point and
/// no `exp`, `sin_cos` of the mode shapes: the same bits (the unit test checks them
/// against `Model::point_position`) for about a twentieth of the work. A flexible
/// link 1 asks the model for each point.
pub(super) struct ArmDrawing {
    /// Link 1's length, m.
    l1: f64,
    /// Link 2's modes n, with a rigid link 1 (else `None`).
    rigid: Option<usize>,
    /// The abscissae along link 2, m.
    x: [f64; LINK2_POINTS],
    /// phi_j(x_k), row k, n a row (rigid link 1 only).
    phi: Vec<f64>,
    /// Points drawn along a flexible link 1 (0 for a rigid one).
    k1: usize,
}

impl ArmDrawing {
    pub(super) fn new(model: &Model) -> Self {
        let l2 = model.params.link2.length;
        let x = std::array::from_fn(|k| l2 * k as f64 / (LINK2_POINTS - 1) as f64);
        let rigid = model.link1_modes() == 0;
        let phi = if rigid {
            x.iter().flat_map(|&x| model.beam.modes.iter().map(move |m| m.phi(x))).collect()
        } else {
            Vec::new()
        };
        Self {
            l1: model.params.link1.length,
            rigid: rigid.then_some(model.beam.modes.len()),
            x,
            phi,
            k1: if rigid { 0 } else { LINK1_POINTS },
        }
    }

    /// Points of a drawing.
    pub(super) fn points(&self) -> usize {
        1 + self.k1 + LINK2_POINTS
    }

    /// The drawing of `a` into `out` (of [`ArmDrawing::points`] points; `out[0]`, the
    /// base, is left as it is).
    pub(super) fn points_into(&self, model: &Model, a: &[f64], out: &mut [Point3]) {
        let (link1, link2) = out[1..].split_at_mut(self.k1);
        match self.rigid {
            Some(n) => {
                // Model::point_position's rigid branch, its trigonometry once.
                let (s1, c1) = a[0].sin_cos();
                let (s12, c12) = (a[0] + a[1]).sin_cos();
                let q = &a[2..];
                for (k, (p, &x)) in link2.iter_mut().zip(&self.x).enumerate() {
                    let phi = &self.phi[k * n..(k + 1) * n];
                    let delta: f64 = phi.iter().zip(q).map(|(p, qj)| p * qj).sum();
                    *p = Point3 { x: self.l1 * c1 + x * c12 - delta * s12, y: self.l1 * s1 + x * s12 + delta * c12, z: 0.0 };
                }
            }
            None => {
                let k1 = self.k1;
                for (k, p) in link1.iter_mut().enumerate() {
                    let [px, py] = model.link1_point_position(a, self.l1 * (k + 1) as f64 / (k1 + 1) as f64);
                    *p = Point3 { x: px, y: py, z: 0.0 };
                }
                for (p, &x) in link2.iter_mut().zip(&self.x) {
                    let [px, py] = model.point_position(a, x);
                    *p = Point3 { x: px, y: py, z: 0.0 };
                }
            }
        }
    }
}

/// Frame of every scene entity: the base frame, joint 1 at the origin, x-y the plane
/// of motion.
pub(super) const FRAME_ID: &str = "base";

/// Thickness (m) and colour (RGBA) of a scene line.
pub(super) type LineStyle = (f64, [f64; 4]);
/// The arm's line: 1 cm, blue.
pub(super) const ARM_LINE: LineStyle = (0.01, [0.2, 0.5, 1.0, 1.0]);
/// The surface's line: 5 mm, grey.
pub(super) const SURFACE_LINE: LineStyle = (0.005, [0.6, 0.6, 0.6, 1.0]);

/// A `foxglove.SceneUpdate` of one entity `id` at log time `ns`: one line of type
/// `kind` (0 line strip, 1 line loop) through `points`, in frame [`FRAME_ID`], pose
/// the identity, lifetime 0 (shown until replaced), written at the end of `buf`.
/// The bytes are prost's for the SDK's message (the unit tests check them), but
/// for a coordinate -0.0, which is written (as [`super::pb`] does), not omitted.
///
/// By hand, since prost recomputes every nested message's length at each level it
/// encodes (a scene is five deep): that cost more than all the rows' messages
/// together. Here each length is computed once, bottom up, then the bytes top down.
pub(super) fn scene_into(buf: &mut Vec<u8>, ns: u64, id: &str, kind: u8, points: &[Point3], style: LineStyle) {
    let (thickness, [r, g, b, a]) = style;
    let (sec, nsec) = ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
    // Lengths, innermost first.
    let point = |p: &Point3| dlen(p.x) + dlen(p.y) + dlen(p.z);
    let points_len: usize = points.iter().map(|p| field_len(point(p))).sum();
    let color_len = dlen(r) + dlen(g) + dlen(b) + dlen(a);
    // pose: position (0, 0, 0), an empty message; orientation (0, 0, 0, 1).
    let pose_len = field_len(0) + field_len(dlen(1.0));
    let line_len = if kind != 0 { 1 + vlen(u64::from(kind)) } else { 0 }
        + field_len(pose_len)
        + dlen(thickness)
        + points_len
        + field_len(color_len);
    let stamp_len = if sec != 0 { 1 + vlen(u64::from(sec)) } else { 0 } + if nsec != 0 { 1 + vlen(u64::from(nsec)) } else { 0 };
    let entity_len = field_len(stamp_len)
        + field_len(FRAME_ID.len())
        + if id.is_empty() { 0 } else { field_len(id.len()) }
        + field_len(0)
        + field_len(line_len);
    // SceneUpdate.entities (2) -> SceneEntity.
    buf.reserve(field_len(entity_len));
    pb::len_key(buf, 2, entity_len);
    // SceneEntity: timestamp (1), frame_id (2), id (3), lifetime (4, zero), lines (11).
    pb::len_key(buf, 1, stamp_len);
    pb::uint(buf, 1, u64::from(sec));
    pb::uint(buf, 2, u64::from(nsec));
    pb::len_key(buf, 2, FRAME_ID.len());
    buf.extend_from_slice(FRAME_ID.as_bytes());
    if !id.is_empty() {
        pb::len_key(buf, 3, id.len());
        buf.extend_from_slice(id.as_bytes());
    }
    pb::len_key(buf, 4, 0);
    pb::len_key(buf, 11, line_len);
    // LinePrimitive: type (1), pose (2), thickness (3), points (5), color (6).
    pb::uint(buf, 1, u64::from(kind));
    pb::len_key(buf, 2, pose_len);
    pb::len_key(buf, 1, 0);
    pb::len_key(buf, 2, dlen(1.0));
    pb::double(buf, 4, 1.0);
    pb::double(buf, 3, thickness);
    for p in points {
        pb::len_key(buf, 5, point(p));
        pb::double(buf, 1, p.x);
        pb::double(buf, 2, p.y);
        pb::double(buf, 3, p.z);
    }
    pb::len_key(buf, 6, color_len);
    for (field, v) in [(1, r), (2, g), (3, b), (4, a)] {
        pb::double(buf, field, v);
    }
}

/// Bytes of a double field holding `v` (0: omitted, as +0.0 is).
fn dlen(v: f64) -> usize {
    if v.to_bits() != 0 {
        9
    } else {
        0
    }
}

/// Bytes of the varint `v`.
fn vlen(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Bytes of a length-delimited field (< 16) holding `len` bytes.
fn field_len(len: usize) -> usize {
    1 + vlen(len as u64) + len
}

/// The scene's drawing of `surface` for an arm of reach `reach` (l1 + l2, m): a
/// circle as [`CIRCLE_POINTS`] vertices about its centre (line loop, kind 1); a line
/// as the segment of it within 1.2 reach of joint 1, at least 0.2 reach long either
/// side of the foot of joint 1 (line strip of two points, kind 0), so that it spans
/// every point the tip can touch.
pub(super) fn surface_drawing(surface: &Surface, reach: f64) -> (Vec<Point3>, u8) {
    let drawing = surface.drawing(&Region::Reach { radius: 1.2 * reach, min_half: 0.2 * reach }, CIRCLE_POINTS);
    let points = drawing.points.iter().map(|p| Point3 { x: p[0], y: p[1], z: 0.0 }).collect();
    (points, if drawing.closed { 1 } else { 0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::messages as fox;
    use foxglove::Encode as _;
    use prost::Message;

    /// Sets the stamps of every entity of `update` to log time `ns`.
    fn set_stamps(update: &mut fox::SceneUpdate, ns: u64) {
        let stamp = fox::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
        for entity in &mut update.entities {
            entity.timestamp = Some(stamp);
        }
    }

    /// The protobuf form of [`json_scene`] (stamps zero here, set per message by
    /// [`set_stamps`]), with every field the JSON writes (empty lists are no bytes in
    /// protobuf).
    fn proto_scene(id: &str, kind: u8, points: Vec<fox::Point3>, (thickness, [r, g, b, a]): LineStyle) -> fox::SceneUpdate {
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

    /// `points` as the SDK's.
    fn sdk(points: &[Point3]) -> Vec<fox::Point3> {
        points.iter().map(|p| fox::Point3 { x: p.x, y: p.y, z: p.z }).collect()
    }

    #[test]
    fn the_scene_is_encoded_as_prost_encodes_the_sdks_message() {
        // Stamps with zero and non-zero parts, points with zero coordinates, a line
        // strip and a loop, both styles, an empty point list.
        let points: Vec<Point3> = (0..23)
            .map(|k| {
                let v = |j: i32| if (k + j) % 5 == 0 { 0.0 } else { (k as f64 * 0.37 + j as f64).sin() * 10f64.powi(j - 1) };
                Point3 { x: v(0), y: v(1), z: v(2) }
            })
            .collect();
        for ns in [0, 1, 999_999_999, 1_000_000_000, 2_500_000_000, 4_294_967_295_999_999_999] {
            for (id, kind, style) in [("arm", 0, ARM_LINE), ("surface", 1, SURFACE_LINE), ("", 2, (0.0, [0.0; 4]))] {
                for pts in [&points[..], &points[..2], &[]] {
                    let mut want = proto_scene(id, kind, sdk(pts), style);
                    set_stamps(&mut want, ns);
                    let mut got = Vec::new();
                    scene_into(&mut got, ns, id, kind, pts, style);
                    assert_eq!(got, want.encode_to_vec(), "{ns} {id} {}", pts.len());
                }
            }
        }
    }

    #[test]
    fn a_minus_zero_coordinate_reads_back_as_minus_zero() {
        let points = [Point3 { x: -0.0, y: 0.5, z: 0.0 }, Point3 { x: 1.0, y: -0.0, z: -0.0 }];
        let mut buf = Vec::new();
        scene_into(&mut buf, 7, "arm", 0, &points, ARM_LINE);
        let back = fox::SceneUpdate::decode(&buf[..]).unwrap();
        let got = &back.entities[0].lines[0].points;
        for (g, p) in got.iter().zip(&points) {
            assert_eq!([g.x.to_bits(), g.y.to_bits(), g.z.to_bits()], [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]);
        }
    }

    #[test]
    fn the_arms_drawing_is_the_models_point_positions_bit_for_bit() {
        // The paper's arm (rigid link 1), and one with a flexible link 1.
        let paper = include_str!("../../../../examples/choi1998.toml");
        let two = include_str!("../../../../examples/two-flexible-links.toml");
        for text in [paper, two] {
            let scenario = flexarm_core::Scenario::parse(text, None).unwrap();
            let model = flexarm_core::sim::Simulator::new(&scenario).unwrap().model().clone();
            let drawing = ArmDrawing::new(&model);
            let n = model.modes();
            let mut out = vec![Point3 { x: 0.0, y: 0.0, z: 0.0 }; drawing.points()];
            let mut seed = 0x9e37_79b9_7f4a_7c15u64;
            let mut next = || {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            for _ in 0..200 {
                let a: Vec<f64> = (0..2 + n).map(|k| if k < 2 { 8.0 * next() } else { 0.05 * next() }).collect();
                drawing.points_into(&model, &a, &mut out);
                let l2 = model.params.link2.length;
                let link2 = &out[out.len() - LINK2_POINTS..];
                for (k, p) in link2.iter().enumerate() {
                    let [x, y] = model.point_position(&a, l2 * k as f64 / (LINK2_POINTS - 1) as f64);
                    assert_eq!((p.x.to_bits(), p.y.to_bits()), (x.to_bits(), y.to_bits()), "{a:?} point {k}");
                }
                assert_eq!((out[0].x, out[0].y), (0.0, 0.0), "the base");
            }
        }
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
