//! The TOML scene file: an `[atmosphere]` table holding every field of [`Atmosphere`].
//! `skyscatter atmosphere NAME` prints a preset in this format.

use super::{Atmosphere, AtmosphereError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Largest scene file read, bytes (a scene is a few kB; this bounds memory on bad input).
pub const MAX_SCENE_FILE_BYTES: u64 = 4 << 20;

/// Longest TOML error message kept, characters. The parser quotes the offending line, and a
/// scene squeezed onto one line (a 4 MB one, say) would otherwise be quoted whole.
pub const MAX_TOML_ERROR_CHARS: usize = 2000;

/// `text` cut to at most `max` characters (plus an ellipsis if it was cut).
fn shorten(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        Some((end, _)) => format!("{}…", &text[..end]),
        None => text.to_string(),
    }
}

/// What a scene file describes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub atmosphere: Atmosphere,
}

impl Scene {
    /// Parses and validates a scene from TOML text.
    pub fn from_toml(text: &str) -> Result<Scene, AtmosphereError> {
        let scene: Scene = toml::from_str(text)
            .map_err(|e| AtmosphereError::Toml(shorten(&e.to_string(), MAX_TOML_ERROR_CHARS)))?;
        scene.atmosphere.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, AtmosphereError> {
        let io = |reason: String| AtmosphereError::Io {
            path: path.display().to_string(),
            reason,
        };
        let len = std::fs::metadata(path)
            .map_err(|e| io(e.to_string()))?
            .len();
        if len > MAX_SCENE_FILE_BYTES {
            return Err(io(format!(
                "{len} bytes is larger than the {MAX_SCENE_FILE_BYTES}-byte limit for a scene"
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        Scene::from_toml(&text)
    }

    /// The scene as TOML text.
    pub fn to_toml(&self) -> String {
        // Serialising plain data (strings, floats, arrays) cannot fail.
        toml::to_string(self).unwrap_or_default()
    }
}

/// An atmosphere from a preset name or, if `name_or_path` ends in `.toml`, a scene file.
pub fn atmosphere_from_arg(name_or_path: &str) -> Result<Atmosphere, AtmosphereError> {
    if name_or_path.ends_with(".toml") {
        Ok(Scene::load(Path::new(name_or_path))?.atmosphere)
    } else {
        Atmosphere::preset(name_or_path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::presets::PRESET_NAMES;

    #[test]
    fn presets_round_trip_through_toml_exactly() {
        for name in PRESET_NAMES {
            let scene = Scene {
                atmosphere: Atmosphere::preset(name).unwrap(),
            };
            let text = scene.to_toml();
            assert!(text.contains("bottom_radius_km"), "{text}");
            assert!(text.contains("top_radius_km"));
            assert_eq!(Scene::from_toml(&text).unwrap(), scene);
        }
    }

    #[test]
    fn bad_scene_text_is_an_error() {
        assert!(matches!(
            Scene::from_toml("[atmosphere]\nname = 3"),
            Err(AtmosphereError::Toml(_))
        ));
        let mut text = Scene {
            atmosphere: Atmosphere::preset("earth").unwrap(),
        }
        .to_toml();
        text = text.replace("top_radius_km = 6420.0", "top_radius_km = 6000.0");
        assert!(matches!(
            Scene::from_toml(&text),
            Err(AtmosphereError::RadiiOrder { .. })
        ));
        assert!(matches!(
            Scene::load(Path::new("/nonexistent/scene.toml")),
            Err(AtmosphereError::Io { .. })
        ));
    }

    #[test]
    fn errors_on_huge_lines_stay_short() {
        // Issue 5: the parser quotes the offending line; a 1 MB line made a 1 MB message.
        let text = format!("a = {}", "[".repeat(1 << 20));
        let raw = toml::from_str::<Scene>(&text).unwrap_err().to_string();
        assert!(
            raw.len() > 1 << 20,
            "the parser quotes the line: {}",
            raw.len()
        );
        let message = Scene::from_toml(&text).unwrap_err().to_string();
        assert!(message.contains("TOML parse error"), "{message}");
        assert!(
            message.chars().count() <= MAX_TOML_ERROR_CHARS + 40,
            "{}",
            message.len()
        );
        assert_eq!(shorten("abcdef", 3), "abc…");
        assert_eq!(shorten("héé", 3), "héé");
    }
}
