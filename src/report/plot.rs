//! `error_vs_time.png`: one point per setting — mean frame time over the views at the viewer's
//! 1280×720 with the camera moving (x, ms, axis from 0) against
//! the mean over the views of the RMS relative luminance error on sky pixels with the
//! reference's noise removed (y, %, log scale) — with the Pareto front drawn through the
//! undominated settings. Labels are placed so that none overlaps another: the front's and the
//! default's first, each beside its point or moved away with a leader line; another setting's
//! label is left out where no place is free. Drawn with `plotters` into an RGB buffer (text in
//! the bundled DejaVu Sans) and written as PNG.

use super::write::{pareto_front, Summary};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/DejaVu-LICENSE.txt`).
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (1100, 700);

/// Registers the bundled font as plotters' sans-serif family, once.
fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the bundled font does not parse".to_string())
        })
        .clone()
}

/// Draws the plot of `summaries` into a `PLOT_SIZE` RGB8 buffer.
pub fn draw(summaries: &[Summary], title: &str) -> Result<Vec<u8>, String> {
    register_font()?;
    let (w, h) = PLOT_SIZE;
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        draw_on(&root, summaries, title).map_err(|e| format!("drawing the plot: {e}"))?;
        root.present()
            .map_err(|e| format!("drawing the plot: {e}"))?;
    }
    Ok(buffer)
}

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    summaries: &[Summary],
    title: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let points: Vec<(f64, f64)> = summaries
        .iter()
        .map(|s| (s.frame_ms_realtime, (100.0 * s.mean_rms_denoised).max(1e-3)))
        .collect();
    let (x_lo, x_hi) = points.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    let (y_lo, y_hi) = points.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    let (x_lo, x_hi) = if points.is_empty() {
        (0.0, 1.0)
    } else {
        // From 0: the settings' times differ by a few per cent, which a zoomed axis would
        // make look like a trade-off.
        let _ = x_lo;
        (0.0, 1.15 * x_hi.max(1e-3))
    };
    // Whole decades: plotters labels a log axis at its decades and their 1–9 steps, so a
    // range that starts just above a decade (1.01 %) would leave the points unlabelled.
    let (y_lo, y_hi) = if points.is_empty() {
        (0.1, 10.0)
    } else {
        let lo = 10f64.powf((y_lo / 1.6).log10().floor());
        let hi = 10f64.powf((y_hi * 1.6).log10().ceil());
        (lo, hi.max(10.0 * lo))
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 24))
        .margin(24)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(x_lo..x_hi, (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .y_labels(24)
        .x_desc("frame time at 1280×720, camera moving, mean over the views (ms)")
        .y_desc("RMS relative luminance error, sky, reference noise removed (%)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;
    let front: Vec<(f64, f64)> = pareto_front(summaries)
        .into_iter()
        .map(|i| points[i])
        .collect();
    chart
        .draw_series(LineSeries::new(front.clone(), RED.stroke_width(2)))?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], RED.stroke_width(2)));
    chart.draw_series(
        front
            .iter()
            .map(|&p| Circle::new(p, 9, RED.stroke_width(2))),
    )?;
    chart
        .draw_series(points.iter().map(|&p| Circle::new(p, 5, BLUE.filled())))?
        .label("setting")
        .legend(|(x, y)| Circle::new((x + 12, y), 5, BLUE.filled()));
    let front_set = pareto_front(summaries);
    let labels = place_labels(
        summaries
            .iter()
            .zip(&points)
            .enumerate()
            .map(|(i, (s, p))| {
                let text = if s.setting == super::DEFAULT_SETTING {
                    format!("{} (viewer)", s.setting)
                } else {
                    s.setting.clone()
                };
                let must = front_set.contains(&i) || s.setting == super::DEFAULT_SETTING;
                (text, chart.backend_coord(p), must)
            })
            .collect(),
        {
            let (xs, ys) = chart.plotting_area().get_pixel_range();
            (xs.start, ys.start, xs.end, ys.end)
        },
    );
    for label in labels {
        if label.leader {
            root.draw(&PathElement::new(
                vec![label.point, label.anchor],
                BLACK.mix(0.5).stroke_width(1),
            ))?;
        }
        root.draw(&Text::new(
            label.text,
            label.corner,
            ("sans-serif", LABEL_FONT),
        ))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Label text height in pixels.
const LABEL_FONT: u32 = 15;
/// A generous mean advance of the labels' characters (DejaVu Sans), as a fraction of
/// [`LABEL_FONT`].
const LABEL_CHAR_WIDTH: f64 = 0.6;

/// A placed label: its text, top-left corner, the point it names, where a leader line from
/// the point ends (`leader` if it is drawn).
struct Label {
    text: String,
    corner: (i32, i32),
    point: (i32, i32),
    anchor: (i32, i32),
    leader: bool,
}

/// Rings of places a label may take around its point.
const LABEL_RINGS: i32 = 8;

/// Places `(text, point, must)` labels (pixel coordinates) inside the plotting area
/// `(x0, y0, x1, y1)` without overlap: the `must` ones first, each at the first free place of a
/// ring of offsets around its point (right, left, above, below and the four diagonals, then
/// the same 2 to [`LABEL_RINGS`] times as far, with a leader line); a label with no free place
/// is placed anyway if `must` (at its first place), else left out.
fn place_labels(
    items: Vec<(String, (i32, i32), bool)>,
    (x0, y0, x1, y1): (i32, i32, i32, i32),
) -> Vec<Label> {
    let text_size = |t: &str| {
        (
            (t.chars().count() as f64 * LABEL_CHAR_WIDTH * LABEL_FONT as f64) as i32 + 4,
            LABEL_FONT as i32 + 4,
        )
    };
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| !items[i].2);
    let mut taken: Vec<(i32, i32, i32, i32)> = items
        .iter()
        .map(|(_, (x, y), _)| (x - 6, y - 6, x + 6, y + 6))
        .collect();
    let mut labels = Vec::new();
    for i in order {
        let (text, (px, py), must) = (&items[i].0, items[i].1, items[i].2);
        let (tw, th) = text_size(text);
        let mut first = None;
        let mut placed = None;
        for ring in 1..=LABEL_RINGS {
            let d = 10 * ring;
            let candidates = [
                (px + d, py - th / 2),
                (px - d - tw, py - th / 2),
                (px - tw / 2, py - d - th),
                (px - tw / 2, py + d),
                (px + d, py - d - th),
                (px + d, py + d),
                (px - d - tw, py - d - th),
                (px - d - tw, py + d),
            ];
            for (x, y) in candidates {
                let rect = (x, y, x + tw, y + th);
                let inside = x >= x0 && y >= y0 && x + tw <= x1 && y + th <= y1;
                if !inside {
                    continue;
                }
                first.get_or_insert((rect, ring));
                let free = taken
                    .iter()
                    .all(|t| rect.2 <= t.0 || t.2 <= rect.0 || rect.3 <= t.1 || t.3 <= rect.1);
                if free {
                    placed = Some((rect, ring));
                    break;
                }
            }
            if placed.is_some() {
                break;
            }
        }
        let Some((rect, ring)) = placed.or(if must { first } else { None }) else {
            continue;
        };
        taken.push(rect);
        let anchor = (px.clamp(rect.0, rect.2), py.clamp(rect.1, rect.3));
        labels.push(Label {
            text: text.clone(),
            corner: (rect.0 + 2, rect.1 + 2),
            point: (px, py),
            anchor,
            leader: ring > 1,
        });
    }
    labels
}

/// Draws the plot and writes it to `path` as PNG.
pub fn write_png(summaries: &[Summary], title: &str, path: &Path) -> Result<(), String> {
    let buffer = draw(summaries, title)?;
    let (w, h) = PLOT_SIZE;
    image::save_buffer(path, &buffer, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Crowded points: every label that is placed overlaps no other, and the must-have ones
    /// are all placed.
    #[test]
    fn labels_do_not_overlap() {
        let items: Vec<(String, (i32, i32), bool)> = (0..30)
            .map(|i| {
                (
                    format!("setting-{i}"),
                    (400 + 3 * i, 300 + 2 * i),
                    i % 7 == 0,
                )
            })
            .collect();
        let labels = place_labels(items, (0, 0, 1100, 700));
        let rects: Vec<(i32, i32, i32, i32)> = labels
            .iter()
            .map(|l| {
                let w = (l.text.len() as f64 * LABEL_CHAR_WIDTH * LABEL_FONT as f64) as i32;
                (
                    l.corner.0,
                    l.corner.1,
                    l.corner.0 + w,
                    l.corner.1 + LABEL_FONT as i32,
                )
            })
            .collect();
        for (i, a) in rects.iter().enumerate() {
            for b in &rects[i + 1..] {
                let apart = a.2 <= b.0 || b.2 <= a.0 || a.3 <= b.1 || b.3 <= a.1;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
        }
        for i in (0..30).step_by(7) {
            let name = format!("setting-{i}");
            assert!(labels.iter().any(|l| l.text == name), "{name} not placed");
        }
    }

    #[test]
    fn plot_draws_points_and_text() {
        let s = |name: &str, ms: f64, rel: f64| Summary {
            setting: name.into(),
            frame_ms_realtime: ms,
            frame_ms_turn_realtime: ms,
            min_psnr_db: 40.0,
            min_psnr_view: "v".into(),
            mean_rel_err: rel,
            mean_rms_denoised: rel,
            max_mean_de2000: 1.0,
        };
        let buffer = draw(&[s("default", 1.0, 0.01), s("f32", 1.2, 0.005)], "test").unwrap();
        let (w, h) = PLOT_SIZE;
        assert_eq!(buffer.len(), (w * h * 3) as usize);
        let blue = buffer
            .chunks_exact(3)
            .filter(|p| p[2] > 200 && p[0] < 60 && p[1] < 60)
            .count();
        let red = buffer
            .chunks_exact(3)
            .filter(|p| p[0] > 200 && p[1] < 60 && p[2] < 60)
            .count();
        let dark = buffer
            .chunks_exact(3)
            .filter(|p| p[0] < 80 && p[1] < 80 && p[2] < 80)
            .count();
        assert!(blue > 50, "points drawn: {blue}");
        assert!(red > 50, "front drawn: {red}");
        assert!(dark > 2000, "axes and text drawn: {dark}");
    }
}
