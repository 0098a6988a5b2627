//! Entry points of the fuzz targets in `fuzz/` (cargo-fuzz), kept in the library so that
//! `tests/fuzz_corpus.rs` replays every committed corpus file through exactly the same checks
//! on stable Rust. Each function takes arbitrary bytes and panics, with a message saying which
//! property failed, if and only if it finds a bug; any other input is fine.
//!
//! * [`mapping_roundtrip`]: bytes → a shell, table sizes and (r, mu, mu_s, nu) of any bit
//!   pattern; every mapping (scalar and the `simd` x8 twins) gives finite, in-range outputs,
//!   and in-domain inputs round-trip.
//! * [`table_file`]: bytes → the table-file reader; it returns a table set that re-encodes
//!   to exactly the same bytes, or a typed error with a message.
//! * [`scene_file`]: text → the TOML scene parser; a scene it accepts is valid, re-serialises
//!   to an equal scene, and has finite non-negative band coefficients.

use crate::atmosphere::Scene;
use crate::mapping::{self, Shell, TableSizes};
use crate::simd::{self, ShellX8};
use crate::tables::file::{self, HEADER_LEN, PAYLOAD_CHECKSUM_LEN};
use wide::f32x8;

/// Reads fields off the front of the fuzzer's bytes; past the end every field is zero, so
/// every input (the empty one included) decodes to something.
struct Input<'a>(&'a [u8]);

impl Input<'_> {
    fn byte(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().unwrap_or((&0, &[]));
        self.0 = rest;
        *b
    }
    fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.byte();
        }
        u64::from_le_bytes(b)
    }
    /// A number in [0, 1] with 53 random bits.
    fn unit(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / ((1u64 << 53) - 1) as f64
    }
    /// Either an arbitrary f64 bit pattern (NaN, ±inf, ±0, subnormals, huge values) or, when
    /// `in_domain`, `lo + unit·(hi − lo)`.
    fn value(&mut self, in_domain: bool, lo: f64, hi: f64) -> f64 {
        if in_domain {
            (lo + self.unit() * (hi - lo)).clamp(lo, hi)
        } else {
            f64::from_bits(self.u64())
        }
    }
}

/// The shells the mapping target draws from: the presets' and the stress atmospheres'
/// (Earth, Mars, tiny, huge, 1 km thin, 500 km thick), and the extremes `Atmosphere::validate`
/// admits (1 m of air, radius 1e7 km).
pub const FUZZ_SHELLS_KM: &[(f64, f64)] = &[
    (6360.0, 6420.0),
    (3389.5, 3489.5),
    (400.0, 460.0),
    (60_000.0, 60_060.0),
    (6360.0, 6361.0),
    (6360.0, 6860.0),
    (6360.0, 6360.001),
    (1e7 - 60.0, 1e7),
    (1.0, 2.0),
];

/// `mu_s_min` values drawn from: Bruneton's cos 102°, cos 120°, and the ends of the range
/// `Atmosphere::validate` admits.
const FUZZ_MU_S_MIN: &[f64] = &[-0.207_911_690_817_759_3, -0.5, -1.0, 0.5, 0.0];

/// |a − b| ≤ tol, with a message.
fn close(what: &str, a: f64, b: f64, tol: f64, context: &dyn std::fmt::Debug) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (tolerance {tol:e}) for {context:?}"
    );
}

fn unit_coord(what: &str, x: f64, context: &dyn std::fmt::Debug) {
    assert!(
        x.is_finite() && (0.0..=1.0).contains(&x),
        "{what} = {x} is not in [0, 1] for {context:?}"
    );
}

fn cosine(what: &str, x: f64, context: &dyn std::fmt::Debug) {
    assert!(
        x.is_finite() && (-1.0..=1.0).contains(&x),
        "{what} = {x} is not a cosine for {context:?}"
    );
}

fn radius(shell: &Shell, what: &str, r: f64, context: &dyn std::fmt::Debug) {
    assert!(
        r >= shell.bottom_radius_km && r <= shell.top_radius_km,
        "{what} = {r} is outside the shell for {context:?}"
    );
}

fn distance(what: &str, d: f64, context: &dyn std::fmt::Debug) {
    assert!(
        !d.is_nan() && d >= 0.0,
        "{what} = {d} is not a distance for {context:?}"
    );
}

/// The mapping fuzz target. Byte 0 picks the shell, byte 1 `mu_s_min`, byte 2 the table
/// sizes, byte 3 which of r, mu, mu_s, nu, u, v are drawn in their domain (bit set) or as raw
/// f64 bits; then 8 bytes per value.
///
/// Checked for every input: all scalar coordinates finite in [0, 1], inverse mappings inside
/// the shell and the cosine range, distances not NaN and ≥ 0, and the same for the x8 twins
/// on the values rounded to f32. For in-domain inputs: coordinates → parameters →
/// coordinates reproduces the coordinates within 1e-6 (the mappings' f64 rounding is ~1e-12
/// here; 1e-6 is a texel fraction of the largest table), radii within 1e-9·top.
pub fn mapping_roundtrip(data: &[u8]) {
    let mut input = Input(data);
    let (bottom, top) = FUZZ_SHELLS_KM[input.byte() as usize % FUZZ_SHELLS_KM.len()];
    let mu_s_min = FUZZ_MU_S_MIN[input.byte() as usize % FUZZ_MU_S_MIN.len()];
    let sizes = match input.byte() % 3 {
        0 => TableSizes::default(),
        1 => TableSizes::default().scaled(0.25),
        _ => TableSizes::default().scaled(0.01),
    };
    let domain = input.byte();
    let shell = Shell::new(bottom, top, mu_s_min);
    let r = input.value(domain & 1 != 0, bottom, top);
    let mu = input.value(domain & 2 != 0, -1.0, 1.0);
    let mu_s = input.value(domain & 4 != 0, -1.0, 1.0);
    let nu = input.value(domain & 8 != 0, -1.0, 1.0);
    let u = input.value(domain & 16 != 0, 0.0, 1.0);
    let v = input.value(domain & 32 != 0, 0.0, 1.0);
    let ctx = (bottom, top, mu_s_min, r, mu, mu_s, nu, u, v);
    let ctx: &dyn std::fmt::Debug = &ctx;

    // Forward mappings: total.
    let (tu, tv) = mapping::transmittance_uv(&shell, &sizes, r, mu);
    unit_coord("transmittance u", tu, ctx);
    unit_coord("transmittance v", tv, ctx);
    let ground = mapping::ray_intersects_ground(&shell, r, mu);
    for g in [ground, !ground] {
        let c = mapping::scattering_coord(&shell, &sizes, r, mu, mu_s, nu, g);
        for (what, x) in [
            ("u_r", c.u_r),
            ("u_mu", c.u_mu),
            ("u_mu_s", c.u_mu_s),
            ("u_nu", c.u_nu),
        ] {
            unit_coord(what, x, ctx);
        }
        assert_eq!(
            c.u_mu < 0.5,
            g,
            "u_mu {} on the wrong half for {ctx:?}",
            c.u_mu
        );
    }
    unit_coord(
        "u_mu_s alone",
        mapping::scattering_u_mu_s(&shell, &sizes, mu_s),
        ctx,
    );
    let (iu, iv) = mapping::irradiance_uv(&shell, &sizes, r, mu_s);
    unit_coord("irradiance u", iu, ctx);
    unit_coord("irradiance v", iv, ctx);
    distance(
        "distance to top",
        mapping::distance_to_top_atmosphere_boundary(&shell, r, mu),
        ctx,
    );
    distance(
        "distance to ground",
        mapping::distance_to_bottom_atmosphere_boundary(&shell, r, mu),
        ctx,
    );
    if let Some((r1, mu1, mu_s1, d)) = mapping::enter_atmosphere(&shell, r, mu, mu_s, nu) {
        radius(&shell, "entry radius", r1, ctx);
        cosine("entry mu", mu1, ctx);
        cosine("entry mu_s", mu_s1, ctx);
        distance("entry distance", d, ctx);
    }

    // Inverse mappings: total.
    let (tr, tmu) = mapping::transmittance_r_mu(&shell, &sizes, u, v);
    radius(&shell, "transmittance r", tr, ctx);
    cosine("transmittance mu", tmu, ctx);
    let coord = mapping::ScatteringCoord {
        u_r: u,
        u_mu: v,
        u_mu_s: u,
        u_nu: v,
    };
    let p = mapping::scattering_params(&shell, &sizes, coord);
    radius(&shell, "scattering r", p.r, ctx);
    cosine("scattering mu", p.mu, ctx);
    cosine("scattering mu_s", p.mu_s, ctx);
    cosine("scattering nu", p.nu, ctx);
    let (ir, imu_s) = mapping::irradiance_r_mu_s(&shell, &sizes, u, v);
    radius(&shell, "irradiance r", ir, ctx);
    cosine("irradiance mu_s", imu_s, ctx);

    // Round trips where the inputs are in the domain.
    const TOL: f64 = 1e-6;
    let tol_r = 1e-9 * top;
    if domain & 3 == 3 {
        let (r2, mu2) = mapping::transmittance_r_mu(&shell, &sizes, tu, tv);
        close("transmittance r round trip", r2, r, tol_r, ctx);
        let (tu2, tv2) = mapping::transmittance_uv(&shell, &sizes, r2, mu2);
        close("transmittance u round trip", tu2, tu, TOL, ctx);
        close("transmittance v round trip", tv2, tv, TOL, ctx);
    }
    if domain & 15 == 15 {
        let c = mapping::scattering_coord(&shell, &sizes, r, mu, mu_s, nu, ground);
        let p = mapping::scattering_params(&shell, &sizes, c);
        assert_eq!(
            p.ray_r_mu_intersects_ground, ground,
            "ground bit for {ctx:?}"
        );
        close("scattering r round trip", p.r, r, tol_r, ctx);
        close("scattering nu round trip", p.nu, nu, 1e-12, ctx);
        let c2 = mapping::scattering_coord(&shell, &sizes, p.r, p.mu, p.mu_s, p.nu, ground);
        close("u_r round trip", c2.u_r, c.u_r, TOL, ctx);
        close("u_mu round trip", c2.u_mu, c.u_mu, TOL, ctx);
        close("u_mu_s round trip", c2.u_mu_s, c.u_mu_s, TOL, ctx);
        close("u_nu round trip", c2.u_nu, c.u_nu, TOL, ctx);
    }
    if domain & 5 == 5 {
        let (r2, mu_s2) = mapping::irradiance_r_mu_s(&shell, &sizes, iu, iv);
        close("irradiance r round trip", r2, r, tol_r, ctx);
        close("irradiance mu_s round trip", mu_s2, mu_s, 1e-12, ctx);
    }

    mapping_x8(&shell, &sizes, [r, mu, mu_s, nu, u, v], ctx);
}

/// The x8 twins on the fuzzed values (rounded to f32) in lane 0 and on a fixed set of
/// special values (±0, subnormals, ±inf, NaN, the shell radii) in the other lanes.
fn mapping_x8(shell: &Shell, sizes: &TableSizes, values: [f64; 6], ctx: &dyn std::fmt::Debug) {
    let x8 = ShellX8::new(shell);
    let special = |x: f64| -> f32x8 {
        f32x8::from([
            x as f32,
            -0.0,
            f32::from_bits(1),
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            shell.bottom_radius_km as f32,
            shell.top_radius_km as f32,
        ])
    };
    let cosines = |x: f64| -> f32x8 {
        f32x8::from([
            x as f32,
            1.0,
            -1.0,
            0.0,
            -f32::from_bits(1),
            f32::NAN,
            f32::MAX,
            -1.0 - f32::EPSILON,
        ])
    };
    let [r, mu, mu_s, nu, _, _] = values;
    for (r, mu, mu_s, nu) in [
        (special(r), cosines(mu), cosines(mu_s), cosines(nu)),
        (special(r), special(mu), special(mu_s), special(nu)),
    ] {
        let lanes = |what: &str, x: f32x8, ok: &dyn Fn(f32) -> bool| {
            for (i, x) in x.to_array().iter().enumerate() {
                assert!(ok(*x), "x8 {what} lane {i} = {x} for {ctx:?}");
            }
        };
        let unit = |x: f32| x.is_finite() && (0.0..=1.0).contains(&x);
        let dist = |x: f32| !x.is_nan() && x >= 0.0;
        let (u, v) = simd::transmittance_uv_x8(&x8, sizes, r, mu);
        lanes("transmittance u", u, &unit);
        lanes("transmittance v", v, &unit);
        let ground = simd::ray_intersects_ground_x8(&x8, r, mu);
        for g in [ground, !ground] {
            let c = simd::scattering_coord_x8(&x8, sizes, r, mu, mu_s, nu, g);
            lanes("u_r", c.u_r, &unit);
            lanes("u_mu", c.u_mu, &unit);
            lanes("u_mu_s", c.u_mu_s, &unit);
            lanes("u_nu", c.u_nu, &unit);
        }
        lanes(
            "u_mu_s alone",
            simd::scattering_u_mu_s_x8(&x8, sizes, mu_s),
            &unit,
        );
        let (u, v) = simd::irradiance_uv_x8(&x8, sizes, r, mu_s);
        lanes("irradiance u", u, &unit);
        lanes("irradiance v", v, &unit);
        lanes(
            "distance to top",
            simd::distance_to_top_x8(&x8, r, mu),
            &dist,
        );
        lanes(
            "distance to ground",
            simd::distance_to_bottom_x8(&x8, r, mu),
            &dist,
        );
    }
}

/// Checks one table-file image: a table set read from it re-encodes to exactly these bytes;
/// an error has a message.
fn table_file_once(data: &[u8]) {
    match file::read_table_set(data) {
        Ok(set) => {
            let mut again = Vec::with_capacity(data.len());
            file::write_table_set(&set, &mut again)
                .unwrap_or_else(|e| panic!("a table set read from a file cannot be written: {e}"));
            assert!(
                again == data,
                "a table file was read as tables that encode differently"
            );
        }
        Err(e) => assert!(!e.to_string().is_empty(), "empty error message: {e:?}"),
    }
    if let Ok(header) = file::read_header(data) {
        assert!(
            header.sizes.validate().is_ok(),
            "header sizes {:?}",
            header.sizes
        );
        assert_eq!(
            Some(header.payload_len),
            file::payload_len(&header.sizes, header.precision)
        );
    }
}

/// The table-file fuzz target: the bytes as they are, then with both checksums recomputed
/// (so that the fuzzer reaches the field validation behind the header checksum). The reader
/// allocates table memory only after checking that the input holds the payload its header
/// declares, so no input allocates more than a small multiple of its own length.
pub fn table_file(data: &[u8]) {
    table_file_once(data);
    if data.len() >= HEADER_LEN {
        let mut fixed = data.to_vec();
        let crc = crc32fast::hash(&fixed[..HEADER_LEN - 4]);
        fixed[HEADER_LEN - 4..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
        if fixed.len() >= HEADER_LEN + PAYLOAD_CHECKSUM_LEN {
            let end = fixed.len() - PAYLOAD_CHECKSUM_LEN;
            let crc = crc32fast::hash(&fixed[HEADER_LEN..end]);
            fixed[end..].copy_from_slice(&crc.to_le_bytes());
        }
        table_file_once(&fixed);
    }
}

/// The scene-file fuzz target: a scene the parser accepts validates, survives a TOML round
/// trip unchanged, and gives finite, non-negative RGB band coefficients and a finite shell.
pub fn scene_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let scene = match Scene::from_toml(text) {
        Ok(scene) => scene,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "empty error message: {e:?}");
            return;
        }
    };
    let atmosphere = &scene.atmosphere;
    if let Err(e) = atmosphere.validate() {
        panic!("the parser accepted an invalid atmosphere: {e}");
    }
    let again = scene.to_toml();
    match Scene::from_toml(&again) {
        Ok(back) => assert!(back == scene, "the scene changed in a TOML round trip"),
        Err(e) => panic!("a valid scene does not parse after serialisation: {e}\n{again}"),
    }
    let b = atmosphere.rgb();
    for (what, v) in [
        ("solar irradiance", b.solar_irradiance),
        ("rayleigh", b.rayleigh_scattering_per_km),
        ("mie scattering", b.mie_scattering_per_km),
        ("mie extinction", b.mie_extinction_per_km),
        ("absorption", b.absorption_extinction_per_km),
        ("ground albedo", b.ground_albedo),
    ] {
        assert!(
            v.is_finite() && v.min_element() >= 0.0,
            "{what} band coefficients {v}"
        );
    }
    let shell = Shell::of(&b);
    assert!(
        shell.horizon_distance_km.is_finite()
            && shell.horizon_distance_km > 0.0
            && shell.mu_s_min_unit_distance.is_finite(),
        "shell {shell:?}"
    );
}
