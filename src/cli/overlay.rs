//! Text drawn into the viewer's frame: the help panel (F1) and the last edit's note, in the
//! bundled DejaVu Sans rasterised by `ab_glyph`. Each glyph is rasterised once per text size
//! into a coverage mask ([`GlyphMask`]) and blended into the 0x00RRGGBB frame from there; a
//! panel darkens the frame behind its text so that it reads on a white sky as on a black one.

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont};
use std::collections::HashMap;

/// White text.
pub const TEXT_COLOUR: u32 = 0x00ff_ffff;

/// Opacity of a panel's dark backing (0 transparent, 1 black).
const PANEL_OPACITY: f32 = 0.62;

/// A glyph's coverage at one text size, and where it sits relative to the pen on the baseline.
#[derive(Clone, Debug)]
struct GlyphMask {
    /// Offset of the mask's top-left pixel from the pen (x) and from the baseline (y), px.
    left: i32,
    top: i32,
    width: usize,
    height: usize,
    /// Coverage in [0, 1], row-major.
    coverage: Vec<f32>,
    advance: f32,
    id: GlyphId,
}

/// Lays text out and draws it at one pixel size, caching every glyph it has drawn.
pub struct TextOverlay {
    font: FontRef<'static>,
    scale: PxScale,
    glyphs: HashMap<char, GlyphMask>,
}

/// The text size for a frame `height` pixels tall: a fortieth of it, 11 to 22 px.
pub fn text_px(height: usize) -> f32 {
    (height as f32 / 40.0).clamp(11.0, 22.0)
}

impl TextOverlay {
    /// The overlay at `px` pixels per em, or why the bundled font does not load.
    pub fn new(px: f32) -> Result<TextOverlay, String> {
        let font = FontRef::try_from_slice(skyscatter::report::plot::FONT)
            .map_err(|e| format!("the bundled font does not parse: {e}"))?;
        Ok(TextOverlay {
            font,
            scale: PxScale::from(px),
            glyphs: HashMap::new(),
        })
    }

    /// Pixels per em.
    pub fn px(&self) -> f32 {
        self.scale.y
    }

    /// Baseline-to-baseline distance, px.
    pub fn line_height(&self) -> f32 {
        let s = self.font.as_scaled(self.scale);
        s.height() + s.line_gap()
    }

    /// The mask of `c`, rasterised the first time it is asked for.
    fn glyph(&mut self, c: char) -> &GlyphMask {
        let (font, scale) = (&self.font, self.scale);
        self.glyphs.entry(c).or_insert_with(|| {
            let scaled = font.as_scaled(scale);
            let id = font.glyph_id(c);
            let glyph = id.with_scale_and_position(scale, ab_glyph::point(0.0, 0.0));
            let advance = scaled.h_advance(id);
            match font.outline_glyph(glyph) {
                Some(outline) => {
                    let bounds = outline.px_bounds();
                    let width = bounds.width().max(0.0) as usize;
                    let height = bounds.height().max(0.0) as usize;
                    let mut coverage = vec![0.0f32; width * height];
                    outline.draw(|x, y, c| {
                        let (x, y) = (x as usize, y as usize);
                        if x < width && y < height {
                            coverage[y * width + x] = c.clamp(0.0, 1.0);
                        }
                    });
                    GlyphMask {
                        left: bounds.min.x as i32,
                        top: bounds.min.y as i32,
                        width,
                        height,
                        coverage,
                        advance,
                        id,
                    }
                }
                // A space, or a character the font lacks: advance only.
                None => GlyphMask {
                    left: 0,
                    top: 0,
                    width: 0,
                    height: 0,
                    coverage: Vec::new(),
                    advance,
                    id,
                },
            }
        })
    }

    /// How many glyphs have been rasterised (each once).
    #[cfg(test)]
    pub fn cached_glyphs(&self) -> usize {
        self.glyphs.len()
    }

    /// Width of `text` on one line, px (with kerning).
    pub fn text_width(&mut self, text: &str) -> f32 {
        let mut pen = 0.0;
        let mut previous: Option<GlyphId> = None;
        for c in text.chars() {
            let g = self.glyph(c);
            let (id, advance) = (g.id, g.advance);
            if let Some(p) = previous {
                pen += self.font.as_scaled(self.scale).kern(p, id);
            }
            pen += advance;
            previous = Some(id);
        }
        pen
    }

    /// Draws `text` with its baseline at `baseline` and its pen starting at `x` into `frame`
    /// (`width` pixels a row), blending `colour` by each pixel's coverage; pixels off the frame
    /// are skipped.
    pub fn draw_text(
        &mut self,
        frame: &mut [u32],
        width: usize,
        (x, baseline): (f32, f32),
        text: &str,
        colour: u32,
    ) {
        if width == 0 {
            return;
        }
        let height = frame.len() / width;
        let mut pen = x;
        let mut previous: Option<GlyphId> = None;
        for c in text.chars() {
            let kern = match (previous, self.glyphs.get(&c)) {
                (Some(p), Some(g)) => self.font.as_scaled(self.scale).kern(p, g.id),
                _ => 0.0,
            };
            pen += kern;
            let g = self.glyph(c);
            let x0 = pen.round() as i32 + g.left;
            let y0 = baseline.round() as i32 + g.top;
            for gy in 0..g.height {
                let py = y0 + gy as i32;
                if py < 0 || py as usize >= height {
                    continue;
                }
                let row = &mut frame[py as usize * width..(py as usize + 1) * width];
                for gx in 0..g.width {
                    let px = x0 + gx as i32;
                    let a = g.coverage[gy * g.width + gx];
                    if px < 0 || px as usize >= width || a <= 0.0 {
                        continue;
                    }
                    let p = &mut row[px as usize];
                    *p = blend(*p, colour, a);
                }
            }
            pen += g.advance;
            previous = Some(g.id);
        }
    }

    /// Draws `lines` in a darkened panel whose top-left corner is at `(x, y)`; returns the
    /// panel's size (px). A line `(key, Some(text))` has its text in a second column that
    /// starts at the same x on every such line.
    pub fn draw_panel(
        &mut self,
        frame: &mut [u32],
        width: usize,
        (x, y): (usize, usize),
        lines: &[(&str, Option<&str>)],
    ) -> (usize, usize) {
        let pad = (self.px() * 0.5).round() as usize;
        let gap = self.px();
        let line_height = self.line_height();
        let mut first_column = 0.0f32;
        for (key, text) in lines {
            if text.is_some() {
                first_column = first_column.max(self.text_width(key));
            }
        }
        let column = if first_column > 0.0 {
            first_column + gap
        } else {
            0.0
        };
        let mut text_width = 0.0f32;
        for (key, text) in lines {
            let w = match text {
                Some(t) => column + self.text_width(t),
                None => self.text_width(key),
            };
            text_width = text_width.max(w);
        }
        let panel = (
            text_width.ceil() as usize + 2 * pad,
            (line_height * lines.len() as f32).ceil() as usize + 2 * pad,
        );
        darken(frame, width, (x, y), panel, PANEL_OPACITY);
        let ascent = self.font.as_scaled(self.scale).ascent();
        let left = (x + pad) as f32;
        for (i, (key, text)) in lines.iter().enumerate() {
            let baseline = y as f32 + pad as f32 + ascent + i as f32 * line_height;
            self.draw_text(frame, width, (left, baseline), key, TEXT_COLOUR);
            if let Some(t) = text {
                self.draw_text(frame, width, (left + column, baseline), t, TEXT_COLOUR);
            }
        }
        panel
    }
}

/// The lines of a help text in two columns: a line indented by spaces whose key is followed
/// by two or more spaces splits there (`"  W / S     move"` → `("W / S", Some("move"))`);
/// every other line stays whole.
pub fn help_columns(help: &str) -> Vec<(&str, Option<&str>)> {
    help.lines()
        .map(|line| {
            let trimmed = line.trim_start();
            match trimmed.find("  ") {
                Some(at) if trimmed.len() < line.len() => {
                    (&trimmed[..at], Some(trimmed[at..].trim_start()))
                }
                _ => (line, None),
            }
        })
        .collect()
}

/// `dst` blended toward `src` by `a`: per channel `dst + (src − dst)·a`.
fn blend(dst: u32, src: u32, a: f32) -> u32 {
    let a = a.clamp(0.0, 1.0);
    let mut out = 0u32;
    for shift in [16, 8, 0] {
        let d = ((dst >> shift) & 0xff) as f32;
        let s = ((src >> shift) & 0xff) as f32;
        out |= ((d + (s - d) * a).round() as u32).min(255) << shift;
    }
    out
}

/// Darkens the rectangle at `(x, y)` of size `(w, h)` (clipped to the frame) by `opacity`.
fn darken(
    frame: &mut [u32],
    width: usize,
    (x, y): (usize, usize),
    (w, h): (usize, usize),
    opacity: f32,
) {
    if width == 0 {
        return;
    }
    let height = frame.len() / width;
    for row in frame
        .chunks_exact_mut(width)
        .take(height.min(y + h))
        .skip(y)
    {
        for p in row.iter_mut().take(width.min(x + w)).skip(x) {
            *p = blend(*p, 0, opacity);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_lines_split_into_key_and_text() {
        let lines = help_columns("title line\n  W / S     move on\n  F1  help\nwrapped text  here");
        assert_eq!(
            lines,
            [
                ("title line", None),
                ("W / S", Some("move on")),
                ("F1", Some("help")),
                ("wrapped text  here", None)
            ]
        );
    }

    #[test]
    fn blend_goes_from_the_frame_to_the_colour() {
        assert_eq!(blend(0x00102030, 0x00ffffff, 0.0), 0x00102030);
        assert_eq!(blend(0x00102030, 0x00ffffff, 1.0), 0x00ffffff);
        assert_eq!(blend(0x00000000, 0x00ffffff, 0.5), 0x00808080);
    }

    /// Text lands inside its panel, lights pixels, rasterises each character once, and text
    /// running off the frame is clipped rather than written out of bounds.
    #[test]
    fn text_is_drawn_clipped_and_cached() {
        let (w, h) = (200, 60);
        let mut frame = vec![0x00_40_60_80u32; w * h];
        let mut overlay = TextOverlay::new(14.0).unwrap();
        let lines = [("Help:", Some("F1")), ("aerosol x1.25", None)];
        let (pw, ph) = overlay.draw_panel(&mut frame, w, (4, 4), &lines);
        assert!(pw > 40 && ph > 28, "{pw}x{ph}");
        let lit = frame.iter().filter(|&&p| p & 0xff > 0xa0).count();
        assert!(lit > 50, "{lit} text pixels");
        // Outside the panel the frame is untouched.
        assert_eq!(frame[(h - 1) * w + w - 1], 0x00_40_60_80);
        let cached = overlay.cached_glyphs();
        overlay.draw_panel(&mut frame, w, (150, 40), &[("Help: F1 runs off", None)]);
        assert!(overlay.cached_glyphs() < cached + 20);
        overlay.draw_text(&mut frame, w, (-30.0, -3.0), "clipped", TEXT_COLOUR);
        assert!(overlay.text_width("ab") > overlay.text_width("a"));
    }
}
