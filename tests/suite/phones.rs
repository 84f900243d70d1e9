//! Phone labels in three formats, and per-phone statistics against a direct computation.

use facefactor::anim::{Interval, read_labels};
use facefactor::phones;

use crate::util::tempdir;

fn iv(s: f64, e: f64, l: &str) -> Interval {
    Interval { start_s: s, end_s: e, label: l.into() }
}

const LONG: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0 \nxmax =   1.5\ntiers? <exists> \nsize = 2 \nitem []: \n    item [1]:\n        class = \"IntervalTier\" \n        name = \"words\" \n        xmin = 0 \n        xmax = 1.5 \n        intervals: size = 1 \n        intervals [1]:\n            xmin = 0 \n            xmax = 1.5 \n            text = \"ʃɛ̃ \"\"quoted\"\"\" \n    item [2]:\n        class = \"IntervalTier\" \n        name = \"phones\" \n        xmin = 0 \n        xmax = 1.5 \n        intervals: size = 3 \n        intervals [1]:\n            xmin = 0 \n            xmax = 0.4 \n            text = \"ʃ\" \n        intervals [2]:\n\t\t\txmin = 0.4\n            xmax = 1.1 \n            text = \"ɛ̃\" \n        intervals [3]:\n            xmin = 1.1 \n            xmax = 1.5 \n            text = \"\" \n";

const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1.5\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0   1.5\n3\n0\n0.4\n\"ʃ\"\n0.4 1.1 \"ɛ̃\"\n1.1\n1.5\n\"\"\n";

#[test]
fn textgrids_in_both_formats_with_odd_spacing_and_non_ascii_labels_parse() {
    let dir = tempdir();
    let want = vec![iv(0.0, 0.4, "ʃ"), iv(0.4, 1.1, "ɛ̃")];
    for (name, text) in [("long.TextGrid", LONG), ("short.TextGrid", SHORT)] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        assert_eq!(read_labels(&path, None).unwrap(), want, "{name}");
    }
    // The words tier by name, with a doubled quote inside the label.
    let path = dir.path().join("long.TextGrid");
    assert_eq!(read_labels(&path, Some("words")).unwrap(), vec![iv(0.0, 1.5, "ʃɛ̃ \"quoted\"")]);
    let e = read_labels(&path, Some("syllables")).unwrap_err().to_string();
    assert!(e.contains("syllables") && e.contains("'words', 'phones'"), "{e}");
    // Praat saves non-ASCII TextGrids as UTF-16.
    let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain(SHORT.encode_utf16().flat_map(|u| u.to_le_bytes())).collect();
    let path = dir.path().join("utf16.TextGrid");
    std::fs::write(&path, utf16).unwrap();
    assert_eq!(read_labels(&path, None).unwrap(), want);
}

#[test]
fn lab_and_csv_labels_parse_in_seconds() {
    let dir = tempdir();
    let htk = dir.path().join("htk.lab");
    std::fs::write(&htk, "0 4000000 sil\n4000000 11000000 a\n").unwrap();
    assert_eq!(read_labels(&htk, None).unwrap(), vec![iv(0.0, 0.4, "sil"), iv(0.4, 1.1, "a")]);
    let mocha = dir.path().join("mocha.lab");
    std::fs::write(&mocha, "0.000 0.400 sil\n0.400 1.100 a\n").unwrap();
    assert_eq!(read_labels(&mocha, None).unwrap(), vec![iv(0.0, 0.4, "sil"), iv(0.4, 1.1, "a")]);
    let csv = dir.path().join("p.csv");
    std::fs::write(&csv, "start_s,end_s,label\n0.0,0.4,sil\n0.4,1.1,a\n").unwrap();
    assert_eq!(read_labels(&csv, None).unwrap(), vec![iv(0.0, 0.4, "sil"), iv(0.4, 1.1, "a")]);
    std::fs::write(&csv, "start_s,end_s,label\n0.0,zero,sil\n").unwrap();
    let e = read_labels(&csv, None).unwrap_err().to_string();
    assert!(e.contains("p.csv:2") && e.contains("zero"), "{e}");
}

#[test]
fn per_phone_means_equal_a_direct_computation() {
    // 100 Hz frames with two factors; frame 37 is missing (not scored).
    let rate = 100.0;
    let times: Vec<f64> = (0..200).filter(|&f| f != 37).map(|f| f as f64 / rate).collect();
    let scores: Vec<Vec<f64>> = times.iter().map(|t| vec![(7.0 * t).sin(), t * t - 1.0]).collect();
    let labels = vec![iv(0.0, 0.3, "a"), iv(0.3, 0.44, "b"), iv(0.44, 0.9, "a"), iv(0.9, 1.99, "c")];
    let stats = phones::summarize(&phones::tokens(&labels, &times, &scores, rate), 2);
    assert_eq!(stats.iter().map(|s| s.label.as_str()).collect::<Vec<_>>(), ["a", "b", "c"]);
    for s in &stats {
        // Brute force: for each token, scan every scored frame for the one nearest the midpoint.
        let mut mids = Vec::new();
        let mut inside = Vec::new();
        for l in labels.iter().filter(|l| l.label == s.label) {
            let mid = 0.5 * (l.start_s + l.end_s);
            let (best, _) = times
                .iter()
                .enumerate()
                .map(|(i, t)| (i, (t - mid).abs()))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            if (times[best] - mid).abs() <= 0.005 + 1e-9 {
                mids.push(scores[best].clone());
            }
            inside.extend(
                times
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| **t >= l.start_s && **t < l.end_s)
                    .map(|(i, _)| scores[i].clone()),
            );
        }
        assert_eq!(s.count, mids.len());
        assert_eq!(s.frames, inside.len());
        if mids.is_empty() {
            continue;
        }
        for c in 0..2 {
            let m = mids.iter().map(|r| r[c]).sum::<f64>() / mids.len() as f64;
            let im = inside.iter().map(|r| r[c]).sum::<f64>() / inside.len() as f64;
            assert!((s.midpoint_mean[c] - m).abs() < 1e-12, "{} f{} midpoint", s.label, c + 1);
            assert!((s.interval_mean[c] - im).abs() < 1e-12, "{} f{} interval", s.label, c + 1);
        }
    }
    // Phone "b" (0.30–0.44 s) has its midpoint at 0.37 s, the missing frame: the nearest scored
    // frame is half a frame or more away, so the token has no midpoint score.
    let b = stats.iter().find(|s| s.label == "b").unwrap();
    assert_eq!((b.count, b.frames), (0, 13));
    assert!(b.midpoint_mean.iter().all(|v| v.is_nan()) && b.interval_mean.iter().all(|v| v.is_finite()));
}
