//! C3D: read through the `c3dio` crate, around which this module adds what a robust reader needs
//! (header checks before parsing, `POINT:UNITS` to millimetres, residual < 0 or an all-zero point
//! = missing, trimmed labels, no panic on a corrupt file); written by hand, because `c3dio`'s
//! writer stores a missing point's residual as +255 in floating-point files.

use std::io;
use std::path::Path;

use super::{Loaded, MarkerSet, MocapError, ReadOptions, mm_per_unit};

const BLOCK: usize = 512;
/// Processor type 84 = Intel (little-endian, IEEE floats).
const PROCESSOR_INTEL: u8 = 84;

pub(super) fn read(path: &Path, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let bytes = std::fs::read(path).map_err(|error| MocapError::Io { path: path.into(), error })?;
    parse(path, &bytes, options)
}

pub(super) fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Loaded, MocapError> {
    let binary =
        |offset: usize, message: String| MocapError::Binary { path: path.into(), offset: offset as u64, message };
    check_layout(bytes).map_err(|(offset, message)| binary(offset, message))?;
    // c3dio indexes without bounds checks in places; a corrupt file must be an error, not a crash.
    #[allow(clippy::result_large_err)] // c3dio's own error type, read once per file
    let parsed = crate::untrusted::catch(|| c3dio::C3d::from_bytes(bytes))
        .ok_or_else(|| binary(BLOCK, "corrupt parameter or data section".into()))?
        .map_err(|e| binary(BLOCK, parse_error(&e)))?;
    let points = &parsed.points;
    let units: String =
        points.units.iter().collect::<String>().trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_string();
    let scale = mm_per_unit(&units).ok_or_else(|| MocapError::File {
        path: path.into(),
        message: format!("POINT:UNITS '{units}' is not mm, cm or m"),
    })?;
    let m = points.cols();
    let names: Vec<String> = (0..m)
        .map(|i| match points.labels.get(i).map(|l| l.trim_matches(|c: char| c == '\0' || c.is_whitespace())) {
            Some(l) if !l.is_empty() => l.to_string(),
            _ => format!("M{:03}", i + 1),
        })
        .collect();
    let rate_hz = options.rate_hz.unwrap_or(points.frame_rate as f64);
    let frames = points.rows();
    let mut set = MarkerSet::new_missing(names, rate_hz, [true; 3], frames);
    for f in 0..frames {
        for j in 0..m {
            let p = points.points[f][j];
            let missing =
                p.residual < 0.0 || p.point.iter().all(|&v| v == 0.0) || p.point.iter().any(|v| !v.is_finite());
            if !missing {
                set.set_point(f, j, p.point.map(|v| v as f64 * scale));
            }
        }
    }
    Ok(Loaded { markers: set, warnings: Vec::new() })
}

/// c3dio's errors in words (its own Display prints the enum).
fn parse_error(e: &c3dio::C3dParseError) -> String {
    match e {
        c3dio::C3dParseError::FrameRateMismatch(header, parameter) => {
            format!("the header's frame rate {header} Hz and POINT:RATE {parameter} Hz disagree")
        }
        other => format!("{other:?}"),
    }
}

/// The header facts `c3dio` relies on without checking them.
fn check_layout(bytes: &[u8]) -> Result<(), (usize, String)> {
    if bytes.len() < 2 * BLOCK {
        return Err((bytes.len(), format!("truncated: {} bytes, a C3D file has at least 1024", bytes.len())));
    }
    if bytes[1] != 0x50 {
        return Err((1, format!("not a C3D file: key byte is 0x{:02x}, expected 0x50", bytes[1])));
    }
    let param_block = bytes[0] as usize;
    if param_block != 2 {
        return Err((0, format!("parameter section at block {param_block}; this reader expects block 2")));
    }
    let processor = bytes[BLOCK + 3];
    if !(84..=86).contains(&processor) {
        return Err((BLOCK + 3, format!("unknown processor type {processor} (84 Intel, 85 DEC, 86 MIPS)")));
    }
    // The header is two blocks long (checked above), so every header word is there.
    let word = |i: usize| word_at(bytes, processor, i).map_or(0, usize::from);
    let data_block = word(16);
    if data_block < 3 || (data_block - 1) * BLOCK > bytes.len() {
        return Err((16, format!("data section at block {data_block} lies outside the {}-byte file", bytes.len())));
    }
    if word(8) < word(6) {
        return Err((8, format!("last frame {} is before first frame {}", word(8), word(6))));
    }
    // Every frame the header announces takes at least 8 bytes per point (integer format).
    let (points, frames) = (word(2), word(8) - word(6) + 1);
    if points * frames * 8 > bytes.len() {
        return Err((2, format!("{points} points × {frames} frames cannot fit in the {}-byte file", bytes.len())));
    }
    check_allocation(bytes, processor, points, frames, data_block)
}

/// c3dio sizes its grids from the parameters (the largest of POINT:FRAMES, POINT:LONG_FRAMES and
/// TRIAL:ACTUAL_*_FIELD, capped by the data only when a frame has bytes) times the points and
/// ANALOG:USED × the header's samples per channel, and allocates them before it checks that they
/// agree: a 1 KB file could ask for terabytes, an abort no `catch_unwind` catches. Every cell of
/// those grids is at least two bytes of data in a valid file, so more cells than data bytes is
/// refused here, before c3dio reads anything.
fn check_allocation(
    bytes: &[u8],
    processor: u8,
    points: usize,
    header_frames: usize,
    data_block: usize,
) -> Result<(), (usize, String)> {
    let params = scan_parameters(bytes, processor);
    let get = |group: &str, name: &str| params.iter().find(|p| p.0 == group && p.1 == name).map(|p| &p.2);
    let word = |i: usize| word_at(bytes, processor, i).map_or(0, usize::from);
    let first = |v: Option<&Vec<f64>>| v.and_then(|v| v.first().copied());
    let field = |v: Option<&Vec<f64>>| {
        v.map(|v| v.first().copied().unwrap_or(0.0) + 65536.0 * v.get(1).copied().unwrap_or(0.0))
    };
    let mut frames = header_frames as f64;
    for candidate in [
        first(get("POINT", "FRAMES")),
        first(get("POINT", "LONG_FRAMES")),
        field(get("TRIAL", "ACTUAL_END_FIELD"))
            .zip(field(get("TRIAL", "ACTUAL_START_FIELD")))
            .map(|(e, s)| e - s + 1.0),
    ]
    .into_iter()
    .flatten()
    {
        frames = frames.max(if candidate.is_finite() { candidate } else { f64::MAX });
    }
    let data = bytes.len().saturating_sub((data_block - 1) * BLOCK) as f64;
    let per_frame = (points * 8 + word(4) * 2) as f64;
    if per_frame > 0.0 {
        frames = frames.min((data / per_frame).floor());
    }
    let used = first(get("ANALOG", "USED")).unwrap_or(0.0).max(0.0);
    let cells = frames * (points as f64 + word(18) as f64 * used);
    if cells > data {
        return Err((
            BLOCK,
            format!(
                "the header and parameters describe {frames:.0} frames of {points} points and {used:.0} analog channels × {} samples, more than the {data:.0}-byte data section holds",
                word(18)
            ),
        ));
    }
    Ok(())
}

/// The 16-bit word at byte `i`, in the processor's byte order (MIPS big-endian, the others little).
fn word_at(bytes: &[u8], processor: u8, i: usize) -> Option<u16> {
    let b = [*bytes.get(i)?, *bytes.get(i + 1)?];
    Some(if processor == 86 { u16::from_be_bytes(b) } else { u16::from_le_bytes(b) })
}

/// The parameter section's parameters as (group, name, values), numbers only (bytes, 16-bit
/// integers, floats; characters are skipped). A record that runs off the section ends the scan.
fn scan_parameters(bytes: &[u8], processor: u8) -> Vec<(String, String, Vec<f64>)> {
    let start = (bytes[0] as usize).saturating_sub(1) * BLOCK;
    let end = bytes.len().min(start + BLOCK * (bytes.get(start + 2).copied().unwrap_or(0) as usize).max(1));
    let u16_at = |i: usize| word_at(bytes, processor, i);
    let f32_at = |i: usize| -> Option<f64> {
        let b: [u8; 4] = bytes.get(i..i + 4)?.try_into().ok()?;
        Some(match processor {
            86 => f32::from_be_bytes(b) as f64,
            // DEC floats: the 16-bit words swapped, and a quarter of the IEEE value.
            85 => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) as f64 / 4.0,
            _ => f32::from_le_bytes(b) as f64,
        })
    };
    let (mut groups, mut params) = (Vec::<(u8, String)>::new(), Vec::new());
    let mut at = start + 4;
    while at + 2 <= end {
        let (len, id) = ((bytes[at] as i8).unsigned_abs() as usize, bytes[at + 1] as i8);
        if len == 0 {
            break;
        }
        let Some(name) = bytes.get(at + 2..at + 2 + len) else { break };
        let name = String::from_utf8_lossy(name).trim().to_ascii_uppercase();
        let link = at + 2 + len;
        let Some(next) = u16_at(link) else { break };
        if id < 0 {
            groups.push((id.unsigned_abs(), name)); // -128 is a group id too
        } else if let (Some(&kind), Some(&dims)) = (bytes.get(link + 2), bytes.get(link + 3)) {
            let shape = bytes.get(link + 4..link + 4 + dims as usize).unwrap_or(&[]);
            let count = shape.iter().fold(1usize, |n, &d| n.saturating_mul(d as usize));
            let data = link + 4 + dims as usize;
            let values: Vec<f64> = match kind as i8 {
                1 => (0..count.min(4)).filter_map(|i| bytes.get(data + i).map(|&b| b as f64)).collect(),
                // Unsigned, as c3dio reads frame counts.
                2 => (0..count.min(4)).filter_map(|i| u16_at(data + 2 * i).map(f64::from)).collect(),
                4 => (0..count.min(4)).filter_map(|i| f32_at(data + 4 * i)).collect(),
                _ => Vec::new(),
            };
            params.push((id, name, values));
        }
        if next == 0 {
            break;
        }
        at = link + next as usize;
    }
    params
        .into_iter()
        .filter_map(|(id, name, values)| {
            groups.iter().find(|g| g.0 == id.unsigned_abs()).map(|g| (g.1.clone(), name, values))
        })
        .collect()
}

/// How a C3D file stores its points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum C3dFormat {
    /// 32-bit IEEE floats (`POINT:SCALE` negative).
    Float,
    /// 16-bit integers times `scale` units.
    Integer { scale: f32 },
}

#[derive(Clone, Debug)]
pub struct C3dOptions {
    pub format: C3dFormat,
    /// `POINT:UNITS` of the file: "mm", "cm" or "m".
    pub units: String,
}

impl Default for C3dOptions {
    fn default() -> Self {
        C3dOptions { format: C3dFormat::Float, units: "mm".into() }
    }
}

/// Writes a C3D file (Intel processor, one parameter group POINT). Missing points get residual −1.
pub fn write_c3d(path: &Path, set: &MarkerSet, options: &C3dOptions) -> io::Result<()> {
    let bytes = encode(set, options)?;
    crate::fsutil::write_atomically(path, |w| w.write_all(&bytes))
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

fn encode(set: &MarkerSet, options: &C3dOptions) -> io::Result<Vec<u8>> {
    let m = set.markers();
    let frames = set.frames();
    if m > 255 {
        return Err(invalid(format!("C3D output holds at most 255 markers here; this recording has {m}")));
    }
    if frames > u16::MAX as usize {
        return Err(invalid(format!("C3D output holds at most 65535 frames here; this recording has {frames}")));
    }
    let per_unit = mm_per_unit(&options.units)
        .filter(|_| !options.units.is_empty())
        .ok_or_else(|| invalid(format!("unknown C3D unit '{}'", options.units)))?;
    let scale_param = match options.format {
        C3dFormat::Float => -1.0f32,
        C3dFormat::Integer { scale } if scale > 0.0 => scale,
        C3dFormat::Integer { scale } => return Err(invalid(format!("integer scale {scale} must be positive"))),
    };
    let label_len = set.names.iter().map(|n| n.len()).max().unwrap_or(1).max(4);
    if label_len > 255 || !set.names.iter().all(|n| n.is_ascii()) {
        return Err(invalid("C3D labels must be ASCII and at most 255 characters".into()));
    }

    let mut params = Vec::new();
    params.extend_from_slice(&[1, 0x50, 0, PROCESSOR_INTEL]);
    push_group(&mut params, 1, "POINT", "3D point data");
    let data_start_placeholder = {
        push_param(&mut params, 1, "USED", &ParamData::Int(vec![m as u16]), &[]);
        push_param(&mut params, 1, "SCALE", &ParamData::Float(vec![scale_param]), &[]);
        push_param(&mut params, 1, "RATE", &ParamData::Float(vec![set.rate_hz as f32]), &[]);
        push_param(&mut params, 1, "FRAMES", &ParamData::Int(vec![frames as u16]), &[]);
        let labels: String = set.names.iter().map(|n| format!("{n:<label_len$}")).collect();
        push_param(&mut params, 1, "LABELS", &ParamData::Chars(labels.into_bytes()), &[label_len as u8, m as u8]);
        let descriptions = " ".repeat(m);
        push_param(&mut params, 1, "DESCRIPTIONS", &ParamData::Chars(descriptions.into_bytes()), &[1, m as u8]);
        push_param(&mut params, 1, "UNITS", &ParamData::Chars(format!("{:<4}", options.units).into_bytes()), &[4]);
        let at = params.len();
        push_param(&mut params, 1, "DATA_START", &ParamData::Int(vec![0]), &[]);
        at
    };
    // The last record's "offset to next" is 0: the end of the parameter section.
    let last_offset_at = data_start_placeholder + 2 + "DATA_START".len();
    params[last_offset_at..last_offset_at + 2].copy_from_slice(&0u16.to_le_bytes());
    let param_blocks = params.len().div_ceil(BLOCK);
    params[2] = param_blocks as u8;
    let data_block = 2 + param_blocks;
    let value_at = data_start_placeholder + 2 + "DATA_START".len() + 2 + 2;
    params[value_at..value_at + 2].copy_from_slice(&(data_block as u16).to_le_bytes());
    params.resize(param_blocks * BLOCK, 0);

    let mut header = vec![0u8; BLOCK];
    header[0] = 2;
    header[1] = 0x50;
    let put16 = |h: &mut Vec<u8>, word: usize, v: u16| h[2 * word..2 * word + 2].copy_from_slice(&v.to_le_bytes());
    put16(&mut header, 1, m as u16);
    put16(&mut header, 2, 0);
    put16(&mut header, 3, 1);
    put16(&mut header, 4, frames.max(1) as u16);
    put16(&mut header, 5, 0);
    header[12..16].copy_from_slice(&scale_param.to_le_bytes());
    put16(&mut header, 8, data_block as u16);
    put16(&mut header, 9, 0);
    header[20..24].copy_from_slice(&(set.rate_hz as f32).to_le_bytes());

    let mut out = header;
    out.extend_from_slice(&params);
    for f in 0..frames {
        for j in 0..m {
            let p = set.point(f, j);
            // An axis the recording lacks is written as 0 (C3D is 3D).
            let p = [0, 1, 2].map(|a| if set.axes_present[a] { p[a] / per_unit } else { 0.0 });
            let visible = set.is_visible(f, j);
            match options.format {
                C3dFormat::Float => {
                    let (q, residual) = if visible { (p, 0.0f32) } else { ([0.0; 3], -1.0) };
                    for v in q {
                        out.extend_from_slice(&(v as f32).to_le_bytes());
                    }
                    out.extend_from_slice(&residual.to_le_bytes());
                }
                C3dFormat::Integer { scale } => {
                    let (q, residual) = if visible { (p, 0i16) } else { ([0.0; 3], -1) };
                    for v in q {
                        let n = (v / scale as f64).round();
                        if n.abs() > i16::MAX as f64 {
                            return Err(invalid(format!(
                                "{} at frame {f} exceeds the integer range at scale {scale}",
                                set.names[j]
                            )));
                        }
                        out.extend_from_slice(&(n as i16).to_le_bytes());
                    }
                    out.extend_from_slice(&residual.to_le_bytes());
                }
            }
        }
    }
    out.resize(out.len().div_ceil(BLOCK) * BLOCK, 0);
    Ok(out)
}

enum ParamData {
    Chars(Vec<u8>),
    Int(Vec<u16>),
    Float(Vec<f32>),
}

fn push_group(out: &mut Vec<u8>, id: i8, name: &str, description: &str) {
    out.push(name.len() as u8);
    out.push((-id) as u8);
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(&((2 + 1 + description.len()) as u16).to_le_bytes());
    out.push(description.len() as u8);
    out.extend_from_slice(description.as_bytes());
}

fn push_param(out: &mut Vec<u8>, group: i8, name: &str, data: &ParamData, dims: &[u8]) {
    let (kind, bytes): (i8, Vec<u8>) = match data {
        ParamData::Chars(c) => (-1, c.clone()),
        ParamData::Int(v) => (2, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        ParamData::Float(v) => (4, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
    };
    out.push(name.len() as u8);
    out.push(group as u8);
    out.extend_from_slice(name.as_bytes());
    let offset = 2 + 1 + 1 + dims.len() + bytes.len() + 1;
    out.extend_from_slice(&(offset as u16).to_le_bytes());
    out.push(kind as u8);
    out.push(dims.len() as u8);
    out.extend_from_slice(dims);
    out.extend_from_slice(&bytes);
    out.push(0);
}
