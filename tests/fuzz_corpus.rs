//! Replays every committed fuzz corpus file (`fuzz/corpus/<target>/`) through the same library
//! entry points the cargo-fuzz targets call ([`skyscatter::fuzzing`]), on stable Rust, so a
//! corpus file that once found a bug stays a regression test. Also feeds each target a few
//! thousand deterministic pseudo-random inputs, mutated from the corpus, so that the checks
//! themselves run on more than the seeds.

use skyscatter::testing::SplitMix64;
use std::path::{Path, PathBuf};

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no corpus in {}", dir.display());
    files
}

/// Replays the corpus, then `mutations` inputs made by flipping, overwriting, truncating and
/// extending corpus files at random.
fn replay(target: &str, check: fn(&[u8]), mutations: usize) {
    let files = corpus(target);
    for (path, bytes) in &files {
        let result = std::panic::catch_unwind(|| check(bytes));
        assert!(
            result.is_ok(),
            "{target}: corpus file {} fails",
            path.display()
        );
    }
    let mut rng = SplitMix64::new(0x5eed ^ target.len() as u64);
    for _ in 0..mutations {
        let (_, seed) = &files[rng.next_u64() as usize % files.len()];
        let mut bytes = seed.clone();
        for _ in 0..1 + rng.next_u64() % 4 {
            let at = if bytes.is_empty() {
                0
            } else {
                rng.next_u64() as usize % bytes.len()
            };
            match rng.next_u64() % 5 {
                0 if !bytes.is_empty() => bytes[at] ^= 1 << (rng.next_u64() % 8),
                1 if !bytes.is_empty() => bytes[at] = rng.next_u64() as u8,
                2 => bytes.truncate(at),
                3 => bytes.insert(at, rng.next_u64() as u8),
                _ => {
                    let n = rng.next_u64() as usize % 16;
                    bytes.extend((0..n).map(|_| rng.next_u64() as u8));
                }
            }
        }
        let result = std::panic::catch_unwind(|| check(&bytes));
        assert!(result.is_ok(), "{target}: mutated input {bytes:02x?} fails");
    }
}

#[test]
fn mapping_roundtrip_corpus() {
    replay(
        "mapping_roundtrip",
        skyscatter::fuzzing::mapping_roundtrip,
        20_000,
    );
}

#[test]
fn table_file_corpus() {
    replay("table_file", skyscatter::fuzzing::table_file, 2_000);
}

#[test]
fn scene_file_corpus() {
    replay("scene_file", skyscatter::fuzzing::scene_file, 2_000);
}
