//! Tests of the precomputation against the plain integrators of [`crate::integrate`], at
//! reduced table sizes so they run in seconds.

use super::*;
use crate::atmosphere::Atmosphere;
use crate::integrate::{
    indirect_irradiance, multiple_scattering, scattering_density, single_scattering,
};

fn small_sizes() -> TableSizes {
    TableSizes::default().scaled(0.5)
}

fn rel(a: DVec3, b: DVec3) -> f64 {
    let scale = a.abs().max(b.abs()).max_element().max(1e-30);
    (a - b).abs().max_element() / scale
}

/// Some texels of every region: ground and sky halves of mu, low and high r and mu_s.
fn sample_texels(sizes: &TableSizes) -> Vec<(usize, usize, usize, usize)> {
    let mut v = Vec::new();
    for i_r in [0, sizes.scattering_r / 3, sizes.scattering_r - 1] {
        for i_mu in [
            0,
            sizes.scattering_mu / 2 - 1,
            sizes.scattering_mu / 2,
            sizes.scattering_mu - 1,
            5,
        ] {
            for i_mu_s in [0, sizes.scattering_mu_s / 2, sizes.scattering_mu_s - 1] {
                for i_nu in [0, sizes.scattering_nu / 2, sizes.scattering_nu - 1] {
                    v.push((i_r, i_mu, i_mu_s, i_nu));
                }
            }
        }
    }
    v
}

struct Stages {
    atm: BandAtmosphere,
    sizes: TableSizes,
    transmittance: TransmittanceTable,
    direct_irradiance: Table2,
    rayleigh: Table4<f32>,
    mie: Table4<f32>,
}

impl Stages {
    fn lut(&self) -> TransmittanceLookup<'_> {
        TransmittanceLookup {
            shell: Shell::of(&self.atm),
            sizes: self.sizes,
            table: &self.transmittance,
        }
    }

    /// The delta tables after single scattering (no multiple scattering yet: `zero`).
    fn order_1_tables<'a>(&'a self, zero: &'a Table4<f32>) -> DeltaTables<'a> {
        DeltaTables::new(&self.atm, &self.lut(), &self.rayleigh, &self.mie, zero)
    }

    /// The scattering density of order 2 ([`compute_scattering_density`]).
    fn order_2_density(&self, zero: &Table4<f32>) -> Table4<f32> {
        let (lut, irradiance) = (self.lut(), &self.direct_irradiance);
        compute_scattering_density(
            &self.atm,
            &lut,
            integrate::DENSITY_QUADRATURE,
            2,
            &self.rayleigh,
            &self.mie,
            zero,
            irradiance,
        )
    }
}

fn stages() -> Stages {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let sizes = small_sizes();
    let shell = Shell::of(&atm);
    let transmittance = compute_transmittance(&atm, &shell, &sizes);
    let lut = TransmittanceLookup {
        shell,
        sizes,
        table: &transmittance,
    };
    let direct_irradiance = compute_direct_irradiance(&atm, &lut);
    let (rayleigh, mie) = compute_single_scattering(&atm, &lut);
    Stages {
        atm,
        sizes,
        transmittance,
        direct_irradiance,
        rayleigh,
        mie,
    }
}

/// The restructured single-scattering stage equals the plain integrator (same quadrature, so
/// only rounding differs: 1e-5 relative, the f32 storage).
#[test]
fn single_scattering_table_equals_the_plain_integrator() {
    let s = stages();
    let shell = Shell::of(&s.atm);
    let lut = s.lut();
    for (i_r, i_mu, i_mu_s, i_nu) in sample_texels(&s.sizes) {
        let p = mapping::scattering_texel_params(&shell, &s.sizes, i_r, i_mu, i_mu_s, i_nu);
        let (want_r, want_m) =
            single_scattering(&lut, &s.atm, p, bruneton_samples::SINGLE_SCATTERING);
        let k = s.rayleigh.index(i_r, i_mu, i_mu_s, i_nu);
        let (got_r, got_m) = (s.rayleigh.texel_at(k), s.mie.texel_at(k));
        assert!(
            rel(got_r, want_r) < 1e-5,
            "{:?}: {got_r} vs {want_r}",
            (i_r, i_mu, i_mu_s, i_nu)
        );
        assert!(rel(got_m, want_m) < 1e-5, "{got_m} vs {want_m}");
    }
}

/// The gather-once scattering density equals Bruneton's per-texel integral
/// ([`scattering_density`] with table look-ups). The two use the same rule
/// ([`integrate::DENSITY_QUADRATURE`]), but
/// the gather's φ = 0 is the sun's azimuth while the plain integral's is the view's, so they
/// differ by the quadrature error of the sharp Mie lobe: within 3 % for order 2 (where the
/// incoming light has the sun's single-scattering aureole), 1 % in the mean.
#[test]
fn gathered_scattering_density_matches_the_plain_integral() {
    let s = stages();
    let shell = Shell::of(&s.atm);
    let lut = s.lut();
    let zero: Table4<f32> = Table4::zeros(&s.sizes);
    let density = s.order_2_density(&zero);
    let single = s.order_1_tables(&zero);
    let incoming = single.of_order(1);
    let ground_irradiance = |mu_s: f64| {
        let (u, v) = mapping::irradiance_uv(&shell, &s.sizes, s.atm.bottom_radius_km, mu_s);
        s.direct_irradiance.bilinear(u, v)
    };
    let mut worst: f64 = 0.0;
    let mut mean = 0.0;
    let texels = sample_texels(&s.sizes);
    for &(i_r, i_mu, i_mu_s, i_nu) in &texels {
        let p = mapping::scattering_texel_params(&shell, &s.sizes, i_r, i_mu, i_mu_s, i_nu);
        let want = scattering_density(
            &lut,
            &s.atm,
            p,
            &incoming,
            &ground_irradiance,
            integrate::DENSITY_QUADRATURE,
        );
        let got = density.texel_at(density.index(i_r, i_mu, i_mu_s, i_nu));
        let e = rel(got, want);
        worst = worst.max(e);
        mean += e / texels.len() as f64;
    }
    assert!(
        worst < 0.03 && mean < 0.01,
        "worst {worst:e}, mean {mean:e}"
    );
}

/// Multiple scattering and indirect irradiance stages equal the plain integrators fed with
/// the same tables (same quadrature: 1e-5).
#[test]
fn multiple_scattering_and_indirect_irradiance_equal_the_plain_integrators() {
    let s = stages();
    let shell = Shell::of(&s.atm);
    let lut = s.lut();
    let zero: Table4<f32> = Table4::zeros(&s.sizes);
    let density = s.order_2_density(&zero);
    let multiple = compute_multiple_scattering(&s.atm, &lut, &density);
    let density_lookup = |r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool| {
        density.sample(mapping::scattering_coord(
            &shell, &s.sizes, r, mu, mu_s, nu, ground,
        ))
    };
    for (i_r, i_mu, i_mu_s, i_nu) in sample_texels(&s.sizes) {
        let p = mapping::scattering_texel_params(&shell, &s.sizes, i_r, i_mu, i_mu_s, i_nu);
        let want = multiple_scattering(
            &lut,
            &s.atm,
            p,
            &density_lookup,
            bruneton_samples::MULTIPLE_SCATTERING,
        );
        let got = multiple.texel_at(multiple.index(i_r, i_mu, i_mu_s, i_nu));
        assert!(
            rel(got, want) < 1e-5,
            "{:?}: {got} vs {want}",
            (i_r, i_mu, i_mu_s, i_nu)
        );
    }
    let irradiance = compute_indirect_irradiance(&s.atm, &lut, 1, &s.rayleigh, &s.mie, &zero);
    let single = s.order_1_tables(&zero);
    let sky = single.of_order(1);
    for y in 0..s.sizes.irradiance_r {
        for x in 0..s.sizes.irradiance_mu_s {
            let (r, mu_s) = irradiance_texel_params(&shell, &s.sizes, x, y);
            let want = indirect_irradiance(r, mu_s, &sky, bruneton_samples::INDIRECT_IRRADIANCE);
            assert!(rel(irradiance.texel(x, y), want) < 1e-5);
        }
    }
}

/// Every preset precomputes with `auto` orders to finite tables; order contributions fall.
#[test]
fn presets_precompute_to_finite_tables_with_auto_orders() {
    for name in crate::atmosphere::presets::PRESET_NAMES {
        let atm = Atmosphere::preset(name).unwrap().rgb();
        let options = PrecomputeOptions {
            sizes: TableSizes::default().scaled(0.25),
            orders: Orders::Auto {
                tolerance: 1e-2,
                max: 64,
            },
            precision: Precision::F16,
            ..PrecomputeOptions::default()
        };
        let (tables, report) = precompute(&atm, &options, &|_| {}).unwrap();
        assert!(report.orders >= 2, "{name}: {report:?}");
        assert!(
            *report.order_contributions.last().unwrap() < 1e-2,
            "{name}: {:?}",
            report.order_contributions
        );
        assert!(tables
            .irradiance
            .data
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0));
    }
}

#[test]
fn bad_options_are_errors() {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let mut options = PrecomputeOptions {
        orders: Orders::Fixed(0),
        ..Default::default()
    };
    assert_eq!(
        precompute(&atm, &options, &|_| {}).unwrap_err(),
        PrecomputeError::ZeroOrders
    );
    options.orders = Orders::Auto {
        tolerance: f64::NAN,
        max: 4,
    };
    assert!(matches!(
        precompute(&atm, &options, &|_| {}),
        Err(PrecomputeError::Tolerance(_))
    ));
    options.orders = Orders::Fixed(2);
    options.sizes.scattering_mu = 7;
    assert!(matches!(
        precompute(&atm, &options, &|_| {}),
        Err(PrecomputeError::Sizes(_))
    ));
    assert!("0".parse::<Orders>().is_err());
    assert!("x".parse::<Orders>().is_err());
    assert_eq!(
        "auto".parse::<Orders>().unwrap(),
        Orders::Auto {
            tolerance: DEFAULT_ORDER_TOLERANCE,
            max: MAX_ORDERS
        }
    );
}

/// Issue 5: an optically very thick atmosphere (Mie extinction = scattering = 0.01 m⁻¹, a
/// visibility of 400 m, vertical optical depth 12) makes the order-to-order quadrature gain
/// exceed 1 at a quarter of the default sizes (order 4 adds 2.1× order 3); the precomputation says so instead of
/// summing until the tables overflow to infinity.
#[test]
fn diverging_orders_are_an_error_not_infinite_tables() {
    let mut a = Atmosphere::preset("earth").unwrap();
    for v in a
        .spectrum
        .mie_extinction_per_m
        .iter_mut()
        .chain(a.spectrum.mie_scattering_per_m.iter_mut())
    {
        *v = 0.01;
    }
    a.validate().unwrap();
    let options = PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.25),
        orders: Orders::Fixed(40),
        precision: Precision::F32,
        ..PrecomputeOptions::default()
    };
    match precompute(&a.rgb(), &options, &|_| {}) {
        Err(PrecomputeError::Diverged { order, ratio }) => {
            assert!((4..40).contains(&order) && ratio > 1.1, "{order} {ratio}");
            let message = PrecomputeError::Diverged { order, ratio }.to_string();
            assert!(message.contains("too optically thick"), "{message}");
        }
        other => panic!("{:?}", other.map(|(_, r)| r)),
    }
}

/// Issue 5: with g = 0.999999 the Mie phase function at the ν = 1 texels is ~10¹² sr⁻¹;
/// the auto-order criterion must not let that peak make multiple scattering look negligible.
/// Expected: about as many orders as Earth needs (7 at these sizes, from
/// `tests/stress_atmospheres.rs`), certainly more than 2 (Rayleigh's order 2 alone adds
/// ~30 % of single scattering).
#[test]
fn a_sharp_mie_peak_does_not_stop_auto_orders_early() {
    let mut a = Atmosphere::preset("earth").unwrap();
    a.mie_phase_g = 0.999_999;
    let options = PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.25),
        orders: Orders::Auto {
            tolerance: DEFAULT_ORDER_TOLERANCE,
            max: 32,
        },
        precision: Precision::F32,
        ..PrecomputeOptions::default()
    };
    let (_, report) = precompute(&a.rgb(), &options, &|_| {}).unwrap();
    assert!(report.orders >= 5, "{report:?}");
    assert!(report.order_contributions[0] > 0.1, "{report:?}");
}

/// The density rule is part of the parameter hash, is validated, and the horizon split of
/// the same cost precomputes finite tables that differ from the midpoint grid's.
#[test]
fn the_density_rule_is_an_option_of_the_tables() {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let midpoint = PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.25),
        orders: Orders::Fixed(2),
        density: "midpoint-16".parse().unwrap(),
        ..PrecomputeOptions::default()
    };
    let split = PrecomputeOptions {
        density: "split-4-12-32".parse().unwrap(),
        ..midpoint
    };
    assert_ne!(
        parameter_hash(&atm, &midpoint),
        parameter_hash(&atm, &split)
    );
    let (a, _) = precompute(&atm, &midpoint, &|_| {}).unwrap();
    let (b, _) = precompute(&atm, &split, &|_| {}).unwrap();
    let values = |t: &TableSet| match &t.scattering {
        ScatteringTable::F32(t) => t.data.clone(),
        ScatteringTable::F16(_) => unreachable!("f32 tables"),
    };
    let (va, vb) = (values(&a), values(&b));
    assert!(vb.iter().all(|x| x.is_finite() && *x >= 0.0));
    assert!(va.iter().zip(&vb).any(|(x, y)| x != y));
    let bad = PrecomputeOptions {
        density: integrate::DensityQuadrature::HorizonSplit {
            ground: 0,
            sky: 12,
            azimuths: 32,
        },
        ..midpoint
    };
    assert!(matches!(
        precompute(&atm, &bad, &|_| {}),
        Err(PrecomputeError::DensityRule(_))
    ));
}
