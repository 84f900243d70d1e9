//! Reading and writing recordings: round trips, the real HPRC files, units, missing samples,
//! axis mapping, and errors that name the file, line and field (never a panic).

use std::path::Path;

use facefactor::mocap::{self, AxisMap, C3dFormat, C3dOptions, MarkerSet, MocapError, ReadOptions, write_c3d};
use proptest::prelude::*;

use crate::util::{hprc_dir, random_recording, tempdir};

fn with_gaps(mut set: MarkerSet) -> MarkerSet {
    set.set_point(3, 1, [f64::NAN; 3]);
    set.set_point(4, 1, [f64::NAN; 3]);
    set.set_point(7, 0, [f64::NAN; 3]);
    set
}

fn assert_same(a: &MarkerSet, b: &MarkerSet, tol: f64) {
    assert_eq!(a.names, b.names);
    assert_eq!(a.frames(), b.frames());
    assert!((a.rate_hz - b.rate_hz).abs() < 1e-4, "rates {} and {}", a.rate_hz, b.rate_hz);
    for (x, y) in a.positions.iter().zip(&b.positions) {
        assert!(x.is_nan() == y.is_nan(), "missing samples differ: {x} vs {y}");
        if x.is_finite() {
            assert!((x - y).abs() <= tol, "{x} vs {y}");
        }
    }
}

fn read(path: &Path) -> MarkerSet {
    mocap::read(path, &ReadOptions::default()).expect("reads back").markers
}

#[test]
fn csv_and_trc_round_trip_exactly_with_missing_samples() {
    let dir = tempdir();
    let set = with_gaps(random_recording(20, 4, 3));
    for name in ["r.csv", "r.trc"] {
        let path = dir.path().join(name);
        mocap::write(&path, &set).unwrap();
        assert_same(&set, &read(&path), 1e-9);
    }
}

#[test]
fn c3d_round_trips_in_float_and_integer_formats_and_in_metres() {
    let dir = tempdir();
    let set = with_gaps(random_recording(30, 5, 4));
    let float = dir.path().join("f.c3d");
    mocap::write(&float, &set).unwrap();
    // 32-bit floats: relative precision 6e-8 of values up to ~60 mm.
    assert_same(&set, &read(&float), 1e-5);

    let int = dir.path().join("i.c3d");
    write_c3d(&int, &set, &C3dOptions { format: C3dFormat::Integer { scale: 0.01 }, units: "mm".into() }).unwrap();
    // Integers of 0.01 mm: rounding error at most half a step.
    assert_same(&set, &read(&int), 0.005 + 1e-6);

    let metres = dir.path().join("m.c3d");
    write_c3d(&metres, &set, &C3dOptions { format: C3dFormat::Float, units: "m".into() }).unwrap();
    assert_same(&set, &read(&metres), 1e-5);
}

#[test]
fn c3d_all_zero_point_is_missing() {
    let dir = tempdir();
    let mut set = random_recording(10, 3, 5);
    set.set_point(2, 2, [0.0, 0.0, 0.0]);
    let path = dir.path().join("z.c3d");
    mocap::write(&path, &set).unwrap();
    let back = read(&path);
    assert!(back.point(2, 2).iter().all(|v| v.is_nan()));
    assert!(back.is_visible(3, 2));
}

#[test]
fn c3d_labels_are_trimmed() {
    let dir = tempdir();
    let mut set = random_recording(5, 2, 6);
    set.names = vec!["UL".into(), "JAWLONGNAME".into()];
    let path = dir.path().join("l.c3d");
    mocap::write(&path, &set).unwrap();
    assert_eq!(read(&path).names, vec!["UL", "JAWLONGNAME"]);
}

#[test]
fn real_hprc_csv_reads_with_rate_from_time_and_one_warning() {
    let Some(dir) = hprc_dir() else { return };
    let path = dir.join("F01_B01_S01_R01_N.ema.csv");
    let loaded = mocap::read(&path, &ReadOptions::default()).unwrap();
    let set = &loaded.markers;
    assert_eq!(set.names, ["TR", "TB", "TT", "UL", "LL", "ML", "JAW", "JAWL"]);
    assert_eq!(set.frames(), 262);
    assert!((set.rate_hz - 100.0).abs() < 1e-6, "rate {}", set.rate_hz);
    assert_eq!(loaded.warnings.len(), 1);
    assert!(loaded.warnings[0].contains("24 column") && loaded.warnings[0].contains("JAW_ox"));
    // The first row as written in the file: UL_px,UL_py,UL_pz = 10.1665,-0.1516,5.8437.
    let text = std::fs::read_to_string(&path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()].parse::<f64>().unwrap();
    let ul = set.point(0, 3);
    assert_eq!(ul, [col("UL_px"), col("UL_py"), col("UL_pz")]);
    assert!(set.positions.iter().all(|v| v.is_finite()), "HPRC has no missing samples");
}

#[test]
fn axes_map_swaps_and_flips_and_drops() {
    let set = random_recording(4, 2, 7);
    let map = AxisMap::parse("x=py,y=-px,z=pz").unwrap();
    let out = map.apply(&set).unwrap();
    let (p, q) = (set.point(1, 1), out.point(1, 1));
    assert_eq!(q, [p[1], -p[0], p[2]]);
    let two = AxisMap::parse("y=-x,z=y").unwrap().apply(&set).unwrap();
    assert_eq!(two.axes_present, [false, true, true]);
    assert!(two.point(0, 0)[0].is_nan());
    assert_eq!(two.point(2, 1)[1], -set.point(2, 1)[0]);
    for bad in ["x=y,y=y", "x=q", "z=x", "x=x,x=y", "nonsense"] {
        assert!(AxisMap::parse(bad).is_err(), "{bad} should be rejected");
    }
}

#[test]
fn two_dimensional_csv_is_valid_and_maps_to_the_midsagittal_plane() {
    let dir = tempdir();
    let path = dir.path().join("two.csv");
    std::fs::write(&path, "time,UL_x,UL_y,LL_x,LL_y\n0.00,1,2,3,4\n0.01,1.5,,3.5,4.5\n0.02,NaN,2.5,4,5\n").unwrap();
    let set = read(&path);
    assert_eq!(set.axes_present, [true, true, false]);
    assert!(set.is_visible(0, 0) && !set.is_visible(1, 0) && !set.is_visible(2, 0));
    let mapped = AxisMap::parse("y=-x,z=y").unwrap().apply(&set).unwrap();
    let p = mapped.point(0, 1);
    assert!(p[0].is_nan() && p[1] == -3.0 && p[2] == 4.0);
    assert!((set.rate_hz - 100.0).abs() < 1e-9);
}

fn error_text(path: &Path, text: &str) -> String {
    std::fs::write(path, text).unwrap();
    match mocap::read(path, &ReadOptions::default()) {
        Ok(_) => panic!("{} should not read", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_csv_errors_name_file_line_and_field() {
    let dir = tempdir();
    let path = dir.path().join("bad.csv");
    let e = error_text(&path, "time,A_x,A_y,A_z\n0,1,2,3\n0.01,1,oops,3\n");
    assert!(e.contains("bad.csv:3") && e.contains("A_y") && e.contains("oops"), "{e}");
    let e = error_text(&path, "time,A_x,A_y,A_z\n0,1,2,3\n0.01,1,2\n");
    assert!(e.contains("bad.csv:3") && e.contains("expected 4 fields, found 3"), "{e}");
    let e = error_text(&path, "A_x,A_y,A_z\n1,2,3\n");
    assert!(e.contains("--rate"), "{e}");
    let e = error_text(&path, "time,foo,bar\n0,1,2\n");
    assert!(e.contains("bad.csv:1") && e.contains("no marker columns"), "{e}");
}

#[test]
fn bad_trc_and_c3d_errors_name_the_place() {
    let dir = tempdir();
    let trc = dir.path().join("bad.trc");
    let e = error_text(&trc, "Hello\n");
    assert!(e.contains("bad.trc:1"), "{e}");
    let e = error_text(&trc, "PathFileType\t4\n");
    assert!(e.contains("truncated"), "{e}");
    let good = dir.path().join("good.trc");
    mocap::write(&good, &random_recording(3, 2, 1)).unwrap();
    let text = std::fs::read_to_string(&good).unwrap().replacen("\tmm\t", "\tfurlong\t", 1);
    let e = error_text(&trc, &text);
    assert!(e.contains("bad.trc:3") && e.contains("Units") && e.contains("furlong"), "{e}");

    let c3d = dir.path().join("bad.c3d");
    std::fs::write(&c3d, [0u8; 100]).unwrap();
    let e = mocap::read(&c3d, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("bad.c3d") && e.contains("byte") && e.contains("truncated"), "{e}");
    let good = dir.path().join("good.c3d");
    mocap::write(&good, &random_recording(3, 2, 1)).unwrap();
    let mut bytes = std::fs::read(&good).unwrap();
    bytes[1] = 0x51;
    std::fs::write(&c3d, &bytes).unwrap();
    let e = mocap::read(&c3d, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("byte 1") && e.contains("0x50"), "{e}");
}

#[test]
fn unknown_marker_is_named_with_the_flag() {
    let set = random_recording(3, 2, 1);
    let e = set.indices_of(&["M0".into(), "NOSE".into()], "--reference").unwrap_err();
    assert!(matches!(e, MocapError::UnknownMarker { .. }));
    let text = e.to_string();
    assert!(text.contains("NOSE") && text.contains("--reference") && text.contains("M1"), "{text}");
}

fn sample_files() -> Vec<(&'static str, Vec<u8>)> {
    let dir = tempdir();
    let set = with_gaps(random_recording(10, 3, 9));
    ["s.csv", "s.trc", "s.c3d"]
        .into_iter()
        .map(|name| {
            let path = dir.path().join(name);
            mocap::write(&path, &set).unwrap();
            (name, std::fs::read(&path).unwrap())
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]
    /// Corrupted files (bytes overwritten, or cut short) give a result or an error, never a panic.
    #[test]
    fn corrupted_files_never_panic(which in 0usize..3, edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8), cut in any::<prop::sample::Index>(), truncate in any::<bool>()) {
        let (name, mut bytes) = sample_files().swap_remove(which);
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        if truncate {
            let n = cut.index(bytes.len());
            bytes.truncate(n);
        }
        let dir = tempdir();
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        let _ = mocap::read(&path, &ReadOptions::default());
    }
}

#[test]
fn a_header_of_80000_markers_is_read() {
    // The marker names are matched by hash, not by a search of those seen so far (which took 49 s).
    let markers = 80_000;
    let mut text = String::from("frame,time");
    for m in 0..markers {
        text.push_str(&format!(",M{m}_x,M{m}_y,M{m}_z"));
    }
    text.push('\n');
    for f in 0..2 {
        text.push_str(&format!("{f},{}", f as f64 / 100.0));
        for m in 0..markers {
            text.push_str(&format!(",{m},1,2"));
        }
        text.push('\n');
    }
    let dir = crate::util::tempdir();
    let path = dir.path().join("wide.csv");
    std::fs::write(&path, text).unwrap();
    let set = facefactor::mocap::read(&path, &Default::default()).unwrap().markers;
    assert_eq!((set.names.len(), set.frames()), (markers, 2));
    assert_eq!(set.names[79_999], "M79999");
}

#[test]
fn a_csv_keeps_its_times_a_late_start_and_a_gap() {
    let dir = crate::util::tempdir();
    let path = dir.path().join("late.csv");
    let rows: Vec<String> =
        [0, 1, 2, 4, 5].iter().map(|&f| format!("{f},{:.2},{},2,3", 12.0 + f as f64 / 100.0, f)).collect();
    std::fs::write(&path, format!("frame,time,A_x,A_y,A_z\n{}\n", rows.join("\n"))).unwrap();
    let loaded = facefactor::mocap::read(&path, &Default::default()).unwrap();
    let set = loaded.markers;
    assert_eq!(set.frames(), 6, "the missing row is a missing frame");
    assert!((set.time_s(0) - 12.0).abs() < 1e-12 && (set.time_s(5) - 12.05).abs() < 1e-9);
    assert!(set.point(3, 0).iter().all(|c| c.is_nan()) && set.point(4, 0)[0] == 4.0);
    assert!(loaded.warnings.iter().any(|w| w.contains("skips 1 frames")), "{:?}", loaded.warnings);
}

/// A C3D of 1.5 KB whose parameters claim a billion frames and a thousand analog channels of a
/// thousand samples each, with no point and no analog byte per frame in the header: c3dio would
/// size its grids from them before any check.
fn c3d_claiming_terabytes() -> Vec<u8> {
    let mut b = vec![0u8; 3 * 512];
    b[0] = 2; // parameter section at block 2
    b[1] = 0x50;
    let w = |b: &mut Vec<u8>, at: usize, v: u16| b[at..at + 2].copy_from_slice(&v.to_le_bytes());
    w(&mut b, 2, 0); // points
    w(&mut b, 4, 0); // analog samples per frame
    w(&mut b, 6, 1); // first frame
    w(&mut b, 8, 1); // last frame
    w(&mut b, 16, 3); // data section at block 3
    w(&mut b, 18, 1000); // analog samples per channel per frame
    b[20..24].copy_from_slice(&100f32.to_le_bytes()); // frame rate
    let p = 512;
    b[p + 1] = 0x50;
    b[p + 2] = 1; // one parameter block
    b[p + 3] = 84; // Intel
    let mut at = p + 4;
    let mut record = |b: &mut Vec<u8>, id: i8, name: &str, body: &[u8]| {
        b[at] = name.len() as u8;
        b[at + 1] = id as u8;
        b[at + 2..at + 2 + name.len()].copy_from_slice(name.as_bytes());
        let link = at + 2 + name.len();
        let next = (2 + body.len()) as u16;
        b[link..link + 2].copy_from_slice(&next.to_le_bytes());
        b[link + 2..link + 2 + body.len()].copy_from_slice(body);
        at = link + next as usize;
    };
    record(&mut b, -1, "POINT", &[0]);
    record(&mut b, -2, "ANALOG", &[0]);
    let float = |v: f32| [&[4u8, 0][..], &v.to_le_bytes(), &[0]].concat();
    let int = |v: u16| [&[2u8, 0][..], &v.to_le_bytes(), &[0]].concat();
    record(&mut b, 1, "USED", &int(0));
    record(&mut b, 1, "LONG_FRAMES", &float(1e9));
    record(&mut b, 1, "SCALE", &float(-1.0));
    record(&mut b, 1, "RATE", &float(100.0));
    record(&mut b, 2, "USED", &int(1000));
    record(&mut b, 2, "RATE", &float(100_000.0));
    b
}

#[test]
fn a_c3d_claiming_terabytes_is_refused_before_anything_is_allocated() {
    let dir = tempdir();
    let path = dir.path().join("huge.c3d");
    std::fs::write(&path, c3d_claiming_terabytes()).unwrap();
    let e = facefactor::mocap::read(&path, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("huge.c3d") && e.contains("1000000000 frames") && e.contains("1000 analog channels"), "{e}");
}
