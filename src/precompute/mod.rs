//! Precomputation of all tables for N scattering orders (Bruneton 2017's `Model::Init` /
//! `Precompute`), parallel with rayon, with per-stage timing and a progress callback.
//!
//! Stages: transmittance → direct irradiance → single scattering → for each order n ≥ 2:
//! scattering density (order n) → indirect irradiance (order n − 1) → multiple scattering
//! (order n). The scattering density uses the gather-once restructuring of [`density`].

pub mod density;
mod gather;
pub mod ray_integrals;
mod ray_simd;

pub use ray_integrals::{
    compute_multiple_scattering, compute_multiple_scattering_with, compute_single_scattering,
    DensityWeights,
};

use crate::atmosphere::{rayleigh_phase, BandAtmosphere};
use crate::hash::Fnv64;
use crate::integrate::{self, bruneton_samples, densities, GroundHit, TransmittanceLookup};
use crate::mapping::{self, Shell, TableSizes};
use crate::tables::{
    AxisTaps, Precision, ScatteringTable, Table2, Table4, TableSet, TransmittanceTable, CHANNELS,
};
use density::{PhaseSums, SphereSamples};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// Bumped whenever the numbers the precomputation produces change, so cached tables made by
/// an older version are not reused.
pub const INTEGRATOR_VERSION: u64 = 9;

/// Default tolerance of `--orders auto`: stop once an order adds less than this fraction of
/// the radiance of all lower orders (summed over the table, per band).
pub const DEFAULT_ORDER_TOLERANCE: f64 = 1e-3;
/// Most orders `--orders auto` computes.
pub const MAX_ORDERS: u32 = 128;

/// How many scattering orders to sum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orders {
    /// Exactly this many (1 = single scattering only).
    Fixed(u32),
    /// Until an order adds less than `tolerance` of the lower orders' radiance, at most `max`.
    Auto { tolerance: f64, max: u32 },
}

impl Default for Orders {
    fn default() -> Self {
        Orders::Fixed(4)
    }
}

impl std::str::FromStr for Orders {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "auto" {
            return Ok(Orders::Auto {
                tolerance: DEFAULT_ORDER_TOLERANCE,
                max: MAX_ORDERS,
            });
        }
        match s.parse::<u32>() {
            Ok(n) if (1..=MAX_ORDERS).contains(&n) => Ok(Orders::Fixed(n)),
            _ => Err(format!(
                "orders must be 'auto' or a whole number from 1 to {MAX_ORDERS}, got '{s}'"
            )),
        }
    }
}

/// What to precompute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrecomputeOptions {
    pub sizes: TableSizes,
    pub orders: Orders,
    pub precision: Precision,
    /// The scattering-density rule ([`integrate::DENSITY_QUADRATURE`] by default).
    pub density: integrate::DensityQuadrature,
}

impl Default for PrecomputeOptions {
    fn default() -> Self {
        PrecomputeOptions {
            sizes: TableSizes::default(),
            orders: Orders::default(),
            precision: Precision::F32,
            density: integrate::DENSITY_QUADRATURE,
        }
    }
}

/// Errors of the precomputation.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PrecomputeError {
    #[error("invalid table sizes: {0}")]
    Sizes(String),
    #[error("{0}")]
    DensityRule(String),
    #[error("orders must be at least 1")]
    ZeroOrders,
    #[error("invalid order tolerance {0}: must be a finite number in (0, 1)")]
    Tolerance(f64),
    #[error(
        "multiple scattering grows from order to order (order {order} added {ratio:.2}× the \
         radiance of order {}): the atmosphere is too optically thick for these table \
         sizes (use larger tables or a thinner atmosphere)",
        order - 1
    )]
    Diverged { order: u32, ratio: f64 },
    #[error("the {table} table contains a non-finite value at element {index} (a bug; please report the atmosphere)")]
    NonFinite { table: &'static str, index: usize },
    #[error("cancelled")]
    Cancelled,
}

/// Time spent in one stage.
#[derive(Clone, Debug, PartialEq)]
pub struct StageTime {
    pub stage: &'static str,
    /// The scattering order the stage computed (1 for single scattering, 0 for transmittance).
    pub order: u32,
    pub seconds: f64,
}

/// What a precomputation did.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PrecomputeReport {
    pub stages: Vec<StageTime>,
    /// Orders summed into the tables.
    pub orders: u32,
    /// For n = 2, 3, …: the radiance order n added relative to orders 1..n−1 (max over bands).
    pub order_contributions: Vec<f64>,
}

impl PrecomputeReport {
    /// Total seconds per stage name, in first-run order.
    pub fn seconds_by_stage(&self) -> Vec<(&'static str, f64)> {
        let mut totals: Vec<(&'static str, f64)> = Vec::new();
        for s in &self.stages {
            match totals.iter_mut().find(|(n, _)| *n == s.stage) {
                Some((_, t)) => *t += s.seconds,
                None => totals.push((s.stage, s.seconds)),
            }
        }
        totals
    }
    pub fn total_seconds(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }
}

/// Progress of a precomputation: the stage starting now and an estimate of the fraction done.
#[derive(Clone, Copy, Debug)]
pub struct ProgressEvent {
    pub stage: &'static str,
    pub order: u32,
    pub fraction_done: f64,
}

/// Hash of everything the tables depend on: the atmosphere, sizes, orders, precision and
/// [`INTEGRATOR_VERSION`].
pub fn parameter_hash(atm: &BandAtmosphere, options: &PrecomputeOptions) -> u64 {
    let mut h = Fnv64::default();
    h.bytes(b"skyscatter tables");
    h.u64(INTEGRATOR_VERSION);
    atm.hash_into(&mut h);
    let z = options.sizes;
    for n in [
        z.transmittance_mu,
        z.transmittance_r,
        z.scattering_r,
        z.scattering_mu,
        z.scattering_mu_s,
        z.scattering_nu,
        z.irradiance_mu_s,
        z.irradiance_r,
    ] {
        h.u64(n as u64);
    }
    match options.orders {
        Orders::Fixed(n) => {
            h.u64(0);
            h.u64(n as u64);
        }
        Orders::Auto { tolerance, max } => {
            h.u64(1);
            h.f64(tolerance);
            h.u64(max as u64);
        }
    }
    h.u64(match options.precision {
        Precision::F32 => 32,
        Precision::F16 => 16,
    });
    match options.density {
        integrate::DensityQuadrature::Midpoint { polar } => {
            h.u64(0);
            h.u64(polar as u64);
        }
        integrate::DensityQuadrature::HorizonSplit {
            ground,
            sky,
            azimuths,
        } => {
            h.u64(1);
            for n in [ground, sky, azimuths] {
                h.u64(n as u64);
            }
        }
    }
    h.finish()
}

/// Computes all tables. `progress` is called at the start of every stage.
pub fn precompute(
    atm: &BandAtmosphere,
    options: &PrecomputeOptions,
    progress: &(dyn Fn(ProgressEvent) + Sync),
) -> Result<(TableSet, PrecomputeReport), PrecomputeError> {
    precompute_unless_cancelled(atm, options, progress, &|| false)
}

/// [`precompute`] that asks `cancelled` before every stage and stops with
/// [`PrecomputeError::Cancelled`] once it says yes (a stage takes up to a few hundred
/// milliseconds at the default sizes).
pub fn precompute_unless_cancelled(
    atm: &BandAtmosphere,
    options: &PrecomputeOptions,
    progress: &(dyn Fn(ProgressEvent) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<(TableSet, PrecomputeReport), PrecomputeError> {
    let sizes = options.sizes;
    sizes.validate().map_err(PrecomputeError::Sizes)?;
    options
        .density
        .validate()
        .map_err(PrecomputeError::DensityRule)?;
    let max_orders = match options.orders {
        Orders::Fixed(0) => return Err(PrecomputeError::ZeroOrders),
        Orders::Fixed(n) => n,
        Orders::Auto { tolerance, max } => {
            if !(tolerance > 0.0 && tolerance < 1.0) {
                return Err(PrecomputeError::Tolerance(tolerance));
            }
            max.max(1)
        }
    };
    let shell = Shell::of(atm);
    let mut report = PrecomputeReport::default();
    // Stages: 3 + 3 per order beyond the first (an estimate for `auto`).
    let expected_orders = if let Orders::Fixed(n) = options.orders {
        n
    } else {
        8
    };
    let total_stages = (3 + 3 * (expected_orders.saturating_sub(1))) as f64;
    let mut stage_index = 0.0;
    let mut run = |stage: &'static str, order: u32| {
        if cancelled() {
            return Err(PrecomputeError::Cancelled);
        }
        progress(ProgressEvent {
            stage,
            order,
            fraction_done: (stage_index / total_stages).min(0.99),
        });
        stage_index += 1.0;
        let start = Instant::now();
        Ok(move |report: &mut PrecomputeReport| {
            report.stages.push(StageTime {
                stage,
                order,
                seconds: start.elapsed().as_secs_f64(),
            })
        })
    };

    let done = run("transmittance", 0)?;
    let transmittance = compute_transmittance(atm, &shell, &sizes);
    done(&mut report);
    let lut = TransmittanceLookup {
        shell,
        sizes,
        table: &transmittance,
    };

    let done = run("direct irradiance", 1)?;
    let mut delta_irradiance = compute_direct_irradiance(atm, &lut);
    done(&mut report);
    let mut irradiance = Table2::zeros(sizes.irradiance_mu_s, sizes.irradiance_r);

    let done = run("single scattering", 1)?;
    let (delta_rayleigh, delta_mie) = compute_single_scattering(atm, &lut);
    done(&mut report);

    let texel_nu = texel_nominal_nu(&sizes);
    let mut scattering = delta_rayleigh.clone();
    let mut radiance_so_far = single_scattering_energy(&delta_rayleigh, &delta_mie);
    // Radiance of the previous order, and how many orders in a row have grown.
    let mut previous_added = radiance_so_far;
    let mut growing_orders = 0;
    let mut delta_multiple: Table4<f32> = Table4::zeros(&sizes);
    let mut orders_done = 1;
    let mut density_weights: Option<DensityWeights> = None;
    for order in 2..=max_orders {
        let done = run("scattering density", order)?;
        let density = compute_scattering_density(
            atm,
            &lut,
            options.density,
            order,
            &delta_rayleigh,
            &delta_mie,
            &delta_multiple,
            &delta_irradiance,
        );
        done(&mut report);

        let done = run("indirect irradiance", order - 1)?;
        delta_irradiance = compute_indirect_irradiance(
            atm,
            &lut,
            order - 1,
            &delta_rayleigh,
            &delta_mie,
            &delta_multiple,
        );
        for (acc, d) in irradiance.data.iter_mut().zip(&delta_irradiance.data) {
            *acc += d;
        }
        done(&mut report);

        let done = run("multiple scattering", order)?;
        let weights = density_weights.get_or_insert_with(|| DensityWeights::new(atm, &lut));
        delta_multiple = compute_multiple_scattering_with(atm, &lut, &density, weights);
        accumulate_multiple(&mut scattering, &delta_multiple, &texel_nu);
        done(&mut report);
        orders_done = order;

        let added = table_energy(&delta_multiple);
        let contribution = (added / radiance_so_far.max(DVec3::splat(1e-300))).max_element();
        report.order_contributions.push(contribution);
        radiance_so_far += added;
        // With albedos ≤ 1 each order carries less light than the one before, so growth by
        // more than 10 % three orders in a row is the quadrature failing on an optically
        // thick medium (docs/ARCHITECTURE.md, § Precomputation).
        let ratio = (added / previous_added.max(DVec3::splat(1e-300))).max_element();
        growing_orders = if ratio > 1.1 { growing_orders + 1 } else { 0 };
        if growing_orders >= 3 {
            return Err(PrecomputeError::Diverged { order, ratio });
        }
        previous_added = added;
        if let Orders::Auto { tolerance, .. } = options.orders {
            if contribution < tolerance {
                break;
            }
        }
    }
    report.orders = orders_done;
    progress(ProgressEvent {
        stage: "done",
        order: orders_done,
        fraction_done: 1.0,
    });

    for (table, data) in [
        ("transmittance", &transmittance.optical_depth().data),
        ("irradiance", &irradiance.data),
        ("scattering", &scattering.data),
        ("single Mie scattering", &delta_mie.data),
    ] {
        if let Some(index) = data.iter().position(|x| !x.is_finite()) {
            return Err(PrecomputeError::NonFinite { table, index });
        }
    }
    let set = TableSet {
        shell,
        sizes,
        parameter_hash: parameter_hash(atm, options),
        orders: orders_done,
        transmittance,
        scattering: ScatteringTable::from_f32(scattering, options.precision),
        single_mie_scattering: ScatteringTable::from_f32(delta_mie, options.precision),
        irradiance,
    };
    Ok((set, report))
}

/// Transmittance table: the optical depth to the top `τ(r, mu)` by adaptive quadrature
/// ([`integrate::optical_depth_direct`], converged to 1e-10) at every texel centre, and its
/// `T = exp(−τ)` ([`TransmittanceTable`]).
pub fn compute_transmittance(
    atm: &BandAtmosphere,
    shell: &Shell,
    sizes: &TableSizes,
) -> TransmittanceTable {
    TransmittanceTable::from_optical_depth(Table2::from_fn_par(
        sizes.transmittance_mu,
        sizes.transmittance_r,
        |x, y| {
            let u = (x as f64 + 0.5) / sizes.transmittance_mu as f64;
            let v = (y as f64 + 0.5) / sizes.transmittance_r as f64;
            let (r, mu) = mapping::transmittance_r_mu(shell, sizes, u, v);
            let d = mapping::distance_to_top_atmosphere_boundary(shell, r, mu);
            integrate::optical_depth_direct(atm, r, mu, d)
        },
    ))
}

/// Direct irradiance table (ground irradiance of order 0, used by order 2's ground bounce).
pub fn compute_direct_irradiance(atm: &BandAtmosphere, lut: &TransmittanceLookup) -> Table2 {
    let sizes = lut.sizes;
    Table2::from_fn_par(sizes.irradiance_mu_s, sizes.irradiance_r, |x, y| {
        let (r, mu_s) = irradiance_texel_params(&lut.shell, &sizes, x, y);
        integrate::direct_irradiance(lut, atm, r, mu_s)
    })
}

fn irradiance_texel_params(shell: &Shell, sizes: &TableSizes, x: usize, y: usize) -> (f64, f64) {
    mapping::irradiance_r_mu_s(
        shell,
        sizes,
        (x as f64 + 0.5) / sizes.irradiance_mu_s as f64,
        (y as f64 + 0.5) / sizes.irradiance_r as f64,
    )
}

/// Number of f32 in one (r, mu) row of a scattering table: all (nu, mu_s) texels.
pub(crate) fn row_len(sizes: &TableSizes) -> usize {
    sizes.scattering_nu * sizes.scattering_mu_s * CHANNELS
}

/// The nominal nu of every texel, `2·i_nu/(n_nu − 1) − 1` (the nu its `u_nu` stands for),
/// indexed like a table without channels: `((i_r·n_mu + i_mu)·n_nu + i_nu)·n_mu_s + i_mu_s`.
///
/// Multiple scattering is stored divided by the Rayleigh phase of this nu, which is the phase
/// the renderer multiplies a look-up at that texel by. Where mu and mu_s do not allow the
/// nominal nu (the nu range `mu·mu_s ± sqrt((1 − mu²)(1 − mu_s²))` shrinks to a point as
/// mu_s → ±1 or mu → ±1), the texel holds the radiance of the clamped geometry; dividing it
/// by the phase of the *clamped* nu instead would scale it by `P_R(nu)/P_R(nu_clamped)` at
/// render time, which is not how multiple scattering depends on nu (docs/ARCHITECTURE.md,
/// § Precomputation).
fn texel_nominal_nu(sizes: &TableSizes) -> Vec<f64> {
    let n = sizes.scattering_texels();
    let per_row = sizes.scattering_nu * sizes.scattering_mu_s;
    let mut nu = vec![0.0; n];
    for row in nu.chunks_mut(per_row) {
        for i_nu in 0..sizes.scattering_nu {
            let nominal = 2.0 * i_nu as f64 / (sizes.scattering_nu - 1) as f64 - 1.0;
            row[i_nu * sizes.scattering_mu_s..(i_nu + 1) * sizes.scattering_mu_s].fill(nominal);
        }
    }
    nu
}

/// The delta tables of the orders computed so far: the single-scattering tables (Rayleigh,
/// Mie) and the multiple-scattering table of the last order.
struct DeltaTables<'a> {
    atm: &'a BandAtmosphere,
    shell: Shell,
    sizes: TableSizes,
    rayleigh: &'a Table4<f32>,
    mie: &'a Table4<f32>,
    multiple: &'a Table4<f32>,
}

impl<'a> DeltaTables<'a> {
    fn new(
        atm: &'a BandAtmosphere,
        lut: &TransmittanceLookup,
        rayleigh: &'a Table4<f32>,
        mie: &'a Table4<f32>,
        multiple: &'a Table4<f32>,
    ) -> DeltaTables<'a> {
        DeltaTables {
            atm,
            shell: lut.shell,
            sizes: lut.sizes,
            rayleigh,
            mie,
            multiple,
        }
    }

    /// Radiance of scattering order `order` at (r, mu, mu_s, nu), phase functions applied (the
    /// tests' oracle of [`gather::OrderRow`]):
    /// order 1 is `R·P_R(ν) + M·P_M(ν)` from the single-scattering tables; higher orders are
    /// the multiple-scattering table as stored.
    #[cfg(test)]
    fn order_radiance(
        &self,
        order: u32,
        (r, mu, mu_s, nu): (f64, f64, f64, f64),
        ground: bool,
    ) -> DVec3 {
        let c = mapping::scattering_coord(&self.shell, &self.sizes, r, mu, mu_s, nu, ground);
        if order == 1 {
            self.rayleigh.sample(c) * rayleigh_phase(nu)
                + self.mie.sample(c)
                    * crate::atmosphere::cornette_shanks_phase(self.atm.mie_phase_g, nu)
        } else {
            self.multiple.sample(c)
        }
    }

    /// [`Self::order_radiance`] of `order` as a [`integrate::RadianceSource`].
    #[cfg(test)]
    fn of_order(&self, order: u32) -> impl integrate::RadianceSource + '_ {
        move |r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool| {
            self.order_radiance(order, (r, mu, mu_s, nu), ground)
        }
    }
}

/// Scattering density of order `order` at every texel (Bruneton's
/// `ComputeScatteringDensityTexture` with the sphere rule `rule`), by the
/// gather-once method: for each r, the incoming radiance of order − 1 (plus the
/// ground-reflected light of the order − 2 ground irradiance) is gathered over the sphere in
/// the sun's frame of every mu_s, one polar row at a time ([`gather::OrderRow`]), then every
/// (mu, nu) texel is a phase-weighted sum over it ([`density::PhaseSums`]).
#[allow(clippy::too_many_arguments)] // one order's inputs and the rule that gathers them
pub fn compute_scattering_density(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
    rule: integrate::DensityQuadrature,
    order: u32,
    delta_rayleigh: &Table4<f32>,
    delta_mie: &Table4<f32>,
    delta_multiple: &Table4<f32>,
    delta_irradiance: &Table2,
) -> Table4<f32> {
    let sizes = lut.sizes;
    let shell = lut.shell;
    let mut density: Table4<f32> = Table4::zeros(&sizes);
    let slab = sizes.scattering_mu * row_len(&sizes);
    let delta = DeltaTables::new(atm, lut, delta_rayleigh, delta_mie, delta_multiple);
    let with_rayleigh = atm.has_rayleigh();
    let with_mie = atm.has_mie_scattering();
    let ground_irradiance = |mu_s: f64| {
        let (u, v) = mapping::irradiance_uv(&shell, &sizes, atm.bottom_radius_km, mu_s);
        delta_irradiance.bilinear(u, v)
    };
    let n_nu = sizes.scattering_nu;
    let nu_nodes: Vec<f64> = (0..n_nu)
        .map(|i_nu| mapping::clamp_cosine(i_nu as f64 / (n_nu - 1) as f64 * 2.0 - 1.0))
        .collect();
    density
        .data
        .par_chunks_mut(slab)
        .enumerate()
        .for_each(|(i_r, out)| {
            let r = mapping::scattering_texel_params(&shell, &sizes, i_r, 0, 0, 0).r;
            let directions = rule.directions(shell.bottom_radius_km, r);
            // Per mu_s texel: mu_s, the sun direction and the mu_s taps of the look-ups.
            let suns: Vec<(f64, DVec3, AxisTaps)> = (0..sizes.scattering_mu_s)
                .map(|i_mu_s| {
                    let mu_s =
                        mapping::scattering_texel_params(&shell, &sizes, i_r, 0, i_mu_s, 0).mu_s;
                    let sin_s = mapping::safe_sqrt(1.0 - mu_s * mu_s);
                    let taps = gather::mu_s_taps(&delta, mu_s);
                    (mu_s, DVec3::new(sin_s, 0.0, mu_s), taps)
                })
                .collect();
            let mut samples: Vec<SphereSamples> =
                suns.iter().map(|_| SphereSamples::default()).collect();
            let mut row = gather::OrderRow::default();
            // Gather the incoming radiance over the sphere, in each sun's frame.
            for polar in &directions.rows {
                let ground = GroundHit::along(lut, &shell, r, polar.cos_theta);
                row.fill(&delta, order - 1, r, polar.cos_theta, ground.is_some());
                for (&(_, omega_s, taps), samples) in suns.iter().zip(&mut samples) {
                    for m in 0..directions.azimuths.len() {
                        let (omega_i, domega) = directions.direction(polar, m);
                        let mut radiance = row.radiance(taps, omega_s.dot(omega_i));
                        if let Some(hit) = &ground {
                            let pair = (omega_i, omega_s);
                            radiance += hit.reflected_radiance(atm, r, pair, &ground_irradiance);
                        }
                        samples.push(omega_i.to_array(), (radiance * domega).to_array());
                    }
                }
            }
            let rho = densities(atm, r - atm.bottom_radius_km);
            let beta_r = atm.rayleigh_scattering_per_km * rho.x;
            let beta_m = atm.mie_scattering_per_km * rho.y;
            let (mut views, mut view_of_nu, mut view_sums) = (Vec::new(), Vec::new(), Vec::new());
            let mus: Vec<f64> = (0..sizes.scattering_mu)
                .map(|i_mu| mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, 0, 0).mu)
                .collect();
            for (i_mu_s, (samples, &(mu_s, _, _))) in samples.iter_mut().zip(&suns).enumerate() {
                samples.pad();
                let sums = PhaseSums::new(samples, atm.mie_phase_g, with_rayleigh, with_mie);
                for (i_mu, &mu) in mus.iter().enumerate() {
                    // Where the nu range has collapsed, several nu clamp to the same value and
                    // share one view direction.
                    views.clear();
                    view_of_nu.clear();
                    let mut last_nu = None;
                    let (lo, hi) = mapping::nu_range(mu, mu_s);
                    for (i_nu, node) in nu_nodes.iter().enumerate() {
                        // As `scattering_texel_params`: the node's nu clamped to the range.
                        let nu = node.clamp(lo, hi);
                        debug_assert_eq!((mu, nu), {
                            let p = mapping::scattering_texel_params(
                                &shell, &sizes, i_r, i_mu, i_mu_s, i_nu,
                            );
                            (p.mu, p.nu)
                        });
                        if last_nu != Some(nu) {
                            views.push(view_in_sun_frame(mu, mu_s, nu));
                            last_nu = Some(nu);
                        }
                        view_of_nu.push(views.len() - 1);
                    }
                    sums.at_each(samples, &views, &mut view_sums);
                    for (i_nu, &view) in view_of_nu.iter().enumerate() {
                        let (sum_r, sum_m) = view_sums[view];
                        let j =
                            beta_r * DVec3::from_array(sum_r) + beta_m * DVec3::from_array(sum_m);
                        let k = i_mu * row_len(&sizes)
                            + (i_nu * sizes.scattering_mu_s + i_mu_s) * CHANNELS;
                        out[k..k + 3].copy_from_slice(&j.as_vec3().to_array());
                    }
                }
            }
        });
    density
}

/// The view direction of (mu, nu) in the frame where the zenith is z and the sun
/// `(sqrt(1 − mu_s²), 0, mu_s)` lies in the x–z plane:
/// `v = ((nu − mu·mu_s)/sqrt(1 − mu_s²), sqrt(1 − v_x² − mu²), mu)`.
pub fn view_in_sun_frame(mu: f64, mu_s: f64, nu: f64) -> [f64; 3] {
    let sin_s = mapping::safe_sqrt(1.0 - mu_s * mu_s);
    let sin_v = mapping::safe_sqrt(1.0 - mu * mu);
    let v_x = if sin_s > 1e-9 {
        ((nu - mu * mu_s) / sin_s).clamp(-sin_v, sin_v)
    } else {
        sin_v
    };
    let v_y = mapping::safe_sqrt(1.0 - v_x * v_x - mu * mu);
    [v_x, v_y, mu]
}

/// Indirect ground irradiance from the sky of order `order` (Bruneton's
/// `ComputeIndirectIrradianceTexture`: [`integrate::indirect_irradiance`]'s midpoint rule,
/// 16 × 64 directions over the upper hemisphere): per r and polar row, the order's radiance
/// is blended once into a row over (nu, mu_s) ([`gather::OrderRow`]) that every mu_s texel
/// and azimuth interpolates; the azimuths φ and 2π − φ share their nu.
pub fn compute_indirect_irradiance(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
    order: u32,
    delta_rayleigh: &Table4<f32>,
    delta_mie: &Table4<f32>,
    delta_multiple: &Table4<f32>,
) -> Table2 {
    let sizes = lut.sizes;
    let shell = lut.shell;
    let delta = DeltaTables::new(atm, lut, delta_rayleigh, delta_mie, delta_multiple);
    // The upper half of the midpoint rule's rows, and its azimuths in (0, π) (each also
    // stands for its mirror image 2π − φ, which has the same nu).
    let polar = bruneton_samples::INDIRECT_IRRADIANCE;
    let directions = integrate::DensityQuadrature::Midpoint { polar }.directions(1.0, 1.0);
    let (width, height) = (sizes.irradiance_mu_s, sizes.irradiance_r);
    let columns: Vec<Vec<DVec3>> = (0..height)
        .into_par_iter()
        .map(|y| {
            let r = irradiance_texel_params(&shell, &sizes, 0, y).0;
            let suns: Vec<(DVec3, AxisTaps)> = (0..width)
                .map(|x| {
                    let mu_s = irradiance_texel_params(&shell, &sizes, x, y).1;
                    let sin_s = mapping::safe_sqrt(1.0 - mu_s * mu_s);
                    (
                        DVec3::new(sin_s, 0.0, mu_s),
                        gather::mu_s_taps(&delta, mu_s),
                    )
                })
                .collect();
            let mut sums = vec![DVec3::ZERO; width];
            let mut row = gather::OrderRow::default();
            let mut half_circle = Vec::with_capacity(polar);
            for polar_row in &directions.rows[..polar / 2] {
                row.fill(&delta, order, r, polar_row.cos_theta, false);
                half_circle.clear();
                half_circle.extend((0..polar).map(|m| directions.direction(polar_row, m)));
                for (sum, &(omega_s, taps)) in sums.iter_mut().zip(&suns) {
                    for &(omega, domega) in &half_circle {
                        let radiance = row.radiance(taps, omega.dot(omega_s));
                        *sum += radiance * (2.0 * omega.z * domega);
                    }
                }
            }
            sums
        })
        .collect();
    let mut table = Table2::zeros(width, height);
    for (y, column) in columns.iter().enumerate() {
        for (x, value) in column.iter().enumerate() {
            table.set(x, y, *value);
        }
    }
    table
}

/// `scattering += delta_multiple / P_R(nu)` (Bruneton's convention: the combined table is
/// multiplied by the Rayleigh phase at render time).
fn accumulate_multiple(scattering: &mut Table4<f32>, delta: &Table4<f32>, texel_nu: &[f64]) {
    scattering
        .data
        .par_chunks_mut(CHANNELS)
        .zip(delta.data.par_chunks(CHANNELS))
        .zip(texel_nu.par_iter())
        .for_each(|((acc, d), nu)| {
            let k = 1.0 / rayleigh_phase(*nu) as f32;
            for c in 0..CHANNELS {
                acc[c] += d[c] * k;
            }
        });
}

/// Σ over texels of the single-scattering radiance averaged over the scattering angle,
/// `(R + M)/(4π)` per band (both phase functions integrate to 1 over the sphere).
///
/// Not `R·P_R(ν) + M·P_M(ν)` at the texels' ν: the ν axis has texels at exactly ±1, where a
/// sharp Mie peak would dominate such a sum and make every later order look negligible.
fn single_scattering_energy(rayleigh: &Table4<f32>, mie: &Table4<f32>) -> DVec3 {
    let sum = |t: &Table4<f32>| table_energy(t);
    (sum(rayleigh) + sum(mie)) / (4.0 * PI)
}

/// Σ over texels of a radiance table, per band.
fn table_energy(t: &Table4<f32>) -> DVec3 {
    t.data
        .par_chunks(CHANNELS)
        .map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64))
        .reduce(|| DVec3::ZERO, |a, b| a + b)
}

#[cfg(test)]
mod tests;
