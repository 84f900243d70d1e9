//! Absurd and malformed input refused before any work, or read with what was assumed said:
//! bounds, silent wrong results, messages a person can act on (issue 33, parts 2 to 5). One test
//! per finding of the hostile-user review, each named for what it guards.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use facefactor::anim::{Manipulations, Track, read_label_file};
use facefactor::model::FactorModel;
use facefactor::output::wav_info;

use crate::util::{HPRC_FIT, facefactor, hprc_dir, ok, tempdir, write_wav};

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Fails, and says every one of `says`.
fn refused(args: &[&str], says: &[&str]) -> String {
    let out = facefactor(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "facefactor {args:?} should be refused:\n{err}");
    for word in says {
        assert!(err.contains(word), "facefactor {args:?}: the error should say `{word}`:\n{err}");
    }
    err
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn labels(dir: &Path) -> PathBuf {
    write(dir, "utt.csv", "start,end,label\n0,0.1,sil\n0.1,0.2,M\n0.2,0.45,AA1\n0.45,0.5,sp\n")
}

fn speaker() -> &'static FactorModel {
    static MODEL: OnceLock<FactorModel> = OnceLock::new();
    MODEL.get_or_init(|| facefactor::builtin::speaker_model(&Default::default()).unwrap().0)
}

// Part 2: bounds before work.

#[test]
fn export_refuses_a_frame_grid_past_the_sequence_limit() {
    let dir = tempdir();
    // A scores CSV whose times are Unix seconds: 1.7e9 s of animation.
    let epoch = write(dir.path(), "epoch.csv", "time,f1\n1700000000.0,0.5\n1700000000.1,0.7\n");
    let glb = s(&dir.path().join("f.glb"));
    refused(&["export", "--track", &s(&epoch), "-o", &glb, "--occlusion", "false"], &["frames", "at most"]);
    let keys = write(
        dir.path(),
        "k.json",
        r#"{"keys": [{"time": 0, "values": {"f1": 0}}, {"time": 10, "values": {"f1": 1}}]}"#,
    );
    refused(&["export", "--track", &s(&keys), "--fps", "1e9", "-o", &glb, "--occlusion", "false"], &["frames"]);
    assert!(!dir.path().join("f.glb").exists());
}

#[test]
fn synth_refuses_recordings_that_would_fill_memory_or_disk() {
    let dir = tempdir();
    let out = s(&dir.path().join("x.c3d"));
    refused(&["synth", "-o", &out, "--frames", "4000000000"], &["at most", "TB"]);
    let takes = s(&dir.path().join("takes"));
    refused(&["synth", "--speech", "100000000", "-o", &takes], &["1 to 1000", "TB"]);
    refused(&["synth", "--speech", "0", "-o", &takes], &["1 to 1000"]);
    refused(&["synth", "-o", &out, "--noise-mm", "1e300"], &["1e300", "mm"]);
    assert!(!dir.path().join("takes").exists());
}

#[test]
fn synth_takes_do_not_write_over_a_users_files() {
    let dir = tempdir();
    let takes = dir.path().join("takes");
    std::fs::create_dir(&takes).unwrap();
    let mine = write(&takes, "take01.c3d", "my own recording");
    refused(&["synth", "--speech", "1", "-o", &s(&takes)], &["take01.c3d", "--force"]);
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my own recording");
    ok(&["synth", "--speech", "1", "-o", &s(&takes), "--force"]);
    // Its own takes it replaces without being asked.
    ok(&["synth", "--speech", "1", "-o", &s(&takes)]);
}

// Part 3: silent wrong results.

#[test]
fn a_resampled_export_keeps_a_last_key_between_frames() {
    let dir = tempdir();
    let keys = write(
        dir.path(),
        "step.json",
        r#"{"keys": [{"time": 0, "values": {"f1": 0}, "interpolation": "step"}, {"time": 1.01, "values": {"f1": -3}, "interpolation": "step"}]}"#,
    );
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let track = Track::read(&keys).unwrap().for_factors(&names).unwrap();
    let a = facefactor::export::animation::weights(&track, &Manipulations::default(), names.len(), 30.0, true, None);
    assert!((a.times.last().copied().unwrap() - 1.01).abs() < 1e-6, "the track's end is sampled: {:?}", a.times.last());
    let last = &a.outputs[a.outputs.len() - names.len()..];
    assert_eq!(last[0], -3.0, "the final step to f1 = -3 appears");
}

#[test]
fn sequence_with_a_track_refuses_the_options_of_speech() {
    let dir = tempdir();
    let keys = write(
        dir.path(),
        "k.json",
        r#"{"keys": [{"time": 0, "values": {"f1": 0}}, {"time": 1, "values": {"f1": 1}}]}"#,
    );
    let frames = dir.path().join("f");
    for extra in [["--exaggerate", "2"], ["--av-offset", "100"], ["--rate", "0.8"]] {
        let mut args = vec!["sequence", "--track", keys.to_str().unwrap(), "-o", frames.to_str().unwrap()];
        args.extend(extra);
        refused(&args, &[extra[0], "--labels"]);
    }
    assert!(!frames.exists());
}

/// A WAV header for `format` (1 PCM, 3 float, 6 A-law), claiming `claimed` data bytes, followed
/// by `present` bytes of silence.
fn wav(format: u16, bits: u16, channels: u16, rate: u32, claimed: u32, present: usize) -> Vec<u8> {
    let block = channels * bits / 8;
    let mut b = Vec::new();
    b.extend(b"RIFF");
    b.extend(36u32.wrapping_add(claimed).to_le_bytes());
    b.extend(b"WAVEfmt ");
    b.extend(16u32.to_le_bytes());
    b.extend(format.to_le_bytes());
    b.extend(channels.to_le_bytes());
    b.extend(rate.to_le_bytes());
    b.extend((rate * u32::from(block)).to_le_bytes());
    b.extend(block.to_le_bytes());
    b.extend(bits.to_le_bytes());
    b.extend(b"data");
    b.extend(claimed.to_le_bytes());
    b.extend(vec![0u8; present]);
    b
}

#[test]
fn a_wav_lasts_as_long_as_its_bytes_not_its_header_claims() {
    let dir = tempdir();
    // A streamed WAV claiming 0xFFFFFFF0 bytes holds 0.5 s of 16-bit mono at 16 kHz.
    let path = dir.path().join("streamed.wav");
    std::fs::write(&path, wav(1, 16, 1, 16000, 0xFFFF_FFF0, 16000)).unwrap();
    let info = wav_info(&path).unwrap();
    assert!((info.duration_s - 0.5).abs() < 1e-9, "{info:?}");
    assert_eq!(info.claimed_frames, Some(0xFFFF_FFF0 / 2));
    // The commands believe the bytes, and say so.
    let dir2 = tempdir();
    let out = ok(&[
        "speak",
        "--labels",
        &s(&labels(dir2.path())),
        "--audio",
        &s(&path),
        "-o",
        &s(&dir2.path().join("t.csv")),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("claims") && err.contains("0.500 s"), "{err}");
    let track = Track::read(&dir2.path().join("t.csv")).unwrap();
    assert!((track.end_s() - 0.5).abs() < 0.011, "the track lasts as the audio holds: {}", track.end_s());
}

#[test]
fn every_wav_encoding_has_a_duration_and_bad_ones_say_what_they_are() {
    let dir = tempdir();
    let cases: [(&str, Vec<u8>, f64); 4] = [
        ("f64.wav", wav(3, 64, 2, 48000, 48000 * 16, 48000 * 16), 1.0),
        ("alaw.wav", wav(6, 8, 1, 8000, 4000, 4000), 0.5),
        ("s24.wav", wav(1, 24, 2, 44100, 44100 * 6, 44100 * 6), 1.0),
        ("f32.wav", wav(3, 32, 1, 22050, 22050 * 4, 22050 * 4), 1.0),
    ];
    for (name, bytes, seconds) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let info = wav_info(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!((info.duration_s - seconds).abs() < 1e-9, "{name}: {info:?}");
    }
    let zero_rate = dir.path().join("rate0.wav");
    std::fs::write(&zero_rate, wav(1, 16, 1, 0, 100, 100)).unwrap();
    let e = wav_info(&zero_rate).unwrap_err().to_string();
    assert!(e.contains("16-bit PCM") && e.contains("0 Hz"), "{e}");
    let mp3 = dir.path().join("mp3.wav");
    std::fs::write(&mp3, wav(0x55, 0, 1, 44100, 100, 100)).unwrap();
    let e = wav_info(&mp3).unwrap_err().to_string();
    assert!(e.contains("0x0055") && e.contains("supported are PCM"), "{e}");
    let empty = dir.path().join("empty.wav");
    std::fs::write(&empty, wav(1, 16, 1, 16000, 0, 0)).unwrap();
    let e = wav_info(&empty).unwrap_err().to_string();
    assert!(e.contains("no samples"), "{e}");
}

#[test]
fn a_face_model_sharing_no_marker_with_the_speech_model_is_refused() {
    let Some(hprc) = hprc_dir() else { return };
    let dir = tempdir();
    let model = dir.path().join("f01.json");
    let mut args = vec!["fit".to_string(), s(&hprc.join("F01_B01_S01_R01_N.ema.csv")), "-o".into(), s(&model)];
    args.extend(HPRC_FIT.map(String::from));
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    // The built-in speech model is the synthetic speaker's, whose markers HPRC's sensors are not.
    refused(
        &["speak", "--model", &s(&model), "--labels", &s(&labels(dir.path())), "-o", &s(&dir.path().join("t.csv"))],
        &["shares no marker coordinate", "signs"],
    );
}

#[test]
fn speak_refuses_a_track_that_is_not_finite() {
    let dir = tempdir();
    let labels = labels(dir.path());
    let out = s(&dir.path().join("t.csv"));
    refused(&["speak", "--labels", &s(&labels), "--exaggerate", "1e200", "-o", &out], &["--exaggerate", "gain"]);
    assert!(!dir.path().join("t.csv").exists());
}

/// A speech model learned from two synthetic takes, in `dir/speech/` beside its face model.
fn learned(dir: &Path) -> (PathBuf, PathBuf) {
    let takes = dir.join("takes");
    ok(&["synth", "--speech", "2", "-o", &s(&takes)]);
    let folder = dir.join("speech");
    std::fs::create_dir(&folder).unwrap();
    let face = folder.join("face.json");
    speaker().save(&face).unwrap();
    let speech = folder.join("speech.json");
    let mut args = vec!["learn-speech".to_string()];
    for i in 1..=2 {
        let stem = takes.join(format!("take{i:02}"));
        args.push("--take".into());
        args.push(format!("{},{},{}", s(&face), s(&stem.with_extension("c3d")), s(&stem.with_extension("TextGrid"))));
    }
    args.extend(["-o".into(), s(&speech)]);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    (speech, face)
}

#[test]
fn a_speech_model_finds_its_face_model_beside_it_and_checks_its_hash() {
    let dir = tempdir();
    let (speech, face) = learned(dir.path());
    let labels = labels(dir.path());
    // Moved with its face model to another folder, and said from yet another working folder.
    let moved = dir.path().join("moved");
    std::fs::rename(speech.parent().unwrap(), &moved).unwrap();
    let elsewhere = tempdir();
    let said = std::process::Command::new(env!("CARGO_BIN_EXE_facefactor"))
        .args(["speak", &s(&moved.join("speech.json")), "--labels", &s(&labels), "-o", "t.csv"])
        .current_dir(elsewhere.path())
        .output()
        .unwrap();
    assert!(said.status.success(), "{}", String::from_utf8_lossy(&said.stderr));
    // An edited face model is not the one it was learned with.
    let face = moved.join(face.file_name().unwrap());
    let mut text = std::fs::read_to_string(&face).unwrap();
    text.push('\n');
    std::fs::write(&face, text).unwrap();
    refused(
        &["speak", &s(&moved.join("speech.json")), "--labels", &s(&labels), "-o", &s(&dir.path().join("t.csv"))],
        &["SHA-256 differs", "--model"],
    );
}

#[test]
fn a_speech_model_out_of_range_is_refused_naming_the_field() {
    let dir = tempdir();
    let (speech, _) = learned(dir.path());
    let text = std::fs::read_to_string(&speech).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["phones"][3]["factors"][1]["log_magnitude"] = serde_json::json!(800.0);
    std::fs::write(&speech, serde_json::to_string_pretty(&value).unwrap()).unwrap();
    let e = facefactor::speech::SpeechModel::load(&speech).unwrap_err().to_string();
    assert!(e.contains("phones[3].factors[1].log_magnitude") && e.contains("800"), "{e}");
    // A wrong type: the line and the JSON path, not "line 0".
    value["phones"][3]["factors"][1]["log_magnitude"] = serde_json::json!("big");
    std::fs::write(&speech, serde_json::to_string_pretty(&value).unwrap()).unwrap();
    let e = facefactor::speech::SpeechModel::load(&speech).unwrap_err().to_string();
    assert!(e.contains("phones[3].factors[1].log_magnitude") && !e.contains(":0:"), "{e}");
    // A key given twice.
    let doubled = text.replacen("\"kind\"", "\"kind\": \"x\", \"kind\"", 1);
    std::fs::write(&speech, doubled).unwrap();
    let e = facefactor::speech::SpeechModel::load(&speech).unwrap_err().to_string();
    assert!(e.contains("appears twice"), "{e}");
}

#[test]
fn learn_speech_refuses_takes_where_only_silence_is_scored() {
    let dir = tempdir();
    let takes = dir.path().join("takes");
    ok(&["synth", "--speech", "1", "-o", &s(&takes)]);
    let face = dir.path().join("face.json");
    speaker().save(&face).unwrap();
    // The labels shifted past the recording's end: only the silence before them is on its frames.
    let labels = read_label_file(&takes.join("take01.TextGrid"), None).unwrap().intervals;
    let end = labels.last().unwrap().end_s;
    let shifted: Vec<_> = labels
        .iter()
        .map(|i| facefactor::anim::Interval {
            start_s: i.start_s + end + 1.0,
            end_s: i.end_s + end + 1.0,
            label: i.label.clone(),
        })
        .collect();
    let grid = write(dir.path(), "shifted.TextGrid", &facefactor::anim::to_textgrid(&shifted, "phones", 3.0 * end));
    let take = format!("{},{},{}", s(&face), s(&takes.join("take01.c3d")), s(&grid));
    refused(&["learn-speech", "--take", &take, "-o", &s(&dir.path().join("sp.json"))], &["only silence"]);
}

#[test]
fn label_readers_refuse_what_is_malformed_with_its_line() {
    let dir = tempdir();
    let d = dir.path();
    let cases: [(&str, &str, &[&str]); 6] = [
        ("overlap.csv", "start,end,label\n0,0.3,a\n0.2,0.5,b\n", &["overlap.csv:3", "before 'a'", "overlapping"]),
        ("zero.csv", "0,0.2,a\n0.2,0.2,b\n0.2,0.4,c\n", &["zero.csv:2", "lasts 0 s"]),
        ("negative.csv", "0,0.2,a\n0.4,0.3,b\n", &["negative.csv:2", "before it starts"]),
        ("before0.lab", "-0.5 0.2 a\n", &["before0.lab:1", "≥ 0"]),
        // An xwaves file without its header reads as `start end label`: 121 s intervals overlap.
        ("xwaves.lab", "0.25 121 sil\n0.50 121 AA\n", &["xwaves.lab:2", "overlapping"]),
        ("header.csv", "when,what\n0,a\n", &["header.csv:1", "no start time column"]),
    ];
    for (name, text, says) in cases {
        let e = read_label_file(&write(d, name, text), None).unwrap_err().to_string();
        for word in says {
            assert!(e.contains(word), "{name}: `{word}` in {e}");
        }
    }
    // A TextGrid whose interval count is smaller than its intervals.
    let grid = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0\n1\n1\n0\n0.5\n\"a\"\n0.5\n1\n\"b\"\n";
    let e = read_label_file(&write(d, "short.TextGrid", grid), None).unwrap_err().to_string();
    assert!(e.contains("short.TextGrid:16") && e.contains("sizes declare"), "{e}");
    // A broken one says the line and what it expected, not Rust's debug values.
    let broken = grid.replacen("\n1\n\"IntervalTier\"", "\n<exists>\n\"IntervalTier\"", 1);
    let e = read_label_file(&write(d, "broken.TextGrid", &broken), None).unwrap_err().to_string();
    assert!(e.contains("broken.TextGrid:7") && e.contains("number of tiers") && !e.contains("Some("), "{e}");
    // A tier named for a CSV, which has none.
    let csv = write(d, "p.csv", "0,0.2,a\n");
    let e = read_label_file(&csv, Some("words")).unwrap_err().to_string();
    assert!(e.contains("only a TextGrid has tiers"), "{e}");
}

#[test]
fn label_readers_say_what_they_assumed() {
    let dir = tempdir();
    let d = dir.path();
    let ms = read_label_file(&write(d, "ms.csv", "start_ms,end_ms,label\n0,200,a\n200,450,b\n"), None).unwrap();
    assert_eq!(ms.intervals[1].end_s, 0.45);
    assert!(ms.notes[0].contains("milliseconds"), "{:?}", ms.notes);
    let xwaves =
        "signal utt\ntype 0\ncolor 121\nfont -misc\nnfields 1\n#\n    0.250000  121 sil\n    0.500000  121 AA\n";
    let x = read_label_file(&write(d, "x.lab", xwaves), None).unwrap();
    assert_eq!(x.intervals.len(), 2);
    assert_eq!((x.intervals[1].start_s, x.intervals[1].end_s), (0.25, 0.5));
    assert!(x.notes[0].contains("xwaves"), "{:?}", x.notes);
    let integers = read_label_file(&write(d, "int.lab", "0 1 sil\n1 2 a\n"), None).unwrap();
    assert_eq!(integers.intervals[1].end_s, 2.0);
    assert!(integers.notes[0].contains("integer times read as seconds"), "{:?}", integers.notes);
    // No tier named phones: the first is read, and the note says which and how to choose.
    let two = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n2\n\"IntervalTier\"\n\"words\"\n0\n1\n1\n0\n1\n\"ba\"\n\"IntervalTier\"\n\"segments\"\n0\n1\n2\n0\n0.5\n\"b\"\n0.5\n1\n\"a\"\n";
    let t = read_label_file(&write(d, "two.TextGrid", two), None).unwrap();
    assert!(t.notes[0].contains("'words'") && t.notes[0].contains("--tier"), "{:?}", t.notes);
    // A valid TextGrid with nothing labelled says so.
    let empty = two.replace("\"ba\"", "\"\"");
    let t = read_label_file(&write(d, "empty.TextGrid", &empty), Some("words")).unwrap();
    assert!(t.intervals.is_empty() && t.notes[0].contains("no labelled interval"), "{:?}", t.notes);
    // A byte-order mark is not part of the header.
    let bom = read_label_file(&write(d, "bom.csv", "\u{feff}start,end,label\n0,0.2,a\n"), None).unwrap();
    assert_eq!(bom.intervals.len(), 1);
}

#[test]
fn labels_valid_in_two_phone_sets_say_which_was_read() {
    let dir = tempdir();
    // "m", "n" and "b" spell the same phones in ARPAbet and MOCHA.
    let path = write(dir.path(), "m.csv", "0,0.1,m\n0.1,0.2,n\n0.2,0.3,b\n");
    let read =
        facefactor::speech::read_phones(&path, None, facefactor::speech::PhoneSet::Auto, &Default::default()).unwrap();
    assert!(read.notes.iter().any(|n| n.contains("valid") && n.contains("--phoneset")), "{:?}", read.notes);
}

#[test]
fn absurd_values_are_refused_before_any_work() {
    let dir = tempdir();
    let png = s(&dir.path().join("x.png"));
    refused(&["render", "--set", "f1=1e30", "-o", &png], &["f1=1e30", "σ"]);
    let labels = labels(dir.path());
    refused(
        &["speak", "--labels", &s(&labels), "--av-offset", "1e9", "-o", &s(&dir.path().join("t.csv"))],
        &["--av-offset", "lasts"],
    );
    let keys = write(dir.path(), "k.json", r#"{"keys": [{"time": 0, "values": {"f1": 1e30}}]}"#);
    let e = Track::read(&keys).unwrap_err().to_string();
    assert!(e.contains("1e30") && e.contains("1000"), "{e}");
    let doubled = write(dir.path(), "d.json", r#"{"keys": [{"time": 0, "values": {"f1": 1, "f1": 2}}]}"#);
    let e = Track::read(&doubled).unwrap_err().to_string();
    assert!(e.contains("appears twice"), "{e}");
    // Negative numbers reach the command, which says what is wrong with them.
    refused(
        &["speak", "--labels", &s(&labels), "--rate", "-1", "-o", &s(&dir.path().join("t.csv"))],
        &["--rate -1", "positive"],
    );
    refused(
        &["speak", "--labels", &s(&labels), "--fps", "-5", "-o", &s(&dir.path().join("t.csv"))],
        &["--fps", "positive"],
    );
    let three = ["export", "--html", &s(&dir.path().join("web")), "--three", "{{THREE_URL}}/"];
    refused(&three, &["--three", "placeholder"]);
    assert!(!dir.path().join("web").exists());
}

#[test]
fn rig_eval_says_what_is_wrong_with_its_shapes() {
    let dir = tempdir();
    let (mesh, binding) = (dir.path().join("m.obj"), dir.path().join("b.json"));
    let (m, b) = facefactor::synth::default_face_with_binding();
    let mut obj = String::new();
    for p in &m.positions {
        obj.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for t in &m.triangles {
        obj.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    std::fs::write(&mesh, &obj).unwrap();
    std::fs::write(&binding, serde_json::to_string(&b).unwrap()).unwrap();
    let glb = write(dir.path(), "shape.glb", "glTF binary");
    refused(&["rig-eval", "--mesh", &s(&mesh), "--binding", &s(&binding), "--shape", &s(&glb)], &["shape.glb", "OBJ"]);
    let empty = dir.path().join("no-shapes");
    std::fs::create_dir(&empty).unwrap();
    refused(
        &["rig-eval", "--mesh", &s(&mesh), "--binding", &s(&binding), "--shape", &s(&mesh), "--prior", &s(&empty)],
        &["no-shapes", "no shapes"],
    );
    // The rest shape as a shape: nothing moves, and the report says so instead of NaN.
    let out = ok(&["rig-eval", "--mesh", &s(&mesh), "--binding", &s(&binding), "--shape", &s(&mesh)]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("NaN") && text.contains("does not move"), "{text}");
}

// Part 5: still open from the earlier hardening.

#[test]
fn a_fit_that_is_not_finite_is_refused_naming_the_marker() {
    let dir = tempdir();
    let rec = dir.path().join("c.csv");
    // Three markers; C never moves.
    let mut csv = String::from("frame,time,A_x,A_y,A_z,B_x,B_y,B_z,C_x,C_y,C_z\n");
    for f in 0..200 {
        let t = f as f64 / 100.0;
        let (a, b) = ((3.0 * t).sin(), (5.0 * t).cos());
        csv.push_str(&format!("{f},{t},{a},{b},{},{b},{a},{},1,2,3\n", a * b, a - b));
    }
    std::fs::write(&rec, csv).unwrap();
    let model = dir.path().join("m.json");
    refused(
        &[
            "fit",
            &s(&rec),
            "--no-align",
            "--metric",
            "covariance",
            "--jaw",
            "A",
            "--pca",
            "1",
            "--proxy-test",
            "C",
            "-o",
            &s(&model),
        ],
        &["C", "does not move"],
    );
    assert!(!model.exists(), "nothing saved");
}

#[test]
fn a_model_with_more_than_sixteen_factors_renders() {
    let dir = tempdir();
    let rec = dir.path().join("s.c3d");
    ok(&["synth", "-o", &s(&rec), "--frames", "1200", "--seed", "3"]);
    let model = dir.path().join("m.json");
    let mut args = vec!["fit".to_string(), s(&rec), "-o".into(), s(&model), "--pca".into(), "17".into()];
    args.extend(crate::util::SPEAKER_FIT.map(String::from));
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let loaded = FactorModel::load(&model).unwrap();
    assert_eq!(loaded.factors.len(), 20);
    // f20 moves the face: its frame differs from the rest pose's.
    let (rest, moved) = (dir.path().join("rest.png"), dir.path().join("f20.png"));
    ok(&["render", &s(&model), "--size", "160x90", "-o", &s(&rest)]);
    ok(&["render", &s(&model), "--size", "160x90", "--set", "f20=3", "-o", &s(&moved)]);
    let (a, b) = (image::open(&rest).unwrap().to_rgba8(), image::open(&moved).unwrap().to_rgba8());
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(changed > 20, "f20 = 3σ changes the frame ({changed} pixels)");
}

#[test]
fn a_closed_standard_output_ends_the_command_quietly() {
    let dir = tempdir();
    let rec = dir.path().join("s.c3d");
    ok(&["synth", "-o", &s(&rec), "--frames", "3000"]);
    let model = dir.path().join("m.json");
    let mut args = vec!["fit".to_string(), s(&rec), "-o".into(), s(&model)];
    args.extend(crate::util::SPEAKER_FIT.map(String::from));
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    // `report | head -1`: the reader goes after one line.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_facefactor"))
        .args(["scores", &s(&model), &s(&rec), "-o", "-"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "no panic on a closed pipe:\n{err}");
}

#[test]
fn an_obj_without_its_material_library_says_so() {
    let dir = tempdir();
    let obj = write(dir.path(), "t.obj", "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let mesh = facefactor::rig::read_mesh(&obj).unwrap();
    assert!(mesh.notes.iter().any(|n| n.contains("gone.mtl") && n.contains("missing")), "{:?}", mesh.notes);
}

#[test]
fn a_csv_with_a_byte_order_mark_reads() {
    let dir = tempdir();
    let track = write(dir.path(), "t.csv", "\u{feff}time,f1\n0,0\n1,1\n");
    assert_eq!(Track::read(&track).unwrap().end_s(), 1.0);
    let rec = write(dir.path(), "r.csv", "\u{feff}frame,time,A_x,A_y,A_z\n0,0,1,2,3\n1,0.01,1,2,3\n");
    let read = facefactor::mocap::read(&rec, &facefactor::mocap::ReadOptions { rate_hz: None }).unwrap();
    assert_eq!(read.markers.frames(), 2);
}

#[test]
fn wav_tone_helper_reads_as_its_length() {
    // The tone the other tests use is read by the header reader as hound wrote it.
    let dir = tempdir();
    let path = dir.path().join("t.wav");
    write_wav(&path, 0.75);
    assert!((wav_info(&path).unwrap().duration_s - 0.75).abs() < 1e-4);
}

#[test]
fn a_take_path_holding_a_comma_is_explained() {
    let dir = tempdir();
    let out = s(&dir.path().join("sp.json"));
    refused(
        &["learn-speech", "--take", "m.json,my,take.c3d,l.TextGrid", "-o", &out],
        &["MODEL,RECORDING,LABELS", "comma"],
    );
}
