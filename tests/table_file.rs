//! Corrupt-file matrix for the table file format, through the public API only: truncations,
//! bit flips, trailing garbage, wrong hashes, empty and random files. Every case must be an
//! `Err` naming the right problem, never a panic.

use skyscatter::mapping::TableSizes;
use skyscatter::tables::file::{self, TableFileError, HEADER_LEN};
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::{random_table_set, scratch_dir, SplitMix64};
use std::fs;
use std::path::PathBuf;

/// A small table set (1/8 of the default sizes) with pseudo-random values in [0, 2).
fn sample_set(precision: Precision, seed: u64) -> TableSet {
    let sizes = TableSizes::default().scaled(0.125);
    random_table_set(
        sizes,
        precision,
        seed,
        0.0..2.0,
        0xfeed_0000_0000_0000 | seed,
    )
}

fn encode(set: &TableSet) -> Vec<u8> {
    let mut bytes = Vec::new();
    file::write_table_set(set, &mut bytes).expect("write");
    bytes
}

/// A fresh directory for one test, removed by the test when it passes.
fn temp_dir(name: &str) -> PathBuf {
    scratch_dir(&format!("table-file-{name}"))
}

fn is_length_error(e: &TableFileError) -> bool {
    matches!(
        e,
        TableFileError::Truncated { .. } | TableFileError::PayloadLength { .. }
    )
}

#[test]
fn round_trips_through_files_are_bit_identical() {
    let dir = temp_dir("round-trip");
    for (k, precision) in [Precision::F32, Precision::F16].into_iter().enumerate() {
        let set = sample_set(precision, k as u64);
        let path = dir.join(format!("{k}.sstab"));
        file::save(&set, &path).unwrap();
        let back = file::load_expecting(&path, set.parameter_hash).unwrap();
        assert_eq!(back, set);
        assert_eq!(back.precision(), precision);
        let bits = |t: &TableSet| {
            t.transmittance
                .optical_depth()
                .data
                .iter()
                .chain(&t.irradiance.data)
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&set));
        assert_eq!(fs::read(&path).unwrap(), encode(&set));
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncation_at_any_offset_is_a_length_error() {
    for precision in [Precision::F32, Precision::F16] {
        let bytes = encode(&sample_set(precision, 1));
        let mut offsets: Vec<usize> = (0..=HEADER_LEN).collect();
        let payload_end = bytes.len() - 4;
        for k in 1..=50 {
            offsets.push(HEADER_LEN + (payload_end - HEADER_LEN) * k / 51);
        }
        offsets.extend([
            payload_end,
            payload_end + 1,
            payload_end + 3,
            bytes.len() - 1,
        ]);
        for len in offsets {
            match file::read_table_set(&bytes[..len]) {
                Err(e) if is_length_error(&e) => {}
                other => panic!("{precision} truncated to {len} bytes: {other:?}"),
            }
        }
    }
}

#[test]
fn truncated_files_on_disk_are_length_errors() {
    let dir = temp_dir("truncated");
    let bytes = encode(&sample_set(Precision::F32, 2));
    let path = dir.join("t.sstab");
    for len in [
        0,
        1,
        8,
        11,
        12,
        50,
        HEADER_LEN - 1,
        HEADER_LEN,
        HEADER_LEN + 1,
    ]
    .into_iter()
    .chain((1..=10).map(|k| HEADER_LEN + (bytes.len() - HEADER_LEN) * k / 11))
    .chain([bytes.len() - 4, bytes.len() - 1])
    {
        fs::write(&path, &bytes[..len]).unwrap();
        match file::load(&path) {
            Err(e) if is_length_error(&e) => {}
            other => panic!("file truncated to {len} bytes: {other:?}"),
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_header_bit_flip_is_rejected() {
    let mut bytes = encode(&sample_set(Precision::F32, 3));
    for bit in 0..HEADER_LEN * 8 {
        let (byte, mask) = (bit / 8, 1u8 << (bit % 8));
        bytes[byte] ^= mask;
        let result = file::read_table_set(&bytes);
        bytes[byte] ^= mask;
        match (byte, &result) {
            (0..8, Err(TableFileError::BadMagic { .. }))
            | (8..12, Err(TableFileError::UnsupportedVersion { .. }))
            | (12.., Err(TableFileError::HeaderChecksum { .. })) => {}
            _ => panic!("flipping bit {bit} of the header: {result:?}"),
        }
    }
    assert!(file::read_table_set(&bytes).is_ok(), "flips were undone");
}

#[test]
fn payload_bit_flips_are_checksum_errors() {
    for precision in [Precision::F32, Precision::F16] {
        let mut bytes = encode(&sample_set(precision, 4));
        let bits = (bytes.len() - HEADER_LEN) * 8;
        // Every 5th bit of the payload and of its checksum, plus the very last bit.
        for bit in (0..bits).step_by(5).chain([bits - 1]) {
            let (byte, mask) = (HEADER_LEN + bit / 8, 1u8 << (bit % 8));
            bytes[byte] ^= mask;
            let result = file::read_table_set(&bytes);
            bytes[byte] ^= mask;
            match result {
                Err(TableFileError::PayloadChecksum { stored, computed }) => {
                    assert_ne!(stored, computed)
                }
                other => panic!("{precision}: flipping payload bit {bit}: {other:?}"),
            }
        }
        assert!(file::read_table_set(&bytes).is_ok(), "flips were undone");
    }
}

#[test]
fn payload_bit_flip_on_disk_is_a_checksum_error() {
    let dir = temp_dir("flip");
    let path = dir.join("t.sstab");
    let mut bytes = encode(&sample_set(Precision::F16, 5));
    let at = bytes.len() / 2;
    bytes[at] ^= 0x08;
    fs::write(&path, &bytes).unwrap();
    let e = file::load(&path).unwrap_err();
    assert!(matches!(e, TableFileError::PayloadChecksum { .. }), "{e:?}");
    assert!(e.to_string().contains("corrupt"), "{e}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trailing_garbage_is_rejected() {
    let dir = temp_dir("trailing");
    let path = dir.join("t.sstab");
    let bytes = encode(&sample_set(Precision::F32, 6));
    for extra in [1usize, 3, 4, 1000] {
        let mut long = bytes.clone();
        long.extend((0..extra).map(|i| i as u8));
        match file::read_table_set(&long) {
            Err(TableFileError::TrailingBytes(n)) => assert_eq!(n, extra as u64),
            other => panic!("{extra} trailing bytes: {other:?}"),
        }
        fs::write(&path, &long).unwrap();
        match file::load(&path) {
            Err(TableFileError::TrailingBytes(n)) => assert_eq!(n, extra as u64),
            other => panic!("{extra} trailing bytes on disk: {other:?}"),
        }
    }
    // Two files concatenated.
    let twice = [bytes.as_slice(), bytes.as_slice()].concat();
    assert!(matches!(
        file::read_table_set(&twice),
        Err(TableFileError::TrailingBytes(_))
    ));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wrong_hash_is_a_parameter_mismatch() {
    let dir = temp_dir("hash");
    let path = dir.join("t.sstab");
    let set = sample_set(Precision::F32, 7);
    file::save(&set, &path).unwrap();
    for wrong in [0, set.parameter_hash ^ 1, u64::MAX] {
        match file::load_expecting(&path, wrong) {
            Err(TableFileError::ParameterMismatch { expected, found }) => {
                assert_eq!((expected, found), (wrong, set.parameter_hash))
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(
        file::load_expecting(&path, set.parameter_hash).unwrap(),
        set
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_and_random_files_are_rejected() {
    let dir = temp_dir("garbage");
    let path = dir.join("t.sstab");
    fs::write(&path, b"").unwrap();
    let e = file::load(&path).unwrap_err();
    assert!(
        matches!(e, TableFileError::Truncated { got_bytes: 0, .. }),
        "{e:?}"
    );
    assert!(file::read_table_set(&[]).is_err());

    let mut rng = SplitMix64::new(8);
    for len in [1usize, 7, 8, 95, 96, 97, 4096, 20_000] {
        let bytes: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        fs::write(&path, &bytes).unwrap();
        assert!(file::load(&path).is_err(), "{len} random bytes loaded");
        assert!(file::read_table_set(&bytes).is_err());
        // Random bytes behind a valid magic and version.
        let mut tagged = bytes.clone();
        let prefix = [&b"SKYSCTAB"[..], &1u32.to_le_bytes()].concat();
        let n = prefix.len().min(tagged.len());
        tagged[..n].copy_from_slice(&prefix[..n]);
        assert!(file::read_table_set(&tagged).is_err());
    }
    // A directory is not a table file.
    assert!(matches!(file::load(&dir), Err(TableFileError::Io { .. })));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn error_messages_are_plain_sentences() {
    let bytes = encode(&sample_set(Precision::F32, 9));
    let payload = bytes.len() - HEADER_LEN - 4;
    let e = file::read_table_set(&bytes[..HEADER_LEN + 1000]).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("table file is truncated: payload needs {payload} bytes, only 1000 present")
    );
    let e = file::read_table_set(b"GIF89a\0\0\0\0\0\0").unwrap_err();
    assert!(e.to_string().contains("not a skyscatter table file"), "{e}");
    let mut v1 = bytes.clone();
    v1[8] = 1;
    let e = file::read_table_set(&v1).unwrap_err();
    assert_eq!(
        e.to_string(),
        "table file format version 1 is not supported (this build reads version 2)"
    );
}
