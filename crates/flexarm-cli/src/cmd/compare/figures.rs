//! The comparison's overlay figures, one line per controller, drawn with the
//! helpers of `flexarm plot` (bundled font, PNG encoding, axis ranges and labels):
//!
//! | file | shows |
//! | --- | --- |
//! | `normal_force.png` | normal force (N) vs t, and each law's set force F* dashed (one line per set force, naming the laws asked for it); the axis ends at 4 F* at most (the largest F*; higher impact peaks are drawn flat along it and named in the axis label) |
//! | `tracking_error.png` | tangential tracking error (arc length: R (phi - phi*) on the circle about joint 1, s - s*(t) elsewhere) (mm) vs t, from the first touch |
//! | `tip_deflection.png` | tip deflection (mm) vs t |
//! | `torques.png` | tau1, tau2 (N m) vs t, two panels |
//!
//! Without a surface the first two are not drawn (a note on stderr). A run with no
//! log rows (its scenario refused the controller) has no line.

use super::super::plot::{encode_png, label_formatter, padded_range, register_font, FONT};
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
    /// Dashed horizontal reference lines and their labels.
    references: Vec<(f64, String)>,
    /// The top of the y axis at most (lines above it drawn flat along it, and the
    /// label says so with each clipped run's peak): a rigid impact's peak of
    /// hundreds of newtons would otherwise flatten every other line.
    y_cap: Option<f64>,
}

/// Draws the figures into `dir`, the set forces the laws were asked for as
/// `(N, label)` lines; returns the files written.
pub fn write_all(runs: &[Run], dir: &Path, set_forces: &[(f64, String)], surface: bool) -> Result<Vec<PathBuf>, CliError> {
    let largest_set_force = set_forces.iter().map(|(f, _)| f.abs()).fold(0.0, f64::max);
    register_font();
    let series = |f: &dyn Fn(&Log) -> Vec<f64>| -> Vec<Option<(Vec<f64>, Vec<f64>)>> {
        runs.iter().map(|r| (!r.log.is_empty()).then(|| (r.log.t.clone(), f(r.log)))).collect()
    };
    let col2 = |k: usize| move |log: &Log| -> Vec<f64> { log.tau.iter().skip(k).step_by(2).copied().collect() };
    let mut figures: Vec<(&str, &str, Vec<Panel>)> = Vec::new();
    if surface {
        figures.push((
            FILES[0],
            "Normal force",
            vec![Panel {
                y_desc: "normal force (N)".into(),
                lines: series(&|log| log.normal_force.clone()),
                references: set_forces.to_vec(),
                y_cap: (largest_set_force > 0.0).then_some(FORCE_CAP * largest_set_force),
            }],
        ));
        figures.push((
            FILES[1],
            "Tangential tracking error (arc length)",
            vec![Panel {
                y_desc: "tracking error (mm)".into(),
                lines: runs
                    .iter()
                    .map(|r| match (&r.tracking_error, r.first_touch) {
                        (Some(e), Some(tc)) => {
                            let from = r.log.t.partition_point(|t| *t < tc);
                            (from < r.log.len()).then(|| (r.log.t[from..].to_vec(), e[from..].iter().map(|e| 1e3 * e).collect()))
                        }
                        _ => None,
                    })
                    .collect(),
                references: Vec::new(),
                y_cap: None,
            }],
        ));
    } else {
        output::note("normal_force.png and tracking_error.png not drawn: the scenario has no surface");
    }
    figures.push((
        FILES[2],
        "Tip deflection",
        vec![Panel {
            y_desc: "tip deflection (mm)".into(),
            lines: series(&|log| log.tip_deflection.iter().map(|d| 1e3 * d).collect()),
            references: Vec::new(),
            y_cap: None,
        }],
    ));
    figures.push((
        FILES[3],
        "Joint torques",
        (0..2)
            .map(|k| Panel { y_desc: format!("τ{} (N m)", k + 1), lines: series(&col2(k)), references: Vec::new(), y_cap: None })
            .collect(),
    ));

    let mut written = Vec::new();
    for (file, title, panels) in figures {
        let path = dir.join(file);
        let fail = |what: &str, e: String| CliError::Output(std::io::Error::other(format!("{}: cannot {what} the figure: {e}", path.display())));
        let (w, h) = (SIZE.0, SIZE.1 * panels.len() as u32);
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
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
    for (i, (panel, area)) in panels.iter().zip(&areas).enumerate() {
        let any_ok = runs.iter().zip(&panel.lines).any(|(r, l)| r.ok && l.is_some());
        let ys = runs
            .iter()
            .zip(&panel.lines)
            .filter(|(r, _)| r.ok || !any_ok)
            .filter_map(|(_, l)| l.as_ref())
            .flat_map(|(_, y)| y.iter().copied())
            .chain(panel.references.iter().map(|r| r.0));
        let cap = panel.y_cap.unwrap_or(f64::INFINITY);
        let (y0, y1) = padded_range(ys.map(|v| v.min(cap)), 0.05);
        // Runs whose line rises above the cap, with their peaks.
        let mut clipped = Vec::new();
        for (run, line) in runs.iter().zip(&panel.lines) {
            let Some((_, y)) = line else { continue };
            let peak = y.iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
            if peak > cap {
                clipped.push(format!("{} {}", run.name, output::num(peak, 4)));
            }
        }
        let y_desc = if clipped.is_empty() {
            panel.y_desc.clone()
        } else {
            format!("{}, clipped at {} (peaks: {})", panel.y_desc, output::num(cap, 3), clipped.join(", "))
        };
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(if i + 1 == panels.len() { 45 } else { 25 })
            .y_label_area_size(85)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(e)?;
        let y_label = label_formatter(y1 - y0);
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(y_desc.as_str())
            .y_label_formatter(&y_label)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .light_line_style(WHITE);
        if i + 1 == panels.len() {
            mesh.x_desc("t (s)");
        }
        mesh.draw().map_err(e)?;
        for (k, (run, line)) in runs.iter().zip(&panel.lines).enumerate() {
            let Some((t, y)) = line else { continue };
            let colour = COLOURS[k % COLOURS.len()];
            let points = t.iter().copied().zip(y.iter().map(|v| v.min(cap))).filter(|(_, y)| y.is_finite());
            chart
                .draw_series(LineSeries::new(points, ShapeStyle::from(colour).stroke_width(1)))
                .map_err(e)?
                .label(if run.ok { run.name.to_string() } else { format!("{} (failed)", run.name) })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
        }
        for (level, label) in &panel.references {
            let style = ShapeStyle::from(REFERENCE).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new([(t0, *level), (t1, *level)], 8, 5, style))
                .map_err(e)?
                .label(label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], REFERENCE));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}
