//! The viewer's automatic exposure (`X`): the exposure follows the log-average luminance of
//! the frame on screen, adapting with a time constant of [`ADAPTATION_TIME_S`] (most of the
//! way in about half a second, as eyes and cameras do).
//!
//! The luminance is read back from a sparse grid of the displayed pixels by inverting the
//! display transform (sRGB code → display-linear `t` → the tone curve's inverse → scene value
//! `v_c = L_c · exposure · white_balance_c`), so that no linear frame is kept: the scene
//! luminance at a pixel is `Y = Σ_c w_c v_c / exposure` (Rec. 709 weights `w`), and the
//! exposure that puts the log-average `Ȳ = exp(mean ln Y)` at the display's middle grey is
//! `exposure = KEY / Ȳ`. Clipped and black pixels are read as the brightest and darkest values
//! the codes can stand for, so a frame that is all white or all black still pulls the
//! exposure the right way, frame after frame, until it is readable; black pixels count only
//! in a frame without any other (the space around a planet is black at every exposure).

use skyscatter::render::tonemap::{srgb_to_linear, ToneCurve, ToneMapping, REC709_LUMINANCE};

/// Scene value `v` the log-average luminance is put at: the display-linear 0.18 of the
/// exponential curve (`−ln(1 − 0.18)`), middle grey.
pub const KEY: f64 = 0.198;

/// Time constant of the adaptation (s): after 0.5 s, 95 % of a step in log exposure is done.
pub const ADAPTATION_TIME_S: f64 = 0.5 / 3.0;

/// Pixels sampled per frame along x and along y.
const GRID: (usize, usize) = (48, 27);

/// Relative change of the exposure below which it is left alone (no new frame for it).
const DEAD_BAND: f64 = 0.01;

/// The exposure range, as the manual `+` / `-` keys clamp it.
pub const EXPOSURE_RANGE: (f32, f32) = (1e-6, 1e9);

/// Automatic exposure: on or off, its compensation, and the exposure the last frame asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoExposure {
    pub enabled: bool,
    /// Factor on [`KEY`] (`+` / `-` change it while the exposure is automatic).
    pub compensation: f64,
    /// Exposure measured from the last frame before compensation (`KEY / Ȳ`), if any.
    target: Option<f64>,
}

impl Default for AutoExposure {
    fn default() -> Self {
        AutoExposure {
            enabled: false,
            compensation: 1.0,
            target: None,
        }
    }
}

impl AutoExposure {
    /// Multiplies the compensation by `factor` (within 1/1000 to 1000).
    pub fn compensate(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.compensation = (self.compensation * factor).clamp(1e-3, 1e3);
        }
    }

    /// Turns it on or off (on: measured afresh from the next frame).
    pub fn toggle(&mut self) {
        self.enabled = !self.enabled;
        self.target = None;
    }

    /// Measures the frame `pixels` (0x00RRGGBB, `width` × `height`) displayed with `tone`.
    pub fn measure(&mut self, pixels: &[u32], width: usize, height: usize, tone: &ToneMapping) {
        if !self.enabled {
            return;
        }
        self.target = log_average_luminance(pixels, width, height, tone).map(|y| KEY / y);
    }

    /// The exposure after `dt_s` seconds of adapting from `exposure` toward the last frame's
    /// target times the compensation, `ln e ← ln e + (ln target − ln e)(1 − e^{−dt/τ})`;
    /// `exposure` itself when off, unmeasured, or within [`DEAD_BAND`] of the target.
    pub fn adapt(&self, exposure: f32, dt_s: f64) -> f32 {
        let Some(target) = self.target.filter(|_| self.enabled) else {
            return exposure;
        };
        let (lo, hi) = EXPOSURE_RANGE;
        let target = (target * self.compensation).clamp(f64::from(lo), f64::from(hi));
        let current = f64::from(exposure.clamp(lo, hi));
        let step = (target / current).ln();
        if step.abs() < DEAD_BAND {
            return exposure;
        }
        let blend = 1.0 - (-dt_s.max(0.0) / ADAPTATION_TIME_S).exp();
        let next = current * (step * blend).exp();
        // A step too small to pass the dead band next frame lands on the target at once.
        let next = if (target / next).ln().abs() < DEAD_BAND {
            target
        } else {
            next
        };
        (next as f32).clamp(lo, hi)
    }

    /// `exposure 12.50 (auto)`, `exposure 12.50 (auto x1.56)` or `exposure 12.50 (manual)`.
    pub fn label(&self, exposure: f32) -> String {
        match (self.enabled, self.compensation) {
            (false, _) => format!("exposure {exposure:.3} (manual)"),
            (true, c) if (c - 1.0).abs() < 1e-9 => format!("exposure {exposure:.3} (auto)"),
            (true, c) => format!("exposure {exposure:.3} (auto x{c:.2})"),
        }
    }
}

/// The tone curve's inverse `v = curve⁻¹(t)` for display-linear `t` in `[0, 1)`:
/// exponential `−ln(1 − t)`; ACES fit, the positive root of
/// `(2.51 − 2.43 t) v² + (0.03 − 0.59 t) v − 0.14 t = 0`; clamp `t`.
pub fn inverse_curve(curve: ToneCurve, t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0 - 1e-6);
    match curve {
        ToneCurve::Exponential => -(-t).ln_1p(),
        ToneCurve::AcesFitted => {
            let (a, b, c) = (2.51 - 2.43 * t, 0.03 - 0.59 * t, -0.14 * t);
            (-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a)
        }
        ToneCurve::Clamp => t,
    }
}

/// The scene value (`v`, before the curve) an 8-bit sRGB `code` stands for; codes 0 and 255
/// are read as half a code inside the range (the darkest and brightest values they can hold).
fn scene_value(curve: ToneCurve, code: u32) -> f64 {
    let code = (code as f64).clamp(0.5, 254.5) / 255.0;
    inverse_curve(curve, f64::from(srgb_to_linear(code as f32)))
}

/// Log-average scene luminance `exp(mean ln Y)` of a frame displayed with `tone`, read at a
/// [`GRID`] of its pixels (in the units of the linear frame; `None` for an empty frame or an
/// exposure of 0).
pub fn log_average_luminance(
    pixels: &[u32],
    width: usize,
    height: usize,
    tone: &ToneMapping,
) -> Option<f64> {
    let exposure = f64::from(tone.exposure);
    if width == 0
        || height == 0
        || pixels.len() < width * height
        || exposure.is_nan()
        || exposure <= 0.0
    {
        return None;
    }
    // One table per code value: 256 inversions instead of one per sampled channel.
    let mut values = [0.0f64; 256];
    for (code, v) in values.iter_mut().enumerate() {
        *v = scene_value(tone.curve, code as u32);
    }
    let (gx, gy) = (GRID.0.min(width), GRID.1.min(height));
    // Sums of ln Y over the pixels that are not black, and over the black ones.
    let (mut lit, mut black) = ((0.0, 0usize), (0.0, 0usize));
    for j in 0..gy {
        let y = (2 * j + 1) * height / (2 * gy);
        for i in 0..gx {
            let x = (2 * i + 1) * width / (2 * gx);
            let p = pixels[y * width + x] & 0x00ff_ffff;
            let codes = [(p >> 16) & 0xff, (p >> 8) & 0xff, p & 0xff];
            let mut luminance = 0.0;
            for c in 0..3 {
                let wb = f64::from(tone.white_balance[c]);
                if wb > 0.0 && wb.is_finite() {
                    luminance += f64::from(REC709_LUMINANCE[c]) * values[codes[c] as usize] / wb;
                }
            }
            if luminance > 0.0 {
                let sums = if p == 0 { &mut black } else { &mut lit };
                sums.0 += (luminance / exposure).ln();
                sums.1 += 1;
            }
        }
    }
    // Black pixels are empty space (or too dark to tell): they count only when nothing else
    // is lit, so that space around a planet does not drive the exposure to its limit.
    let (sum_ln, n) = if lit.1 > 0 { lit } else { black };
    (n > 0).then(|| (sum_ln / n as f64).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyscatter::render::tonemap::encode_rgb_to_u32;

    /// A frame of linear grey `level` everywhere, displayed with `tone`.
    fn grey_frame(level: f32, tone: &ToneMapping) -> Vec<u32> {
        let (w, h) = (96, 54);
        let linear = vec![level; w * h * 3];
        let mut out = vec![0u32; w * h];
        encode_rgb_to_u32(&linear, &mut out, tone);
        out
    }

    #[test]
    fn inverse_curve_inverts_every_curve() {
        for curve in ToneCurve::ALL {
            for v in [0.001f32, 0.05, 0.2, 0.7, 1.5] {
                if curve == ToneCurve::Clamp && v > 1.0 {
                    continue;
                }
                let t = curve.apply(v);
                let back = inverse_curve(curve, f64::from(t));
                assert!(
                    (back - f64::from(v)).abs() < 1e-4 * (1.0 + f64::from(v)),
                    "{curve}: {v} -> {t} -> {back}"
                );
            }
        }
    }

    /// The luminance read back from the display is the frame's, whatever the exposure it is
    /// shown with, while the codes are neither black nor white.
    #[test]
    fn log_average_reads_the_linear_luminance_back() {
        for exposure in [0.5f32, 2.0, 8.0] {
            let tone = ToneMapping {
                exposure,
                ..ToneMapping::default()
            };
            let y = log_average_luminance(&grey_frame(0.1, &tone), 96, 54, &tone).unwrap();
            assert!((y / 0.1 - 1.0).abs() < 0.03, "exposure {exposure}: {y}");
        }
    }

    /// From a frame far too dark or far too bright, adapting frame after frame reaches the
    /// exposure that puts the frame at middle grey: most of the way in half a second.
    #[test]
    fn adaptation_converges_from_black_and_from_white() {
        let level = 0.05f32;
        let want = KEY / f64::from(level);
        for start in [1e-4f32, 1e4] {
            let mut auto = AutoExposure::default();
            auto.toggle();
            let mut exposure = start;
            let dt = 1.0 / 60.0;
            let mut after_half_second = 0.0;
            for frame in 0..600 {
                let tone = ToneMapping {
                    exposure,
                    ..ToneMapping::default()
                };
                auto.measure(&grey_frame(level, &tone), 96, 54, &tone);
                exposure = auto.adapt(exposure, dt);
                assert!(exposure.is_finite() && exposure > 0.0);
                if frame == 30 {
                    after_half_second = exposure;
                }
            }
            let err = (f64::from(exposure) / want).ln().abs();
            assert!(err < 0.03, "from {start}: {exposure}, want {want}");
            // From a readable frame (not all black or white) half a second does most of it.
            if start > 1.0 {
                let left = (f64::from(after_half_second) / want).ln().abs();
                assert!(
                    left < 0.5 * (f64::from(start) / want).ln().abs(),
                    "{after_half_second}"
                );
            }
        }
    }

    /// Black space beside a lit planet does not pull the exposure up.
    #[test]
    fn black_pixels_count_only_in_a_black_frame() {
        let tone = ToneMapping::default();
        let mut frame = grey_frame(0.1, &tone);
        let lit = log_average_luminance(&frame, 96, 54, &tone).unwrap();
        for p in frame.iter_mut().take(96 * 40) {
            *p = 0;
        }
        let part = log_average_luminance(&frame, 96, 54, &tone).unwrap();
        assert!((part / lit - 1.0).abs() < 1e-9, "{part} vs {lit}");
        let black = log_average_luminance(&vec![0; 96 * 54], 96, 54, &tone).unwrap();
        assert!(black > 0.0 && black < 1e-3 * lit, "{black}");
    }

    #[test]
    fn off_or_unmeasured_leaves_the_exposure() {
        let mut auto = AutoExposure::default();
        assert_eq!(auto.adapt(3.0, 0.1), 3.0);
        auto.toggle();
        assert_eq!(auto.adapt(3.0, 0.1), 3.0);
        let tone = ToneMapping::default();
        auto.measure(&[], 0, 0, &tone);
        assert_eq!(auto.adapt(3.0, 0.1), 3.0);
        assert_eq!(auto.label(3.0), "exposure 3.000 (auto)");
        auto.toggle();
        assert_eq!(auto.label(3.0), "exposure 3.000 (manual)");
    }
}
