//! `error_vs_time.png`: one point per setting — mean frame time over the views at the viewer's
//! 1280×720 (x, ms, axis from 0) against
//! the mean over the views of the RMS relative luminance error on sky pixels with the
//! reference's noise removed (y, %, log scale) — with the Pareto front drawn through the undominated settings. Drawn with
//! `plotters` into an RGB buffer (text in the bundled DejaVu Sans) and written as PNG.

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
        .x_desc("frame time at 1280×720, mean over the views (ms)")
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
    chart.draw_series(summaries.iter().zip(&points).map(|(s, &p)| {
        let label = if s.setting == super::DEFAULT_SETTING {
            format!("{} (viewer)", s.setting)
        } else {
            s.setting.clone()
        };
        Text::new(label, p, ("sans-serif", 15)).into_dyn()
    }))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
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

    #[test]
    fn plot_draws_points_and_text() {
        let s = |name: &str, ms: f64, rel: f64| Summary {
            setting: name.into(),
            frame_ms: ms,
            frame_ms_realtime: ms,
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
