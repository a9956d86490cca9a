//! Drawing the figures: the time panels stacked on one axis of t, and the tip
//! path on the surface with equal axis scales (what each shows is chosen in the
//! parent module's figure list).

use super::*;

impl Figures<'_> {
    /// Panels stacked vertically, sharing the time axis; the x label under the last,
    /// the phase switch marked in each and named in the first one's legend.
    pub(super) fn draw_time<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, title: &str, panels: &[Panel]) -> DrawResult<DB> {
        let t = &self.log.t;
        let area = root.titled(title, (FONT, 26))?;
        let areas = area.split_evenly((panels.len(), 1));
        let drawn: Vec<panel::Panel> = panels
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut legend: Vec<Entry> = p.curves.iter().filter(|c| !c.label.is_empty()).map(|c| Entry::line(&c.label, c.colour, c.stroke)).collect();
                if let Some(ts) = self.switch.filter(|_| i == 0) {
                    legend.push(Entry::line(format!("contact phase from t = {} s", output::num(ts, 4)), SWITCH, MARKER));
                }
                legend.extend(p.notes.iter().map(Entry::note));
                panel::Panel {
                    axes: Axes {
                        t: padded_range(t.iter().copied(), 0.0),
                        y: YAxis::fit(p.scale, p.curves.iter().flat_map(|c| c.y.iter().copied())),
                        y_desc: &p.y_desc,
                        t_desc: (i + 1 == panels.len()).then_some("t (s)"),
                        marker: self.switch.map(|ts| (ts, SWITCH)),
                    },
                    lines: p.curves.iter().map(|c| Line::new(t, c.y.iter().copied(), c.colour, c.stroke)).collect(),
                    legend,
                }
            })
            .collect();
        panel::draw_stack(&areas, &drawn).map(|_| ())
    }

    /// The tip path (approach and contact parts) and the surface (a circle about its
    /// centre, or a line clipped to the window), X and Y on the same scale; the
    /// legend where it hides none of them, or in a strip kept free for it.
    pub(super) fn draw_tip_path<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let log = self.log;
        let tip: Vec<(f64, f64)> =
            log.tip.chunks_exact(2).map(|r| (r[0], r[1])).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        // The points the window must hold besides the path: a closed surface whole (a
        // circle); for an open one, the feet of the path's ends on it (so that a line
        // crosses the window).
        let outline: Vec<(f64, f64)> =
            self.surface.and_then(|s| s.outline(SURFACE_VERTICES)).map(|d| pairs(&d.path())).unwrap_or_default();
        let feet: Vec<(f64, f64)> = match self.surface.filter(|_| outline.is_empty()) {
            Some(s) => pairs(&tip.first().into_iter().chain(tip.last()).map(|&(x, y)| s.foot([x, y])).collect::<Vec<_>>()),
            None => Vec::new(),
        };
        // Bounds of the path and of the surface, the base (joint 1) included.
        let all = || tip.iter().chain(&outline).chain(&feet).copied().chain([(0.0, 0.0)]);
        let (x0, x1) = padded_range(all().map(|p| p.0), 0.05);
        let (y0, y1) = padded_range(all().map(|p| p.1), 0.05);

        let area = root.titled("Tip path", (FONT, 26))?;
        let (margin, x_label, y_label) = (12u32, 50u32, 70u32);
        // The chart, X and Y on equal scales (metres per pixel the same along both),
        // the data in its plotting area less `(right, top)` px kept free along the
        // right or the top edge; its window [x0, x1, y0, y1] and the window's spans.
        let build = |(right, top): (u32, u32)| {
            let (w, h) = area.dim_in_pixel();
            let (pw, ph) = (w.saturating_sub(2 * margin + y_label).max(1) as f64, h.saturating_sub(2 * margin + x_label).max(1) as f64);
            let (dw, dh) = ((pw - right as f64).max(1.0), (ph - top as f64).max(1.0));
            let scale = ((x1 - x0) / dw).max((y1 - y0) / dh);
            // The data centred in its part; the window reaches over the kept strip.
            let (left, bottom) = (0.5 * (x0 + x1) - 0.5 * scale * dw, 0.5 * (y0 + y1) - 0.5 * scale * dh);
            let (xr, yr) = (left..left + scale * pw, bottom..bottom + scale * ph);
            let window = [xr.start, xr.end, yr.start, yr.end];
            let chart = ChartBuilder::on(&area).margin(margin).x_label_area_size(x_label).y_label_area_size(y_label).build_cartesian_2d(xr, yr);
            chart.map(|c| (c, window, (scale * pw, scale * ph), scale))
        };
        let surface_line = |window: [f64; 4]| -> Vec<(f64, f64)> {
            match self.surface {
                Some(_) if !outline.is_empty() => outline.clone(),
                Some(s) => pairs(&s.drawing(&Region::Window(window), SURFACE_VERTICES).path()),
                None => Vec::new(),
            }
        };
        let split = self.switch_row.unwrap_or(tip.len()).min(tip.len());
        let parts: Vec<(&[(f64, f64)], RGBColor, &str)> = [(&tip[..split], COLOURS[0], "tip (approach)"), (&tip[split.saturating_sub(1)..], COLOURS[1], "tip (contact)")]
            .into_iter()
            .enumerate()
            .filter(|(_, (p, _, _))| p.len() >= 2)
            .map(|(k, (p, c, label))| (p, c, if self.switch_row.is_none() && k == 0 { "tip" } else { label }))
            .collect();
        let ends: Vec<((f64, f64), RGBColor, &str)> = match (tip.first(), tip.last()) {
            (Some(first), Some(last)) => vec![(*first, BLACK, "start"), (*last, REFERENCE, "end")],
            _ => Vec::new(),
        };
        let mut legend = Vec::new();
        if let Some(s) = self.surface.filter(|_| surface_line([x0, x1, y0, y1]).len() >= 2) {
            legend.push(Entry::line(s.label(), SURFACE, Stroke::Solid));
        }
        legend.extend(parts.iter().map(|(_, c, label)| Entry::line(*label, *c, Stroke::Solid)));
        legend.extend(ends.iter().map(|(_, c, label)| Entry { label: (*label).into(), swatch: Swatch::Dot(*c) }));

        let (mut chart, mut window, mut span, _) = build((0, 0))?;
        let mut place = None;
        if let Some(size) = panel::legend_size(&area, &legend) {
            // The cells the surface, the path and the end dots take on `chart`.
            let occupied = |chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, window: [f64; 4]| {
                let plot = chart.plotting_area();
                let base = plot.get_base_pixel();
                let px = |p: &(f64, f64)| {
                    let (x, y) = chart.backend_coord(p);
                    (x - base.0, y - base.1)
                };
                let mut o = Occupancy::new(plot.dim_in_pixel());
                o.add_path(surface_line(window).iter().map(px));
                for (points, _, _) in &parts {
                    o.add_path(points.iter().map(px));
                }
                for (p, _, _) in &ends {
                    o.add_blob(px(p), 6);
                }
                o
            };
            let (mut at, cost) = occupied(&chart, window).best(size, panel::Places::Edges);
            if cost > 0 {
                // A strip kept free for it along the top or the right edge, whichever
                // shrinks the drawing less; the box in the upper right corner.
                let strips = [(0, (size.1 + 2 * panel::INSET) as u32), ((size.0 + 2 * panel::INSET) as u32, 0)];
                let (top, side) = (build(strips[0])?, build(strips[1])?);
                (chart, window, span, _) = if top.3 <= side.3 { top } else { side };
                at = (chart.plotting_area().dim_in_pixel().0 as i32 - panel::INSET - size.0, panel::INSET);
            }
            let (base, plot) = (area.get_base_pixel(), chart.plotting_area().get_base_pixel());
            place = Some(((plot.0 - base.0 + at.0, plot.1 - base.1 + at.1), size));
        }
        let (x_fmt, y_fmt) = (label_formatter(span.0), label_formatter(span.1));
        chart
            .configure_mesh()
            .x_desc("X (m)")
            .y_desc("Y (m)")
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(WHITE)
            .draw()?;
        let line = surface_line(window);
        if self.surface.is_some() && line.len() >= 2 {
            chart.draw_series(LineSeries::new(line, ShapeStyle::from(SURFACE).stroke_width(2)))?;
        }
        for (points, colour, _) in &parts {
            chart.draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))?;
        }
        for (p, colour, _) in &ends {
            chart.draw_series([Circle::new(*p, 5, colour.filled())])?;
        }
        if let Some((at, size)) = place {
            panel::draw_legend(&area, &legend, at, size)?;
        }
        Ok(())
    }
}
