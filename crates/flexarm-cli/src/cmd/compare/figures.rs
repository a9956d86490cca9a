//! The comparison's overlay figures, one line per controller, drawn with the
//! helpers of `flexarm plot` (bundled font, PNG encoding, axis ranges and labels):
//!
//! | file | shows |
//! | --- | --- |
//! | `normal_force.png` | normal force (N) vs t, and each law's set force F* dashed (one line per set force, naming the laws asked for it); the axis ends at 4 F* at most (the largest F*; higher impact peaks are drawn flat along it and named in the legend) |
//! | `tracking_error.png` | tangential tracking error (arc length: R (phi - phi*) on the circle about joint 1, s - s*(t) elsewhere) (mm) vs t, from the first touch; its magnitude again on a log axis, two panels |
//! | `tip_deflection.png` | tip deflection (mm) vs t |
//! | `torques.png` | tau1, tau2 (N m) vs t, two panels |
//!
//! Without a surface the first two are not drawn (a note on stderr). A run with no
//! log rows (its scenario refused the controller) has no line. The legend names the
//! runs once a figure (in its first panel), where it hides the least of the lines.

use super::super::plot::panel::{self, Axes, Entry, Line, Scale, Stroke, YAxis, DASHED};
use super::super::plot::{encode_png, padded_range, register_font, Typeset, FONT};
use crate::error::CliError;
use crate::output;
use flexarm_core::sim::Log;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Every figure file the comparison may write.
pub const FILES: [&str; 4] = ["normal_force.png", "tracking_error.png", "tip_deflection.png", "torques.png"];

/// The normal-force figure's y axis ends at most at this multiple of the set force.
const FORCE_CAP: f64 = 4.0;
/// Size of a one-panel figure, px (two panels: twice as high).
const SIZE: (u32, u32) = (1000, 500);
/// One colour per controller, in the order of the rows (cycled beyond eight).
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
const REFERENCE: RGBColor = RGBColor(90, 90, 90);

/// One controller's run as the figures see it.
pub struct Run<'a> {
    pub name: &'a str,
    pub log: &'a Log,
    /// The run reached its end: the axes are scaled to such runs' lines (a diverged
    /// run's line is clipped to them), when there is one.
    pub ok: bool,
    /// The tangential tracking error of each row, m (with a surface).
    pub tracking_error: Option<Vec<f64>>,
    /// The first touch, s: the tracking error is drawn from it on, as the metrics
    /// measure it (a run that never touched has no line).
    pub first_touch: Option<f64>,
}

/// A panel: a y label and one `(t, y)` line per run (`None` for a run without it).
struct Panel {
    y_desc: String,
    lines: Vec<Option<(Vec<f64>, Vec<f64>)>>,
    scale: Scale,
    /// Dashed horizontal reference lines and their labels.
    references: Vec<(f64, String)>,
    /// The top of the y axis at most, and its unit (lines above it drawn flat along
    /// it, and the legend says so with each clipped run's peak): a rigid impact's
    /// peak of hundreds of newtons would otherwise flatten every other line.
    y_cap: Option<(f64, &'static str)>,
    /// The legend names the runs (the first panel of a figure; the others share it).
    names: bool,
}

impl Panel {
    fn new(y_desc: impl Into<String>, lines: Vec<Option<(Vec<f64>, Vec<f64>)>>) -> Self {
        Self { y_desc: y_desc.into(), lines, scale: Scale::Linear, references: Vec::new(), y_cap: None, names: true }
    }
}

/// Draws the figures into `dir`; returns the files written.
pub fn write_all(runs: &[Run], dir: &Path, set_forces: &[(f64, String)], surface: bool) -> Result<Vec<PathBuf>, CliError> {
    let largest_set_force = set_forces.iter().map(|(f, _)| f.abs()).fold(0.0, f64::max);
    register_font();
    let series = |f: &dyn Fn(&Log) -> Vec<f64>| -> Vec<Option<(Vec<f64>, Vec<f64>)>> {
        runs.iter().map(|r| (!r.log.is_empty()).then(|| (r.log.t.clone(), f(r.log)))).collect()
    };
    let col2 = |k: usize| move |log: &Log| -> Vec<f64> { log.tau.iter().skip(k).step_by(2).copied().collect() };
    let mut figures: Vec<(&str, &str, Vec<Panel>)> = Vec::new();
    if surface {
        let mut force = Panel::new("normal force (N)", series(&|log| log.normal_force.clone()));
        force.references = set_forces.to_vec();
        force.y_cap = (largest_set_force > 0.0).then_some((FORCE_CAP * largest_set_force, "N"));
        figures.push((FILES[0], "Normal force", vec![force]));
        // From the first touch on, as the metrics measure it; the magnitude again on
        // a log axis, where the converged laws' fractions of a millimetre show beside
        // an approach error of hundreds.
        let error: Vec<Option<(Vec<f64>, Vec<f64>)>> = runs
            .iter()
            .map(|r| match (&r.tracking_error, r.first_touch) {
                (Some(e), Some(tc)) => {
                    let from = r.log.t.partition_point(|t| *t < tc);
                    (from < r.log.len()).then(|| (r.log.t[from..].to_vec(), e[from..].iter().map(|e| 1e3 * e).collect()))
                }
                _ => None,
            })
            .collect();
        let mut magnitude = Panel::new("|tracking error| (mm), log scale", error.clone());
        magnitude.scale = Scale::Log;
        magnitude.names = false;
        figures.push((FILES[1], "Tangential tracking error (arc length), from the first touch", vec![Panel::new("tracking error (mm)", error), magnitude]));
    } else {
        output::note("normal_force.png and tracking_error.png not drawn: the scenario has no surface");
    }
    figures.push((
        FILES[2],
        "Tip deflection",
        vec![Panel::new("tip deflection (mm)", series(&|log| log.tip_deflection.iter().map(|d| 1e3 * d).collect()))],
    ));
    let torques = (0..2)
        .map(|k| {
            let mut p = Panel::new(format!("τ{} (N m)", k + 1), series(&col2(k)));
            p.names = k == 0;
            p
        })
        .collect();
    figures.push((FILES[3], "Joint torques", torques));

    let mut written = Vec::new();
    for (file, title, panels) in figures {
        let path = dir.join(file);
        let fail = |what: &str, e: String| CliError::Output(std::io::Error::other(format!("{}: cannot {what} the figure: {e}", path.display())));
        let (w, h) = (SIZE.0, SIZE.1 * panels.len() as u32);
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        {
            let root = Typeset(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
            draw(&root, title, &panels, runs).map_err(|e| fail("draw", e))?;
        }
        let png = encode_png(&rgb, (w, h)).map_err(|e| fail("encode", e.to_string()))?;
        let partial = super::partial_path(&path);
        std::fs::write(&partial, &png)
            .and_then(|()| std::fs::rename(&partial, &path))
            .map_err(|e| fail("write", e.to_string()))?;
        written.push(path);
    }
    Ok(written)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, panels: &[Panel], runs: &[Run]) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let all_t = || panels.iter().flat_map(|p| p.lines.iter().flatten().flat_map(|(t, _)| t.iter().copied()));
    let (t0, t1) = padded_range(all_t(), 0.0);
    let area = root.titled(title, (FONT, 26)).map_err(e)?;
    let areas = area.split_evenly((panels.len(), 1));
    let drawn: Vec<panel::Panel> = panels.iter().enumerate().map(|(i, p)| layout(p, runs, (t0, t1), i + 1 == panels.len())).collect();
    panel::draw_stack(&areas, &drawn).map_err(e)?;
    root.present().map_err(e)
}

/// The lines and legend of panel `p` over `t`: one line per run in its colour, the
/// reference dashed, a capped axis' clipped peaks named.
fn layout<'a>(p: &'a Panel, runs: &[Run], t: (f64, f64), last: bool) -> panel::Panel<'a> {
    // The axes are scaled to the runs that reached their end, when there is one.
    let any_ok = runs.iter().zip(&p.lines).any(|(r, l)| r.ok && l.is_some());
    let (cap, unit) = p.y_cap.unwrap_or((f64::INFINITY, ""));
    let ys = runs
        .iter()
        .zip(&p.lines)
        .filter(|(r, _)| r.ok || !any_ok)
        .filter_map(|(_, l)| l.as_ref())
        .flat_map(|(_, y)| y.iter().copied())
        .chain(p.references.iter().map(|r| r.0))
        .map(|v| v.min(cap));
    let y = YAxis::fit(p.scale, ys);
    let mut lines = Vec::new();
    let mut legend = Vec::new();
    // Runs whose line rises above the cap, with their peaks.
    let mut clipped = Vec::new();
    for (k, (run, line)) in runs.iter().zip(&p.lines).enumerate() {
        let Some((t, y)) = line else { continue };
        let colour = COLOURS[k % COLOURS.len()];
        let peak = y.iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
        if peak > cap {
            clipped.push(format!("{} {} {unit}", run.name, output::num(peak, 4)));
        }
        lines.push(Line::new(t, y.iter().map(|v| v.min(cap)), colour, Stroke::Solid));
        if p.names {
            legend.push(Entry::line(if run.ok { run.name.to_string() } else { format!("{} (failed)", run.name) }, colour, Stroke::Solid));
        }
    }
    for (level, label) in &p.references {
        lines.push(Line::new(&[t.0, t.1], [*level, *level], REFERENCE, DASHED));
        legend.push(Entry::line(label.as_str(), REFERENCE, DASHED));
    }
    if !clipped.is_empty() {
        legend.push(Entry::note(format!("clipped at {} {unit} ({})", output::num(cap, 3), clipped.join(", "))));
    }
    if p.names && lines.len() > 1 {
        legend.push(Entry::note("overlaps: the last listed on top"));
    }
    let axes = Axes { t, y, y_desc: &p.y_desc, t_desc: last.then_some("t (s)"), marker: None };
    panel::Panel { axes, lines, legend }
}
