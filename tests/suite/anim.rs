//! Tracks and manipulations: interpolation against closed forms (step, linear, a line the cubic must
//! reproduce), the monotone cubic's no-overshoot guarantee on random keys, CSV resampling, and errors
//! that name the file, line and field.

use std::path::Path;

use facefactor::anim::{Interpolation, Keyframe, Manipulation, Manipulations, Track, TrackError, TrackFile};
use proptest::prelude::*;

fn keys(points: &[(f64, f64, Interpolation)]) -> Track {
    let file = TrackFile {
        keys: points
            .iter()
            .map(|&(time, v, interpolation)| Keyframe { time, values: [("f1".to_string(), v)].into(), interpolation })
            .collect(),
    };
    Track::from_keyframes(Path::new("test.json"), &file).unwrap()
}

fn f1(track: &Track, t: f64) -> f64 {
    track.curves[0].value_at(t)
}

#[test]
fn step_and_linear_segments_follow_their_closed_forms_and_the_ends_hold() {
    use Interpolation::*;
    let track = keys(&[(0.5, 1.0, Linear), (1.5, 3.0, Step), (2.0, -1.0, Smooth)]);
    assert_eq!(f1(&track, 0.0), 1.0, "held before the first key");
    assert!((f1(&track, 1.0) - 2.0).abs() < 1e-12);
    assert!((f1(&track, 0.75) - 1.5).abs() < 1e-12);
    assert_eq!(f1(&track, 1.99), 3.0, "a step holds until the next key");
    assert_eq!(f1(&track, 2.0), -1.0);
    assert_eq!(f1(&track, 9.0), -1.0, "held after the last key");
    assert_eq!(track.end_s(), 2.0);
}

#[test]
fn the_smooth_cubic_reproduces_keys_on_a_line_with_uneven_spacing() {
    let times = [0.0, 0.1, 0.45, 0.5, 1.3, 2.0];
    let track = keys(&times.map(|t| (t, 3.0 * t - 1.0, Interpolation::Smooth)));
    for i in 0..=200 {
        let t = 2.0 * i as f64 / 200.0;
        assert!((f1(&track, t) - (3.0 * t - 1.0)).abs() < 1e-12, "t = {t}");
    }
}

#[test]
fn the_smooth_cubic_is_continuous_in_slope_at_interior_keys() {
    let track = keys(&[
        (0.0, 0.0, Interpolation::Smooth),
        (0.4, 1.0, Interpolation::Smooth),
        (1.0, 1.8, Interpolation::Smooth),
    ]);
    let h = 1e-6;
    let left = (f1(&track, 0.4) - f1(&track, 0.4 - h)) / h;
    let right = (f1(&track, 0.4 + h) - f1(&track, 0.4)) / h;
    assert!((left - right).abs() < 1e-4, "slope {left} vs {right}");
    // Fritsch–Butland at the key: weighted harmonic mean of the secants 2.5 and 4/3.
    let (h0, h1, d0, d1) = (0.4, 0.6, 2.5, 0.8 / 0.6);
    let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
    let expected = (w1 + w2) / (w1 / d0 + w2 / d1);
    assert!((left - expected).abs() < 1e-4, "slope {left}, expected {expected}");
}

proptest! {
    #[test]
    fn the_smooth_cubic_passes_through_its_keys_and_never_overshoots(
        steps in prop::collection::vec((0.01f64..1.0, -4.0f64..4.0), 2..12)
    ) {
        let mut t = 0.0;
        let points: Vec<(f64, f64, Interpolation)> = steps
            .iter()
            .map(|&(dt, v)| { t += dt; (t, v, Interpolation::Smooth) })
            .collect();
        let track = keys(&points);
        for w in points.windows(2) {
            let ((t0, v0, _), (t1, v1, _)) = (w[0], w[1]);
            prop_assert!((f1(&track, t0) - v0).abs() < 1e-12);
            let (lo, hi) = (v0.min(v1), v0.max(v1));
            let mut previous = v0;
            for i in 1..=40 {
                let v = f1(&track, t0 + (t1 - t0) * i as f64 / 40.0);
                prop_assert!(v >= lo - 1e-9 && v <= hi + 1e-9, "{v} outside [{lo}, {hi}]");
                // Monotone within the segment, in the direction of the keys.
                prop_assert!((v - previous) * (v1 - v0) >= -1e-9);
                previous = v;
            }
        }
    }
}

#[test]
fn a_scores_csv_is_resampled_linearly_and_its_frame_column_ignored() {
    let text = "frame,time,f1,f4\n0,0.00,1.0,-2.0\n1,0.01,2.0,-1.0\n3,0.03,0.0,3.0\n";
    let track = Track::from_csv(Path::new("s.csv"), text).unwrap();
    let names: Vec<String> = ["f1", "f2", "f3", "f4", "f5"].map(String::from).to_vec();
    let at = track.for_factors(&names).unwrap();
    let v = at.values_at(0.005);
    assert!((v[0] - 1.5).abs() < 1e-12 && (v[3] + 1.5).abs() < 1e-12, "{v:?}");
    // Across the skipped frame 2: linear between t = 0.01 and 0.03.
    let v = at.values_at(0.025);
    assert!((v[0] - 0.5).abs() < 1e-12 && (v[3] - 2.0).abs() < 1e-12, "{v:?}");
    assert_eq!(v[1], 0.0, "a factor without a curve stays at the mean");
}

#[test]
fn a_track_as_keyframes_merges_equal_times_and_keeps_the_curves() {
    // f1 keyed at 0 and 1, f4 at 1 and 2: three keyframes, the one at t = 1 holding both.
    let file = TrackFile {
        keys: vec![
            Keyframe {
                time: 1.0,
                values: [("f1".into(), 3.0), ("f4".into(), -1.0)].into(),
                interpolation: Interpolation::Linear,
            },
            Keyframe { time: 0.0, values: [("f1".into(), 1.0)].into(), interpolation: Interpolation::Linear },
            Keyframe { time: 2.0, values: [("f4".into(), 1.0)].into(), interpolation: Interpolation::Step },
        ],
    };
    let track = Track::from_keyframes(Path::new("k.json"), &file).unwrap();
    let keyframes = track.to_keyframes();
    let times: Vec<f64> = keyframes.keys.iter().map(|k| k.time).collect();
    assert_eq!(times, [0.0, 1.0, 2.0]);
    assert_eq!(keyframes.keys[1].values.len(), 2);
    assert_eq!(keyframes.keys[2].interpolation, Interpolation::Step);
    // The same curves: f1 = 1 + 2t on [0, 1] then held at 3; f4 = −1 up to t = 1, then −1 + 2(t − 1).
    let again = Track::from_keyframes(Path::new("k.json"), &keyframes).unwrap();
    let names: Vec<String> = ["f1", "f2", "f3", "f4", "f5"].map(String::from).to_vec();
    let (a, b) = (track.for_factors(&names).unwrap(), again.for_factors(&names).unwrap());
    for t in [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0] {
        let expected_f1 = if t < 1.0 { 1.0 + 2.0 * t } else { 3.0 };
        let expected_f4 = if t < 1.0 {
            -1.0
        } else if t < 2.0 {
            -1.0 + 2.0 * (t - 1.0)
        } else {
            1.0
        };
        assert_eq!(a.values_at(t), b.values_at(t), "t = {t}");
        assert!((b.values_at(t)[0] - expected_f1).abs() < 1e-12 && (b.values_at(t)[3] - expected_f4).abs() < 1e-12);
    }
}

#[test]
fn track_errors_name_the_file_line_and_field() {
    let bad = Track::from_csv(Path::new("s.csv"), "time,f1,f2\n0,1,2\n0.1,1,x\n").unwrap_err();
    let message = bad.to_string();
    assert!(matches!(bad, TrackError::Line { line: 3, .. }), "{message}");
    assert!(message.starts_with("s.csv:3:") && message.contains("f2") && message.contains("`x`"), "{message}");

    let backwards = Track::from_csv(Path::new("s.csv"), "time,f1\n0.2,1\n0.1,1\n").unwrap_err().to_string();
    assert!(backwards.starts_with("s.csv:3:") && backwards.contains("does not come after"), "{backwards}");

    let no_time = Track::from_csv(Path::new("s.csv"), "t,f1\n0,1\n").unwrap_err().to_string();
    assert!(no_time.contains("no `time` column"), "{no_time}");

    let json = Track::from_json(Path::new("k.json"), "{\"keys\": [{\"time\": 0, \"values\": {}, \"interp\": 1}]}");
    let json = json.unwrap_err().to_string();
    assert!(json.starts_with("k.json:1:") && json.contains("interp"), "{json}");

    let twice = "{\"keys\": [{\"time\": 1, \"values\": {\"f1\": 0}}, {\"time\": 1, \"values\": {\"f1\": 2}}]}";
    let twice = Track::from_json(Path::new("k.json"), twice).unwrap_err().to_string();
    assert!(twice.contains("f1 has two keys at t = 1 s"), "{twice}");

    let track = Track::from_csv(Path::new("s.csv"), "time,f1,f9\n0,1,2\n").unwrap();
    let unknown = track.for_factors(&["f1".into(), "f2".into()]).unwrap_err().to_string();
    assert!(unknown.contains("s.csv") && unknown.contains("`f9`") && unknown.contains("f1, f2"), "{unknown}");
}

#[test]
fn manipulations_apply_in_the_order_given() {
    let (model, _) = crate::util::speaker_model(1200, 3);
    let run = |list: &[Manipulation], values: [f64; 5]| {
        let mut v = values.to_vec();
        Manipulations::resolve(list, &model).unwrap().apply(&mut v);
        v
    };
    let scale = Manipulation::Scale { factor: "f1".into(), by: 2.0 };
    let offset = Manipulation::Offset { factor: "f1".into(), by: 1.0 };
    assert_eq!(run(&[scale.clone(), offset.clone()], [1.0; 5])[0], 3.0);
    assert_eq!(run(&[offset.clone(), scale.clone()], [1.0; 5])[0], 4.0);

    let freeze = Manipulation::parse_freeze("f4,f5=1.5").unwrap();
    assert_eq!(run(&[freeze], [1.0, 2.0, 3.0, 4.0, 5.0]), [1.0, 2.0, 3.0, 1.5, 1.5]);
    assert_eq!(run(&[Manipulation::parse_freeze("f2").unwrap()], [1.0; 5]), [1.0, 0.0, 1.0, 1.0, 1.0]);

    use facefactor::anim::FactorGroup;
    use facefactor::model::FactorKind;
    let jaw_only = run(&[Manipulation::Only { group: FactorGroup::Jaw }], [1.0; 5]);
    let lips_only = run(&[Manipulation::Only { group: FactorGroup::Lips }], [1.0; 5]);
    for (k, f) in model.factors.iter().enumerate() {
        let is_jaw = f.kind == FactorKind::Jaw;
        assert_eq!(jaw_only[k], if is_jaw { 1.0 } else { 0.0 }, "{}", f.name);
        assert_eq!(lips_only[k], if is_jaw { 0.0 } else { 1.0 }, "{}", f.name);
    }

    let unknown = Manipulations::resolve(&[Manipulation::parse_freeze("f7").unwrap()], &model).unwrap_err();
    assert!(unknown.to_string().contains("`f7`"), "{unknown}");
    let syntax = Manipulation::parse_each("scale", "f1=fast").unwrap_err().to_string();
    assert!(syntax.contains("--scale") && syntax.contains("`fast`"), "{syntax}");
}
