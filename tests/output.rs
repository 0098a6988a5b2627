//! Image output round trips: write PNG / HDR / EXR with `write_image`, read back with
//! `image::open`, plus the error cases and a timing of the per-frame encode.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use skyscatter::render::output::{write_image, ImageFormat, LinearImage, OutputError};
use skyscatter::render::tonemap::{encode_pixel, encode_rgb_to_u32, ToneCurve, ToneMapping};

/// A fresh, empty directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("skyscatter-output-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A small test image with a sky-like gradient, a few extreme and invalid values, and an odd
/// width (tail of the 8-pixel kernel).
fn test_image() -> LinearImage {
    let (w, h) = (37, 19);
    let mut im = LinearImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let u = x as f32 / (w - 1) as f32;
            let v = y as f32 / (h - 1) as f32;
            im.set(
                x,
                y,
                [
                    0.02 + 0.3 * u * v,
                    0.05 + 0.2 * u,
                    0.1 + 0.5 * (1.0 - v) * (0.2 + u),
                ],
            );
        }
    }
    im.set(0, 0, [f32::NAN, 1.0, 1.0]);
    im.set(1, 0, [f32::INFINITY, 0.0, 0.0]);
    im.set(2, 0, [-1.0, -0.5, 0.2]);
    im.set(3, 0, [1e30, 1e30, 1e30]);
    im.set(4, 0, [0.0, 0.0, 0.0]);
    im.set(5, 0, [1e-40, 2e-40, 0.0]);
    im
}

/// Files in `dir` (to check that no temporary file is left behind).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn png_round_trip_equals_viewer_and_oracle() {
    let dir = TempDir::new("png");
    let im = test_image();
    for curve in ToneCurve::ALL {
        let tm = ToneMapping {
            exposure: 4.0,
            white_balance: [1.1, 1.0, 0.8],
            curve,
        };
        let path = dir.path().join(format!("frame-{curve}.PNG"));
        write_image(&path, &im, &tm).unwrap();
        let read = image::open(&path).unwrap().to_rgb8();
        assert_eq!(
            (read.width() as usize, read.height() as usize),
            (im.width, im.height)
        );

        let mut viewer = vec![0u32; im.width * im.height];
        encode_rgb_to_u32(&im.rgb, &mut viewer, &tm);
        let mut differing = 0;
        for y in 0..im.height {
            for x in 0..im.width {
                let got = read.get_pixel(x as u32, y as u32).0;
                let v = viewer[y * im.width + x];
                // Bit-identical to the viewer's frame.
                assert_eq!(
                    got,
                    [(v >> 16) as u8, (v >> 8) as u8, v as u8],
                    "({x}, {y})"
                );
                // Within one code of the exact oracle.
                let o = encode_pixel(im.get(x, y), &tm);
                let o = [(o >> 16) as u8, (o >> 8) as u8, o as u8];
                for c in 0..3 {
                    assert!(
                        got[c].abs_diff(o[c]) <= 1,
                        "({x}, {y}) {got:?} vs oracle {o:?}"
                    );
                }
                differing += usize::from(got != o);
            }
        }
        println!(
            "PNG {curve}: {differing} of {} pixels differ from the oracle by one code",
            im.width * im.height
        );
        assert_eq!(read.get_pixel(0, 0).0, [0, 0, 0], "NaN pixel");
        assert_eq!(read.get_pixel(1, 0).0, [0, 0, 0], "inf pixel");
        assert_eq!(read.get_pixel(3, 0).0, [255, 255, 255], "1e30 pixel");
    }
    assert_eq!(entries(dir.path()).len(), 3, "{:?}", entries(dir.path()));
}

#[test]
fn hdr_round_trip_linear_within_rgbe_precision() {
    let dir = TempDir::new("hdr");
    let im = test_image();
    let path = dir.path().join("frame.hdr");
    // The tone mapping must not matter for HDR.
    let tm = ToneMapping {
        exposure: 123.0,
        ..ToneMapping::default()
    };
    write_image(&path, &im, &tm).unwrap();
    let read = image::open(&path).unwrap().to_rgb32f();
    assert_eq!(
        (read.width() as usize, read.height() as usize),
        (im.width, im.height)
    );
    for y in 0..im.height {
        for x in 0..im.width {
            let got = read.get_pixel(x as u32, y as u32).0;
            let want = im
                .get(x, y)
                .map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 });
            let want = if want.iter().copied().fold(0.0, f32::max) < f32::MIN_POSITIVE {
                [0.0; 3]
            } else {
                want
            };
            let max = want.iter().copied().fold(0.0, f32::max);
            for c in 0..3 {
                // RGBE: 8-bit mantissa shared by the channels, truncated → < 1/128 of the max.
                assert!(
                    (got[c] - want[c]).abs() <= max / 128.0,
                    "({x}, {y}) c{c}: {got:?} vs {want:?}"
                );
                // And within 1 % of the channel itself where it is the pixel's largest.
                if want[c] == max && max > 0.0 {
                    assert!(
                        (got[c] - want[c]).abs() <= 0.01 * max,
                        "({x}, {y}) c{c}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }
    assert_eq!(
        read.get_pixel(0, 0).0,
        [0.0, 1.0, 1.0],
        "NaN channel written as 0"
    );
    assert_eq!(entries(dir.path()), vec!["frame.hdr".to_string()]);
}

#[test]
fn exr_round_trip_bit_exact() {
    let dir = TempDir::new("exr");
    let im = test_image();
    let path = dir.path().join("frame.Exr");
    write_image(&path, &im, &ToneMapping::default()).unwrap();
    let read = image::open(&path).unwrap().to_rgb32f();
    assert_eq!(
        (read.width() as usize, read.height() as usize),
        (im.width, im.height)
    );
    for y in 0..im.height {
        for x in 0..im.width {
            let got = read.get_pixel(x as u32, y as u32).0;
            let want = im.get(x, y).map(|v| if v.is_finite() { v } else { 0.0 });
            assert_eq!(
                got.map(f32::to_bits),
                want.map(f32::to_bits),
                "({x}, {y}): {got:?} vs {want:?}"
            );
        }
    }
    assert_eq!(entries(dir.path()), vec!["frame.Exr".to_string()]);
}

#[test]
fn overwrites_existing_file() {
    let dir = TempDir::new("overwrite");
    let path = dir.path().join("a.png");
    fs::write(&path, b"old contents").unwrap();
    let im = LinearImage::new(2, 2);
    write_image(&path, &im, &ToneMapping::default()).unwrap();
    let read = image::open(&path).unwrap().to_rgb8();
    assert_eq!(read.get_pixel(1, 1).0, [0, 0, 0]);
    assert_eq!(entries(dir.path()), vec!["a.png".to_string()]);
}

#[test]
fn unknown_extension_is_rejected() {
    let dir = TempDir::new("unknown");
    let im = LinearImage::new(4, 4);
    for name in ["x.jpg", "x.tiff", "x", "x.png.bak"] {
        let path = dir.path().join(name);
        let err = write_image(&path, &im, &ToneMapping::default()).unwrap_err();
        assert!(
            matches!(err, OutputError::UnknownFormat { .. }),
            "{name}: {err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains(".png, .hdr or .exr"), "{msg}");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(!path.exists());
    }
    let err = ImageFormat::from_path(Path::new("shot.jpeg")).unwrap_err();
    assert!(err.to_string().contains("\".jpeg\""), "{err}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn unwritable_directory_is_an_io_error_naming_the_path() {
    let dir = TempDir::new("io");
    // A path under a regular file: fails with ENOTDIR even as root.
    let file = dir.path().join("not-a-dir");
    fs::write(&file, b"x").unwrap();
    let im = LinearImage::new(4, 4);
    for ext in ["png", "hdr", "exr"] {
        let path = file.join(format!("out.{ext}"));
        let err = write_image(&path, &im, &ToneMapping::default()).unwrap_err();
        match &err {
            OutputError::Io { path: p, .. } => assert_eq!(p, &path),
            other => panic!("expected Io, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!("cannot write {}: ", path.display())),
            "{msg}"
        );
        assert!(!msg.contains("os error"), "{msg}");
        println!("{msg}");
    }
    // Writing over a directory fails too, and leaves no temporary file.
    let sub = dir.path().join("sub.png");
    fs::create_dir(&sub).unwrap();
    let err = write_image(&sub, &im, &ToneMapping::default()).unwrap_err();
    assert!(matches!(err, OutputError::Io { .. }), "{err:?}");
    assert_eq!(
        entries(dir.path()),
        vec!["not-a-dir".to_string(), "sub.png".to_string()]
    );
}

#[test]
fn bad_sizes_are_rejected() {
    let dir = TempDir::new("size");
    let tm = ToneMapping::default();
    let cases = [
        LinearImage::new(0, 10),
        LinearImage::new(10, 0),
        LinearImage::new(0, 0),
        LinearImage {
            width: 40_000,
            height: 1,
            rgb: vec![0.0; 120_000],
        },
        LinearImage {
            width: 4,
            height: 4,
            rgb: vec![0.0; 47],
        },
    ];
    for im in &cases {
        for ext in ["png", "hdr", "exr"] {
            let path = dir.path().join(format!("bad.{ext}"));
            let err = write_image(&path, im, &tm).unwrap_err();
            match err {
                OutputError::BadSize {
                    width,
                    height,
                    buffer_len,
                    ..
                } => {
                    assert_eq!(
                        (width, height, buffer_len),
                        (im.width, im.height, im.rgb.len())
                    )
                }
                other => panic!("expected BadSize, got {other:?}"),
            }
        }
    }
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn timing_encode_1280x720() {
    let (w, h) = (1280usize, 720usize);
    let n = w * h;
    // Sky-like smooth data.
    let rgb: Vec<f32> = (0..n)
        .flat_map(|i| {
            let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
            [0.02 + 0.1 * x * y, 0.05 + 0.08 * x, 0.12 + 0.1 * (1.0 - y)]
        })
        .collect();
    let mut out = vec![0u32; n];
    let tm = ToneMapping::default();
    let best = |f: &mut dyn FnMut()| {
        (0..9)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .fold(f64::INFINITY, f64::min)
    };
    let fast = best(&mut || encode_rgb_to_u32(&rgb, &mut out, &tm));
    let checksum_fast: u64 = out.iter().map(|&p| u64::from(p)).sum();
    let oracle = best(&mut || {
        for (px, o) in rgb.chunks_exact(3).zip(out.iter_mut()) {
            *o = encode_pixel([px[0], px[1], px[2]], &tm);
        }
    });
    let checksum_oracle: u64 = out.iter().map(|&p| u64::from(p)).sum();
    println!(
        "encode_rgb_to_u32 1280x720 (best of 9): fast {fast:.2} ms, scalar oracle {oracle:.2} ms, ratio {:.1}x \
         (checksums {checksum_fast} / {checksum_oracle})",
        oracle / fast
    );
}
