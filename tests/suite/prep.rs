//! Preparation: the Butterworth filter against its closed-form response, gap filling, Kabsch
//! against known transforms, alignment of the synthetic speaker, and the dropped-frame counts.

use facefactor::mocap::MarkerSet;
use facefactor::prep::{self, PrepConfig, Selection, butterworth4, fill_gaps, filtfilt, kabsch_2d, kabsch_3d};
use facefactor::synth::{self, SpeakerConfig};

/// |H(f)|² of a 4th-order digital Butterworth made by the bilinear transform with pre-warping.
fn butterworth_power(f: f64, fc: f64, fs: f64) -> f64 {
    let r = (std::f64::consts::PI * f / fs).tan() / (std::f64::consts::PI * fc / fs).tan();
    1.0 / (1.0 + r.powi(8))
}

#[test]
fn forward_backward_gain_is_the_squared_butterworth_response() {
    let (fc, fs) = (10.0, 120.0);
    let sections = butterworth4(fc, fs);
    let mut scratch = Vec::new();
    for f in [1.0, 5.0, 10.0, 14.0, 20.0] {
        let n = 4000;
        let mut x: Vec<f64> = (0..n).map(|t| (std::f64::consts::TAU * f * t as f64 / fs).sin()).collect();
        let input = x.clone();
        filtfilt(&sections, &mut x, &mut scratch);
        // Gain measured away from the ends: projection on the input sinusoid.
        let mid = 500..n - 500;
        let gain = mid.clone().map(|t| x[t] * input[t]).sum::<f64>() / mid.map(|t| input[t] * input[t]).sum::<f64>();
        let expected = butterworth_power(f, fc, fs);
        assert!((gain - expected).abs() < 2e-3, "gain at {f} Hz: {gain}, closed form {expected}");
    }
    // Zero phase: a symmetric pulse stays symmetric about its centre.
    let mut pulse = vec![0.0; 201];
    pulse[100] = 1.0;
    filtfilt(&sections, &mut pulse, &mut scratch);
    for k in 1..50 {
        assert!((pulse[100 - k] - pulse[100 + k]).abs() < 1e-12);
    }
    // A constant passes unchanged, ends included (steady-state start, odd extension).
    let mut flat = vec![3.5; 50];
    filtfilt(&sections, &mut flat, &mut scratch);
    assert!(flat.iter().all(|v| (v - 3.5).abs() < 1e-12));
}

#[test]
fn gaps_up_to_the_limit_are_interpolated_linearly_and_longer_ones_kept() {
    let nan = f64::NAN;
    let mut s = vec![nan, 1.0, nan, nan, 4.0, nan, nan, nan, nan, 9.0, nan];
    let filled = fill_gaps(&mut s, 3);
    assert_eq!(filled, 2);
    assert_eq!(&s[1..5], &[1.0, 2.0, 3.0, 4.0]);
    assert!(s[0].is_nan() && s[10].is_nan(), "ends are not extrapolated");
    assert!(s[5..9].iter().all(|v| v.is_nan()), "a 4-sample gap exceeds the limit of 3");
}

fn rotation(ax: f64, ay: f64, az: f64) -> [[f64; 3]; 3] {
    let (sx, cx) = ax.sin_cos();
    let (sy, cy) = ay.sin_cos();
    let (sz, cz) = az.sin_cos();
    [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
}

#[test]
fn kabsch_recovers_a_known_rigid_transform() {
    let src = [[0.0, 0.0, 0.0], [50.0, 3.0, 1.0], [10.0, 40.0, -5.0], [-20.0, 7.0, 30.0]];
    let r = rotation(0.3, -0.2, 0.9);
    let t = [5.0, -7.0, 12.0];
    let dst: Vec<[f64; 3]> =
        src.iter().map(|p| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])).collect();
    let fit = kabsch_3d(&src, &dst).unwrap();
    for (s, d) in src.iter().zip(&dst) {
        let q = fit.apply(*s);
        for i in 0..3 {
            assert!((q[i] - d[i]).abs() < 1e-9);
        }
    }
    // A mirror image is not a rotation: Kabsch must not reflect.
    let mirrored: Vec<[f64; 3]> = src.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let fit = kabsch_3d(&src, &mirrored).unwrap();
    let r = fit.rotation;
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    assert!((det - 1.0).abs() < 1e-9);
    assert!(kabsch_3d(&src[..2], &dst[..2]).is_none(), "two points do not fix a 3D rotation");

    let (s, c) = 0.4f64.sin_cos();
    let flat = [[0.0, 1.0, 2.0], [0.0, 30.0, 5.0], [0.0, -4.0, 20.0]];
    let turned: Vec<[f64; 3]> =
        flat.iter().map(|p| [0.0, c * p[1] - s * p[2] + 3.0, s * p[1] + c * p[2] - 1.0]).collect();
    let fit = kabsch_2d(&flat, &turned, 1, 2).unwrap();
    for (p, q) in flat.iter().zip(&turned) {
        let r = fit.apply(*p);
        assert!((r[1] - q[1]).abs() < 1e-9 && (r[2] - q[2]).abs() < 1e-9);
    }
}

fn reference_names() -> Vec<String> {
    synth::REFERENCE.iter().map(|s| s.to_string()).collect()
}

#[test]
fn alignment_returns_the_synthetic_speaker_to_its_head_fixed_positions() {
    let noise_mm = 0.15;
    let rec = synth::generate(&SpeakerConfig { frames: 1200, seed: 11, noise_mm, ..Default::default() });
    let config = PrepConfig { reference: reference_names(), ..Default::default() };
    let resolved = config.resolve(&rec.observed).unwrap();
    let prepared = prep::prepare(rec.observed.clone(), &resolved).unwrap();
    // Aligned data sit in the reference frame's head position, which that frame's noise shifts a
    // little for good: compare each marker's motion after removing its constant offset.
    let pose0 = rec.truth.head[0];
    let m = rec.observed.markers();
    let used: Vec<usize> = (0..1200).filter(|&f| prepared.status[f] == prep::FrameStatus::Complete).collect();
    let diff = |f: usize, j: usize| {
        let (got, want) = (prepared.markers.point(f, j), pose0.apply(rec.head_fixed.point(f, j)));
        [0, 1, 2].map(|i| got[i] - want[i])
    };
    let (mut sum, mut raw_sum, mut worst) = (0.0, 0.0, 0.0f64);
    for j in 0..m {
        let offset = [0, 1, 2].map(|i| used.iter().map(|&f| diff(f, j)[i]).sum::<f64>() / used.len() as f64);
        let ms = used.iter().map(|&f| (0..3).map(|i| (diff(f, j)[i] - offset[i]).powi(2)).sum::<f64>()).sum::<f64>()
            / used.len() as f64;
        sum += ms;
        worst = worst.max(ms.sqrt());
        raw_sum += used
            .iter()
            .map(|&f| {
                let (raw, want) = (rec.observed.point(f, j), pose0.apply(rec.head_fixed.point(f, j)));
                (0..3).map(|i| (raw[i] - want[i]).powi(2)).sum::<f64>()
            })
            .filter(|v| v.is_finite())
            .sum::<f64>()
            / used.len() as f64;
    }
    let (rms, raw_rms) = ((sum / m as f64).sqrt(), (raw_sum / m as f64).sqrt());
    let noise_3d = noise_mm * 3f64.sqrt();
    eprintln!(
        "aligned RMS {rms:.3} mm (worst marker {worst:.3}), before alignment {raw_rms:.2} mm, noise {noise_3d:.3} mm"
    );
    assert!(rms < noise_3d, "aligned RMS error {rms} mm exceeds the noise level {noise_3d}");
    assert!(worst < 1.5 * noise_3d, "worst marker {worst} mm");
    assert!(raw_rms > 3.0, "the head moved (unaligned RMS {raw_rms} mm)");
}

#[test]
fn dropped_frames_are_counted_by_cause() {
    let names: Vec<String> =
        ["R1", "R2", "R3", "A", "B", "C", "D", "E", "F", "G"].iter().map(|s| s.to_string()).collect();
    let mut set = MarkerSet::new_missing(names, 100.0, [true; 3], 40);
    for f in 0..40 {
        for m in 0..10 {
            set.set_point(f, m, [m as f64 * 10.0 + 1.0, (m * m) as f64 + 2.0, (f as f64 * 0.1).sin() + m as f64]);
        }
    }
    // Frame 5: two reference markers gone → unaligned.
    set.set_point(5, 0, [f64::NAN; 3]);
    set.set_point(5, 1, [f64::NAN; 3]);
    // Frame 10: 6 of 7 analysed markers gone → too many missing (limit 5).
    for m in 3..9 {
        set.set_point(10, m, [f64::NAN; 3]);
    }
    // Frames 20–24: marker A gone for 5 frames, beyond a 3-frame gap limit → incomplete.
    for f in 20..25 {
        set.set_point(f, 3, [f64::NAN; 3]);
    }
    // Frame 30: a 1-frame gap → filled, used.
    set.set_point(30, 4, [f64::NAN; 3]);
    let config = PrepConfig {
        reference: vec!["R1".into(), "R2".into(), "R3".into()],
        max_gap_frames: Some(3),
        lowpass_hz: None,
        selection: Selection::Exclude(vec![]),
        ..Default::default()
    };
    let resolved = config.resolve(&set).unwrap();
    assert_eq!(resolved.analysed.len(), 7, "reference markers are not analysed");
    let prepared = prep::prepare(set, &resolved).unwrap();
    let r = &prepared.report;
    assert_eq!((r.frames_total, r.dropped_unaligned, r.dropped_too_many_missing, r.dropped_incomplete), (40, 1, 1, 5));
    assert_eq!(r.frames_used, 33);
    assert_eq!(prepared.status[30], prep::FrameStatus::Complete);
}

#[test]
fn resolve_rejects_bad_settings_with_clear_errors() {
    let set = crate::util::random_recording(10, 4, 2);
    let e = PrepConfig { reference: vec!["M0".into(), "NOPE".into()], ..Default::default() }
        .resolve(&set)
        .unwrap_err()
        .to_string();
    assert!(e.contains("NOPE") && e.contains("--reference"), "{e}");
    let e = PrepConfig { lowpass_hz: Some(60.0), ..Default::default() }.resolve(&set).unwrap_err().to_string();
    assert!(e.contains("60"), "{e}");
    let e = PrepConfig {
        reference: vec!["M0".into(), "M1".into(), "M2".into()],
        reference_frame: 99,
        ..Default::default()
    }
    .resolve(&set)
    .unwrap_err()
    .to_string();
    assert!(e.contains("99"), "{e}");
}

#[test]
fn frame_major_filtering_equals_filtering_each_series() {
    let (frames, width) = (500, 7);
    let mut rng = crate::util::Lcg(17);
    let data: Vec<f64> = (0..frames * width).map(|_| rng.normal()).collect();
    let sections = butterworth4(10.0, 120.0);
    let mut together = data.clone();
    prep::filtfilt_columns(&sections, &mut together, width);
    let mut scratch = Vec::new();
    for c in 0..width {
        let mut series: Vec<f64> = (0..frames).map(|f| data[f * width + c]).collect();
        filtfilt(&sections, &mut series, &mut scratch);
        for f in 0..frames {
            assert!((series[f] - together[f * width + c]).abs() < 1e-12, "column {c}, frame {f}");
        }
    }
}

#[test]
fn the_reference_markers_spread_is_measured() {
    let at = |points: &[[f64; 3]]| prep::ResolvedPrep {
        reference: (0..points.len()).map(|i| format!("R{i}")).collect(),
        reference_positions: points.iter().map(|p| p.map(Some)).collect(),
        max_gap_frames: 0,
        lowpass_hz: None,
        analysed: Vec::new(),
        max_missing: 0,
    };
    // A right isosceles triangle: covariance eigenvalues 100/3 and 100/9 (worked by hand), ratio 1/√3.
    let triangle = at(&[[0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [0.0, 10.0, 5.0]]).reference_spread().unwrap();
    assert!((triangle - (1.0f64 / 3.0).sqrt()).abs() < 1e-9, "{triangle}");
    // Three on a line, and one a hair off it.
    let line = at(&[[0.0, 0.0, 0.0], [10.0, 10.0, 10.0], [20.0, 20.0, 20.0]]).reference_spread().unwrap();
    assert!(line < 1e-6, "{line}");
    let almost = at(&[[0.0, 0.0, 0.0], [10.0, 0.05, 0.0], [20.0, 0.0, 0.0]]).reference_spread().unwrap();
    assert!(almost > 1e-4 && almost < 0.05, "{almost}");
    assert_eq!(at(&[[0.0; 3], [1.0; 3]]).reference_spread(), None);
}

/// The head motion the alignment removes is kept: each frame's pose relative to the reference
/// frame is the generator's H_f ∘ H_0⁻¹, through noise, spikes, dropouts and the low-pass. The
/// reference frame's own noise (its markers are the alignment's unfiltered target) offsets every
/// pose alike by some 0.25°; between frames the motion is within a tenth of a degree.
#[test]
fn the_removed_head_motion_is_kept_as_the_generator_made_it() {
    let recording = synth::generate(&SpeakerConfig { frames: 1200, seed: 5, ..Default::default() });
    let config = facefactor::builtin::speaker_prep_config();
    let resolved = config.resolve(&recording.observed).unwrap();
    let prepared = prep::prepare(recording.observed.clone(), &resolved).unwrap();
    assert_eq!(prepared.head.len(), 1200);
    let truth = &recording.truth.head;
    let rotation = |f: usize| glam::DMat3::from_cols_array_2d(&truth[f].rotation).transpose();
    let angle = |m: glam::DMat3| glam::DQuat::from_mat3(&m).to_axis_angle().1.to_degrees();
    let largest = (0..1200).map(|f| angle(rotation(f))).fold(0.0, f64::max);
    assert!(largest > 2.0, "the generator turns the head ({largest:.1}°)");
    // H_0(x) = R₀ x + H_0(0), so H_0⁻¹(y) = R₀ᵀ (y − H_0(0)).
    let inverse_0 =
        |p: [f64; 3]| rotation(0).transpose() * (glam::DVec3::from(p) - glam::DVec3::from(truth[0].apply([0.0; 3])));
    let (probe, middle) = ([0.0, 60.0, 20.0], 600);
    let centre = prepared.head[middle].expect("the middle frame is aligned");
    let (mut absolute, mut between, mut landed) = (Vec::new(), Vec::new(), Vec::new());
    // The ends are left out: the filter's start-up there is the low-pass's, not the pose's.
    for (f, pose) in prepared.head.iter().enumerate().take(1170).skip(30) {
        let Some(pose) = pose else { continue };
        absolute.push(angle(pose.rotation * (rotation(f) * rotation(0).transpose()).transpose()));
        let truth_between = rotation(f) * rotation(middle).transpose();
        between.push(angle(pose.rotation * centre.rotation.transpose() * truth_between.transpose()));
        let moved = glam::DVec3::from(truth[f].apply(inverse_0(probe).to_array()));
        landed.push(glam::DVec3::from(pose.apply(probe)).distance(moved));
        // The channels give the same rotation back in the model's axes.
        let [yaw, pitch, roll, ..] = facefactor::anim::channels::head_channels(pose.rotation, pose.shift_mm);
        let turned =
            facefactor::anim::Channels { head_rotation: [yaw, pitch, roll], ..Default::default() }.head_matrix();
        let a = facefactor::anim::channels::MODEL_TO_HEAD;
        assert!(angle(a * turned * a * pose.rotation.transpose()) < 1e-6);
    }
    assert!(absolute.len() > 1000, "{} frames aligned", absolute.len());
    let spread = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() - 1])
    };
    let (absolute, between, landed) = (spread(absolute), spread(between), spread(landed));
    assert!(absolute.1 < 0.6, "rotation from the reference frame: median, largest error {absolute:?}°");
    assert!(between.0 < 0.12 && between.1 < 0.4, "rotation between frames: median, largest error {between:?}°");
    assert!(landed.1 < 0.7, "a point 60 mm before the skull lands off by (median, largest) {landed:?} mm");
}
