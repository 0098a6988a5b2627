//! Replays every committed fuzz corpus file (`fuzz/corpus/<target>/`) through the same library
//! entry points the cargo-fuzz targets call ([`skyscatter::fuzzing`]), on stable Rust, so a
//! corpus file that once found a bug stays a regression test. Also feeds each target a few
//! thousand deterministic pseudo-random inputs, mutated from the corpus, so that the checks
//! themselves run on more than the seeds.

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

/// splitmix64.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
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
    let mut rng = Rng(0x5eed ^ target.len() as u64);
    for _ in 0..mutations {
        let (_, seed) = &files[rng.next() as usize % files.len()];
        let mut bytes = seed.clone();
        for _ in 0..1 + rng.next() % 4 {
            let at = if bytes.is_empty() {
                0
            } else {
                rng.next() as usize % bytes.len()
            };
            match rng.next() % 5 {
                0 if !bytes.is_empty() => bytes[at] ^= 1 << (rng.next() % 8),
                1 if !bytes.is_empty() => bytes[at] = rng.next() as u8,
                2 => bytes.truncate(at),
                3 => bytes.insert(at, rng.next() as u8),
                _ => {
                    let n = rng.next() as usize % 16;
                    bytes.extend((0..n).map(|_| rng.next() as u8));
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
