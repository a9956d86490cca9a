//! `flexarm plot` end to end: the figures of a run's log are PNG files of the
//! expected sizes, in `<log stem>-plots/` next to the log or in `-o DIR`; bad input
//! (missing file, not MCAP, an MCAP file that is no flexarm log, a directory that
//! cannot be made) exits 2 naming the file.

mod common;

use common::{assert_input_error, example, flexarm_in, png_size, stderr, stdout, TempDir};
use std::path::Path;

/// Runs the free-vibration example for 1 s into `dir/free.mcap`, in the default
/// encoding.
fn free_log(dir: &TempDir) {
    free_log_in(dir, None);
}

/// The same with `--encoding encoding` (the default without one).
fn free_log_in(dir: &TempDir, encoding: Option<&str>) {
    let text = common::with_duration(&std::fs::read_to_string(example("free-vibration.toml")).unwrap(), 1.0);
    std::fs::write(dir.join("free.toml"), text).unwrap();
    let mut args = vec!["run", "free.toml", "-o", "free.mcap"];
    if let Some(e) = encoding {
        args.extend(["--encoding", e]);
    }
    let out = flexarm_in(&dir.0, &args);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
}

/// The figures of a log without controller and surface, and their pixel sizes.
const FREE_FIGURES: [(&str, (u32, u32)); 6] = [
    ("joint_angles.png", (1000, 750)),
    ("tip_path.png", (850, 850)),
    ("tip_deflection.png", (1000, 500)),
    ("torques.png", (1000, 750)),
    ("energy.png", (1000, 500)),
    ("energy_balance.png", (1000, 750)),
];

/// Checks that `dir` holds exactly the free-run figures, each a PNG of its size with
/// real content (a blank or text-only image compresses to a few KB), and that
/// `listing` (stdout of plot) names each with its size.
fn assert_free_figures(dir: &Path, listing: &str) {
    let mut found: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    found.sort();
    let mut want: Vec<String> = FREE_FIGURES.iter().map(|(n, _)| n.to_string()).collect();
    want.sort();
    assert_eq!(found, want);
    assert_eq!(listing.lines().count(), FREE_FIGURES.len(), "{listing}");
    for (name, size) in FREE_FIGURES {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(png_size(&bytes), size, "{name}");
        assert!(bytes.len() > 20_000, "{name}: only {} bytes", bytes.len());
        // The path as given on the command line (relative or not), and the size.
        let line = format!("{name} ({} bytes)", bytes.len());
        assert!(listing.lines().any(|l| l.ends_with(&format!("/{line}"))), "{line:?} not in {listing}");
    }
}

#[test]
fn plot_writes_the_figures_next_to_the_log() {
    for encoding in ["protobuf", "json"] {
        let dir = TempDir::new("plot");
        free_log_in(&dir, Some(encoding));
        let out = flexarm_in(&dir.0, &["plot", "free.mcap"]);
        assert_eq!(out.status.code(), Some(0), "{encoding}: stderr: {}", stderr(&out));
        assert_free_figures(&dir.join("free-plots"), &stdout(&out));
        // The figures a free run has no signals for are named on stderr.
        let err = stderr(&out);
        assert!(err.contains("contact_force.png not drawn") && err.contains("radius_error.png not drawn"), "{err}");
        assert!(!err.contains("error:") && !err.contains("warning:"), "{err}");
    }
    let dir = TempDir::new("plot");
    free_log(&dir);
}

#[test]
fn plot_writes_into_the_given_directory_creating_it() {
    let dir = TempDir::new("plot-o");
    free_log(&dir);
    let target = dir.join("figs/nested");
    let out = flexarm_in(&dir.0, &["plot", "free.mcap", "-o", target.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert_free_figures(&target, &stdout(&out));
    assert!(!dir.join("free-plots").exists());
}

#[test]
fn plot_of_bad_input_exits_2_naming_the_file() {
    let dir = TempDir::new("plot-bad");
    // Missing, not MCAP.
    let out = flexarm_in(&dir.0, &["plot", "missing.mcap"]);
    assert_input_error(&out, &["missing.mcap", "cannot read"]);
    std::fs::write(dir.join("text.mcap"), b"not an mcap file").unwrap();
    let out = flexarm_in(&dir.0, &["plot", "text.mcap"]);
    assert_input_error(&out, &["text.mcap", "not a valid flexarm MCAP log"]);

    // A valid MCAP file with other topics.
    {
        let file = std::io::BufWriter::new(std::fs::File::create(dir.join("other.mcap")).unwrap());
        let mut w = mcap::WriteOptions::new().compression(None).create(file).unwrap();
        let schema = w.add_schema("x.Y", "jsonschema", b"{}").unwrap();
        let channel = w.add_channel(schema, "/camera", "json", &Default::default()).unwrap();
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, b"{}").unwrap();
        w.finish().unwrap();
    }
    let out = flexarm_in(&dir.0, &["plot", "other.mcap"]);
    assert_input_error(&out, &["other.mcap", "not a flexarm log", "/arm/state"]);
    let out = flexarm_in(&dir.0, &["export", "other.mcap"]);
    assert_input_error(&out, &["other.mcap", "not a flexarm log"]);

    // A directory that cannot be made: its parent is a file.
    free_log(&dir);
    let out = flexarm_in(&dir.0, &["plot", "free.mcap", "-o", "free.toml/figs"]);
    assert_input_error(&out, &["free.toml/figs", "cannot create the directory"]);
    assert!(!dir.join("free-plots").exists());
}

/// Runs example `name` for `duration` s into `dir/<stem>.mcap` and plots it into
/// `dir/<stem>-plots`; returns that directory.
fn plotted(dir: &TempDir, name: &str, duration: f64) -> std::path::PathBuf {
    let stem = name.trim_end_matches(".toml");
    let text = common::with_duration(&std::fs::read_to_string(example(name)).unwrap(), duration);
    std::fs::write(dir.join(name), text).unwrap();
    let log = format!("{stem}.mcap");
    let out = flexarm_in(&dir.0, &["run", name, "-o", &log]);
    assert_eq!(out.status.code(), Some(0), "run {name}: {}", stderr(&out));
    let out = flexarm_in(&dir.0, &["plot", &log]);
    assert_eq!(out.status.code(), Some(0), "plot {name}: {}", stderr(&out));
    dir.join(&format!("{stem}-plots"))
}

/// The contact figures have the panels their signals call for (each panel 250 px
/// of a 1000 px wide figure, one alone 500): the paper case's multiplier in its
/// joint form beside the force (lambda2, zero throughout, in a note, not a panel);
/// on the wall, whose lambda1 is the normal force, one panel for both; the
/// distances to the surface a second, log panel from the contact phase on.
#[test]
fn the_contact_figures_have_the_panels_their_signals_call_for() {
    let dir = TempDir::new("plot-contact");
    let size = |figs: &Path, name: &str| png_size(&std::fs::read(figs.join(name)).unwrap());
    // The paper case touches at 3.64 s.
    let paper = plotted(&dir, "choi1998.toml", 4.0);
    assert_eq!(size(&paper, "contact_force.png"), (1000, 750), "normal force, lambda1");
    assert_eq!(size(&paper, "radius_error.png"), (1000, 750), "linear, log");
    assert_eq!(size(&paper, "gap.png"), (1000, 750), "linear, log");
    // The wall is touched at 2.51 s.
    let wall = plotted(&dir, "wall.toml", 3.0);
    assert_eq!(size(&wall, "contact_force.png"), (1000, 500), "normal force = lambda1");
    assert_eq!(size(&wall, "gap.png"), (1000, 750), "linear, log");
}
