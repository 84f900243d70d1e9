//! Preparation of a recording for the model: head alignment, gap filling, zero-phase low-pass,
//! and the selection of analysed markers and usable frames. Knows nothing of factors.

mod align;
mod filter;
mod gapfill;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::mocap::{MarkerSet, MocapError};

pub use align::{Rigid, align_frames, kabsch_2d, kabsch_3d};
pub use filter::{Biquad, butterworth4, filter_runs, filtfilt, filtfilt_columns};
pub use gapfill::fill_gaps;

/// Which markers the model analyses (reference markers never are).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Selection {
    /// Every marker except these (and the reference markers).
    Exclude(Vec<String>),
    /// Only these markers.
    Only(Vec<String>),
}

/// The preparation settings, as the user gives them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepConfig {
    /// Rigid skull markers to align on; empty = no alignment.
    pub reference: Vec<String>,
    pub reference_frame: usize,
    /// Longest gap to fill, in frames; `None` = 0.1 s of frames.
    pub max_gap_frames: Option<usize>,
    /// Low-pass cut-off; `None` = no filtering.
    pub lowpass_hz: Option<f64>,
    pub selection: Selection,
    /// A frame with more analysed markers missing than this (before gap filling) is dropped.
    pub max_missing: usize,
}

impl Default for PrepConfig {
    fn default() -> Self {
        PrepConfig {
            reference: Vec::new(),
            reference_frame: 0,
            max_gap_frames: None,
            lowpass_hz: Some(10.0),
            selection: Selection::Exclude(Vec::new()),
            max_missing: 5,
        }
    }
}

/// Settings resolved against one recording, stored in the model so that new recordings are
/// prepared the same way (aligned to the same head position).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResolvedPrep {
    pub reference: Vec<String>,
    /// The reference markers' positions in the reference frame (mm; `NaN` written as null).
    pub reference_positions: Vec<[Option<f64>; 3]>,
    pub max_gap_frames: usize,
    pub lowpass_hz: Option<f64>,
    pub analysed: Vec<String>,
    pub max_missing: usize,
}

impl ResolvedPrep {
    /// How far the reference markers are from lying on a line, at the reference frame: the
    /// ratio of their spread's second axis to its first (0 = collinear; the alignment's rotation
    /// about that line is then undetermined). `None` without three visible reference markers.
    pub fn reference_spread(&self) -> Option<f64> {
        let points: Vec<[f64; 3]> = self
            .reference_positions
            .iter()
            .filter_map(|p| match p {
                [Some(x), Some(y), Some(z)] => Some([*x, *y, *z]),
                _ => None,
            })
            .collect();
        if points.len() < 3 {
            return None;
        }
        let n = points.len() as f64;
        let mean: [f64; 3] = std::array::from_fn(|a| points.iter().map(|p| p[a]).sum::<f64>() / n);
        let c: [[f64; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|b| points.iter().map(|p| (p[a] - mean[a]) * (p[b] - mean[b])).sum::<f64>() / n)
        });
        let [l1, l2, _] = symmetric_eigenvalues(c);
        (l1 > 0.0).then(|| (l2.max(0.0) / l1).sqrt())
    }
}

/// Eigenvalues of a symmetric 3 × 3 matrix, largest first (the trigonometric closed form).
fn symmetric_eigenvalues(a: [[f64; 3]; 3]) -> [f64; 3] {
    let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
    if off == 0.0 {
        let mut d = [a[0][0], a[1][1], a[2][2]];
        d.sort_by(|x, y| y.total_cmp(x));
        return d;
    }
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let p = (((a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * off) / 6.0).sqrt();
    let b: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| (a[i][j] - if i == j { q } else { 0.0 }) / p));
    let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [l1, 3.0 * q - l1 - l3, l3]
}

/// Why a frame is not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameStatus {
    Complete,
    /// Some analysed markers missing after gap filling, but no more than `max_missing`.
    Incomplete,
    TooManyMissing,
    Unaligned,
}

/// What preparation did, for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PrepReport {
    pub frames_total: usize,
    pub frames_used: usize,
    pub dropped_unaligned: usize,
    pub dropped_too_many_missing: usize,
    pub dropped_incomplete: usize,
    pub samples_gap_filled: usize,
}

/// A prepared recording: every marker aligned, filled and filtered; the analysed ones named.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub markers: MarkerSet,
    pub analysed: Vec<usize>,
    pub status: Vec<FrameStatus>,
    pub report: PrepReport,
    /// The head motion the alignment removed, per frame (`None` where a frame could not be
    /// aligned or filled); empty for a recording not aligned (no reference markers, or 2D).
    pub head: Vec<Option<HeadPose>>,
}

#[derive(Debug, thiserror::Error)]
pub enum PrepError {
    #[error(transparent)]
    Marker(#[from] MocapError),
    #[error("--reference-frame {frame} is past the recording's last frame ({frames} frames)")]
    ReferenceFrame { frame: usize, frames: usize },
    #[error("reference frame {frame} shows only {visible} of the reference markers; alignment needs {needed}")]
    ReferenceVisible { frame: usize, visible: usize, needed: usize },
    #[error("low-pass cut-off {cutoff_hz} Hz must lie between 0 and half the {rate_hz} Hz frame rate")]
    Cutoff { cutoff_hz: f64, rate_hz: f64 },
    #[error("no markers left to analyse after selection")]
    NoMarkers,
    #[error("{flag}: marker {name} is given twice")]
    Repeated { flag: &'static str, name: String },
}

/// The first name of `names` that comes again, as an error naming `flag`.
fn once(names: &[String], flag: &'static str) -> Result<(), PrepError> {
    match names.iter().enumerate().find(|(i, n)| names[..*i].contains(n)) {
        Some((_, name)) => Err(PrepError::Repeated { flag, name: name.clone() }),
        None => Ok(()),
    }
}

impl PrepConfig {
    /// Resolves the settings against the recording they are fitted on.
    pub fn resolve(&self, set: &MarkerSet) -> Result<ResolvedPrep, PrepError> {
        once(&self.reference, "--reference")?;
        match &self.selection {
            Selection::Only(names) => once(names, "--markers")?,
            Selection::Exclude(names) => once(names, "--exclude")?,
        }
        let refs = set.indices_of(&self.reference, "--reference")?;
        let frames = set.frames();
        let mut reference_positions = Vec::new();
        if !refs.is_empty() {
            if self.reference_frame >= frames {
                return Err(PrepError::ReferenceFrame { frame: self.reference_frame, frames });
            }
            let needed = if set.dims() == 3 { 3 } else { 2 };
            let visible = refs.iter().filter(|&&r| set.is_visible(self.reference_frame, r)).count();
            if visible < needed {
                return Err(PrepError::ReferenceVisible { frame: self.reference_frame, visible, needed });
            }
            reference_positions =
                refs.iter().map(|&r| set.point(self.reference_frame, r).map(|v| v.is_finite().then_some(v))).collect();
        }
        let analysed: Vec<String> = match &self.selection {
            Selection::Only(names) => {
                set.indices_of(names, "--markers")?;
                names.iter().filter(|n| !self.reference.contains(n)).cloned().collect()
            }
            Selection::Exclude(names) => {
                set.indices_of(names, "--exclude")?;
                set.names.iter().filter(|n| !names.contains(n) && !self.reference.contains(n)).cloned().collect()
            }
        };
        if analysed.is_empty() {
            return Err(PrepError::NoMarkers);
        }
        check_cutoff(self.lowpass_hz, set.rate_hz)?;
        Ok(ResolvedPrep {
            reference: self.reference.clone(),
            reference_positions,
            max_gap_frames: self.max_gap_frames.unwrap_or((0.1 * set.rate_hz).round() as usize),
            lowpass_hz: self.lowpass_hz,
            analysed,
            max_missing: self.max_missing,
        })
    }
}

/// The low-pass cut-off must lie below the Nyquist frequency of the recording it filters.
fn check_cutoff(lowpass_hz: Option<f64>, rate_hz: f64) -> Result<(), PrepError> {
    match lowpass_hz {
        Some(fc) if !(fc > 0.0 && fc < rate_hz / 2.0) => Err(PrepError::Cutoff { cutoff_hz: fc, rate_hz }),
        _ => Ok(()),
    }
}

/// Applies resolved preparation to a recording (the one fitted, or a new one to be scored).
pub fn prepare(mut set: MarkerSet, prep: &ResolvedPrep) -> Result<Prepared, PrepError> {
    let frames = set.frames();
    let analysed = set.indices_of(&prep.analysed, "the model's analysed markers")?;
    let mut status = vec![FrameStatus::Complete; frames];
    let mut head = Vec::new();

    if !prep.reference.is_empty() {
        let refs = set.indices_of(&prep.reference, "the model's reference markers")?;
        let target: Vec<[f64; 3]> = prep.reference_positions.iter().map(|p| p.map(|v| v.unwrap_or(f64::NAN))).collect();
        let aligned = align_frames(&mut set, &refs, &target);
        for (s, transform) in status.iter_mut().zip(&aligned) {
            if transform.is_none() {
                *s = FrameStatus::Unaligned;
            }
        }
        if set.dims() == 3 {
            head = head_poses(
                &aligned,
                &target,
                prep.max_gap_frames,
                prep.lowpass_hz.map(|fc| butterworth4(fc, set.rate_hz)),
            );
        }
    }
    let (missing_before, has_gaps) = scan_missing(&set, &analysed);

    check_cutoff(prep.lowpass_hz, set.rate_hz)?;
    let sections = prep.lowpass_hz.map(|fc| butterworth4(fc, set.rate_hz));
    let filled = smooth_series(&mut set, &has_gaps, prep.max_gap_frames, sections.as_ref());

    // Only markers that had gaps can still have them.
    let gappy_markers: Vec<usize> = analysed.iter().copied().filter(|&m| (0..3).any(|a| has_gaps[m * 3 + a])).collect();
    let missing_after = missing_counts(&set, &gappy_markers);
    let mut report = PrepReport { frames_total: frames, samples_gap_filled: filled, ..Default::default() };
    for f in 0..frames {
        if status[f] == FrameStatus::Complete {
            status[f] = if missing_before[f] > prep.max_missing {
                FrameStatus::TooManyMissing
            } else if missing_after[f] > 0 {
                FrameStatus::Incomplete
            } else {
                FrameStatus::Complete
            };
        }
        match status[f] {
            FrameStatus::Complete => report.frames_used += 1,
            FrameStatus::Incomplete => report.dropped_incomplete += 1,
            FrameStatus::TooManyMissing => report.dropped_too_many_missing += 1,
            FrameStatus::Unaligned => report.dropped_unaligned += 1,
        }
    }
    Ok(Prepared { markers: set, analysed, status, report, head })
}

/// The head's pose in each frame from the transforms that aligned them (`None`: unaligned),
/// gap-filled and low-passed as the markers are: the six series (rotation vector, shift) are
/// filtered, which is exact enough for the few degrees a head turns while talking.
fn head_poses(
    aligned: &[Option<Rigid>],
    target: &[[f64; 3]],
    max_gap: usize,
    sections: Option<[Biquad; 2]>,
) -> Vec<Option<HeadPose>> {
    let known: Vec<&[f64; 3]> = target.iter().filter(|p| p.iter().all(|c| c.is_finite())).collect();
    let centre: [f64; 3] = std::array::from_fn(|a| known.iter().map(|p| p[a]).sum::<f64>() / known.len().max(1) as f64);
    let mut series: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(aligned.len())).collect();
    for transform in aligned {
        let values = match transform {
            Some(t) => HeadPose::from_alignment(t, centre).parameters(),
            None => [f64::NAN; 6],
        };
        for (s, v) in series.iter_mut().zip(values) {
            s.push(v);
        }
    }
    for s in &mut series {
        fill_gaps(s, max_gap);
        if let Some(sections) = &sections {
            filter_runs(sections, s, &mut Vec::new());
        }
    }
    (0..aligned.len())
        .map(|f| {
            let values: [f64; 6] = std::array::from_fn(|i| series[i][f]);
            values.iter().all(|v| v.is_finite()).then(|| HeadPose::from_parameters(values, centre))
        })
        .collect()
}

/// Where the head was in one frame, relative to the reference frame (model axes, mm): a point
/// `x` of the head in the reference frame was recorded at `rotation · (x − centre) + centre +
/// shift_mm`, `centre` being the reference markers' centroid there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadPose {
    pub rotation: glam::DMat3,
    pub centre: [f64; 3],
    pub shift_mm: [f64; 3],
}

impl HeadPose {
    /// From the transform `t` that aligned the frame (recorded → reference).
    fn from_alignment(t: &Rigid, centre: [f64; 3]) -> HeadPose {
        // x = Rᵀ (x_ref − to) + from = Rᵀ (x_ref − c) + c + [Rᵀ (c − to) + from − c]; R's rows
        // taken as columns are Rᵀ.
        let rotation = glam::DMat3::from_cols_array_2d(&t.rotation);
        let (c, to, from) = (glam::DVec3::from(centre), glam::DVec3::from(t.to), glam::DVec3::from(t.from));
        let shift = rotation * (c - to) + from - c;
        HeadPose { rotation, centre, shift_mm: shift.to_array() }
    }

    /// The rotation vector (radians) and the shift.
    fn parameters(&self) -> [f64; 6] {
        let r = glam::DQuat::from_mat3(&self.rotation).to_scaled_axis();
        [r.x, r.y, r.z, self.shift_mm[0], self.shift_mm[1], self.shift_mm[2]]
    }

    fn from_parameters(p: [f64; 6], centre: [f64; 3]) -> HeadPose {
        let rotation = glam::DMat3::from_quat(glam::DQuat::from_scaled_axis(glam::DVec3::new(p[0], p[1], p[2])));
        HeadPose { rotation, centre, shift_mm: [p[3], p[4], p[5]] }
    }

    /// Where the head point `x` (reference frame) was recorded.
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let c = glam::DVec3::from(self.centre);
        (self.rotation * (glam::DVec3::from(x) - c) + c + glam::DVec3::from(self.shift_mm)).to_array()
    }
}

/// Gap-fills and filters every coordinate series. Complete series are filtered all at once in the
/// frame-major layout; series with missing samples are gathered, filled and filtered one by one.
fn smooth_series(set: &mut MarkerSet, has_gaps: &[bool], max_gap: usize, sections: Option<&[Biquad; 2]>) -> usize {
    let frames = set.frames();
    let width = set.markers() * 3;
    let gappy: Vec<usize> = (0..width).filter(|&c| has_gaps[c]).collect();
    let positions = &set.positions;
    let repaired: Vec<(Vec<f64>, usize)> = gappy
        .par_iter()
        .map(|&c| {
            let mut series: Vec<f64> = (0..frames).map(|f| positions[f * width + c]).collect();
            let filled = fill_gaps(&mut series, max_gap);
            if let Some(sections) = sections {
                filter_runs(sections, &mut series, &mut Vec::new());
            }
            (series, filled)
        })
        .collect();
    if let Some(sections) = sections {
        filtfilt_columns(sections, &mut set.positions, width);
    }
    let mut total = 0;
    for (&c, (series, filled)) in gappy.iter().zip(repaired) {
        total += filled;
        for (f, v) in series.into_iter().enumerate() {
            set.positions[f * width + c] = v;
        }
    }
    total
}

/// In one pass: how many of the analysed markers are missing in each frame, and which coordinate
/// columns (of all markers, present axes only) hold a missing sample anywhere. Blocks of frames in
/// parallel; a frame without a missing sample (the common case) skips the per-marker count.
fn scan_missing(set: &MarkerSet, analysed: &[usize]) -> (Vec<usize>, Vec<bool>) {
    const FRAMES: usize = 256;
    let width = set.markers() * 3;
    let axes = set.present_axes();
    let blocks: Vec<(Vec<usize>, Vec<bool>)> = set
        .positions
        .par_chunks(width * FRAMES)
        .map(|block| {
            let mut gaps = vec![false; width];
            let counts = block
                .chunks_exact(width)
                .map(|frame| {
                    let mut any = false;
                    for (g, v) in gaps.iter_mut().zip(frame) {
                        let nan = v.is_nan();
                        *g |= nan;
                        any |= nan;
                    }
                    if !any {
                        return 0;
                    }
                    analysed.iter().filter(|&&m| axes.iter().any(|&a| frame[m * 3 + a].is_nan())).count()
                })
                .collect::<Vec<usize>>();
            (counts, gaps)
        })
        .collect();
    let mut has_gaps = vec![false; width];
    let mut counts = Vec::with_capacity(set.frames());
    for (block_counts, gaps) in blocks {
        counts.extend(block_counts);
        has_gaps.iter_mut().zip(gaps).for_each(|(h, g)| *h |= g);
    }
    for (c, g) in has_gaps.iter_mut().enumerate() {
        *g &= set.axes_present[c % 3];
    }
    (counts, has_gaps)
}

/// How many of the given markers are missing in each frame.
fn missing_counts(set: &MarkerSet, markers: &[usize]) -> Vec<usize> {
    let axes = set.present_axes();
    set.positions
        .par_chunks_exact(set.markers() * 3)
        .map(|frame| markers.iter().filter(|&&m| axes.iter().any(|&a| frame[m * 3 + a].is_nan())).count())
        .collect()
}
