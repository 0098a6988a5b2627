//! Issue 5, part 4: the corrupt-file matrix on *real* tables (precomputed, saved with
//! `file::save`, read back with `file::load`, i.e. the on-disk path the CLI and the cache use).
//! `tests/table_file.rs` covers random-valued sets in memory (single truncations, single bit
//! flips, trailing bytes); this file adds what it does not:
//! * every truncation reports the exact section and byte counts;
//! * multi-bit header damage (every pair of bits in a spread, bursts);
//! * header fields edited *with the header checksum recomputed* (a buggy writer, a hand
//!   edit): each field is validated on its own and named in the error;
//! * payload damage that a careless checksum could miss (zeroed blocks, swapped sections,
//!   another atmosphere's payload of the same size).
//!
//! Every case is a typed `TableFileError` whose message names the problem; none panics, and
//! none loads as tables that differ from the ones saved.

use skyscatter::atmosphere::Atmosphere;
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
use skyscatter::tables::file::{self, TableFileError, HEADER_LEN};
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::{scratch_dir, TablesFixture};
use std::fs;
use std::path::{Path, PathBuf};

/// Byte offsets of the header fields (the table in `src/tables/file.rs`).
const PRECISION_AT: usize = 20;
const SCALE_AT: usize = 21;
const PADDING_AT: usize = 23;
const SHELL_AT: usize = 28;
const SIZES_AT: usize = 52;
const PAYLOAD_LEN_AT: usize = 84;

/// Earth tables at 1/16 of the default sizes, 2 orders, in f32 and converted to f16
/// (computed once).
fn tables(precision: Precision) -> &'static TableSet {
    &TablesFixture::earth(0.0625, 2, Precision::F32)
        .shared_as(precision)
        .1
}

fn encode(set: &TableSet) -> Vec<u8> {
    let mut bytes = Vec::new();
    file::write_table_set(set, &mut bytes).unwrap();
    bytes
}

fn temp_dir(name: &str) -> PathBuf {
    scratch_dir(&format!("corrupt-{name}"))
}

/// Writes `bytes` to `path` and loads it: must fail. Returns the error.
fn load_err(path: &Path, bytes: &[u8], what: &str) -> TableFileError {
    fs::write(path, bytes).unwrap();
    match file::load(path) {
        Err(e) => {
            assert!(!e.to_string().is_empty(), "{what}: empty message");
            e
        }
        Ok(_) => panic!("{what}: a corrupt file loaded"),
    }
}

/// Recomputes the header checksum after an edit.
fn fix_header_crc(bytes: &mut [u8]) {
    let crc = crc32fast::hash(&bytes[..HEADER_LEN - 4]);
    bytes[HEADER_LEN - 4..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn every_truncation_names_its_section_and_byte_counts() {
    let dir = temp_dir("truncate");
    let path = dir.join("t.sstab");
    for precision in [Precision::F32, Precision::F16] {
        let bytes = encode(tables(precision));
        let payload_end = bytes.len() - 4;
        let payload = (payload_end - HEADER_LEN) as u64;
        let mut lens: Vec<usize> = (0..=HEADER_LEN).collect();
        lens.extend((1..200).map(|k| HEADER_LEN + (payload_end - HEADER_LEN) * k / 200));
        lens.extend(payload_end..bytes.len());
        for len in lens {
            let what = format!("{precision} truncated to {len} of {} bytes", bytes.len());
            let e = load_err(&path, &bytes[..len], &what);
            let (section, expected, got) = match &e {
                TableFileError::Truncated {
                    section,
                    expected_bytes,
                    got_bytes,
                } => (*section, *expected_bytes, *got_bytes),
                other => panic!("{what}: {other:?}"),
            };
            let want = if len < HEADER_LEN {
                ("header", HEADER_LEN as u64, len as u64)
            } else if len < payload_end {
                ("payload", payload, (len - HEADER_LEN) as u64)
            } else {
                ("payload checksum", 4, (len - payload_end) as u64)
            };
            assert_eq!((section, expected, got), want, "{what}");
            let message = e.to_string();
            assert!(
                message.contains("truncated") && message.contains(section),
                "{what}: {message}"
            );
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn multi_bit_header_damage_is_always_caught() {
    let dir = temp_dir("header-bits");
    let path = dir.join("t.sstab");
    let original = encode(tables(Precision::F32));
    let mut bytes = original.clone();
    let header_bits = HEADER_LEN * 8;
    // Every pair of bits among every 7th header bit (CRC-32 detects all 2-bit errors in
    // messages this short), then bursts of 2–32 consecutive bits (it detects every burst of
    // up to 32 bits). The magic and version are checked before the checksum, so damage there
    // is reported as what it is.
    let mut cases: Vec<Vec<usize>> = Vec::new();
    let picks: Vec<usize> = (0..header_bits).step_by(7).collect();
    for (i, a) in picks.iter().enumerate() {
        for b in &picks[i + 1..] {
            cases.push(vec![*a, *b]);
        }
    }
    for start in (0..header_bits - 32).step_by(13) {
        for len in [2, 5, 17, 32] {
            cases.push((start..start + len).collect());
        }
    }
    let mut kinds = [0usize; 3];
    for bits in &cases {
        for &bit in bits {
            bytes[bit / 8] ^= 1 << (bit % 8);
        }
        let first_byte = bits[0] / 8;
        let result = file::read_table_set(&bytes);
        match (&result, first_byte) {
            (Err(TableFileError::BadMagic { .. }), 0..8) => kinds[0] += 1,
            (Err(TableFileError::UnsupportedVersion { .. }), 8..12) => kinds[1] += 1,
            (Err(TableFileError::HeaderChecksum { stored, computed }), _) => {
                assert_ne!(stored, computed);
                kinds[2] += 1
            }
            _ => panic!("header bits {bits:?} flipped: {result:?}"),
        }
        for &bit in bits {
            bytes[bit / 8] ^= 1 << (bit % 8);
        }
    }
    assert_eq!(bytes, original, "every flip was undone");
    assert!(kinds.iter().all(|k| *k > 0), "{kinds:?}");
    // The on-disk path agrees on a sample.
    for bits in cases.iter().step_by(97) {
        let mut damaged = original.clone();
        for &bit in bits {
            damaged[bit / 8] ^= 1 << (bit % 8);
        }
        load_err(&path, &damaged, &format!("bits {bits:?} on disk"));
    }
    fs::remove_dir_all(&dir).unwrap();
}

/// Header fields edited with the checksum recomputed: each is validated and named.
#[test]
fn edited_header_fields_are_each_validated() {
    let dir = temp_dir("fields");
    let path = dir.join("t.sstab");
    for precision in [Precision::F32, Precision::F16] {
        let set = tables(precision);
        let original = encode(set);
        let edit = |f: &dyn Fn(&mut Vec<u8>)| {
            let mut b = original.clone();
            f(&mut b);
            fix_header_crc(&mut b);
            b
        };
        let put_f64 = |b: &mut Vec<u8>, at: usize, x: f64| {
            b[at..at + 8].copy_from_slice(&x.to_le_bytes());
        };
        let put_u32 = |b: &mut Vec<u8>, at: usize, x: u32| {
            b[at..at + 4].copy_from_slice(&x.to_le_bytes());
        };
        type Check = fn(&TableFileError) -> bool;
        let mut cases: Vec<(String, Vec<u8>, Check, &str)> = Vec::new();
        for code in [2u8, 3, 0x7f, 0xff] {
            cases.push((
                format!("precision code {code}"),
                edit(&|b| b[PRECISION_AT] = code),
                |e| matches!(e, TableFileError::UnknownPrecision(_)),
                "precision",
            ));
        }
        // The other precision: valid code, but the payload length no longer matches.
        cases.push((
            "precision swapped".into(),
            edit(&|b| b[PRECISION_AT] ^= 1),
            |e| {
                matches!(
                    e,
                    TableFileError::PayloadLength { .. } | TableFileError::BadPadding(_)
                )
            },
            "",
        ));
        cases.push((
            "padding byte".into(),
            edit(&|b| b[PADDING_AT] = 1),
            |e| matches!(e, TableFileError::BadPadding(_)),
            "padding",
        ));
        cases.push((
            "scale exponent out of range".into(),
            edit(&|b| b[SCALE_AT] = 61),
            |e| matches!(e, TableFileError::BadPadding(_)),
            "scale",
        ));
        for (name, value) in [
            ("bottom NaN", f64::NAN),
            ("bottom negative", -6360.0),
            ("bottom zero", 0.0),
            ("bottom above top", 7000.0),
            ("bottom infinite", f64::INFINITY),
        ] {
            cases.push((
                name.into(),
                edit(&|b| put_f64(b, SHELL_AT, value)),
                |e| matches!(e, TableFileError::BadShell { .. }),
                "shell",
            ));
        }
        for value in [f64::NAN, 1.5, -1.0001] {
            cases.push((
                format!("mu_s_min {value}"),
                edit(&|b| put_f64(b, SHELL_AT + 16, value)),
                |e| matches!(e, TableFileError::BadShell { .. }),
                "mu_s_min",
            ));
        }
        for field in 0..8 {
            for value in [0u32, 1, 5000, u32::MAX] {
                cases.push((
                    format!("size field {field} = {value}"),
                    edit(&|b| put_u32(b, SIZES_AT + 4 * field, value)),
                    |e| matches!(e, TableFileError::BadSizes(_)),
                    "sizes",
                ));
            }
            // A valid size that changes the payload length the sizes imply.
            cases.push((
                format!("size field {field} doubled"),
                edit(&|b| {
                    let at = SIZES_AT + 4 * field;
                    let n = u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
                    put_u32(b, at, n * 2)
                }),
                |e| matches!(e, TableFileError::PayloadLength { .. }),
                "payload",
            ));
        }
        cases.push((
            "odd scattering_mu".into(),
            edit(&|b| put_u32(b, SIZES_AT + 12, 7)),
            |e| matches!(e, TableFileError::BadSizes(_)),
            "even",
        ));
        for delta in [1i64, -1, 1 << 40] {
            cases.push((
                format!("payload length {delta:+}"),
                edit(&|b| {
                    let at = PAYLOAD_LEN_AT;
                    let n = u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
                    b[at..at + 8].copy_from_slice(&n.wrapping_add(delta as u64).to_le_bytes())
                }),
                |e| matches!(e, TableFileError::PayloadLength { .. }),
                "payload",
            ));
        }
        // The largest sizes the reader accepts, with a consistent payload length: a small
        // file claiming ~1.6 GB must be refused from its length, before any allocation.
        cases.push((
            "huge consistent sizes".into(),
            edit(&|b| {
                let sizes = TableSizes {
                    transmittance_mu: 4096,
                    transmittance_r: 4096,
                    scattering_r: 64,
                    scattering_mu: 256,
                    scattering_mu_s: 64,
                    scattering_nu: 64,
                    irradiance_mu_s: 4096,
                    irradiance_r: 4096,
                };
                let fields = [
                    sizes.transmittance_mu,
                    sizes.transmittance_r,
                    sizes.scattering_r,
                    sizes.scattering_mu,
                    sizes.scattering_mu_s,
                    sizes.scattering_nu,
                    sizes.irradiance_mu_s,
                    sizes.irradiance_r,
                ];
                for (i, n) in fields.iter().enumerate() {
                    put_u32(b, SIZES_AT + 4 * i, *n as u32);
                }
                let len = file::payload_len(&sizes, precision).unwrap();
                b[PAYLOAD_LEN_AT..PAYLOAD_LEN_AT + 8].copy_from_slice(&len.to_le_bytes());
            }),
            |e| {
                matches!(
                    e,
                    TableFileError::Truncated {
                        section: "payload",
                        ..
                    }
                )
            },
            "truncated",
        ));
        for (what, bytes, check, word) in &cases {
            let what = format!("{precision}, {what}");
            let start = std::time::Instant::now();
            let e = load_err(&path, bytes, &what);
            assert!(check(&e), "{what}: {e:?}");
            assert!(e.to_string().contains(word), "{what}: '{e}' lacks '{word}'");
            // Refused from the header alone: no reading or decoding of a large payload.
            assert!(start.elapsed().as_secs_f64() < 1.0, "{what}: slow refusal");
            let in_memory = file::read_table_set(bytes).unwrap_err();
            assert_eq!(
                std::mem::discriminant(&in_memory),
                std::mem::discriminant(&e),
                "{what}"
            );
        }
        // Fields without redundancy (hash, orders) are protected by the header checksum
        // against damage and by `load_expecting` against a mix-up: with the checksum
        // recomputed, a changed hash is a parameter mismatch for the caller that knows the
        // hash it wants.
        let other_hash = edit(&|b| b[12] ^= 0x40);
        fs::write(&path, &other_hash).unwrap();
        match file::load_expecting(&path, set.parameter_hash) {
            Err(TableFileError::ParameterMismatch { expected, found }) => {
                assert_eq!(expected, set.parameter_hash);
                assert_eq!(found, set.parameter_hash ^ 0x40);
            }
            other => panic!("{precision}: changed hash: {other:?}"),
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn payload_damage_is_a_checksum_error() {
    let dir = temp_dir("payload");
    let path = dir.join("t.sstab");
    for precision in [Precision::F32, Precision::F16] {
        let set = tables(precision);
        let original = encode(set);
        let payload_end = original.len() - 4;
        let payload = HEADER_LEN..payload_end;
        let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
        // Single bits spread over every section and over the stored checksum.
        for k in 0..64 {
            let at = HEADER_LEN + (original.len() - HEADER_LEN) * k / 64;
            let mut b = original.clone();
            b[at] ^= 1 << (k % 8);
            cases.push((format!("bit {} of byte {at}", k % 8), b));
        }
        let mut last = original.clone();
        *last.last_mut().unwrap() ^= 0x80;
        cases.push(("last bit".into(), last));
        // Zeroed and 0xff-filled 64-byte blocks (a lost disk sector, a bad copy).
        for k in 0..8 {
            let at = payload.start + (payload.len() - 64) * k / 7;
            for fill in [0u8, 0xff] {
                let mut b = original.clone();
                b[at..at + 64].fill(fill);
                if b != original {
                    cases.push((format!("64 bytes at {at} set to {fill:#x}"), b));
                }
            }
        }
        // The two 4D tables (equal sizes) swapped: same bytes, other order.
        let four_d = match precision {
            Precision::F32 => 4,
            Precision::F16 => 2,
        } * set.sizes.scattering_texels()
            * 3;
        let mie_at = payload_end - four_d;
        let scattering_at = mie_at - four_d;
        let mut swapped = original.clone();
        swapped[scattering_at..payload_end].rotate_left(four_d);
        cases.push(("scattering and Mie swapped".into(), swapped));
        // Another atmosphere's payload of exactly the same size behind this header.
        let mars = {
            let atm = Atmosphere::preset("mars").unwrap().rgb();
            let options = PrecomputeOptions {
                sizes: set.sizes,
                orders: Orders::Fixed(1),
                precision,
                ..PrecomputeOptions::default()
            };
            encode(&precompute(&atm, &options, &|_| {}).unwrap().0)
        };
        assert_eq!(mars.len(), original.len());
        let mut spliced = original.clone();
        spliced[payload.clone()].copy_from_slice(&mars[payload.clone()]);
        cases.push(("Mars payload behind an Earth header".into(), spliced));
        for (what, bytes) in &cases {
            let what = format!("{precision}, {what}");
            match load_err(&path, bytes, &what) {
                TableFileError::PayloadChecksum { stored, computed } => {
                    assert_ne!(stored, computed, "{what}")
                }
                other => panic!("{what}: {other:?}"),
            }
        }
        // The undamaged file still loads, identical to what was saved.
        fs::write(&path, &original).unwrap();
        assert_eq!(&file::load(&path).unwrap(), set);
        let e = load_err(&path, &cases[0].1, "message");
        assert!(e.to_string().starts_with("table data is corrupt"), "{e}");
    }
    fs::remove_dir_all(&dir).unwrap();
}
