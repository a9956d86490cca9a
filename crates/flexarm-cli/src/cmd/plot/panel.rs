//! A time panel and its legend, shared by `flexarm plot` and `flexarm compare`.
//!
//! The legend is flexarm's own rather than plotters' (whose swatches are whatever
//! element the caller draws and whose box sits where it is told): every entry has the
//! swatch of its line (solid, dashed, a dot, or none for a note), and the box goes
//! where it hides the least of the data. The candidates are the four corners, then
//! every position along the edges; a candidate's cost is the number of 2 px cells
//! under the box that a line (a curve, a reference, the switch marker) passes
//! through. When
//! every candidate covers some data, the panel gets headroom: its y axis is extended
//! upwards until the box fits above the data (at most [`MAX_HEADROOM`] of the
//! height), and the box goes into the free strip; a box too tall for that goes
//! beside the plot, which narrows to make room.

use super::{label_formatter, FONT};
use crate::output;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Font size of the tick labels and of the legend, px.
pub(crate) const LABEL_SIZE: u32 = 16;
/// Font size of the axis descriptions, px.
pub(crate) const DESC_SIZE: u32 = 18;
/// The largest share of a panel's height given to headroom for the legend.
pub(crate) const MAX_HEADROOM: f64 = 0.4;
/// Space right of the plotting area, px (the last tick label overhangs it).
const RIGHT: u32 = 30;
/// Width of a legend swatch, px.
const SWATCH: i32 = 26;
/// Padding inside the legend box, and between a swatch and its text, px.
const PAD: i32 = 7;
/// Space between the legend box and the edge of the plotting area, px.
pub(crate) const INSET: i32 = 8;
/// Side of an occupancy cell, px.
const CELL: i32 = 2;
/// Colour of a legend note's text.
const NOTE: RGBColor = RGBColor(70, 70, 70);

/// How a line is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stroke {
    Solid,
    /// Dashes `on` px long, `off` px apart.
    Dashed { on: u32, off: u32 },
}

/// The dashes of a reference or bound, and of the phase-switch marker.
pub(crate) const DASHED: Stroke = Stroke::Dashed { on: 8, off: 5 };
pub(crate) const MARKER: Stroke = Stroke::Dashed { on: 6, off: 4 };

/// One line of a panel: `(t, y)` points; a non-finite y breaks the line there.
pub(crate) struct Line {
    pub points: Vec<(f64, f64)>,
    pub colour: RGBColor,
    pub stroke: Stroke,
}

impl Line {
    pub(crate) fn new(t: &[f64], y: impl IntoIterator<Item = f64>, colour: RGBColor, stroke: Stroke) -> Self {
        Self { points: t.iter().copied().zip(y).collect(), colour, stroke }
    }

    /// The runs of consecutive finite points.
    fn runs(&self) -> impl Iterator<Item = &[(f64, f64)]> {
        self.points.split(|(x, y)| !(x.is_finite() && y.is_finite())).filter(|r| !r.is_empty())
    }
}

/// The swatch of a legend entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Swatch {
    Line(RGBColor, Stroke),
    /// A filled circle (a marker on the data).
    Dot(RGBColor),
    /// No swatch: the text is a note about the panel.
    Note,
}

/// One entry of a legend.
pub(crate) struct Entry {
    pub label: String,
    pub swatch: Swatch,
}

impl Entry {
    pub(crate) fn line(label: impl Into<String>, colour: RGBColor, stroke: Stroke) -> Self {
        Self { label: label.into(), swatch: Swatch::Line(colour, stroke) }
    }
    pub(crate) fn note(label: impl Into<String>) -> Self {
        Self { label: label.into(), swatch: Swatch::Note }
    }
}

/// The y axis of a panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum YAxis {
    Linear(f64, f64),
    /// Base 10; both ends positive.
    Log(f64, f64),
}

/// The scale of a panel's y axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scale {
    Linear,
    /// Base 10, of the lines' magnitudes |y| (zeros are left out: the caller notes
    /// them).
    Log,
}

impl YAxis {
    /// The axis of `scale` that holds `values`: their range padded by 5 % on a
    /// linear axis, the decades of their magnitudes on a log one.
    pub(crate) fn fit(scale: Scale, values: impl Iterator<Item = f64>) -> Self {
        match scale {
            Scale::Linear => {
                let (lo, hi) = super::padded_range(values, 0.05);
                YAxis::Linear(lo, hi)
            }
            Scale::Log => {
                let (lo, hi) = log_range(values.map(f64::abs));
                YAxis::Log(lo, hi)
            }
        }
    }

    fn ends(self) -> (f64, f64) {
        match self {
            YAxis::Linear(lo, hi) | YAxis::Log(lo, hi) => (lo, hi),
        }
    }

    /// The axis extended upwards so that its old range fills the lower `1 - f` of it.
    fn with_headroom(self, f: f64) -> Self {
        match self {
            YAxis::Linear(lo, hi) => YAxis::Linear(lo, lo + (hi - lo) / (1.0 - f)),
            YAxis::Log(lo, hi) => YAxis::Log(lo, lo * (hi / lo).powf(1.0 / (1.0 - f))),
        }
    }
}

/// What a panel shows besides its lines: the axes and their descriptions.
pub(crate) struct Axes<'a> {
    pub t: (f64, f64),
    pub y: YAxis,
    pub y_desc: &'a str,
    /// The time axis' description, under the last panel of a figure only.
    pub t_desc: Option<&'a str>,
    /// A dashed vertical line across the panel at this t (the phase switch), in this
    /// colour.
    pub marker: Option<(f64, RGBColor)>,
}

/// A panel to draw: its axes, its lines (drawn in order, the last on top) and its
/// legend.
pub(crate) struct Panel<'a> {
    pub axes: Axes<'a>,
    pub lines: Vec<Line>,
    pub legend: Vec<Entry>,
}

/// Draws panels stacked in `areas` (one each), sharing the time axis: each its mesh,
/// its lines and its legend where it hides the least. When a legend must go beside
/// its plot, every panel narrows alike so that the time axes stay aligned.
pub(crate) fn draw_stack<DB: DrawingBackend>(areas: &[DrawingArea<DB, Shift>], panels: &[Panel]) -> Result<Vec<Layout>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut right = RIGHT;
    for (area, p) in areas.iter().zip(panels) {
        right = right.max(draw(area, p, RIGHT, false)?.right);
    }
    areas.iter().zip(panels).map(|(area, p)| draw(area, p, right, true)).collect()
}

/// Where a panel's parts went, px in its area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Layout {
    /// The y axis as drawn (with headroom, if the legend needed it).
    pub y: YAxis,
    /// Space right of the plot.
    pub right: u32,
    /// The plotting area: top-left corner and size.
    pub plot: ((i32, i32), (i32, i32)),
    /// The legend box: top-left corner and size.
    pub legend: Option<((i32, i32), (i32, i32))>,
}

/// Lays out a panel with at least `right` px right of its plot and, if `paint`,
/// draws it; returns the space right of the plot it needs. On a log axis the lines
/// are drawn as their magnitudes, broken where they are zero, and along the bottom
/// where they are smaller than it.
fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel, right: u32, paint: bool) -> Result<Layout, DrawingAreaErrorKind<DB::ErrorType>> {
    match p.axes.y {
        YAxis::Linear(..) => draw_in(area, &p.axes, &p.lines, &p.legend, right, paint, |y| match y {
            YAxis::Linear(lo, hi) | YAxis::Log(lo, hi) => lo..hi,
        }),
        YAxis::Log(lo, _) => {
            // Below the axis' last decade: along its bottom.
            let lines: Vec<Line> = p
                .lines
                .iter()
                .map(|l| Line {
                    points: l.points.iter().map(|&(t, y)| (t, if y == 0.0 || y.is_nan() { f64::NAN } else { y.abs().max(lo) })).collect(),
                    ..*l
                })
                .collect();
            draw_in(area, &p.axes, &lines, &p.legend, right, paint, |y| match y {
                YAxis::Linear(lo, hi) | YAxis::Log(lo, hi) => (lo..hi).log_scale(),
            })
        }
    }
}

fn draw_in<DB, R>(
    area: &DrawingArea<DB, Shift>,
    axes: &Axes,
    lines: &[Line],
    legend: &[Entry],
    right: u32,
    paint: bool,
    range: impl Fn(YAxis) -> R,
) -> Result<Layout, DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    R: AsRangedCoord<Value = f64>,
    R::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (t0, t1) = axes.t;
    let build = |y: YAxis, right: u32| {
        ChartBuilder::on(area)
            .margin(12)
            .margin_right(right)
            .x_label_area_size(if axes.t_desc.is_some() { 50 } else { 28 })
            .y_label_area_size(85)
            .build_cartesian_2d(t0..t1, range(y))
    };
    // The marker spans the axis, whatever its range turns out to be.
    let marker = |y: YAxis| {
        axes.marker.map(|(t, colour)| {
            let (lo, hi) = y.ends();
            Line { points: vec![(t, lo), (t, hi)], colour, stroke: MARKER }
        })
    };
    let mut y = axes.y;
    let mut right = right;
    let mut chart = build(y, right)?;
    // The legend's top-left corner in `area`, px.
    let mut place = None;
    if let Some(size) = legend_size(area, legend) {
        let occupied = |chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, R::CoordDescType>>, y: YAxis| {
            Occupancy::of_lines(chart, lines.iter().chain(marker(y).as_ref()))
        };
        let (mut at, cost) = occupied(&chart, y).best(size, Places::Edges);
        let height = chart.plotting_area().dim_in_pixel().1 as f64;
        let f = (size.1 + 2 * INSET) as f64 / height.max(1.0);
        let beside = (size.0 + 2 * INSET) as u32;
        if cost > 0 && right >= beside {
            // Already narrowed for another panel's legend: beside the plot too.
            at = (chart.plotting_area().dim_in_pixel().0 as i32 + INSET, 0);
        } else if cost > 0 && f <= MAX_HEADROOM {
            y = y.with_headroom(f);
            chart = build(y, right)?;
            at = occupied(&chart, y).best(size, Places::Top).0;
        } else if cost > 0 {
            // Too tall for headroom: beside the plot, which narrows to make room.
            right = beside;
            chart = build(y, right)?;
            at = (chart.plotting_area().dim_in_pixel().0 as i32 + INSET, 0);
        }
        let (base, plot) = (area.get_base_pixel(), chart.plotting_area().get_base_pixel());
        place = Some(((plot.0 - base.0 + at.0, plot.1 - base.1 + at.1), size));
    }
    let (base, plot) = (area.get_base_pixel(), chart.plotting_area().get_base_pixel());
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let layout = Layout { y, right, plot: ((plot.0 - base.0, plot.1 - base.1), (pw as i32, ph as i32)), legend: place };
    if !paint {
        return Ok(layout);
    }
    let (lo, hi) = y.ends();
    let t_label = label_formatter(t1 - t0);
    // A log axis has no zero to snap to: every label is its value.
    let y_label: Box<dyn Fn(&f64) -> String> = match y {
        YAxis::Linear(..) => Box::new(label_formatter(hi - lo)),
        YAxis::Log(..) => Box::new(log_label),
    };
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(axes.y_desc)
        .x_label_formatter(&t_label)
        .y_label_formatter(&y_label)
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .light_line_style(WHITE);
    if let Some(d) = axes.t_desc {
        mesh.x_desc(d);
    }
    mesh.draw()?;
    for line in lines.iter().chain(marker(y).as_ref()) {
        // One pixel wide: plotters draws wider lines as polygons whose mitred joins
        // spike out of the chart at the sharp turns of a dense signal.
        let style = ShapeStyle::from(line.colour).stroke_width(1);
        for run in line.runs() {
            let points = run.iter().copied();
            match line.stroke {
                Stroke::Solid => chart.draw_series(LineSeries::new(points, style))?,
                Stroke::Dashed { on, off } => chart.draw_series(DashedLineSeries::new(points, on, off, style))?,
            };
        }
    }
    if let Some((at, size)) = place {
        draw_legend(area, legend, at, size)?;
    }
    Ok(layout)
}

/// The range of the positive finite values on whole decades (one at least); at most
/// [`LOG_DECADES`] decades below the top, and 1..10 without a positive value.
pub(crate) fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite() && *v > 0.0).fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if hi == 0.0 {
        return (1.0, 10.0);
    }
    let top = hi.log10().ceil();
    let bottom = lo.log10().floor().max(top - LOG_DECADES).min(top - 1.0);
    (10f64.powf(bottom), 10f64.powf(top))
}

/// A log axis' label: decades from 0.001 to 1000 written out, beyond as "1e-6";
/// other values to 3 significant digits.
fn log_label(v: &f64) -> String {
    let k = v.log10().round();
    let decade = (v / 10f64.powf(k) - 1.0).abs() < 1e-9;
    match (decade, k.abs() <= 3.0) {
        (true, true) => format!("{:.*}", (-k).max(0.0) as usize, 10f64.powf(k)),
        (true, false) => format!("1e{k}"),
        (false, _) => output::num(*v, 3),
    }
}

/// The most decades a log axis spans (smaller values are drawn at its bottom).
pub(crate) const LOG_DECADES: f64 = 15.0;

/// Where a legend may go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Places {
    /// The four corners (upper right, upper left, lower right, lower left), then
    /// every position along the right, left, top and bottom edges, in that order of
    /// preference.
    Edges,
    /// The upper corners, then along the top edge (where headroom makes space).
    Top,
}

impl Places {
    /// The top-left corners of a box of `size` at these places in an area of
    /// `dim`, px, best first.
    fn origins(self, (w, h): (i32, i32), dim: (i32, i32)) -> Vec<(i32, i32)> {
        let (left, right) = (INSET, (dim.0 - INSET - w).max(INSET));
        let (top, bottom) = (INSET, (dim.1 - INSET - h).max(INSET));
        let along = |a: i32, b: i32| (a..=b).step_by(SLIDE as usize);
        let mut v = vec![(right, top), (left, top)];
        if self == Places::Edges {
            v.extend([(right, bottom), (left, bottom)]);
            v.extend(along(top, bottom).map(|y| (right, y)));
            v.extend(along(top, bottom).map(|y| (left, y)));
        }
        v.extend(along(left, right).map(|x| (left + right - x, top)));
        if self == Places::Edges {
            v.extend(along(left, right).map(|x| (left + right - x, bottom)));
        }
        v
    }
}

/// Step of the positions a legend may take along an edge, px.
const SLIDE: i32 = 4;

/// The cells of a plotting area that data passes through.
pub(crate) struct Occupancy {
    /// Size of the area, px.
    dim: (i32, i32),
    /// Columns and rows of cells.
    cols: i32,
    rows: i32,
    cells: Vec<bool>,
}

impl Occupancy {
    pub(crate) fn new(dim: (u32, u32)) -> Self {
        let dim = (dim.0 as i32, dim.1 as i32);
        let (cols, rows) = ((dim.0 + CELL - 1) / CELL, (dim.1 + CELL - 1) / CELL);
        Self { dim, cols: cols.max(1), rows: rows.max(1), cells: vec![false; (cols.max(1) * rows.max(1)) as usize] }
    }

    /// The cells `lines` pass through on `chart`.
    fn of_lines<'l, DB: DrawingBackend, Y: Ranged<ValueType = f64>>(
        chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, Y>>,
        lines: impl Iterator<Item = &'l Line>,
    ) -> Self {
        let area = chart.plotting_area();
        let mut occupancy = Self::new(area.dim_in_pixel());
        let base = area.get_base_pixel();
        for line in lines {
            for run in line.runs() {
                occupancy.add_path(run.iter().map(|p| {
                    let (x, y) = chart.backend_coord(p);
                    (x - base.0, y - base.1)
                }));
            }
        }
        occupancy
    }

    fn mark(&mut self, (x, y): (i32, i32)) {
        if x >= 0 && y >= 0 && x < self.dim.0 && y < self.dim.1 {
            let (c, r) = (x / CELL, y / CELL);
            self.cells[(r * self.cols + c) as usize] = true;
        }
    }

    /// Marks the cells a polyline through `points` (px from the area's top left)
    /// passes through.
    pub(crate) fn add_path(&mut self, points: impl IntoIterator<Item = (i32, i32)>) {
        let mut prev: Option<(i32, i32)> = None;
        for p in points {
            match prev {
                None => self.mark(p),
                Some(q) => {
                    // Sampled at least once a cell along the segment.
                    let n = ((p.0 - q.0).abs().max((p.1 - q.1).abs()) / CELL).clamp(1, 100_000);
                    for k in 1..=n {
                        let s = k as f64 / n as f64;
                        self.mark(((q.0 as f64 + s * (p.0 - q.0) as f64).round() as i32, (q.1 as f64 + s * (p.1 - q.1) as f64).round() as i32));
                    }
                }
            }
            prev = Some(p);
        }
    }

    /// Marks a filled square of half side `r` about `c`.
    pub(crate) fn add_blob(&mut self, c: (i32, i32), r: i32) {
        for y in (c.1 - r..=c.1 + r).step_by(CELL as usize) {
            for x in (c.0 - r..=c.0 + r).step_by(CELL as usize) {
                self.mark((x, y));
            }
        }
    }

    /// The place among `places` where a box of `size` covers the fewest occupied
    /// cells (with a margin of `INSET / 2` around it), the first such in their order
    /// of preference, and that number.
    pub(crate) fn best(&self, size: (i32, i32), places: Places) -> ((i32, i32), usize) {
        // Sums of the occupied cells above and left of each cell corner.
        let (cols, rows) = (self.cols as usize, self.rows as usize);
        let mut sums = vec![0usize; (cols + 1) * (rows + 1)];
        for r in 0..rows {
            for c in 0..cols {
                sums[(r + 1) * (cols + 1) + c + 1] = usize::from(self.cells[r * cols + c]) + sums[r * (cols + 1) + c + 1]
                    + sums[(r + 1) * (cols + 1) + c]
                    - sums[r * (cols + 1) + c];
            }
        }
        let cost = |(x, y): (i32, i32)| {
            let m = INSET / 2;
            let cell = |v: i32, n: i32| (v / CELL).clamp(0, n) as usize;
            let (c0, r0) = (cell(x - m, self.cols), cell(y - m, self.rows));
            let (c1, r1) = (cell(x + size.0 + m + CELL - 1, self.cols), cell(y + size.1 + m + CELL - 1, self.rows));
            let at = |r: usize, c: usize| sums[r * (cols + 1) + c];
            at(r1, c1) + at(r0, c0) - at(r0, c1) - at(r1, c0)
        };
        let mut best = ((INSET, INSET), usize::MAX);
        for o in places.origins(size, self.dim) {
            let c = cost(o);
            if c < best.1 {
                best = (o, c);
                if c == 0 {
                    break;
                }
            }
        }
        best
    }
}

/// The size of the legend box of `entries`, px (`None` without entries).
pub(crate) fn legend_size<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, entries: &[Entry]) -> Option<(i32, i32)> {
    if entries.is_empty() {
        return None;
    }
    let style = TextStyle::from((FONT, LABEL_SIZE).into_font());
    let width = entries
        .iter()
        .map(|e| {
            let text = area.estimate_text_size(&e.label, &style).map(|s| s.0 as i32).unwrap_or(0);
            text + if e.swatch == Swatch::Note { 0 } else { SWATCH + PAD }
        })
        .max()
        .unwrap_or(0);
    Some((width + 2 * PAD, entries.len() as i32 * row_height() + 2 * PAD - ROW_GAP))
}

/// Space between legend rows, px.
const ROW_GAP: i32 = 5;

fn row_height() -> i32 {
    LABEL_SIZE as i32 + ROW_GAP
}

/// Draws the legend box of `entries` at `origin` (px in `area`), of `size`.
pub(crate) fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, entries: &[Entry], origin: (i32, i32), size: (i32, i32)) -> DrawResult<DB> {
    let (x0, y0) = origin;
    let corner = (x0 + size.0, y0 + size.1);
    area.draw(&Rectangle::new([origin, corner], WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new([origin, corner], BLACK))?;
    for (k, entry) in entries.iter().enumerate() {
        let y = y0 + PAD + k as i32 * row_height() + LABEL_SIZE as i32 / 2;
        let x = x0 + PAD;
        let (text_x, colour) = match entry.swatch {
            Swatch::Line(c, stroke) => {
                let style = ShapeStyle::from(c).stroke_width(2);
                match stroke {
                    Stroke::Solid => area.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], style))?,
                    // Whole dashes at the line's own proportions, scaled to fit.
                    Stroke::Dashed { on, off } => {
                        let (on, off) = (on as i32, off as i32);
                        let n = ((SWATCH + off) / (on + off)).max(2);
                        let scale = (SWATCH + off) as f64 / (n * (on + off)) as f64;
                        for k in 0..n {
                            let a = x + (k as f64 * (on + off) as f64 * scale).round() as i32;
                            let b = a + (on as f64 * scale).round() as i32;
                            area.draw(&PathElement::new(vec![(a, y), (b.min(x + SWATCH), y)], style))?;
                        }
                    }
                }
                (x + SWATCH + PAD, BLACK)
            }
            Swatch::Dot(c) => {
                area.draw(&Circle::new((x + SWATCH / 2, y), 5, c.filled()))?;
                (x + SWATCH + PAD, BLACK)
            }
            Swatch::Note => (x, NOTE),
        };
        let style = TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&colour).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw_text(&entry.label, &style, (text_x, y))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::plot::{register_font, Typeset};

    const RED: RGBColor = RGBColor(255, 0, 0);
    const W: u32 = 1000;
    const H: u32 = 400;

    /// Draws `panels` stacked into a W x (H per panel) image; returns the pixels,
    /// and each panel's layout with its area's top-left corner.
    fn render(panels: &[Panel]) -> (Vec<u8>, Vec<(Layout, (i32, i32))>) {
        register_font();
        let h = H * panels.len() as u32;
        let mut rgb = vec![255u8; 3 * (W * h) as usize];
        let layouts = {
            let root = Typeset(BitMapBackend::with_buffer(&mut rgb, (W, h))).into_drawing_area();
            let areas = root.split_evenly((panels.len(), 1));
            let layouts = draw_stack(&areas, panels).unwrap();
            let corners: Vec<(i32, i32)> = areas.iter().map(|a| a.get_base_pixel()).collect();
            root.present().unwrap();
            layouts.into_iter().zip(corners).collect()
        };
        (rgb, layouts)
    }

    /// The reddish pixels (the test line's colour, pure or blended) inside the
    /// legend box of `layout`, its swatch column left out.
    fn red_under_legend(rgb: &[u8], (layout, corner): (Layout, (i32, i32))) -> usize {
        let ((x0, y0), (w, h)) = layout.legend.unwrap();
        let (x0, y0) = (x0 + corner.0, y0 + corner.1);
        let swatch = x0 + PAD - 1..=x0 + PAD + SWATCH + 1;
        let mut n = 0;
        for y in y0..=y0 + h {
            for x in x0..=x0 + w {
                let i = 3 * (y as usize * W as usize + x as usize);
                let (r, g) = (rgb[i] as i32, rgb[i + 1] as i32);
                if !swatch.contains(&x) && r > g + 30 {
                    n += 1;
                }
            }
        }
        n
    }

    fn entries(n: usize) -> Vec<Entry> {
        (0..n).map(|k| Entry::line(format!("line number {k}"), RED, Stroke::Solid)).collect()
    }

    fn panel<'a>(t: &[f64], y: &[f64], legend: Vec<Entry>) -> Panel<'a> {
        Panel {
            axes: Axes { t: (t[0], *t.last().unwrap()), y: YAxis::fit(Scale::Linear, y.iter().copied()), y_desc: "y (m)", t_desc: Some("t (s)"), marker: None },
            lines: vec![Line::new(t, y.iter().copied(), RED, Stroke::Solid)],
            legend,
        }
    }

    #[test]
    fn a_legend_covers_no_line_where_a_corner_is_free() {
        // A U: high at both ends, low in the middle; the lower corners are free.
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 / 100.0).collect();
        let y: Vec<f64> = t.iter().map(|t| (t - 5.0).powi(2)).collect();
        let p = panel(&t, &y, entries(3));
        let fitted = p.axes.y;
        let (rgb, layouts) = render(&[p]);
        let (layout, _) = layouts[0];
        assert_eq!((layout.y, layout.right), (fitted, RIGHT), "inside the plot, no headroom");
        assert_eq!(red_under_legend(&rgb, layouts[0]), 0);
    }

    #[test]
    fn a_legend_gets_headroom_when_every_place_is_taken() {
        // A fast sine over the whole panel: no free place, and the box (2 rows)
        // is short enough for headroom.
        let t: Vec<f64> = (0..=4000).map(|i| i as f64 / 400.0).collect();
        let y: Vec<f64> = t.iter().map(|t| (8.0 * t).sin()).collect();
        let p = panel(&t, &y, entries(2));
        let YAxis::Linear(lo, hi) = p.axes.y else { unreachable!() };
        let (rgb, layouts) = render(&[p]);
        let (layout, _) = layouts[0];
        let YAxis::Linear(lo2, hi2) = layout.y else { unreachable!() };
        assert!(lo2 == lo && hi2 > hi, "headroom: {:?} from {lo}..{hi}", layout.y);
        let ((_, ly), (_, lh)) = layout.legend.unwrap();
        let ((_, py), (_, ph)) = layout.plot;
        assert_eq!(layout.right, RIGHT);
        assert!(ly + lh < py + ph / 2, "in the upper half: {layout:?}");
        assert_eq!(red_under_legend(&rgb, layouts[0]), 0);
    }

    #[test]
    fn a_legend_too_tall_for_headroom_goes_beside_and_every_panel_narrows() {
        let t: Vec<f64> = (0..=4000).map(|i| i as f64 / 400.0).collect();
        let y: Vec<f64> = t.iter().map(|t| (8.0 * t).sin()).collect();
        let (rgb, layouts) = render(&[panel(&t, &y, entries(12)), panel(&t, &y, Vec::new())]);
        let ((first, corner), (second, _)) = (layouts[0], layouts[1]);
        let ((lx, _), _) = first.legend.unwrap();
        let ((px, _), (pw, _)) = first.plot;
        assert!(lx > px + pw, "beside the plot: {first:?}");
        assert_eq!(first.plot.1 .0, second.plot.1 .0, "both plots equally wide");
        assert!(second.legend.is_none());
        assert_eq!(red_under_legend(&rgb, (first, corner)), 0);
    }

    #[test]
    fn a_log_panel_draws_magnitudes_inside_its_axis_and_nothing_where_there_is_no_value() {
        // No value before t = 2; then +-1, 1e-30 (beyond the axis' 15 decades: drawn
        // along its bottom) and exact zeros (left out).
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 / 100.0).collect();
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| if *t < 2.0 { f64::NAN } else { [1.0, -1.0, 1e-30, 0.0][i % 4] })
            .collect();
        let mut p = panel(&t, &y, Vec::new());
        p.axes.y = YAxis::fit(Scale::Log, y.iter().copied());
        assert_eq!(p.axes.y, YAxis::Log(1e-15, 1.0));
        let (rgb, layouts) = render(&[p]);
        let (layout, corner) = layouts[0];
        let ((px, py), (pw, ph)) = layout.plot;
        let (px, py) = (px + corner.0, py + corner.1);
        let mut inked = 0;
        for yy in 0..H as i32 {
            for x in 0..W as i32 {
                let i = 3 * (yy as usize * W as usize + x as usize);
                if rgb[i] as i32 > rgb[i + 1] as i32 + 30 {
                    inked += 1;
                    assert!(x >= px && x <= px + pw && yy >= py - 1 && yy <= py + ph, "({x}, {yy}) outside the plot {:?}", layout.plot);
                    assert!(x as f64 >= px as f64 + 0.2 * pw as f64 - 2.0, "({x}, {yy}) where there is no value");
                }
            }
        }
        assert!(inked > 0);
    }

    #[test]
    fn dashed_lines_have_dashed_swatches() {
        register_font();
        let (w, h) = (300u32, 60u32);
        let mut rgb = vec![255u8; 3 * (w * h) as usize];
        {
            let root = Typeset(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
            let legend = [Entry::line("solid", RED, Stroke::Solid), Entry::line("dashed", RED, DASHED)];
            let size = legend_size(&root, &legend).unwrap();
            draw_legend(&root, &legend, (0, 0), size).unwrap();
            root.present().unwrap();
        }
        // The red runs along each swatch's row.
        let runs = |row: i32| {
            let y = PAD + row * row_height() + LABEL_SIZE as i32 / 2;
            let red: Vec<bool> = (0..w as i32).map(|x| rgb[3 * (y * w as i32 + x) as usize] > 200 && rgb[3 * (y * w as i32 + x) as usize + 1] < 80).collect();
            red.windows(2).filter(|p| p[1] && !p[0]).count() + usize::from(red[0])
        };
        assert_eq!(runs(0), 1, "solid");
        assert!(runs(1) >= 2, "dashed: {} dashes", runs(1));
    }


    #[test]
    fn the_legend_goes_where_no_line_passes() {
        // A line along the top and down near the right edge: the upper corners and
        // the lower right are taken, the lower left is free.
        let mut o = Occupancy::new((400, 300));
        o.add_path([(0, 10), (350, 10), (350, 299)]);
        let ((x, y), cost) = o.best((100, 60), Places::Edges);
        assert_eq!(((x, y), cost), ((INSET, 300 - INSET - 60), 0));
        // Lines across the lower part as well: the box slides down the left edge
        // into the free band between them and the top line.
        o.add_path([(0, 290), (399, 290)]);
        o.add_path([(0, 200), (399, 200)]);
        let ((x, y), cost) = o.best((100, 60), Places::Edges);
        assert_eq!((x, cost), (INSET, 0));
        assert!(y - INSET / 2 > 10 && y + 60 + INSET / 2 < 200, "{y}");
        // Everything taken: the least covered place, but some.
        for y in (0..300).step_by(2) {
            o.add_path([(0, y), (399, y)]);
        }
        assert!(o.best((100, 60), Places::Edges).1 > 0);
    }

    #[test]
    fn log_labels_are_plain_near_one_and_powers_beyond() {
        let labels: Vec<String> = [1e-6, 1e-4, 1e-3, 0.01, 1.0, 10.0, 1e3, 1e4, 1e-12, 2e-3, 0.5].iter().map(log_label).collect();
        assert_eq!(labels, ["1e-6", "1e-4", "0.001", "0.01", "1", "10", "1000", "1e4", "1e-12", "0.002", "0.5"]);
    }

    #[test]
    fn headroom_keeps_the_old_range_in_the_lower_part() {
        let YAxis::Linear(lo, hi) = YAxis::Linear(-1.0, 3.0).with_headroom(0.2) else { unreachable!() };
        assert_eq!(lo, -1.0);
        assert!(((3.0 - lo) / (hi - lo) - 0.8).abs() < 1e-12);
        let YAxis::Log(lo, hi) = YAxis::Log(1e-3, 1e1).with_headroom(0.25) else { unreachable!() };
        assert_eq!(lo, 1e-3);
        assert!(((1e1f64 / lo).log10() / (hi / lo).log10() - 0.75).abs() < 1e-12);
    }
}
