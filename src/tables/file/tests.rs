//! Unit tests of the table file format ([`super`]): the documented layout, bit-identical round
//! trips, and every error the reader and the writer report.

use super::*;
use crate::testing::{random_table_set, scratch_dir, SplitMix64};

fn small_sizes() -> TableSizes {
    TableSizes::default().scaled(0.125)
}

/// A small table set with finite pseudo-random values in [−1, 3).
fn sample_set(precision: Precision, seed: u64) -> TableSet {
    random_table_set(
        small_sizes(),
        precision,
        seed,
        -1.0..3.0,
        0x0123_4567_89ab_cdef ^ seed,
    )
}

fn to_bytes(set: &TableSet) -> Vec<u8> {
    let mut v = Vec::new();
    write_table_set(set, &mut v).expect("write");
    v
}

fn bits4(t: &ScatteringTable) -> Vec<u32> {
    match t {
        ScatteringTable::F32(t) => t.data.iter().map(|x| x.to_bits()).collect(),
        ScatteringTable::F16(t) => t.data.iter().map(|x| x.to_bits() as u32).collect(),
    }
}

fn assert_bit_identical(a: &TableSet, b: &TableSet) {
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(a.sizes, b.sizes);
    assert_eq!(a.parameter_hash, b.parameter_hash);
    assert_eq!(a.orders, b.orders);
    assert_eq!(a.precision(), b.precision());
    for (x, y) in [
        (a.shell.bottom_radius_km, b.shell.bottom_radius_km),
        (a.shell.top_radius_km, b.shell.top_radius_km),
        (a.shell.horizon_distance_km, b.shell.horizon_distance_km),
        (a.shell.mu_s_min, b.shell.mu_s_min),
    ] {
        assert_eq!(x.to_bits(), y.to_bits());
    }
    assert_eq!(
        (a.transmittance.width(), a.transmittance.height()),
        (b.transmittance.width(), b.transmittance.height())
    );
    assert_eq!(
        bits(&a.transmittance.optical_depth().data),
        bits(&b.transmittance.optical_depth().data)
    );
    assert_eq!(
        (a.irradiance.width, a.irradiance.height),
        (b.irradiance.width, b.irradiance.height)
    );
    assert_eq!(bits(&a.irradiance.data), bits(&b.irradiance.data));
    assert_eq!(bits4(&a.scattering), bits4(&b.scattering));
    assert_eq!(
        bits4(&a.single_mie_scattering),
        bits4(&b.single_mie_scattering)
    );
}

/// Rewrites the header CRC after a deliberate edit, so later checks are reached.
fn fix_header_crc(bytes: &mut [u8]) {
    let crc = crc32fast::hash(&bytes[..HEADER_CHECKED_LEN]);
    bytes[HEADER_CHECKED_LEN..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
}

/// Reads the file of `sample_set(precision, seed)` after `edit` changed its bytes.
fn read_edited(
    precision: Precision,
    seed: u64,
    edit: impl FnOnce(&mut Vec<u8>),
) -> Result<TableSet, TableFileError> {
    let mut bytes = to_bytes(&sample_set(precision, seed));
    edit(&mut bytes);
    read_table_set(&bytes)
}

fn temp_dir(name: &str) -> PathBuf {
    scratch_dir(&format!("file-test-{name}"))
}

#[test]
fn header_layout_is_as_documented() {
    let set = sample_set(Precision::F16, 1);
    let bytes = to_bytes(&set);
    assert_eq!(&bytes[..8], b"SKYSCTAB");
    assert_eq!(bytes[8..12], FORMAT_VERSION.to_le_bytes());
    assert_eq!(bytes[12..20], set.parameter_hash.to_le_bytes());
    assert_eq!(bytes[20], 1);
    // Values in [−1, 3) put the largest near 3 → exponent 14 − 1 − 1 = 12.
    assert_eq!(bytes[21..24], [12, 12, 0]);
    assert_eq!(set.scattering.scale_log2(), 12);
    assert_eq!(bytes[24..28], 4u32.to_le_bytes());
    assert_eq!(bytes[28..36], 6360.0f64.to_le_bytes());
    assert_eq!(bytes[36..44], 6420.0f64.to_le_bytes());
    assert_eq!(bytes[44..52], (-0.2f64).to_le_bytes());
    let sizes = size_fields(&set.sizes);
    for (k, n) in sizes.iter().enumerate() {
        assert_eq!(bytes[52 + 4 * k..56 + 4 * k], (*n as u32).to_le_bytes());
    }
    let payload = payload_len(&set.sizes, Precision::F16).unwrap();
    assert_eq!(bytes[84..92], payload.to_le_bytes());
    assert_eq!(bytes[92..96], crc32fast::hash(&bytes[..92]).to_le_bytes());
    assert_eq!(bytes.len() as u64, HEADER_LEN as u64 + payload + 4);
    let end = bytes.len() - 4;
    assert_eq!(
        bytes[end..],
        crc32fast::hash(&bytes[HEADER_LEN..end]).to_le_bytes()
    );
    // The payload starts with the transmittance table.
    assert_eq!(
        bytes[96..100],
        set.transmittance.optical_depth().data[0]
            .to_bits()
            .to_le_bytes()
    );
}

#[test]
fn round_trip_f32_is_bit_identical() {
    let set = sample_set(Precision::F32, 2);
    let back = read_table_set(&to_bytes(&set)).expect("read");
    assert_eq!(back, set);
    assert_bit_identical(&back, &set);
}

#[test]
fn round_trip_f16_is_bit_identical() {
    let set = sample_set(Precision::F16, 3);
    assert_eq!(set.precision(), Precision::F16);
    let back = read_table_set(&to_bytes(&set)).expect("read");
    assert_eq!(back, set);
    assert_bit_identical(&back, &set);
}

#[test]
fn round_trip_keeps_non_finite_values_and_nan_payloads() {
    let mut set = sample_set(Precision::F32, 4);
    let specials = [
        f32::NAN,
        f32::from_bits(0x7fc0_1234),
        f32::from_bits(0xffa0_0001),
        f32::INFINITY,
        f32::NEG_INFINITY,
        -0.0,
        f32::from_bits(1),
    ];
    set.transmittance
        .edit_optical_depth(|t| t.data[..specials.len()].copy_from_slice(&specials));
    if let ScatteringTable::F32(t) = &mut set.scattering {
        t.data[..specials.len()].copy_from_slice(&specials);
    }
    let back = read_table_set(&to_bytes(&set)).expect("read");
    assert_bit_identical(&back, &set);

    let mut set = sample_set(Precision::F16, 5);
    if let ScatteringTable::F16(t) = &mut set.single_mie_scattering {
        t.data[0] = f16::from_bits(0x7e01);
        t.data[1] = f16::INFINITY;
        t.data[2] = f16::from_bits(0x8000);
    }
    let back = read_table_set(&to_bytes(&set)).expect("read");
    assert_bit_identical(&back, &set);
}

#[test]
fn save_and_load_round_trip_leaves_no_temporary_files() {
    let dir = temp_dir("save-load");
    let path = dir.join("tables.sstab");
    let a = sample_set(Precision::F32, 6);
    save(&a, &path).expect("save");
    assert_eq!(load(&path).expect("load"), a);
    // Saving again replaces the file.
    let b = sample_set(Precision::F16, 7);
    save(&b, &path).expect("save over");
    assert_eq!(load_expecting(&path, b.parameter_hash).expect("load"), b);
    let names: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("tables.sstab")]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncation_errors_name_the_section() {
    let bytes = to_bytes(&sample_set(Precision::F32, 8));
    let payload = bytes.len() - HEADER_LEN - 4;
    for (len, section) in [
        (0, "header"),
        (5, "header"),
        (10, "header"),
        (HEADER_LEN - 1, "header"),
        (HEADER_LEN, "payload"),
        (HEADER_LEN + 1000, "payload"),
        (bytes.len() - 4, "payload checksum"),
        (bytes.len() - 1, "payload checksum"),
    ] {
        match read_table_set(&bytes[..len]) {
            Err(TableFileError::Truncated { section: s, .. }) => assert_eq!(s, section),
            other => panic!("length {len}: {other:?}"),
        }
    }
    let e = read_table_set(&bytes[..HEADER_LEN + 1000]).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("table file is truncated: payload needs {payload} bytes, only 1000 present")
    );
}

#[test]
fn bad_magic() {
    let e = read_edited(Precision::F32, 9, |bytes| bytes[3] = b'x').unwrap_err();
    assert!(matches!(e, TableFileError::BadMagic { .. }), "{e:?}");
    assert!(e.to_string().contains("not a skyscatter table file"), "{e}");
    // A short prefix that is not the magic is also "bad magic", not "truncated".
    assert!(matches!(
        read_table_set(b"PK\x03"),
        Err(TableFileError::BadMagic { .. })
    ));
}

#[test]
fn unsupported_version() {
    match read_edited(Precision::F32, 10, |bytes| {
        bytes[8..12].copy_from_slice(&1u32.to_le_bytes())
    }) {
        // Version 1 stored the transmittance itself, not its optical depth.
        Err(TableFileError::UnsupportedVersion {
            found: 1,
            supported: FORMAT_VERSION,
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn header_checksum() {
    let result = read_edited(Precision::F32, 11, |bytes| bytes[30] ^= 0x10);
    assert!(matches!(result, Err(TableFileError::HeaderChecksum { .. })));
}

#[test]
fn unknown_precision_and_bad_padding() {
    let result = read_edited(Precision::F32, 12, |bytes| {
        bytes[20] = 7;
        fix_header_crc(bytes);
    });
    assert!(matches!(result, Err(TableFileError::UnknownPrecision(7))));
    let result = read_edited(Precision::F32, 12, |bytes| {
        bytes[22] = 1;
        fix_header_crc(bytes);
    });
    assert!(matches!(result, Err(TableFileError::BadPadding([0, 1, 0]))));
}

#[test]
fn bad_shell() {
    let original = to_bytes(&sample_set(Precision::F32, 13));
    let cases: [(usize, f64); 7] = [
        (28, f64::NAN),
        (28, 0.0),
        (28, -1.0),
        (36, f64::INFINITY),
        (36, 6000.0), // top below bottom
        (36, 6360.0), // top == bottom
        (44, 1.5),    // mu_s_min is a cosine
    ];
    for (offset, value) in cases {
        let mut bytes = original.clone();
        bytes[offset..offset + 8].copy_from_slice(&value.to_le_bytes());
        fix_header_crc(&mut bytes);
        match read_table_set(&bytes) {
            Err(TableFileError::BadShell { .. }) => {}
            other => panic!("offset {offset} value {value}: {other:?}"),
        }
    }
}

#[test]
fn bad_sizes() {
    let original = to_bytes(&sample_set(Precision::F32, 14));
    for (field, value) in [
        (0usize, 0u32),
        (1, 1),
        (3, 7), // scattering_mu odd
        (5, u32::MAX),
        (7, 4097),
    ] {
        let mut bytes = original.clone();
        let at = 52 + 4 * field;
        bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
        fix_header_crc(&mut bytes);
        match read_table_set(&bytes) {
            Err(TableFileError::BadSizes(_)) => {}
            other => panic!("field {field} = {value}: {other:?}"),
        }
    }
    // Every axis in range but too many scattering texels in total.
    let mut bytes = original.clone();
    for field in 2..6 {
        let at = 52 + 4 * field;
        bytes[at..at + 4].copy_from_slice(&4096u32.to_le_bytes());
    }
    fix_header_crc(&mut bytes);
    let e = read_table_set(&bytes).unwrap_err();
    assert!(matches!(e, TableFileError::BadSizes(_)), "{e:?}");
    assert!(e.to_string().contains("texels"), "{e}");
}

#[test]
fn payload_length_must_match_the_sizes() {
    let original = to_bytes(&sample_set(Precision::F32, 15));
    let implied = payload_len(&small_sizes(), Precision::F32).unwrap();
    for claimed in [0, implied - 1, implied + 1, u64::MAX] {
        let mut bytes = original.clone();
        bytes[84..92].copy_from_slice(&claimed.to_le_bytes());
        fix_header_crc(&mut bytes);
        match read_table_set(&bytes) {
            Err(TableFileError::PayloadLength {
                header_says,
                sizes_imply,
            }) => assert_eq!((header_says, sizes_imply), (claimed, implied)),
            other => panic!("{claimed}: {other:?}"),
        }
    }
    // Larger sizes whose payload the buffer does not hold: truncated, nothing allocated.
    let mut bytes = original.clone();
    let mut sizes = small_sizes();
    sizes.scattering_r = 4096;
    sizes.scattering_mu = 4096;
    sizes.scattering_mu_s = 2;
    let at = 52 + 4 * 2;
    bytes[at..at + 4].copy_from_slice(&4096u32.to_le_bytes());
    bytes[at + 4..at + 8].copy_from_slice(&4096u32.to_le_bytes());
    bytes[at + 8..at + 12].copy_from_slice(&2u32.to_le_bytes());
    let big = payload_len(&sizes, Precision::F32).unwrap();
    bytes[84..92].copy_from_slice(&big.to_le_bytes());
    fix_header_crc(&mut bytes);
    assert!(matches!(
        read_table_set(&bytes),
        Err(TableFileError::Truncated {
            section: "payload",
            ..
        })
    ));
}

#[test]
fn payload_checksum() {
    let result = read_edited(Precision::F16, 16, |bytes| bytes[HEADER_LEN + 123] ^= 0x01);
    assert!(matches!(
        result,
        Err(TableFileError::PayloadChecksum { .. })
    ));
}

#[test]
fn trailing_bytes() {
    let result = read_edited(Precision::F32, 17, |bytes| bytes.extend_from_slice(&[0; 5]));
    assert!(matches!(result, Err(TableFileError::TrailingBytes(5))));
}

#[test]
fn parameter_mismatch_and_io_errors() {
    let dir = temp_dir("mismatch");
    let path = dir.join("t.sstab");
    let set = sample_set(Precision::F32, 18);
    save(&set, &path).unwrap();
    match load_expecting(&path, set.parameter_hash ^ 1) {
        Err(TableFileError::ParameterMismatch { expected, found }) => {
            assert_eq!(
                (expected, found),
                (set.parameter_hash ^ 1, set.parameter_hash)
            );
        }
        other => panic!("{other:?}"),
    }
    match load(dir.join("missing.sstab")) {
        Err(TableFileError::Io { source, .. }) => {
            assert_eq!(source.kind(), io::ErrorKind::NotFound)
        }
        other => panic!("{other:?}"),
    }
    // Saving into a directory that does not exist fails cleanly.
    assert!(matches!(
        save(&set, dir.join("no-such-dir").join("t.sstab")),
        Err(TableFileError::Io { .. })
    ));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn file_too_large_is_refused_without_reading() {
    let dir = temp_dir("too-large");
    let path = dir.join("huge.sstab");
    let f = File::create(&path).unwrap();
    // Sparse on most file systems: no disk space is used.
    if f.set_len(MAX_FILE_LEN + 1).is_ok() {
        drop(f);
        match load(&path) {
            Err(TableFileError::FileTooLarge { len, max, .. }) => {
                assert_eq!((len, max), (MAX_FILE_LEN + 1, MAX_FILE_LEN))
            }
            other => panic!("{other:?}"),
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writer_failure_and_inconsistent_sets() {
    struct Failing;
    impl Write for Failing {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::Error::other("disk full"))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    let set = sample_set(Precision::F32, 19);
    assert!(matches!(
        write_table_set(&set, &mut Failing),
        Err(TableFileError::WriteFailed(_))
    ));

    let mut bad = set.clone();
    bad.transmittance.edit_optical_depth(|t| {
        t.data.pop();
    });
    assert!(matches!(
        write_table_set(&bad, &mut Vec::new()),
        Err(TableFileError::Inconsistent(_))
    ));
    let mut bad = set.clone();
    bad.single_mie_scattering = set.with_precision(Precision::F16).single_mie_scattering;
    assert!(matches!(
        write_table_set(&bad, &mut Vec::new()),
        Err(TableFileError::Inconsistent(_))
    ));
    let mut bad = set.clone();
    bad.sizes.scattering_mu = 3;
    assert!(matches!(
        write_table_set(&bad, &mut Vec::new()),
        Err(TableFileError::BadSizes(_))
    ));
    let mut bad = set.clone();
    bad.shell = Shell::new(6420.0, 6360.0, -0.2);
    let mut out = Vec::new();
    assert!(matches!(
        write_table_set(&bad, &mut out),
        Err(TableFileError::BadShell { .. })
    ));
    assert!(out.is_empty(), "nothing is written for an invalid set");
}

#[test]
fn max_file_len_covers_the_largest_valid_sizes() {
    let sizes = TableSizes {
        transmittance_mu: TableSizes::MAX_AXIS,
        transmittance_r: TableSizes::MAX_AXIS,
        scattering_r: 2048,
        scattering_mu: 2048,
        scattering_mu_s: 8,
        scattering_nu: 2,
        irradiance_mu_s: TableSizes::MAX_AXIS,
        irradiance_r: TableSizes::MAX_AXIS,
    };
    assert_eq!(sizes.scattering_texels(), TableSizes::MAX_SCATTERING_TEXELS);
    let payload = payload_len(&sizes, Precision::F32).unwrap();
    assert_eq!(HEADER_LEN as u64 + payload + 4, MAX_FILE_LEN);
}

#[test]
fn random_headers_never_panic() {
    let valid = to_bytes(&sample_set(Precision::F32, 20));
    let mut rng = SplitMix64::new(21);
    for _ in 0..5000 {
        let mut bytes = valid.clone();
        // Scramble a few header fields after the version, keep the CRC valid.
        for _ in 0..1 + rng.next_u64() % 4 {
            let at = 20 + (rng.next_u64() % (HEADER_CHECKED_LEN as u64 - 20)) as usize;
            bytes[at] = rng.next_u64() as u8;
        }
        fix_header_crc(&mut bytes);
        let cut = (rng.next_u64() % (bytes.len() as u64 + 1)) as usize;
        let _ = read_table_set(&bytes);
        let _ = read_table_set(&bytes[..cut]);
    }
}
