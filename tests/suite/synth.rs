//! The synthetic speaker: its layout and determinism, and that its jaw really is a rigid body.

use facefactor::synth::{self, SpeakerConfig};

#[test]
fn layout_has_the_methods_markers() {
    let specs = synth::layout();
    assert_eq!(specs.len(), 65);
    let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
    for n in ["A1", "A2", "A3", "A4", "A5", "B5", "E7", "L1", "L7", "F1"] {
        assert!(names.contains(&n), "{n} missing");
    }
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), 65, "names are unique");
}

#[test]
fn same_seed_same_recording_and_the_rate_is_120_hz() {
    let config = SpeakerConfig { frames: 300, seed: 42, ..Default::default() };
    let (a, b) = (synth::generate(&config), synth::generate(&config));
    let bits = |s: &facefactor::mocap::MarkerSet| s.positions.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.observed), bits(&b.observed));
    assert_eq!(a.observed.rate_hz, 120.0);
    let c = synth::generate(&SpeakerConfig { seed: 43, ..config });
    assert_ne!(bits(&a.observed), bits(&c.observed));
    let missing = a.observed.positions.iter().filter(|v| v.is_nan()).count();
    assert!(missing > 0, "the capture has dropouts");
}

#[test]
fn chin_markers_move_as_one_rigid_body_with_the_jaw() {
    // Fully attached markers (weight 1) keep their mutual distances however the jaw moves.
    let specs = synth::layout();
    let rest = synth::Gestures::rest();
    let moved = synth::Gestures {
        jaw_open_deg: 10.0,
        jaw_protrusion_mm: 2.0,
        jaw_lateral_mm: -1.0,
        lip_round: 1.0,
        lip_open: 1.0,
    };
    let (p0, p1) = (synth::pose(&specs, &rest), synth::pose(&specs, &moved));
    let chin: Vec<usize> = (0..specs.len()).filter(|&i| specs[i].jaw_weight == 1.0).collect();
    assert!(chin.len() >= 3);
    let dist = |p: &Vec<[f64; 3]>, a: usize, b: usize| (0..3).map(|k| (p[a][k] - p[b][k]).powi(2)).sum::<f64>().sqrt();
    for &a in &chin {
        for &b in &chin {
            assert!((dist(&p0, a, b) - dist(&p1, a, b)).abs() < 1e-9);
        }
    }
    // Opening moves the chin down; the forehead does not move at all.
    let e7 = specs.iter().position(|s| s.name == "E7").unwrap();
    let a3 = specs.iter().position(|s| s.name == "A3").unwrap();
    assert!(p1[e7][2] < p0[e7][2] - 5.0);
    assert_eq!(p0[a3], p1[a3]);
}
