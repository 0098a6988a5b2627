//! A versioned binary file format for one [`TableSet`].
//!
//! Everything is little-endian. The file is a fixed-size header, the payload, and a CRC32 of
//! the payload:
//!
//! | bytes | field |
//! |------:|-------|
//! | 8 | magic `b"SKYSCTAB"` |
//! | 4 | format version, u32 (= [`FORMAT_VERSION`]) |
//! | 8 | parameter hash, u64 |
//! | 1 | precision of the 4D tables, u8 (0 = f32, 1 = f16) |
//! | 2 | scale exponents of the scattering and single Mie tables, i8 each (0 for f32; see [`Table4`]) |
//! | 1 | zero padding |
//! | 4 | scattering orders, u32 |
//! | 24 | shell: bottom radius (km), top radius (km), `mu_s_min`, f64 each |
//! | 32 | the eight [`TableSizes`] in field order, u32 each |
//! | 8 | payload length in bytes, u64 |
//! | 4 | CRC32 of all preceding header bytes, u32 |
//! | … | payload: transmittance as optical depth τ (f32), irradiance (f32), scattering and single Mie scattering (f32 or f16, per the precision) |
//! | 4 | CRC32 of the payload bytes, u32 |
//!
//! Reading never panics and never allocates from unchecked numbers: the header checksum,
//! sizes, shell and declared payload length are all validated, and the input is checked to
//! really hold the payload, before any table memory is allocated. Decoded table values are
//! not range-checked (the payload checksum protects their integrity), so a saved and
//! reloaded [`TableSet`] is bit-identical, NaN payloads included.

use super::{Precision, ScatteringTable, Table2, Table4, TableSet, TransmittanceTable, CHANNELS};
use crate::mapping::{Shell, TableSizes};
use half::f16;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The eight bytes every table file starts with.
pub const MAGIC: [u8; 8] = *b"SKYSCTAB";

/// The version of the file format this build writes and reads. Version 2 stores the
/// transmittance table as optical depths τ (version 1 stored `exp(−τ)`).
pub const FORMAT_VERSION: u32 = 2;

/// Length of the header in bytes, its trailing CRC32 included.
pub const HEADER_LEN: usize = 96;

/// Length of the payload checksum that ends the file, in bytes.
pub const PAYLOAD_CHECKSUM_LEN: usize = 4;

/// Size in bytes of the largest valid table file: every 2D table at
/// [`TableSizes::MAX_AXIS`]² texels and both 4D tables at
/// [`TableSizes::MAX_SCATTERING_TEXELS`] texels in f32. [`load`] refuses larger files without
/// reading them.
pub const MAX_FILE_LEN: u64 = HEADER_LEN as u64
    + 2 * (TableSizes::MAX_AXIS as u64 * TableSizes::MAX_AXIS as u64 * CHANNELS as u64 * 4)
    + 2 * (TableSizes::MAX_SCATTERING_TEXELS as u64 * CHANNELS as u64 * 4)
    + PAYLOAD_CHECKSUM_LEN as u64;

/// Number of header bytes covered by the header checksum.
const HEADER_CHECKED_LEN: usize = HEADER_LEN - 4;
/// Precision codes.
const PRECISION_F32: u8 = 0;
const PRECISION_F16: u8 = 1;
/// Elements encoded per write call when streaming the payload.
const WRITE_CHUNK_ELEMENTS: usize = 16 * 1024;

/// Everything that can go wrong reading or writing a table file.
#[derive(Debug, thiserror::Error)]
pub enum TableFileError {
    /// The file system refused an operation on `path`.
    #[error("could not access table file {path}: {source}")]
    Io {
        /// The file (or temporary file) concerned.
        path: String,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// The writer given to [`write_table_set`] failed.
    #[error("could not write table data: {0}")]
    WriteFailed(#[source] io::Error),
    /// The file on disk is larger than any valid table file.
    #[error(
        "table file {path} is {len} bytes, larger than the largest valid table file \
         ({max} bytes)"
    )]
    FileTooLarge {
        /// The file concerned.
        path: String,
        /// Its length in bytes.
        len: u64,
        /// [`MAX_FILE_LEN`].
        max: u64,
    },
    /// The data ends before a section is complete.
    #[error(
        "table file is truncated: {section} needs {expected_bytes} bytes, only {got_bytes} present"
    )]
    Truncated {
        /// `"header"`, `"payload"` or `"payload checksum"`.
        section: &'static str,
        /// Bytes the section needs.
        expected_bytes: u64,
        /// Bytes of the section that are present.
        got_bytes: u64,
    },
    /// The data does not start with [`MAGIC`].
    #[error("not a skyscatter table file: it starts with \"{found}\" instead of \"SKYSCTAB\"")]
    BadMagic {
        /// The first (up to eight) bytes, ASCII-escaped.
        found: String,
    },
    /// The file was written in a format version this build does not read.
    #[error(
        "table file format version {found} is not supported (this build reads version \
         {supported})"
    )]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// [`FORMAT_VERSION`].
        supported: u32,
    },
    /// The precision code is neither 0 (f32) nor 1 (f16).
    #[error("table file declares unknown precision code {0} (expected 0 for f32 or 1 for f16)")]
    UnknownPrecision(u8),
    /// The three bytes after the precision code are not two valid scale exponents (in
    /// [−60, 60], 0 for f32 tables) and a zero.
    #[error("table file header has invalid scale/padding bytes {0:?} (expected two scale exponents in [-60, 60], 0 for f32 tables, then 0)")]
    BadPadding([u8; 3]),
    /// The header's stored checksum does not match its contents.
    #[error("table file header is corrupt: stored checksum {stored:08x}, computed {computed:08x}")]
    HeaderChecksum {
        /// Checksum stored in the header.
        stored: u32,
        /// Checksum of the header bytes as read.
        computed: u32,
    },
    /// The table sizes fail [`TableSizes::validate`].
    #[error("invalid table sizes: {0}")]
    BadSizes(String),
    /// The shell radii or `mu_s_min` are unusable.
    #[error(
        "invalid atmosphere shell: bottom radius {bottom_radius_km} km, top radius \
         {top_radius_km} km, mu_s_min {mu_s_min} (need finite values with \
         0 < bottom < top and -1 <= mu_s_min <= 1)"
    )]
    BadShell {
        /// Bottom radius, km.
        bottom_radius_km: f64,
        /// Top radius, km.
        top_radius_km: f64,
        /// Cosine of the lowest sun zenith angle tabulated.
        mu_s_min: f64,
    },
    /// The header's payload length disagrees with its table sizes and precision.
    #[error(
        "table file header declares a payload of {header_says} bytes, but its table sizes \
         and precision imply {sizes_imply} bytes"
    )]
    PayloadLength {
        /// Payload length stored in the header.
        header_says: u64,
        /// Payload length computed from the sizes and precision.
        sizes_imply: u64,
    },
    /// The payload's stored checksum does not match its contents.
    #[error("table data is corrupt: stored checksum {stored:08x}, computed {computed:08x}")]
    PayloadChecksum {
        /// Checksum stored after the payload.
        stored: u32,
        /// Checksum of the payload bytes as read.
        computed: u32,
    },
    /// There are bytes after the payload checksum.
    #[error("table file has {0} unexpected bytes after the payload checksum")]
    TrailingBytes(u64),
    /// The file is valid but was computed for other parameters.
    #[error(
        "table file was computed for parameter hash {found:016x}, but {expected:016x} was \
         expected"
    )]
    ParameterMismatch {
        /// The hash the caller asked for.
        expected: u64,
        /// The hash stored in the file.
        found: u64,
    },
    /// The table set given to [`write_table_set`] or [`save`] contradicts itself (table
    /// dimensions that differ from its sizes, mixed precisions, …).
    #[error("table set is inconsistent and cannot be written: {0}")]
    Inconsistent(String),
}

/// The validated contents of a table file header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableFileHeader {
    /// Hash of everything the tables depend on.
    pub parameter_hash: u64,
    /// Precision of the two 4D tables.
    pub precision: Precision,
    /// Scattering orders summed in the tables.
    pub orders: u32,
    /// The atmosphere shell, rebuilt with [`Shell::new`].
    pub shell: Shell,
    /// Table sizes (valid per [`TableSizes::validate`]).
    pub sizes: TableSizes,
    /// Payload length in bytes (equal to [`payload_len`] of the sizes and precision).
    pub payload_len: u64,
    /// Scale exponents of the scattering and single Mie tables (see [`Table4`]).
    pub scale_log2: [i8; 2],
}

impl TableFileHeader {
    /// Length in bytes of the complete file this header describes.
    pub fn file_len(&self) -> u64 {
        HEADER_LEN as u64 + self.payload_len + PAYLOAD_CHECKSUM_LEN as u64
    }
}

/// The eight sizes in field (and file) order.
fn size_fields(s: &TableSizes) -> [usize; 8] {
    [
        s.transmittance_mu,
        s.transmittance_r,
        s.scattering_r,
        s.scattering_mu,
        s.scattering_mu_s,
        s.scattering_nu,
        s.irradiance_mu_s,
        s.irradiance_r,
    ]
}

fn sizes_from_fields(f: [usize; 8]) -> TableSizes {
    TableSizes {
        transmittance_mu: f[0],
        transmittance_r: f[1],
        scattering_r: f[2],
        scattering_mu: f[3],
        scattering_mu_s: f[4],
        scattering_nu: f[5],
        irradiance_mu_s: f[6],
        irradiance_r: f[7],
    }
}

/// Bytes per element of the 4D tables.
fn element_bytes(precision: Precision) -> u64 {
    match precision {
        Precision::F32 => 4,
        Precision::F16 => 2,
    }
}

/// Element counts of the four payload sections: transmittance, irradiance, scattering,
/// single Mie scattering. `None` if a count overflows (impossible for validated sizes).
fn element_counts(sizes: &TableSizes) -> Option<[u64; 4]> {
    let c = CHANNELS as u64;
    let prod = |xs: &[usize]| {
        xs.iter()
            .try_fold(c, |acc, &x| acc.checked_mul(u64::try_from(x).ok()?))
    };
    let transmittance = prod(&[sizes.transmittance_mu, sizes.transmittance_r])?;
    let irradiance = prod(&[sizes.irradiance_mu_s, sizes.irradiance_r])?;
    let scattering = prod(&[
        sizes.scattering_r,
        sizes.scattering_mu,
        sizes.scattering_mu_s,
        sizes.scattering_nu,
    ])?;
    Some([transmittance, irradiance, scattering, scattering])
}

/// Byte lengths of the four payload sections (see [`element_counts`]).
fn section_lens(sizes: &TableSizes, precision: Precision) -> Option<[u64; 4]> {
    let [t, i, s, m] = element_counts(sizes)?;
    let e = element_bytes(precision);
    Some([
        t.checked_mul(4)?,
        i.checked_mul(4)?,
        s.checked_mul(e)?,
        m.checked_mul(e)?,
    ])
}

/// Payload length in bytes of tables with these sizes and precision, or `None` if the sizes
/// are invalid.
pub fn payload_len(sizes: &TableSizes, precision: Precision) -> Option<u64> {
    sizes.validate().ok()?;
    section_lens(sizes, precision)?
        .iter()
        .try_fold(0u64, |acc, &x| acc.checked_add(x))
}

fn check_shell(bottom: f64, top: f64, mu_s_min: f64) -> Result<(), TableFileError> {
    let ok = bottom.is_finite()
        && top.is_finite()
        && mu_s_min.is_finite()
        && bottom > 0.0
        && top > bottom
        && (-1.0..=1.0).contains(&mu_s_min);
    if ok {
        Ok(())
    } else {
        Err(TableFileError::BadShell {
            bottom_radius_km: bottom,
            top_radius_km: top,
            mu_s_min,
        })
    }
}

/// Checks that `set` can be written and read back bit-identically; returns its header.
fn header_of(set: &TableSet) -> Result<TableFileHeader, TableFileError> {
    let inconsistent = TableFileError::Inconsistent;
    let shell = set.shell;
    check_shell(shell.bottom_radius_km, shell.top_radius_km, shell.mu_s_min)?;
    let rebuilt = Shell::new(shell.bottom_radius_km, shell.top_radius_km, shell.mu_s_min);
    if rebuilt.horizon_distance_km.to_bits() != shell.horizon_distance_km.to_bits() {
        return Err(inconsistent(format!(
            "shell horizon distance {} km differs from the {} km its radii imply",
            shell.horizon_distance_km, rebuilt.horizon_distance_km
        )));
    }
    let sizes = set.sizes;
    sizes.validate().map_err(TableFileError::BadSizes)?;
    let precision = set.scattering.precision();
    if set.single_mie_scattering.precision() != precision {
        return Err(inconsistent(format!(
            "scattering is {precision} but single_mie_scattering is {}",
            set.single_mie_scattering.precision()
        )));
    }
    let counts = element_counts(&sizes)
        .ok_or_else(|| TableFileError::BadSizes("table sizes overflow".into()))?;
    let check2 = |name: &str, t: &Table2, w: usize, h: usize, n: u64| {
        if t.width != w || t.height != h || t.data.len() as u64 != n {
            return Err(inconsistent(format!(
                "{name} is {}×{} with {} values, but the sizes call for {w}×{h} with {n}",
                t.width,
                t.height,
                t.data.len()
            )));
        }
        Ok(())
    };
    check2(
        "transmittance",
        set.transmittance.optical_depth(),
        sizes.transmittance_mu,
        sizes.transmittance_r,
        counts[0],
    )?;
    check2(
        "irradiance",
        &set.irradiance,
        sizes.irradiance_mu_s,
        sizes.irradiance_r,
        counts[1],
    )?;
    let check4 = |name: &str, t: &ScatteringTable, n: u64| {
        let (dims, len) = match t {
            ScatteringTable::F32(t) => ([t.n_r, t.n_mu, t.n_mu_s, t.n_nu], t.data.len()),
            ScatteringTable::F16(t) => ([t.n_r, t.n_mu, t.n_mu_s, t.n_nu], t.data.len()),
        };
        let want = [
            sizes.scattering_r,
            sizes.scattering_mu,
            sizes.scattering_mu_s,
            sizes.scattering_nu,
        ];
        if dims != want || len as u64 != n {
            return Err(inconsistent(format!(
                "{name} has dimensions {dims:?} (r, mu, mu_s, nu) with {len} values, but the \
                 sizes call for {want:?} with {n}"
            )));
        }
        Ok(())
    };
    check4("scattering", &set.scattering, counts[2])?;
    check4(
        "single_mie_scattering",
        &set.single_mie_scattering,
        counts[3],
    )?;
    let payload_len = payload_len(&sizes, precision)
        .ok_or_else(|| TableFileError::BadSizes("table sizes overflow".into()))?;
    Ok(TableFileHeader {
        parameter_hash: set.parameter_hash,
        precision,
        orders: set.orders,
        shell,
        sizes,
        payload_len,
        scale_log2: [
            set.scattering.scale_log2(),
            set.single_mie_scattering.scale_log2(),
        ],
    })
}

fn encode_header(h: &TableFileHeader) -> Result<[u8; HEADER_LEN], TableFileError> {
    let mut v = Vec::with_capacity(HEADER_LEN);
    v.extend_from_slice(&MAGIC);
    v.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    v.extend_from_slice(&h.parameter_hash.to_le_bytes());
    v.push(match h.precision {
        Precision::F32 => PRECISION_F32,
        Precision::F16 => PRECISION_F16,
    });
    v.extend_from_slice(&[h.scale_log2[0] as u8, h.scale_log2[1] as u8, 0]);
    v.extend_from_slice(&h.orders.to_le_bytes());
    for x in [
        h.shell.bottom_radius_km,
        h.shell.top_radius_km,
        h.shell.mu_s_min,
    ] {
        v.extend_from_slice(&x.to_le_bytes());
    }
    for n in size_fields(&h.sizes) {
        let n = u32::try_from(n)
            .map_err(|_| TableFileError::BadSizes(format!("size {n} does not fit in 32 bits")))?;
        v.extend_from_slice(&n.to_le_bytes());
    }
    v.extend_from_slice(&h.payload_len.to_le_bytes());
    let crc = crc32fast::hash(&v);
    v.extend_from_slice(&crc.to_le_bytes());
    v.try_into().map_err(|v: Vec<u8>| {
        TableFileError::Inconsistent(format!(
            "internal error: header encoded to {} bytes instead of {HEADER_LEN}",
            v.len()
        ))
    })
}

/// Encodes `data` element by element and writes it in chunks, updating `crc`.
fn write_elements<T: Copy, const N: usize>(
    w: &mut impl Write,
    crc: &mut crc32fast::Hasher,
    data: &[T],
    encode: impl Fn(T) -> [u8; N],
) -> io::Result<()> {
    let mut buf = Vec::with_capacity(WRITE_CHUNK_ELEMENTS.min(data.len()) * N);
    for chunk in data.chunks(WRITE_CHUNK_ELEMENTS) {
        buf.clear();
        for &x in chunk {
            buf.extend_from_slice(&encode(x));
        }
        crc.update(&buf);
        w.write_all(&buf)?;
    }
    Ok(())
}

fn write_scattering(
    w: &mut impl Write,
    crc: &mut crc32fast::Hasher,
    t: &ScatteringTable,
) -> io::Result<()> {
    match t {
        ScatteringTable::F32(t) => write_elements(w, crc, &t.data, f32::to_le_bytes),
        ScatteringTable::F16(t) => {
            write_elements(w, crc, &t.data, |x: f16| x.to_bits().to_le_bytes())
        }
    }
}

/// Writes `set` in the table file format to `w`.
///
/// The set is checked first (valid sizes and shell, table dimensions matching the sizes, one
/// precision for both 4D tables); nothing is written if it fails. The payload is streamed, so
/// memory use does not grow with the table size.
pub fn write_table_set(set: &TableSet, w: &mut impl Write) -> Result<(), TableFileError> {
    let header = header_of(set)?;
    let header_bytes = encode_header(&header)?;
    let io = TableFileError::WriteFailed;
    w.write_all(&header_bytes).map_err(io)?;
    let mut crc = crc32fast::Hasher::new();
    write_elements(
        w,
        &mut crc,
        &set.transmittance.optical_depth().data,
        f32::to_le_bytes,
    )
    .map_err(io)?;
    write_elements(w, &mut crc, &set.irradiance.data, f32::to_le_bytes).map_err(io)?;
    write_scattering(w, &mut crc, &set.scattering).map_err(io)?;
    write_scattering(w, &mut crc, &set.single_mie_scattering).map_err(io)?;
    w.write_all(&crc.finalize().to_le_bytes()).map_err(io)?;
    w.flush().map_err(io)
}

/// Reads fixed-size fields off the front of a byte slice.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, rest) = self.0.split_at_checked(N)?;
        self.0 = rest;
        head.try_into().ok()
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take().map(f64::from_le_bytes)
    }
}

fn truncated(section: &'static str, expected_bytes: u64, got_bytes: u64) -> TableFileError {
    TableFileError::Truncated {
        section,
        expected_bytes,
        got_bytes,
    }
}

/// Parses and validates the header at the start of `bytes` (which may hold more than the
/// header, e.g. the whole file).
///
/// Checks, in order: the magic, the format version, that the header is complete, its
/// checksum, the precision code, the padding, the shell, the sizes, and that the declared
/// payload length equals what the sizes and precision imply. Does not look at the payload.
pub fn read_header(bytes: &[u8]) -> Result<TableFileHeader, TableFileError> {
    let got = bytes.len() as u64;
    let header_truncated = || truncated("header", HEADER_LEN as u64, got);
    let prefix = bytes.get(..MAGIC.len()).unwrap_or(bytes);
    if MAGIC.get(..prefix.len()) != Some(prefix) {
        return Err(TableFileError::BadMagic {
            found: prefix.escape_ascii().to_string(),
        });
    }
    let mut fields = Fields(bytes);
    fields.take::<8>().ok_or_else(header_truncated)?;
    let version = fields.u32().ok_or_else(header_truncated)?;
    if version != FORMAT_VERSION {
        return Err(TableFileError::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let header = bytes.get(..HEADER_LEN).ok_or_else(header_truncated)?;
    let (checked, stored) = header
        .split_at_checked(HEADER_CHECKED_LEN)
        .ok_or_else(header_truncated)?;
    let stored = Fields(stored).u32().ok_or_else(header_truncated)?;
    let computed = crc32fast::hash(checked);
    if stored != computed {
        return Err(TableFileError::HeaderChecksum { stored, computed });
    }

    // Fields after magic and version, in file order.
    let mut fields = Fields(header.get(12..).ok_or_else(header_truncated)?);
    let parameter_hash = fields.u64().ok_or_else(header_truncated)?;
    let [code] = fields.take::<1>().ok_or_else(header_truncated)?;
    let precision = match code {
        PRECISION_F32 => Precision::F32,
        PRECISION_F16 => Precision::F16,
        other => return Err(TableFileError::UnknownPrecision(other)),
    };
    let padding = fields.take::<3>().ok_or_else(header_truncated)?;
    let scale_log2 = [padding[0] as i8, padding[1] as i8];
    let scale_ok = |e: i8| (-60..=60).contains(&e) && (precision == Precision::F16 || e == 0);
    if padding[2] != 0 || !scale_ok(scale_log2[0]) || !scale_ok(scale_log2[1]) {
        return Err(TableFileError::BadPadding(padding));
    }
    let orders = fields.u32().ok_or_else(header_truncated)?;
    let bottom = fields.f64().ok_or_else(header_truncated)?;
    let top = fields.f64().ok_or_else(header_truncated)?;
    let mu_s_min = fields.f64().ok_or_else(header_truncated)?;
    let mut size_values = [0usize; 8];
    for n in &mut size_values {
        let raw = fields.u32().ok_or_else(header_truncated)?;
        *n = usize::try_from(raw).map_err(|_| {
            TableFileError::BadSizes(format!("size {raw} does not fit in this platform's usize"))
        })?;
    }
    let header_says = fields.u64().ok_or_else(header_truncated)?;

    check_shell(bottom, top, mu_s_min)?;
    let sizes = sizes_from_fields(size_values);
    sizes.validate().map_err(TableFileError::BadSizes)?;
    let sizes_imply = payload_len(&sizes, precision)
        .ok_or_else(|| TableFileError::BadSizes("table sizes overflow".into()))?;
    if header_says != sizes_imply {
        return Err(TableFileError::PayloadLength {
            header_says,
            sizes_imply,
        });
    }
    Ok(TableFileHeader {
        parameter_hash,
        precision,
        orders,
        shell: Shell::new(bottom, top, mu_s_min),
        sizes,
        payload_len: sizes_imply,
        scale_log2,
    })
}

/// Checks that a file of `len` bytes is exactly as long as `header` says.
fn check_len(header: &TableFileHeader, len: u64) -> Result<(), TableFileError> {
    let header_len = HEADER_LEN as u64;
    let payload_end = header_len + header.payload_len;
    let total = header.file_len();
    if len < payload_end {
        Err(truncated(
            "payload",
            header.payload_len,
            len.saturating_sub(header_len),
        ))
    } else if len < total {
        Err(truncated(
            "payload checksum",
            PAYLOAD_CHECKSUM_LEN as u64,
            len - payload_end,
        ))
    } else if len > total {
        Err(TableFileError::TrailingBytes(len - total))
    } else {
        Ok(())
    }
}

/// Decodes little-endian f32s (`chunks_exact` makes the conversion infallible).
fn decode_f32(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| <[u8; 4]>::try_from(c).map_or(0.0, f32::from_le_bytes))
        .collect()
}

/// Decodes little-endian f16s (`chunks_exact` makes the conversion infallible).
fn decode_f16(bytes: &[u8]) -> Vec<f16> {
    bytes
        .chunks_exact(2)
        .map(|c| f16::from_bits(<[u8; 2]>::try_from(c).map_or(0, u16::from_le_bytes)))
        .collect()
}

/// Decodes the payload of a file whose header has been read and validated.
fn decode(header: &TableFileHeader, bytes: &[u8]) -> Result<TableSet, TableFileError> {
    check_len(header, bytes.len() as u64)?;
    let internal = || truncated("payload", header.payload_len, 0);
    let payload_len = usize::try_from(header.payload_len).map_err(|_| internal())?;
    let rest = bytes.get(HEADER_LEN..).ok_or_else(internal)?;
    let (payload, stored) = rest.split_at_checked(payload_len).ok_or_else(internal)?;
    let stored = Fields(stored).u32().ok_or_else(internal)?;
    let computed = crc32fast::hash(payload);
    if stored != computed {
        return Err(TableFileError::PayloadChecksum { stored, computed });
    }

    let lens = section_lens(&header.sizes, header.precision).ok_or_else(internal)?;
    let mut sections: [&[u8]; 4] = [&[]; 4];
    let mut remaining = payload;
    for (section, len) in sections.iter_mut().zip(lens) {
        let len = usize::try_from(len).map_err(|_| internal())?;
        let (head, tail) = remaining.split_at_checked(len).ok_or_else(internal)?;
        *section = head;
        remaining = tail;
    }
    let [transmittance, irradiance, scattering, mie] = sections;
    let sizes = header.sizes;
    let table4 = |bytes: &[u8], scale_log2: i8| match header.precision {
        Precision::F32 => ScatteringTable::F32(Table4 {
            n_r: sizes.scattering_r,
            n_mu: sizes.scattering_mu,
            n_mu_s: sizes.scattering_mu_s,
            n_nu: sizes.scattering_nu,
            scale_log2,
            data: decode_f32(bytes),
        }),
        Precision::F16 => ScatteringTable::F16(Table4 {
            n_r: sizes.scattering_r,
            n_mu: sizes.scattering_mu,
            n_mu_s: sizes.scattering_mu_s,
            n_nu: sizes.scattering_nu,
            scale_log2,
            data: decode_f16(bytes),
        }),
    };
    Ok(TableSet {
        shell: header.shell,
        sizes,
        parameter_hash: header.parameter_hash,
        orders: header.orders,
        transmittance: TransmittanceTable::from_optical_depth(Table2 {
            width: sizes.transmittance_mu,
            height: sizes.transmittance_r,
            data: decode_f32(transmittance),
        }),
        scattering: table4(scattering, header.scale_log2[0]),
        single_mie_scattering: table4(mie, header.scale_log2[1]),
        irradiance: Table2 {
            width: sizes.irradiance_mu_s,
            height: sizes.irradiance_r,
            data: decode_f32(irradiance),
        },
    })
}

/// Decodes a complete table file held in memory.
///
/// `bytes` must be exactly one file: a validated header (see [`read_header`]), the payload
/// and its checksum, and nothing after it. Table memory is allocated only once all of that
/// has been checked.
pub fn read_table_set(bytes: &[u8]) -> Result<TableSet, TableFileError> {
    let header = read_header(bytes)?;
    decode(&header, bytes)
}

fn io_error(path: &Path) -> impl Fn(io::Error) -> TableFileError + '_ {
    move |source| TableFileError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Distinguishes temporary files of concurrent saves within one process.
static SAVE_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `set` to `path` atomically: the file is written and synced under a temporary name
/// in the same directory, then renamed over `path`, so a crash leaves either the old file or
/// the complete new one, never a partial file. The directory must exist.
pub fn save(set: &TableSet, path: impl AsRef<Path>) -> Result<(), TableFileError> {
    let path = path.as_ref();
    // Check the set before creating anything on disk.
    header_of(set)?;
    let file_name = path.file_name().ok_or_else(|| {
        io_error(path)(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path does not name a file",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp: PathBuf = dir.join(format!(
        ".{}.{}-{}.tmp",
        file_name.to_string_lossy(),
        std::process::id(),
        SAVE_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = write_and_rename(set, &tmp, path);
    if result.is_err() {
        // Best effort: the temporary file may not even exist.
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn write_and_rename(set: &TableSet, tmp: &Path, path: &Path) -> Result<(), TableFileError> {
    let tmp_io = io_error(tmp);
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)
        .map_err(&tmp_io)?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    write_table_set(set, &mut w).map_err(|e| match e {
        TableFileError::WriteFailed(source) => tmp_io(source),
        other => other,
    })?;
    let file = w.into_inner().map_err(|e| tmp_io(e.into_error()))?;
    file.sync_all().map_err(&tmp_io)?;
    drop(file);
    fs::rename(tmp, path).map_err(io_error(path))?;
    // Best effort: make the rename itself durable.
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

fn load_impl(path: &Path, expected_hash: Option<u64>) -> Result<TableSet, TableFileError> {
    let io = io_error(path);
    let mut file = File::open(path).map_err(&io)?;
    let metadata = file.metadata().map_err(&io)?;
    if !metadata.is_file() {
        // Directories, FIFOs, devices: their length says nothing, and reads may block.
        return Err(io(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    let len = metadata.len();
    if len > MAX_FILE_LEN {
        return Err(TableFileError::FileTooLarge {
            path: path.display().to_string(),
            len,
            max: MAX_FILE_LEN,
        });
    }
    let mut bytes = Vec::with_capacity(HEADER_LEN);
    (&mut file)
        .take(HEADER_LEN as u64)
        .read_to_end(&mut bytes)
        .map_err(&io)?;
    let header = read_header(&bytes)?;
    if let Some(expected) = expected_hash {
        if header.parameter_hash != expected {
            return Err(TableFileError::ParameterMismatch {
                expected,
                found: header.parameter_hash,
            });
        }
    }
    check_len(&header, len)?;
    // `check_len` passed, so the file holds exactly this many more bytes (≤ MAX_FILE_LEN).
    let rest = header.file_len() - HEADER_LEN as u64;
    let rest_usize = usize::try_from(rest).map_err(|_| {
        io(io::Error::new(
            io::ErrorKind::OutOfMemory,
            "the table file does not fit in this platform's address space",
        ))
    })?;
    bytes.try_reserve_exact(rest_usize).map_err(|e| {
        io(io::Error::new(
            io::ErrorKind::OutOfMemory,
            format!("cannot allocate {rest} bytes for the table data: {e}"),
        ))
    })?;
    // One byte more than expected, so a file that grew since `metadata` is caught.
    file.take(rest + 1).read_to_end(&mut bytes).map_err(&io)?;
    decode(&header, &bytes)
}

/// Reads the table file at `path`.
///
/// The file length is checked against [`MAX_FILE_LEN`] and against the header before the
/// payload is read.
pub fn load(path: impl AsRef<Path>) -> Result<TableSet, TableFileError> {
    load_impl(path.as_ref(), None)
}

/// Reads the table file at `path`, failing with [`TableFileError::ParameterMismatch`] (before
/// reading the payload) if it was computed for a parameter hash other than `expected_hash`.
pub fn load_expecting(
    path: impl AsRef<Path>,
    expected_hash: u64,
) -> Result<TableSet, TableFileError> {
    load_impl(path.as_ref(), Some(expected_hash))
}

#[cfg(test)]
mod tests;
