//! Text for the figures, set glyph by glyph where the font puts each glyph.
//!
//! plotters' ab_glyph text (0.3.7, and its master as of 2026) draws every glyph's
//! bitmap with its left edge at the pen position truncated to a whole pixel: it drops
//! the glyph's left side bearing (the outline's `px_bounds().min.x`) and the fraction
//! of the pen position. Glyphs with a wide bearing ('0', '5') then sit up to two pixels
//! left of where the font puts them and glyphs with a negative one ('J') right of it,
//! so that at 16 px "450" reads "45 0" and "Joint" has its J under the o. It also puts
//! the baseline at half the font size below the top of the text box, so that the
//! capitals stick out of the box the layout reserves for them and a centred tick label
//! sits about 4 px above its tick.
//!
//! [`Typeset`] wraps the bitmap backend and draws the text itself with ab_glyph: each
//! glyph outlined at its exact (sub-pixel) pen position, advances and pair kerning as
//! the font gives them, the box `size` px high (the font's ascent minus descent at that
//! scale, ab_glyph's `PxScale`), the baseline at the ascent below its top, on a whole
//! pixel row. Everything else goes to the wrapped backend unchanged.

use ab_glyph::{point, Font, FontRef, GlyphId, PxScale, ScaleFont};
use plotters::style::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};
use std::sync::OnceLock;

/// The figures' font, DejaVu Sans (the dejavu crate's bytes, a valid TrueType font).
fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(dejavu::sans::regular()).ok()).as_ref()
}

/// The horizontal layout of `text` at `size` px: each glyph and its pen position
/// (px from the start of the text), and the text's advance width, px.
fn layout(font: &FontRef<'static>, size: f32, text: &str) -> (Vec<(GlyphId, f32)>, f32) {
    let scaled = font.as_scaled(PxScale::from(size));
    let mut glyphs = Vec::with_capacity(text.len());
    let mut pen = 0.0f32;
    let mut prev: Option<GlyphId> = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            pen += scaled.kern(p, id);
        }
        glyphs.push((id, pen));
        pen += scaled.h_advance(id);
        prev = Some(id);
    }
    (glyphs, pen)
}

/// The size of `text`'s box at `size` px: its advance width and the font's ascent
/// minus descent, px.
pub(crate) fn text_size(size: f64, text: &str) -> (f64, f64) {
    match font() {
        Some(f) => (layout(f, size as f32, text).1 as f64, size),
        None => (0.0, size),
    }
}

/// A drawing backend whose text is set by [`draw_text`](DrawingBackend::draw_text)
/// above, the rest drawn by `B`.
pub(crate) struct Typeset<B>(pub B);

impl<B: DrawingBackend> DrawingBackend for Typeset<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, path: I, style: &S) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, vert: I, style: &S) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(&self, text: &str, style: &S) -> Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        let (w, h) = text_size(style.size(), text);
        let (w, h) = (w.ceil() as i32, h.ceil() as i32);
        // The box as it lies on the image (a rotated label's width is its height).
        let (w, h) = style.transform().transform(w, h);
        Ok((w.unsigned_abs(), h.unsigned_abs()))
    }

    fn draw_text<S: BackendTextStyle>(&mut self, text: &str, style: &S, pos: BackendCoord) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let colour = style.color();
        let Some(font) = font() else { return Ok(()) };
        if colour.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let size = style.size() as f32;
        let scale = PxScale::from(size);
        let scaled = font.as_scaled(scale);
        let (glyphs, width) = layout(font, size, text);
        // The anchor's offset within the box (0, 0)..(width, size), in the text's own
        // frame (before the rotation); the start and the baseline on whole pixels, so
        // that every label of an axis is set alike and horizontal strokes stay sharp.
        let anchor = style.anchor();
        let x0 = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * width,
            HPos::Right => -width,
        }
        .round();
        let top = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -0.5 * size,
            VPos::Bottom => -size,
        };
        let baseline = (top + scaled.ascent()).round();
        let transform = style.transform();
        let (w, h) = self.get_size();
        for (id, pen) in glyphs {
            let glyph = id.with_scale_and_position(scale, point(x0 + pen, baseline));
            let Some(outline) = font.outline_glyph(glyph) else { continue };
            let min = outline.px_bounds().min;
            let (mx, my) = (min.x as i32, min.y as i32);
            let mut pixels = Vec::new();
            outline.draw(|x, y, coverage| pixels.push((mx + x as i32, my + y as i32, coverage)));
            for (x, y, coverage) in pixels {
                if coverage <= 0.0 {
                    continue;
                }
                let (dx, dy) = transform.transform(x, y);
                let (px, py) = (pos.0 + dx, pos.1 + dy);
                if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
                    let alpha = colour.alpha * f64::from(coverage.min(1.0));
                    self.0.draw_pixel((px, py), BackendColor { alpha, rgb: colour.rgb })?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    /// The columns of an RGB image of width `w` that hold a dark pixel.
    fn inked_columns(rgb: &[u8], w: usize) -> Vec<bool> {
        let mut cols = vec![false; w];
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            if px.iter().all(|c| *c < 128) {
                cols[i % w] = true;
            }
        }
        cols
    }

    /// The blank runs between inked runs of columns, px.
    fn gaps(cols: &[bool]) -> Vec<usize> {
        let (first, last) = (cols.iter().position(|c| *c).unwrap(), cols.iter().rposition(|c| *c).unwrap());
        let mut gaps = Vec::new();
        let mut run = 0;
        for c in &cols[first..=last] {
            if *c {
                if run > 0 {
                    gaps.push(run);
                }
                run = 0;
            } else {
                run += 1;
            }
        }
        gaps
    }

    fn render(text: &str, size: f64) -> (Vec<u8>, usize) {
        let (w, h) = (200u32, 40u32);
        let mut rgb = vec![255u8; 3 * (w * h) as usize];
        {
            let root = Typeset(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
            root.draw_text(text, &TextStyle::from(("sans-serif", size).into_font()).color(&BLACK), (10, 5)).unwrap();
            root.present().unwrap();
        }
        (rgb, w as usize)
    }

    /// Where the font's own metrics put the glyphs of "450": the blank columns
    /// between 4 and 5 and between 5 and 0 are the font's right bearing of one plus
    /// the left bearing of the next (DejaVu Sans, at 16 px), within a pixel, so that
    /// the two gaps differ by what the font says, not by two pixels of rounding.
    #[test]
    fn digits_are_spaced_as_the_font_spaces_them() {
        let font = font().unwrap();
        let size = 16.0f32;
        let scaled = font.as_scaled(PxScale::from(size));
        // The gap the font puts between the ink of a and b: a's advance minus a's
        // ink right edge, plus b's ink left edge (its left side bearing).
        let ink = |c: char| {
            let id = scaled.glyph_id(c);
            let raw = font.outline(id).unwrap().bounds;
            let f = scaled.h_scale_factor();
            (raw.min.x * f, raw.max.x * f, scaled.h_advance(id))
        };
        let (_, r4, adv4) = ink('4');
        let (l5, r5, adv5) = ink('5');
        let (l0, _, _) = ink('0');
        let want = [adv4 - r4 + l5, adv5 - r5 + l0];
        let (rgb, w) = render("450", size as f64);
        let got = gaps(&inked_columns(&rgb, w));
        assert_eq!(got.len(), 2, "{got:?}");
        for (g, want) in got.iter().zip(want) {
            // Antialiased edges: a blank column is one with no dark pixel, so a gap
            // reads up to a pixel wider than the exact distance, never narrower by
            // more than one.
            assert!((*g as f32 - want).abs() <= 1.5, "gaps {got:?}, the font's {want:?}");
        }
    }

    /// The box is the advance width by the font size, the same as the backend
    /// reports for layout, and a label anchored at its centre has its digits
    /// centred on the anchor row within a pixel.
    #[test]
    fn centred_text_is_centred_on_its_anchor() {
        let (w, h) = (200u32, 60u32);
        let mut rgb = vec![255u8; 3 * (w * h) as usize];
        {
            let root = Typeset(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
            let style = TextStyle::from(("sans-serif", 16.0).into_font()).color(&BLACK).pos(plotters::style::text_anchor::Pos::new(HPos::Center, VPos::Center));
            root.draw_text("0123", &style, (100, 30)).unwrap();
            assert_eq!(root.estimate_text_size("0123", &style).unwrap(), (text_size(16.0, "0123").0.ceil() as u32, 16));
            root.present().unwrap();
        }
        let rows: Vec<usize> = (0..h as usize).filter(|y| (0..w as usize).any(|x| rgb[3 * (y * w as usize + x)] < 128)).collect();
        let (top, bottom) = (rows[0] as f64, *rows.last().unwrap() as f64 + 1.0);
        assert!((0.5 * (top + bottom) - 30.0).abs() <= 1.0, "ink rows {top}..{bottom}");
        let cols = inked_columns(&rgb, w as usize);
        let (left, right) = (cols.iter().position(|c| *c).unwrap() as f64, cols.iter().rposition(|c| *c).unwrap() as f64 + 1.0);
        assert!((0.5 * (left + right) - 100.0).abs() <= 1.5, "ink columns {left}..{right}");
    }
}
