//! The `--view` (a named view) and `--size` (WIDTHxHEIGHT) arguments, parsed and checked the
//! same way by every subcommand.

use super::Failure;
use skyscatter::render::camera::{named_view, named_view_exposure, View, NAMED_VIEWS};
use skyscatter::render::output::MAX_IMAGE_SIDE;

/// `--view` and `--size` of the subcommands that show one named view (`render`, `view`).
#[derive(clap::Args, Clone, Debug)]
pub struct ViewSizeArgs {
    /// Named view: ground-noon, ground-sunset, twilight, airliner, low-orbit, space, far-space
    /// (the viewer starts there).
    #[arg(long, default_value = "ground-noon")]
    pub view: String,
    /// Image size, WIDTHxHEIGHT (the viewer's window starts at this size and is resizable).
    #[arg(long, default_value = "1280x720")]
    pub size: String,
}

impl ViewSizeArgs {
    /// The named view, or an input error listing the known names.
    pub fn named_view(&self) -> Result<View, Failure> {
        named_view_arg(&self.view)
    }

    /// The named view's own exposure (see [`named_view_exposure`]).
    pub fn view_exposure(&self) -> f32 {
        named_view_exposure(&self.view)
    }

    /// `--size` as (width, height) pixels, checked (see [`parse_size`]).
    pub fn size(&self) -> Result<(usize, usize), Failure> {
        parse_size(&self.size)
    }
}

/// The named view called `name`, or an input error listing the known names.
pub fn named_view_arg(name: &str) -> Result<View, Failure> {
    named_view(name).ok_or_else(|| {
        let names: Vec<&str> = NAMED_VIEWS.iter().map(|(n, _)| *n).collect();
        Failure::input(format!(
            "unknown view '{name}' (known: {})",
            names.join(", ")
        ))
    })
}

/// `WIDTHxHEIGHT` (or `WIDTHXHEIGHT`; white space around either number is ignored) as
/// (width, height) pixels, each 1 to [`MAX_IMAGE_SIDE`]; an input error otherwise.
pub fn parse_size(s: &str) -> Result<(usize, usize), Failure> {
    let bad = || {
        Failure::input(format!(
            "--size must be WIDTHxHEIGHT (e.g. 1280x720), got '{s}'"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Failure::input(format!(
            "--size {w}x{h}: each side must be 1 to {MAX_IMAGE_SIDE} pixels"
        )));
    }
    Ok((w, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The size, or the error message.
    fn size(s: &str) -> Result<(usize, usize), String> {
        parse_size(s).map_err(|f| {
            assert_eq!(f.code, 2, "{s:?}: an input error");
            f.message
        })
    }

    #[test]
    fn sizes_parse_with_either_x_and_surrounding_white_space() {
        assert_eq!(size("320x180"), Ok((320, 180)));
        assert_eq!(size("320X180"), Ok((320, 180)));
        assert_eq!(size(" 320 x 180 "), Ok((320, 180)));
        assert_eq!(size("1x1"), Ok((1, 1)));
        let side = MAX_IMAGE_SIDE;
        assert_eq!(size(&format!("{side}x{side}")), Ok((side, side)));
    }

    #[test]
    fn bad_sizes_are_input_errors_naming_the_problem() {
        for s in [
            "big", "12", "", "x", "-5x3", "1.5x2", "NaNxNaN", "3x4x5", "1 2x3",
        ] {
            let message = size(s).unwrap_err();
            assert!(
                message.contains("--size must be WIDTHxHEIGHT"),
                "{s:?}: {message}"
            );
            assert!(message.contains(&format!("got '{s}'")), "{s:?}: {message}");
        }
        for s in ["0x10", "10x0", &format!("{}x8", MAX_IMAGE_SIDE + 1)] {
            let message = size(s).unwrap_err();
            assert!(
                message.contains("each side must be 1 to"),
                "{s:?}: {message}"
            );
        }
    }

    #[test]
    fn unknown_views_list_the_known_names() {
        assert!(named_view_arg("twilight").is_ok());
        let Err(f) = named_view_arg("nowhere") else {
            panic!("'nowhere' is not a view");
        };
        assert_eq!(f.code, 2);
        assert!(
            f.message
                .starts_with("unknown view 'nowhere' (known: ground-noon, "),
            "{}",
            f.message
        );
    }
}
