//! `--setting NAME`: a setting of the report ([`skyscatter::report::settings_grid`]) by name
//! for `view`, `render` and `bench` — its tables and its frame method — and the scene and
//! tables it shows.

use super::{tables_arg, Failure, TableArgs};
use skyscatter::atmosphere::BandAtmosphere;
use skyscatter::render::method::FrameMethod;
use skyscatter::render::shade::Scene;
use skyscatter::report::{setting_named, setting_names, RgbColour, Setting};
use skyscatter::spectral::SpectralMode;
use skyscatter::tables::{Precision, TableSet};

/// The report setting named `name`, or the list of names.
pub fn parse_setting(name: &str) -> Result<Setting, String> {
    setting_named(name.trim()).ok_or_else(|| {
        format!(
            "unknown setting '{name}' (known: {})",
            setting_names().join(", ")
        )
    })
}

/// `--setting NAME` (the option of `view`, `render`; `bench` takes a list).
#[derive(clap::Args, Clone, Debug)]
pub struct SettingArgs {
    /// A setting of the report by name: its tables and how its frames are shaded. The quick
    /// grid: default, f32, scale-0.5, scale-2, orders-1, orders-2, orders-auto, density-midpoint,
    /// luminance-15,
    /// rgb-global-matrix, rgb-diagonal, table-512, table-256, table-128, table-64, half-rate,
    /// quarter-rate, eighth-rate, table-256-quarter-rate, table-128-quarter-rate,
    /// table-64-quarter-rate, table-256-eighth-rate, table-128-eighth-rate,
    /// table-64-eighth-rate, hillaire, hillaire-quarter-rate, hillaire-steps-16, hillaire-table-512; the full grid adds scale-S-PRECISION-orders-N-MODE (e.g. scale-2-f32-orders-auto-rgb).
    /// Replaces --orders, --precision, --size-scale, --density-rule, --bands, --luminance and
    /// --tables.
    #[arg(
        long,
        value_parser = parse_setting,
        conflicts_with_all = ["orders", "precision", "size_scale", "density_rule", "bands", "luminance", "tables"]
    )]
    pub setting: Option<Setting>,
}

/// The setting that `tables` describe without `--setting`: their tables, shaded per pixel
/// with the colour matrices per sun elevation (the viewer's frames).
pub fn setting_of(tables: &TableArgs) -> Result<Setting, Failure> {
    Ok(Setting {
        name: "custom".to_string(),
        size_scale: tables.size_scale,
        precision: tables.precision,
        orders: tables.orders,
        density: tables.density_rule,
        mode: tables_arg::mode(tables)?,
        rgb_colour: RgbColour::PerSunElevation,
        frame: FrameMethod::PER_PIXEL,
    })
}

/// The table arguments of `setting` over `atmosphere`, its tables at `precision`.
pub fn table_args(atmosphere: &str, setting: &Setting, precision: Precision) -> TableArgs {
    TableArgs {
        atmosphere: atmosphere.to_string(),
        orders: setting.orders,
        precision,
        size_scale: setting.size_scale,
        density_rule: setting.density,
        tables: None,
        bands: match setting.mode {
            SpectralMode::Luminance(n) | SpectralMode::Bands(n) => Some(n),
            SpectralMode::Rgb => None,
        },
        luminance: matches!(setting.mode, SpectralMode::Luminance(_)),
    }
}

/// The table arguments and the setting a command runs with: `--setting` over the command's
/// `--atmosphere`, or the command's own table arguments shaded per pixel.
pub fn resolve(
    tables: &TableArgs,
    setting: &Option<Setting>,
) -> Result<(TableArgs, Setting), Failure> {
    match setting {
        Some(s) => Ok((table_args(&tables.atmosphere, s, s.precision), s.clone())),
        None => Ok((tables.clone(), setting_of(tables)?)),
    }
}

/// The scene `setting` shows `tables` with ([`tables_arg::display_scene`], then the setting's
/// colour: the matrices per sun elevation, the one global matrix, or none).
pub fn setting_scene<'a>(
    targs: &TableArgs,
    tables: &'a TableSet,
    shading: &'a BandAtmosphere,
    setting: &Setting,
) -> Result<Scene<'a>, Failure> {
    let scene = tables_arg::display_scene(targs, tables, shading)?;
    Ok(with_setting_colour(scene, setting))
}

/// `scene` (with the display's colour matrices) shown in `setting`'s colour: the matrices
/// per sun elevation, the one global matrix, or none.
pub fn with_setting_colour<'a>(mut scene: Scene<'a>, setting: &Setting) -> Scene<'a> {
    match setting.rgb_colour {
        RgbColour::PerSunElevation => {}
        RgbColour::Global => {
            // The global fit the per-sun-elevation matrices already hold.
            if let Some(global) = scene.colour_matrices.as_ref().map(|m| m.global) {
                scene = scene.with_colour_matrix(global);
            }
        }
        RgbColour::Diagonal => scene.colour_matrices = None,
    }
    scene
}

/// Whether two settings have the same tables (and so can share one loaded table set).
pub fn same_tables(a: &Setting, b: &Setting) -> bool {
    (a.size_scale, a.precision, a.orders, a.density, a.mode)
        == (b.size_scale, b.precision, b.orders, b.density, b.mode)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Args;

    /// `--density-rule`'s default is the library's rule, and `density-midpoint` names
    /// Bruneton's rule of the same cost.
    #[test]
    fn the_density_rule_defaults_to_the_librarys() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            tables: TableArgs,
        }
        let cli = Cli::try_parse_from(["skyscatter"]).unwrap();
        assert_eq!(
            cli.tables.density_rule,
            skyscatter::integrate::DENSITY_QUADRATURE
        );
        assert_eq!(cli.tables.density_rule.to_string(), "split-4-12-32");
        let midpoint = skyscatter::report::setting_named("density-midpoint").unwrap();
        assert_eq!(midpoint.density.to_string(), "midpoint-16");
        assert_eq!(midpoint.density.len(), cli.tables.density_rule.len());
        assert!(!same_tables(&midpoint, &Setting::viewer_default()));
    }

    /// `--setting`'s help names every setting of the quick grid.
    #[test]
    fn help_names_every_quick_setting() {
        let command = SettingArgs::augment_args(clap::Command::new("skyscatter"));
        let help = command
            .get_arguments()
            .find(|a| a.get_id() == "setting")
            .and_then(|a| a.get_help())
            .map(|h| h.to_string())
            .unwrap_or_default();
        let listed: Vec<&str> = help
            .split([',', ';', ':', ' '])
            .map(|w| w.trim_end_matches('.'))
            .collect();
        for setting in skyscatter::report::settings_grid(true) {
            assert!(
                listed.contains(&setting.name.as_str()),
                "{} is missing from: {help}",
                setting.name
            );
        }
    }
}
