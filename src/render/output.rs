//! Image files: a linear RGB frame ([`LinearImage`]) written as PNG (8-bit sRGB through the
//! tone mapping, identical to what the viewer shows), Radiance HDR (RGBE) or OpenEXR (f32),
//! the latter two holding the linear values themselves, with what they mean
//! ([`ImageMetadata`]: primaries, white, units, lat-long mapping) in the file's header.
//!
//! Files are written to a temporary file in the destination directory and renamed into place,
//! so a failed write never leaves a partial file under the requested name.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::codecs::hdr::HdrEncoder;
use image::codecs::png::PngEncoder;
use image::{ImageError, Rgb32FImage, RgbImage};

use super::tonemap::{encode_rgb_to_u32, ToneMapping};

/// Largest accepted width or height, in pixels.
pub const MAX_IMAGE_SIDE: usize = 32768;

/// Largest value stored in Radiance HDR files: RGBE's exponent byte holds 2^−128 … 2^127, and
/// larger values are clamped to this (smaller ones, below [`f32::MIN_POSITIVE`], become 0).
const HDR_MAX: f32 = 1.0e38;

/// A linear RGB frame: `rgb[3 (y · width + x) + c]` is channel `c` (R, G, B) of the pixel in
/// column `x` and row `y`, rows top first. Values are linear radiance in the units of the
/// tables (see [`ToneMapping`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Interleaved RGB, row-major, top row first; length `3 · width · height`.
    pub rgb: Vec<f32>,
}

impl LinearImage {
    /// A black (all zero) image of `width × height` pixels.
    ///
    /// # Panics
    /// If `3 · width · height` overflows `usize`.
    pub fn new(width: usize, height: usize) -> Self {
        let len = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(3))
            .expect("LinearImage::new: size overflows usize");
        LinearImage {
            width,
            height,
            rgb: vec![0.0; len],
        }
    }

    /// Index of the first float of pixel `(x, y)`: `3 (y · width + x)`.
    fn offset(&self, x: usize, y: usize) -> usize {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside a {}×{} image",
            self.width,
            self.height
        );
        3 * (y * self.width + x)
    }

    /// The linear RGB of the pixel in column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        let i = self.offset(x, y);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Sets the linear RGB of the pixel in column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn set(&mut self, x: usize, y: usize, rgb: [f32; 3]) {
        let i = self.offset(x, y);
        self.rgb[i..i + 3].copy_from_slice(&rgb);
    }
}

/// What the linear values of an HDR or EXR file mean, written into its header so that
/// colour-managed readers interpret them (PNG files ignore it: they are display sRGB).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageMetadata {
    /// The values are absolute linear Rec. 709 (sRGB primaries, D65 white) whose
    /// `Y = 0.2126 R + 0.7152 G + 0.0722 B` is the luminance in cd m⁻². EXR: the
    /// `chromaticities` attribute and `whiteLuminance` 1 (the cd m⁻² of RGB (1, 1, 1)).
    /// Radiance HDR: `PRIMARIES=` and `EXPOSURE=179`, since Radiance's own unit is
    /// W sr⁻¹ m⁻² at 179 lm/W (the file holds 179× that).
    pub rec709_cd_per_m2: bool,
    /// The image is a latitude–longitude environment map (EXR `envmap` = latlong).
    pub lat_long: bool,
    /// Free ASCII text: the EXR `comments` attribute, `#` lines in the HDR header (characters
    /// outside ASCII are replaced by `?`).
    pub comments: Option<String>,
}

/// Rec. 709 / sRGB primaries and D65 white, CIE 1931 xy: red, green, blue, white.
pub const REC709_CHROMATICITIES: [[f32; 2]; 4] =
    [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]];

/// The luminous efficacy Radiance's unit assumes: its luminance is 179 lm/W times the
/// RGB's Y (Radiance's `WHTEFFICACY`).
pub const RADIANCE_EFFICACY_LM_PER_W: f32 = 179.0;

/// The output file formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// `.png`: 8-bit sRGB, tone mapped (exposure, white balance, curve, OETF).
    Png,
    /// `.hdr`: Radiance RGBE of the linear radiance (no exposure, no tone mapping).
    Hdr,
    /// `.exr`: OpenEXR, 32-bit float RGB of the linear radiance (no exposure, no tone mapping).
    Exr,
}

impl ImageFormat {
    /// The format for `path`'s extension: `.png`, `.hdr` or `.exr`, case-insensitive.
    ///
    /// # Errors
    /// [`OutputError::UnknownFormat`] for any other or no extension.
    pub fn from_path(path: &Path) -> Result<ImageFormat, OutputError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        match ext.to_ascii_lowercase().as_str() {
            "png" => Ok(ImageFormat::Png),
            "hdr" => Ok(ImageFormat::Hdr),
            "exr" => Ok(ImageFormat::Exr),
            _ => Err(OutputError::UnknownFormat {
                path: path.to_path_buf(),
                extension: ext,
            }),
        }
    }

    /// The canonical extension, without the dot: `"png"`, `"hdr"` or `"exr"`.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Hdr => "hdr",
            ImageFormat::Exr => "exr",
        }
    }
}

/// Errors of [`write_image`] and [`ImageFormat::from_path`]; the messages are plain
/// ("cannot write /x/y.png: permission denied").
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The path's extension is not `.png`, `.hdr` or `.exr` (`extension` is empty if there is
    /// none).
    #[error("cannot write {}: {} (expected .png, .hdr or .exr)", path.display(), describe_extension(extension))]
    UnknownFormat {
        /// The requested path.
        path: PathBuf,
        /// Its extension without the dot, as written (may be empty).
        extension: String,
    },
    /// Creating, writing or renaming the file failed.
    #[error("cannot write {}: {}", path.display(), plain_io_message(source))]
    Io {
        /// The requested path (not the temporary file's).
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The image encoder failed for a reason other than I/O.
    #[error("cannot write {}: {message}", path.display())]
    Encode {
        /// The requested path.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// A side is 0 or larger than [`MAX_IMAGE_SIDE`], or the buffer does not hold
    /// `3 · width · height` floats.
    #[error(
        "cannot write {}: bad image size {width}×{height} with {buffer_len} floats \
         (sides must be 1..={MAX_IMAGE_SIDE} and the buffer must hold 3·width·height floats)",
        path.display()
    )]
    BadSize {
        /// The requested path.
        path: PathBuf,
        /// The image's width.
        width: usize,
        /// The image's height.
        height: usize,
        /// The length of the image's `rgb` buffer.
        buffer_len: usize,
    },
}

fn describe_extension(ext: &str) -> String {
    if ext.is_empty() {
        "no file extension".to_string()
    } else {
        format!("unknown image format \".{ext}\"")
    }
}

/// `"Permission denied (os error 13)"` → `"permission denied"`.
fn plain_io_message(e: &io::Error) -> String {
    let s = e.to_string();
    let s = match (e.raw_os_error(), s.rfind(" (os error ")) {
        (Some(_), Some(i)) => &s[..i],
        _ => &s[..],
    };
    let mut chars = s.chars();
    match chars.next() {
        Some(first) if chars.clone().next().is_some_and(char::is_lowercase) => {
            first.to_lowercase().chain(chars).collect()
        }
        _ => s.to_string(),
    }
}

/// Writes `image` to `path` in the format given by the extension (see [`ImageFormat`]), with
/// no [`ImageMetadata`]: [`write_image_with`] with the default.
///
/// # Errors
/// As [`write_image_with`].
pub fn write_image(path: &Path, image: &LinearImage, tm: &ToneMapping) -> Result<(), OutputError> {
    write_image_with(
        path,
        image,
        tm,
        &ImageMetadata::default(),
        Durability::Synced,
    )
}

/// Whether [`write_image_with`] waits for the file's data to reach the disk before renaming it
/// into place. Either way the file appears under its name only once it is whole; `Synced`
/// also keeps it whole across a crash of the machine right after.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// `sync_all` before the rename.
    Synced,
    /// The data are left to the page cache (many files in a row: the sync of a 1.5 MB file
    /// costs as much as rendering it).
    Buffered,
}

/// Writes `image` to `path` in the format given by the extension (see [`ImageFormat`]):
///
/// - **PNG**: 8-bit sRGB, `code = round(255 · srgb_oetf(curve(L · exposure · white_balance)))`
///   computed by [`encode_rgb_to_u32`], so the file is bit-identical to the viewer's frame;
///   `metadata` is ignored.
/// - **HDR** (Radiance RGBE): the linear values `L` themselves; `tm` is ignored (neither the
///   exposure nor the white balance nor the curve is applied). RGBE cannot store negatives, so
///   negative and non-finite values are written as 0; values above 10³⁸ are clamped to it and a
///   pixel whose largest channel is below 2⁻¹²⁶ is written black. Precision: 8-bit mantissa
///   shared by the three channels (≤ 1/128 of the largest channel). `metadata` goes into
///   header lines.
/// - **EXR**: the linear values `L` as 32-bit floats in scan lines (no compression), `tm`
///   ignored; non-finite values are written as 0 (negatives are kept); `metadata` goes into
///   standard attributes.
///
/// The data go to a temporary file in the destination directory which is flushed, synced if
/// `durability` says so and then renamed over `path`; on any failure the temporary file is
/// removed and `path` is left untouched.
///
/// # Errors
/// [`OutputError::UnknownFormat`], [`OutputError::BadSize`], [`OutputError::Io`] (naming
/// `path`), [`OutputError::Encode`].
pub fn write_image_with(
    path: &Path,
    image: &LinearImage,
    tm: &ToneMapping,
    metadata: &ImageMetadata,
    durability: Durability,
) -> Result<(), OutputError> {
    let format = ImageFormat::from_path(path)?;
    check_size(path, image)?;

    let io_err = |source: io::Error| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = temporary_path(path);
    let result = (|| {
        let file = File::create_new(&tmp).map_err(io_err)?;
        // 1 MiB: a 512×256 EXR in two write calls rather than two hundred.
        let mut writer = BufWriter::with_capacity(1 << 20, file);
        encode(&mut writer, format, image, tm, metadata).map_err(|e| match e {
            EncodeError::Io(source) => io_err(source),
            EncodeError::Other(message) => OutputError::Encode {
                path: path.to_path_buf(),
                message,
            },
        })?;
        writer.flush().map_err(io_err)?;
        let file = writer.into_inner().map_err(|e| io_err(e.into_error()))?;
        if durability == Durability::Synced {
            file.sync_all().map_err(io_err)?;
        }
        drop(file);
        fs::rename(&tmp, path).map_err(io_err)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Why an encoder failed: I/O (reported with the path) or anything else.
enum EncodeError {
    Io(io::Error),
    Other(String),
}

impl From<ImageError> for EncodeError {
    fn from(e: ImageError) -> Self {
        match e {
            ImageError::IoError(source) => EncodeError::Io(source),
            other => EncodeError::Other(other.to_string()),
        }
    }
}

impl From<exr::error::Error> for EncodeError {
    fn from(e: exr::error::Error) -> Self {
        match e {
            exr::error::Error::Io(source) => EncodeError::Io(source),
            other => EncodeError::Other(other.to_string()),
        }
    }
}

fn check_size(path: &Path, image: &LinearImage) -> Result<(), OutputError> {
    let sides_ok =
        (1..=MAX_IMAGE_SIDE).contains(&image.width) && (1..=MAX_IMAGE_SIDE).contains(&image.height);
    // With both sides ≤ 32768, 3·w·h < 2^32 fits any 64-bit usize; checked anyway.
    let expected = image
        .width
        .checked_mul(image.height)
        .and_then(|n| n.checked_mul(3));
    if sides_ok && expected == Some(image.rgb.len()) {
        Ok(())
    } else {
        Err(OutputError::BadSize {
            path: path.to_path_buf(),
            width: image.width,
            height: image.height,
            buffer_len: image.rgb.len(),
        })
    }
}

/// `dir/.name.<pid>.<n>.tmp` next to `path`.
fn temporary_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp_name = format!(".{name}.{}.{n}.tmp", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    }
}

fn encode(
    writer: &mut BufWriter<File>,
    format: ImageFormat,
    image: &LinearImage,
    tm: &ToneMapping,
    metadata: &ImageMetadata,
) -> Result<(), EncodeError> {
    // Sizes were checked: both sides ≤ 32768 fit u32.
    let (w, h) = (image.width as u32, image.height as u32);
    let size_error = || EncodeError::Other(format!("buffer does not hold {w}×{h} pixels"));
    match format {
        ImageFormat::Png => {
            let mut packed = vec![0u32; image.width * image.height];
            encode_rgb_to_u32(&image.rgb, &mut packed, tm);
            let bytes: Vec<u8> = packed
                .iter()
                .flat_map(|&p| [(p >> 16) as u8, (p >> 8) as u8, p as u8])
                .collect();
            let buffer = RgbImage::from_raw(w, h, bytes).ok_or_else(size_error)?;
            Ok(buffer.write_with_encoder(PngEncoder::new(writer))?)
        }
        ImageFormat::Hdr => {
            let data: Vec<f32> = image
                .rgb
                .chunks_exact(3)
                .flat_map(|px| hdr_pixel([px[0], px[1], px[2]]))
                .collect();
            let buffer = Rgb32FImage::from_raw(w, h, data).ok_or_else(size_error)?;
            let mut bytes = Vec::new();
            buffer.write_with_encoder(HdrEncoder::new(&mut bytes))?;
            let body = bytes
                .strip_prefix(HDR_SIGNATURE_LINE)
                .ok_or_else(|| EncodeError::Other("unexpected Radiance header".into()))?;
            writer
                .write_all(HDR_SIGNATURE_LINE)
                .map_err(EncodeError::Io)?;
            writer
                .write_all(hdr_header_lines(metadata).as_bytes())
                .map_err(EncodeError::Io)?;
            writer.write_all(body).map_err(EncodeError::Io)
        }
        ImageFormat::Exr => write_exr(writer, image, metadata),
    }
}

/// The first line of every Radiance file.
const HDR_SIGNATURE_LINE: &[u8] = b"#?RADIANCE\n";

/// The header lines [`ImageMetadata`] adds to a Radiance file (each ends in a newline; none
/// is empty, which would end the header).
fn hdr_header_lines(metadata: &ImageMetadata) -> String {
    let mut lines = String::new();
    for line in metadata.comments.iter().flat_map(|c| c.lines()) {
        lines += &format!("# {}\n", ascii(line));
    }
    if metadata.rec709_cd_per_m2 {
        let xy: Vec<String> = REC709_CHROMATICITIES
            .iter()
            .flatten()
            .map(|v| format!("{v:.4}"))
            .collect();
        lines += &format!("PRIMARIES= {}\n", xy.join(" "));
        lines += &format!("EXPOSURE= {RADIANCE_EFFICACY_LM_PER_W}\n");
    }
    lines
}

/// `s` with every character outside printable ASCII (and newlines) replaced by `?`.
fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c == ' ' || c == '\n' || c.is_ascii_graphic() {
                c
            } else {
                '?'
            }
        })
        .collect()
}

/// One RGB layer of 32-bit floats in uncompressed scan lines (the `image` crate's encoder
/// writes no attributes, so the `exr` crate is used directly). The channels go in as planes,
/// which the crate copies line by line (a closure per pixel took twice as long).
fn write_exr(
    writer: &mut BufWriter<File>,
    image: &LinearImage,
    metadata: &ImageMetadata,
) -> Result<(), EncodeError> {
    use exr::image::write::WritableImage;
    use exr::image::{AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer};
    use exr::math::Vec2;
    use exr::meta::attribute::{Chromaticities, EnvironmentMap, Text};
    use exr::meta::header::LayerAttributes;
    use exr::prelude::SmallVec;
    let plane = |c: usize| {
        let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
        FlatSamples::F32(image.rgb.chunks_exact(3).map(|px| finite(px[c])).collect())
    };
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("R", plane(0)),
        AnyChannel::new("G", plane(1)),
        AnyChannel::new("B", plane(2)),
    ]));
    let mut attributes = LayerAttributes {
        software_name: Text::new_or_none("skyscatter"),
        comments: metadata
            .comments
            .as_deref()
            .and_then(|c| Text::new_or_none(ascii(c))),
        ..LayerAttributes::default()
    };
    if metadata.rec709_cd_per_m2 {
        attributes.white_luminance = Some(1.0);
    }
    if metadata.lat_long {
        attributes.environment_map = Some(EnvironmentMap::LatitudeLongitude);
    }
    let layer = Layer::new(
        (image.width, image.height),
        attributes,
        Encoding::UNCOMPRESSED,
        channels,
    );
    let mut exr_image = Image::from_layer(layer);
    if metadata.rec709_cd_per_m2 {
        let [r, g, b, white] = REC709_CHROMATICITIES.map(|[x, y]| Vec2(x, y));
        exr_image.attributes.chromaticities = Some(Chromaticities {
            red: r,
            green: g,
            blue: b,
            white,
        });
    }
    exr_image.write().non_parallel().to_buffered(writer)?;
    Ok(())
}

/// Makes a pixel representable in RGBE: non-finite and negative channels → 0, channels
/// clamped to [`HDR_MAX`], and a pixel whose largest channel is below the smallest normal f32
/// → black (image's encoder would wrap the exponent byte otherwise).
fn hdr_pixel(rgb: [f32; 3]) -> [f32; 3] {
    let px = rgb.map(|v| {
        if v.is_finite() && v > 0.0 {
            v.min(HDR_MAX)
        } else {
            0.0
        }
    });
    if px.iter().copied().fold(0.0, f32::max) < f32::MIN_POSITIVE {
        [0.0; 3]
    } else {
        px
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_io_messages() {
        let e = io::Error::from_raw_os_error(13);
        assert_eq!(plain_io_message(&e), "permission denied");
        let e = io::Error::other("Custom thing");
        assert_eq!(plain_io_message(&e), "custom thing");
        let e = io::Error::other("HDR broke");
        assert_eq!(plain_io_message(&e), "HDR broke");
    }

    #[test]
    fn hdr_pixel_sanitizes() {
        assert_eq!(hdr_pixel([f32::NAN, -1.0, f32::INFINITY]), [0.0; 3]);
        assert_eq!(hdr_pixel([f32::MAX, 1.0, 0.0]), [HDR_MAX, 1.0, 0.0]);
        assert_eq!(hdr_pixel([1e-40, 1e-39, 0.0]), [0.0; 3]);
        assert_eq!(hdr_pixel([0.5, 1e-40, 2.0]), [0.5, 1e-40, 2.0]);
    }

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            ImageFormat::from_path(Path::new("a/b.PNG")).unwrap(),
            ImageFormat::Png
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("b.Hdr")).unwrap(),
            ImageFormat::Hdr
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("/x/b.exr")).unwrap(),
            ImageFormat::Exr
        );
        let e = ImageFormat::from_path(Path::new("/x/y.jpg")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cannot write /x/y.jpg: unknown image format \".jpg\" (expected .png, .hdr or .exr)"
        );
        let e = ImageFormat::from_path(Path::new("/x/y")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cannot write /x/y: no file extension (expected .png, .hdr or .exr)"
        );
    }

    #[test]
    fn linear_image_get_set() {
        let mut im = LinearImage::new(3, 2);
        assert_eq!(im.rgb.len(), 18);
        im.set(2, 1, [1.0, 2.0, 3.0]);
        assert_eq!(im.get(2, 1), [1.0, 2.0, 3.0]);
        assert_eq!(&im.rgb[15..18], &[1.0, 2.0, 3.0]);
        assert_eq!(im.get(0, 0), [0.0; 3]);
    }
}
