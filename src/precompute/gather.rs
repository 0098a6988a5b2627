//! The radiance of one scattering order along a fixed (r, mu), as a function of (mu_s, nu):
//! the four (r, mu) corners of the order's tables blended once into one row over the
//! (nu, mu_s) texels, which every look-up at that (r, mu) then interpolates in two dimensions.
//! The scattering-density gather and the indirect irradiance look up the order before at
//! many (mu_s, nu) for each (r, mu) of their quadratures; this replaces a mapping and a
//! 16-tap look-up per direction with a 4- or 8-tap one.

use super::DeltaTables;
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};
use crate::mapping::{self, clamp_cosine};
use crate::tables::{axis, nu_axis, AxisTaps, Table4, Texel, CHANNELS};
use glam::DVec3;

/// One order's radiance at a fixed (r, mu) over (nu, mu_s): entry
/// `(i_nu·n_mu_s + i_mu_s)·3 + band`, linear in r and mu between the table's texels, as
/// [`Table4::sample`] interpolates.
#[derive(Default)]
pub(super) struct OrderRow {
    n_nu: usize,
    n_mu_s: usize,
    /// Order 1: the single Rayleigh row (phase not applied); else the order's row.
    first: Vec<f64>,
    /// Order 1: the single Mie row (phase not applied); else empty.
    mie: Vec<f64>,
    mie_phase_g: f64,
}

impl OrderRow {
    /// The row of order `order` at (r, mu), for rays that hit the ground if `ground`.
    pub(super) fn fill(&mut self, delta: &DeltaTables, order: u32, r: f64, mu: f64, ground: bool) {
        let sizes = &delta.sizes;
        (self.n_nu, self.n_mu_s) = (sizes.scattering_nu, sizes.scattering_mu_s);
        self.mie_phase_g = delta.atm.mie_phase_g;
        let c = mapping::scattering_coord(&delta.shell, sizes, r, mu, 1.0, 0.0, ground);
        let taps = (
            axis(c.u_r, sizes.scattering_r),
            axis(c.u_mu, sizes.scattering_mu),
        );
        if order == 1 {
            blend_corners(delta.rayleigh, taps, &mut self.first);
            blend_corners(delta.mie, taps, &mut self.mie);
        } else {
            blend_corners(delta.multiple, taps, &mut self.first);
            self.mie.clear();
        }
    }

    /// The radiance at the mu_s taps `mu_s` (as [`mu_s_taps`] gives) and view–sun cosine
    /// `nu`, phase functions applied (order 1: `R·P_R(ν) + M·P_M(ν)`).
    #[inline]
    pub(super) fn radiance(&self, mu_s: AxisTaps, nu: f64) -> DVec3 {
        let nu = clamp_cosine(nu);
        let taps = nu_axis((nu + 1.0) * 0.5, self.n_nu);
        let first = self.interpolate(&self.first, mu_s, taps);
        if self.mie.is_empty() {
            first
        } else {
            first * rayleigh_phase(nu)
                + self.interpolate(&self.mie, mu_s, taps)
                    * cornette_shanks_phase(self.mie_phase_g, nu)
        }
    }

    #[inline(always)]
    fn interpolate(&self, row: &[f64], mu_s: AxisTaps, nu: AxisTaps) -> DVec3 {
        let at = |i_nu: usize| {
            let texel = |i_mu_s: usize| {
                let k = (i_nu * self.n_mu_s + i_mu_s) * CHANNELS;
                DVec3::new(row[k], row[k + 1], row[k + 2])
            };
            texel(mu_s.i0).lerp(texel(mu_s.i1), mu_s.f)
        };
        if nu.f == 0.0 {
            at(nu.i0)
        } else {
            at(nu.i0).lerp(at(nu.i1), nu.f)
        }
    }
}

/// The mu_s taps of a scattering table at sun zenith cosine `mu_s` (as [`Table4::sample`]
/// takes them from [`mapping::scattering_coord`]).
pub(super) fn mu_s_taps(delta: &DeltaTables, mu_s: f64) -> AxisTaps {
    let (sizes, shell) = (&delta.sizes, &delta.shell);
    // u_mu_s does not depend on r: any radius of the shell serves.
    let c = mapping::scattering_coord(shell, sizes, shell.bottom_radius_km, 1.0, mu_s, 0.0, false);
    axis(c.u_mu_s, sizes.scattering_mu_s)
}

/// `out = Σ_corners w · table[(i_r, i_mu), ·]` over the four (r, mu) corners of the taps, the
/// values unscaled, for every (nu, mu_s) entry.
fn blend_corners<T: Texel>(table: &Table4<T>, (tr, tm): (AxisTaps, AxisTaps), out: &mut Vec<f64>) {
    let len = table.n_nu * table.n_mu_s * CHANNELS;
    out.clear();
    out.resize(len, 0.0);
    let unscale = table.unscale();
    for (ir, im, w) in [
        (tr.i0, tm.i0, (1.0 - tr.f) * (1.0 - tm.f)),
        (tr.i0, tm.i1, (1.0 - tr.f) * tm.f),
        (tr.i1, tm.i0, tr.f * (1.0 - tm.f)),
        (tr.i1, tm.i1, tr.f * tm.f),
    ] {
        if w == 0.0 {
            continue;
        }
        let start = table.index(ir, im, 0, 0);
        let w = w * unscale;
        for (o, x) in out.iter_mut().zip(&table.data[start..start + len]) {
            *o += w * x.to_f32() as f64;
        }
    }
}
