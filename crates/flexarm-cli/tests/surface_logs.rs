//! The logs, the figures and `flexarm check` on surfaces other than the circle about
//! joint 1: a zero-torque swing of link 2 into the wall X = 0.7 m (rigid contact),
//! exported, plotted and read back from the MCAP file; an off-centre circle in the
//! scene; the paper case's `/arm/contact` fields unchanged in meaning; and the
//! surfaces `check` refuses (a wall out of reach, an off-centre circle out of reach,
//! an initial tip beyond the wall), each with exit 2 and the key.

mod common;

use common::{assert_input_error, column, example, flexarm_in, number, parse_csv, stderr, stdout, TempDir};
use serde_json::Value;
use std::path::Path;

/// The paper's example with `[surface]` replaced by `surface` (TOML lines), zero
/// torque, the arm at theta = [0.3, 1.2] rad turning towards +X at theta1_dot =
/// -0.5 rad/s, for 2 s: the tip (0.187 m from the wall X = 0.7) reaches it at about
/// 0.58 s and slides along it.
fn swing(surface: &str, extra_contact: &str) -> String {
    let text = std::fs::read_to_string(example("choi1998.toml")).unwrap();
    let mut out = Vec::new();
    let mut table = String::new();
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            table = t.to_string();
            out.push(line.to_string());
            if table.starts_with("[surface]") {
                out.push(surface.to_string());
            }
            if table.starts_with("[contact]") && !extra_contact.is_empty() {
                out.push(extra_contact.to_string());
            }
            continue;
        }
        let replaced = match table.as_str() {
            s if s.starts_with("[surface]") => continue,
            s if s.starts_with("[controller]") && t.starts_with("kind =") => "kind = \"none\"".to_string(),
            s if s.starts_with("[initial]") && t.starts_with("theta =") => "theta = [0.3, 1.2]".to_string(),
            s if s.starts_with("[initial]") && t.starts_with("theta_dot =") => "theta_dot = [-0.5, 0.0]".to_string(),
            s if s.starts_with("[sim]") && t.starts_with("duration =") => "duration = 2.0".to_string(),
            _ => line.to_string(),
        };
        out.push(replaced);
    }
    out.join("\n") + "\n"
}

const WALL: &str = "shape = \"line\"\npoint = [0.7, 0.0]\nnormal = [1.0, 0.0]\nside = \"inside\"";

/// Runs `text` as `name.toml` into `name.mcap` in `dir`, JSON-encoded (the tests
/// read its messages as JSON; export and plot read either encoding).
fn run(dir: &TempDir, name: &str, text: &str) {
    std::fs::write(dir.join(&format!("{name}.toml")), text).unwrap();
    let out =
        flexarm_in(&dir.0, &["run", &format!("{name}.toml"), "-o", &format!("{name}.mcap"), "--encoding", "json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
}

/// The messages of `topic` in the log, as JSON.
fn messages(path: &Path, topic: &str) -> Vec<Value> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

/// The surface entity's line of a `/arm/surface` message (the only entity there;
/// `/arm/scene` draws the arm alone).
fn scene_surface(scene: &Value) -> &Value {
    let entities = scene["entities"].as_array().unwrap();
    assert_eq!(entities.len(), 1, "{scene}");
    let surface = &entities[0];
    assert_eq!(surface["id"], "surface");
    assert_eq!(surface["lifetime"], serde_json::json!({"sec": 0, "nsec": 0}), "shown until replaced");
    let lines = surface["lines"].as_array().unwrap();
    assert_eq!(lines.len(), 1);
    &lines[0]
}

/// `/arm/surface` of the log at `path`: once a second of simulated time from
/// t = 0, and `/arm/scene` without a surface entity.
fn surface_messages(path: &Path, duration: f64) -> Vec<Value> {
    let surfaces = messages(path, "/arm/surface");
    assert_eq!(surfaces.len(), duration.floor() as usize + 1, "one a second from t = 0");
    for (k, s) in surfaces.iter().enumerate() {
        assert_eq!(s["entities"][0]["timestamp"]["sec"], k as u64);
    }
    for s in messages(path, "/arm/scene") {
        let ids: Vec<&Value> = s["entities"].as_array().unwrap().iter().map(|e| &e["id"]).collect();
        assert_eq!(ids, [&Value::from("arm")]);
    }
    surfaces
}

#[test]
fn a_swing_into_the_wall_is_logged_exported_and_plotted_with_the_gap() {
    let dir = TempDir::new("wall");
    run(&dir, "wall", &swing(WALL, ""));

    // The CSV: the contact columns appended (then the energy balance's and the
    // commanded torque's), gap = 0.7 - X (free side X <= 0.7), no radius on a line.
    let out = flexarm_in(&dir.0, &["export", "wall.mcap"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let (header, rows) = parse_csv(&stdout(&out));
    let n = header.len();
    assert_eq!(
        header[n - 18..n - 11],
        ["in_contact", "normal_force", "radius_error", "gap", "tangential_force", "slip_speed", "stick"]
    );
    let c = |name: &str| column(&header, name);
    let mut touching = 0;
    for r in &rows {
        let (x, gap) = (number(&r[c("tip_x")]), number(&r[c("gap")]));
        assert!((gap - (0.7 - x)).abs() < 1e-12, "gap {gap} at X = {x}");
        assert_eq!(r[c("radius_error")], "", "no radius on a line");
        assert!(matches!(r[c("stick")].as_str(), "true" | "false"));
        number(&r[c("tangential_force")]);
        number(&r[c("slip_speed")]);
        if r[c("in_contact")] == "true" {
            touching += 1;
            assert!(gap >= -1e-9 && gap <= 1e-9, "in contact: on the wall, gap {gap}");
            assert!(number(&r[c("normal_force")]) >= 0.0);
        } else {
            assert!(gap >= -1e-9, "never through the wall: gap {gap}");
        }
    }
    assert!(touching > 0 && touching < rows.len(), "the tip reaches the wall during the run ({touching} rows)");
    // The first row: the undeformed tip at l1 cos 0.3 + l2 cos 1.5 from joint 1 along X.
    let x0 = 0.5 * 0.3f64.cos() + 0.5 * 1.5f64.cos();
    assert!((number(&rows[0][c("gap")]) - (0.7 - x0)).abs() < 1e-12);

    // The MCAP: `gap` on every contact message, `radius_error` on none.
    let contacts = messages(&dir.join("wall.mcap"), "/arm/contact");
    assert_eq!(contacts.len(), rows.len());
    for m in &contacts {
        for k in ["gap", "tangential_force", "slip_speed", "stick", "normal_force", "in_contact"] {
            assert!(m.get(k).is_some(), "{k} missing in {m}");
        }
        assert!(m.get("radius_error").is_none(), "radius_error on a line: {m}");
    }
    // The scene: the wall as a line strip on X = 0.7 spanning the reach (|Y| up to
    // sqrt(1.2^2 - 0.7^2) = 0.975 m, the arm reaching 1 m).
    let scenes = surface_messages(&dir.join("wall.mcap"), 2.0);
    for s in &scenes {
        let line = scene_surface(s);
        assert_eq!(line["type"], 0);
        let points = line["points"].as_array().unwrap();
        assert_eq!(points.len(), 2);
        for p in points {
            assert!((p["x"].as_f64().unwrap() - 0.7).abs() < 1e-12, "{p}");
        }
        let (y0, y1) = (points[0]["y"].as_f64().unwrap(), points[1]["y"].as_f64().unwrap());
        assert!(y0.min(y1) < -0.7 && y0.max(y1) > 0.7, "{y0} .. {y1}");
    }

    // The figures: gap.png, no radius_error.png (noted), friction.png not drawn
    // (frictionless, no tangential force); the wall drawn in tip_path.png.
    let out = flexarm_in(&dir.0, &["plot", "wall.mcap", "-o", "figs"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("radius_error.png not drawn: the surface is a line"), "{err}");
    assert!(err.contains("friction.png not drawn"), "{err}");
    assert!(dir.join("figs/gap.png").is_file() && !dir.join("figs/radius_error.png").exists());
    let (w, h, rgb) = decode(&dir.join("figs/tip_path.png"));
    // The surface's colour (plot::SURFACE, orange): a vertical line, all its pixels
    // within a few columns, across most of the plot's height.
    let surface: Vec<(usize, usize)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let i = 3 * (y * w + x);
            rgb[i..i + 3] == [255, 127, 14]
        })
        .collect();
    assert!(surface.len() > 300, "{} surface pixels", surface.len());
    // The legend's sample is orange too: leave out the pixels of the legend box row.
    let xs: Vec<usize> = surface.iter().map(|p| p.0).collect();
    let mut counts = std::collections::BTreeMap::new();
    for x in &xs {
        *counts.entry(*x).or_insert(0usize) += 1;
    }
    let (&x_line, &most) = counts.iter().max_by_key(|(_, n)| **n).unwrap();
    let on_line = surface.iter().filter(|p| p.0.abs_diff(x_line) <= 2).count();
    assert!(
        on_line as f64 > 0.9 * surface.len() as f64 && most > 300,
        "{on_line} of {} at x = {x_line}",
        surface.len()
    );
    let (ys_min, ys_max) =
        surface.iter().filter(|p| p.0.abs_diff(x_line) <= 2).fold((h, 0), |(a, b), p| (a.min(p.1), b.max(p.1)));
    assert!(ys_max - ys_min > h / 2, "the wall spans the window: rows {ys_min} .. {ys_max} of {h}");
    // And it stands right of the path's start (X = 0.513 m) and of joint 1 (X = 0):
    // the path's start marker is black; the line's column is right of the centre.
    assert!(x_line > w / 2, "the wall at X = 0.7 m is right of the middle, column {x_line} of {w}");
}

/// An 8-bit RGB PNG's width, height and pixels.
fn decode(path: &Path) -> (usize, usize, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

#[test]
fn friction_gets_its_figure_and_an_off_centre_circle_its_scene() {
    let dir = TempDir::new("fric");
    run(&dir, "fric", &swing(WALL, "friction_static = 0.3"));
    let out = flexarm_in(&dir.0, &["plot", "fric.mcap", "-o", "figs"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert!(dir.join("figs/friction.png").is_file(), "{}", stdout(&out));
    assert!(!stderr(&out).contains("friction.png not drawn"));

    // A circle of radius 0.3 m about (0.9, 0.5), the tip outside it: drawn about
    // its centre; radius_error = |tip - c| - R and gap on every message.
    let circle = "shape = \"circle\"\ncenter = [0.9, 0.5]\nradius = 0.3\nside = \"outside\"";
    run(&dir, "off", &swing(circle, ""));
    let scenes = surface_messages(&dir.join("off.mcap"), 2.0);
    let line = scene_surface(&scenes[0]);
    assert_eq!(line["type"], 1, "a line loop");
    for p in line["points"].as_array().unwrap() {
        let (x, y) = (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap());
        assert!(((x - 0.9).hypot(y - 0.5) - 0.3).abs() < 1e-12, "({x}, {y})");
    }
    let states = messages(&dir.join("off.mcap"), "/arm/state");
    let contacts = messages(&dir.join("off.mcap"), "/arm/contact");
    assert_eq!(states.len(), contacts.len());
    for (s, c) in states.iter().zip(&contacts) {
        let tip = [s["tip"][0].as_f64().unwrap(), s["tip"][1].as_f64().unwrap()];
        let e = (tip[0] - 0.9).hypot(tip[1] - 0.5) - 0.3;
        assert!((c["radius_error"].as_f64().unwrap() - e).abs() < 1e-12);
        assert!((c["gap"].as_f64().unwrap() - e).abs() < 1e-12, "outside: gap = radius error");
    }
    let out = flexarm_in(&dir.0, &["plot", "off.mcap", "-o", "off-figs"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert!(dir.join("off-figs/radius_error.png").is_file() && dir.join("off-figs/gap.png").is_file());
}

#[test]
fn the_paper_case_keeps_its_contact_fields() {
    // 4 s: the tip touches the circle at about 3.6 s.
    let dir = TempDir::new("paper");
    let text = common::with_duration(&std::fs::read_to_string(example("choi1998.toml")).unwrap(), 4.0);
    run(&dir, "paper", &text);
    let states = messages(&dir.join("paper.mcap"), "/arm/state");
    let contacts = messages(&dir.join("paper.mcap"), "/arm/contact");
    assert_eq!(states.len(), contacts.len());
    let mut touching = 0;
    for (s, c) in states.iter().zip(&contacts) {
        let tip = [s["tip"][0].as_f64().unwrap(), s["tip"][1].as_f64().unwrap()];
        // radius_error: tip radius minus surface radius, as before; the gap equals
        // it on the outside of the circle.
        let e = tip[0].hypot(tip[1]) - 0.5;
        let re = c["radius_error"].as_f64().unwrap();
        assert!((re - e).abs() < 1e-12, "{re} vs {e}");
        assert!((c["gap"].as_f64().unwrap() - re).abs() < 1e-12);
        assert_eq!((c["tangential_force"].as_f64(), c["stick"].as_bool()), (Some(0.0), Some(false)), "frictionless");
        if c["in_contact"] == true {
            touching += 1;
            assert!(c["normal_force"].as_f64().unwrap() >= 0.0);
        }
    }
    assert!(touching > 0, "the paper case reaches the circle by 4 s");
    // The scene's surface: the circle of 0.5 m about joint 1.
    let scenes = surface_messages(&dir.join("paper.mcap"), 4.0);
    for p in scene_surface(&scenes[0])["points"].as_array().unwrap() {
        assert!((p["x"].as_f64().unwrap().hypot(p["y"].as_f64().unwrap()) - 0.5).abs() < 1e-12);
    }
}

#[test]
fn check_describes_the_wall_and_refuses_surfaces_out_of_reach() {
    let dir = TempDir::new("check");
    std::fs::write(dir.join("wall.toml"), swing(WALL, "")).unwrap();
    let out = flexarm_in(&dir.0, &["check", "wall.toml", "--json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let doc: Value = serde_json::from_str(&stdout(&out)).unwrap();
    let s = &doc["surface"];
    assert_eq!(s["shape"], "line");
    assert!(s["description"].as_str().unwrap().starts_with("line through (0.7, 0) m"));
    // Reachable: 0.7 m (the wall's nearest point) to the usable reach, just short of 1 m.
    let reach = s["reachable_distances_m"].as_array().unwrap();
    let hi = flexarm_core::reach::tip_radius(0.5, 0.5, flexarm_core::reach::SINGULAR_ELBOW_MARGIN);
    assert_eq!(reach[0], 0.7);
    assert!((reach[1].as_f64().unwrap() - hi).abs() < 1e-12, "{reach:?}");
    assert!(s["surface_distances_m"][1].is_null(), "a line is unbounded");
    // Reachable arc: Y within +-sqrt(hi^2 - 0.7^2) ~ 0.714 m.
    let arcs = s["reachable_arcs_m"].as_array().unwrap();
    assert_eq!(arcs.len(), 1);
    assert!((arcs[0][1].as_f64().unwrap() - (hi * hi - 0.49).sqrt()).abs() < 1e-9, "{arcs:?}");
    // Joint 1 is unloaded at the foot of joint 1 on the wall (Y = 0).
    let sets = s["singular_arcs"].as_array().unwrap();
    let unloaded = sets.iter().find(|a| a["set"] == "joint1_unloaded").expect("joint 1 unloaded near Y = 0");
    assert!(unloaded["from_m"].as_f64().unwrap() < 0.0 && unloaded["to_m"].as_f64().unwrap() > 0.0);
    // The initial tip's foot (0.7, 0.6465): reachable, clear of the singular sets.
    let foot = &s["initial_foot"];
    assert_eq!(foot["reachable"], true);
    let y0 = 0.5 * 0.3f64.sin() + 0.5 * 1.5f64.sin();
    assert!((foot["point_m"][1].as_f64().unwrap() - y0).abs() < 1e-12);
    assert_eq!(doc["warnings"].as_array().unwrap().len(), 0, "{}", stderr(&out));
    let text = stdout(&flexarm_in(&dir.0, &["check", "wall.toml"]));
    assert!(text.contains("line through (0.7, 0) m") && text.contains("reachable at distances 0.7 m"), "{text}");

    // Starting with the tip's foot where joint 1 is unloaded: a warning.
    // theta = [-0.8, 1.6]: the tip at (l cos 0.8 + l cos 0.8, 0) = (0.697, 0) m.
    let level = swing(WALL, "").replace("theta = [0.3, 1.2]", "theta = [-0.8, 1.6]");
    std::fs::write(dir.join("level.toml"), level).unwrap();
    let out = flexarm_in(&dir.0, &["check", "level.toml"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.starts_with("warning: ") && err.contains("key `initial.theta`") && err.contains("joint 1"), "{err}");

    // Refused with exit 2 and the key: a wall out of reach, an off-centre circle out
    // of reach, an initial tip beyond the wall.
    let cases = [
        (
            "far-wall",
            WALL.replace("[0.7, 0.0]", "[1.2, 0.0]"),
            vec!["far-wall.toml:", "key `surface.point`", "cannot reach"],
        ),
        (
            "far-circle",
            "shape = \"circle\"\ncenter = [2.0, 0.0]\nradius = 0.5".to_string(),
            vec!["far-circle.toml:", "key `surface", "cannot reach", "about (2, 0)"],
        ),
        ("beyond", WALL.replace("[0.7, 0.0]", "[0.4, 0.0]"), vec!["beyond.toml:", "key `initial.theta`", "wrong side"]),
    ];
    for (name, surface, needles) in cases {
        std::fs::write(dir.join(&format!("{name}.toml")), swing(&surface, "")).unwrap();
        let file = format!("{name}.toml");
        for args in [vec!["check", file.as_str()], vec!["check", file.as_str(), "--json"]] {
            assert_input_error(&flexarm_in(&dir.0, &args), &needles);
        }
    }
}
