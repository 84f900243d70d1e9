//! The command line as a user runs it: the JSON contract, report, scores and synth, and errors
//! that name the file and leave nothing half-written.

use std::path::Path;

use crate::util::{facefactor, hprc_dir, ok, tempdir};

fn synth_file(dir: &Path, name: &str, frames: &str) -> String {
    let path = dir.join(name).display().to_string();
    ok(&["synth", "-o", &path, "--frames", frames, "--seed", "5"]);
    path
}

/// The HPRC EMA files: axes mapped, already head-corrected, JAW as the jaw marker.
const HPRC_FLAGS: [&str; 7] = ["--axes", "x=y,y=x,z=z", "--no-align", "--jaw", "JAW", "--markers", "UL,LL,ML,JAW,JAWL"];

const SPEAKER_FLAGS: [&str; 8] =
    ["--reference", "A1,A2,A3,A4,A5,B5", "--exclude", "F1,F2,F3,F4", "--jaw", "E7", "--proxy-test", "E6,E7,E8"];

#[test]
fn fit_json_is_one_object_with_the_contract_fields_and_report_repeats_it() {
    let dir = tempdir();
    let input = synth_file(dir.path(), "s.c3d", "2400");
    let model = dir.path().join("m.json").display().to_string();
    let mut args = vec!["fit", &input, "-o", &model, "--json"];
    args.extend(SPEAKER_FLAGS);
    let out = ok(&args);
    let text = String::from_utf8(out.stdout).unwrap();
    let json: serde_json::Value = serde_json::from_str(text.trim()).expect("stdout is exactly one JSON object");
    assert_eq!(json["frames_total"], 2400);
    assert!(json["frames_used"].as_u64().unwrap() > 2000);
    assert_eq!(json["variables"], 165);
    assert_eq!(json["metric"], "correlation");
    let factors = json["factors"].as_array().unwrap();
    assert_eq!(factors.len(), 5);
    assert_eq!(factors[0]["kind"], "jaw");
    assert_eq!(factors[0]["guide"], "E7.z");
    assert_eq!(factors[1]["guide"], "E7.y");
    assert_eq!(factors[4]["kind"], "principal");
    assert!(factors[4]["guide"].is_null());
    assert!(json["pca_explained_pct"].as_array().unwrap().len() >= 6);
    for axis in ["x", "y", "z"] {
        assert!(json["jaw_sigma_mm"][axis].as_f64().unwrap() > 0.0);
    }
    let report = ok(&["report", &model, "--json"]);
    let again: serde_json::Value = serde_json::from_slice(&report.stdout).unwrap();
    assert_eq!(again, json);
    let table = String::from_utf8(ok(&["report", &model]).stdout).unwrap();
    assert!(table.contains("cumulative %") && table.contains("jaw vertical (E7.z)"), "{table}");
}

#[test]
fn scores_write_one_row_per_scoreable_frame() {
    let dir = tempdir();
    let input = synth_file(dir.path(), "s.trc", "1500");
    let other = synth_file(dir.path(), "t.csv", "600");
    let model = dir.path().join("m.json").display().to_string();
    let mut args = vec!["fit", &input, "-o", &model];
    args.extend(SPEAKER_FLAGS);
    ok(&args);
    let scores = dir.path().join("scores.csv");
    ok(&["scores", &model, &other, "-o", &scores.display().to_string()]);
    let text = std::fs::read_to_string(&scores).unwrap();
    let mut lines = text.lines();
    // The head motion the alignment removed follows the factors as the head channels.
    assert_eq!(lines.next().unwrap(), "frame,time,f1,f2,f3,f4,f5,head_yaw,head_pitch,head_roll,head_x,head_y,head_z");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(rows.len() > 550 && rows.len() <= 600, "{} rows", rows.len());
    // Frame times follow the 120 Hz rate; scores are in σ units (f1 of a new take of the same speaker).
    assert!((rows[1][1] - rows[1][0] / 120.0).abs() < 1e-6);
    let f1: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    let sd = (f1.iter().map(|v| v * v).sum::<f64>() / f1.len() as f64).sqrt();
    assert!(sd > 0.5 && sd < 2.0, "f1 spread {sd}");
    // The synthetic speaker turns its head a few degrees: the channels move, and within reason.
    for (c, name) in (7..10).zip(["yaw", "pitch", "roll"]) {
        let (lo, hi) = rows.iter().map(|r| r[c]).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        assert!(hi - lo > 0.5 && lo > -20.0 && hi < 20.0, "head_{name} spans {lo:.2}…{hi:.2}°");
    }
    // Played back with the recorded motion the head moves; by default it stays still.
    let scores_s = scores.display().to_string();
    let frame = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args =
            vec!["sequence", &model, "--track", &scores_s, "--fps", "10", "--size", "96x64", "--frames", "40..41"];
        args.extend(extra);
        args.extend(["-o", out.to_str().unwrap()]);
        let run = ok(&args);
        (std::fs::read(out.join("frame_000040.png")).unwrap(), String::from_utf8_lossy(&run.stderr).into_owned())
    };
    let (still, note) = frame("still", &["--still-eyes"]);
    assert!(note.contains("--head-motion recorded"), "{note}");
    let (moving, _) = frame("moving", &["--head-motion", "recorded", "--blinks", "off"]);
    assert!(still != moving, "the recorded head motion moves the head");
    let manifest = std::fs::read_to_string(dir.path().join("moving/manifest.json")).unwrap();
    assert!(manifest.contains(r#""head_motion": "recorded""#), "{manifest}");
}

#[test]
fn hprc_fit_from_the_command_line() {
    let Some(dir) = hprc_dir() else { return };
    let input = dir.join("M01_B01_S01_R01_N.ema.csv").display().to_string();
    let mut args = vec!["fit", &input, "--json"];
    args.extend(HPRC_FLAGS);
    let out = ok(&args);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["frames_total"], 270);
    assert_eq!(json["variables"], 15);
    assert!(String::from_utf8_lossy(&out.stderr).contains("ignored 24 column"));
}

#[test]
fn errors_name_the_problem_and_write_nothing() {
    let dir = tempdir();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time,A_x,A_y,A_z\n0,1,2,3\n0.01,1,x,3\n").unwrap();
    let model = dir.path().join("never.json");
    let out = facefactor(&["fit", &bad.display().to_string(), "-o", &model.display().to_string()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:3") && err.contains("A_y"), "{err}");
    assert!(!model.exists(), "no model file after a failure");

    let input = synth_file(dir.path(), "s.csv", "300");
    let out = facefactor(&["fit", &input, "--jaw", "CHIN"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("CHIN.z"), "{err}");
    let out = facefactor(&["fit", &input, "--reference", "A1,NOSE"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("NOSE") && err.contains("--reference"), "{err}");
    let out = facefactor(&["report", &input]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("not a facefactor model"));
    assert!(
        std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(".tmp")),
        "no temporary files left"
    );
}

#[test]
fn help_explains_every_flag() {
    let text = String::from_utf8(ok(&["fit", "--help"]).stdout).unwrap();
    for flag in [
        "--axes",
        "--reference",
        "--reference-frame",
        "--no-align",
        "--max-gap",
        "--lowpass",
        "--no-filter",
        "--exclude",
        "--markers",
        "--max-missing",
        "--metric",
        "--jaw",
        "--jaw-order",
        "--guide",
        "--pca",
        "--ica",
        "--proxy-test",
        "--json",
        "--rate",
    ] {
        assert!(text.contains(flag), "fit --help lacks {flag}");
    }
}

/// The shells' completions and the manual pages come from the same definitions as --help: every
/// command completes, and a command's page lists its flags.
#[test]
fn completions_and_manual_pages_cover_every_command() {
    // The commands as --help lists them: the indented lines between "Commands:" and "Options:".
    let help = String::from_utf8(ok(&["--help"]).stdout).unwrap();
    let listed = help.split("Commands:").nth(1).and_then(|t| t.split("Options:").next()).unwrap_or_default();
    let commands: Vec<&str> = listed
        .lines()
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .collect();
    assert!(commands.len() > 15 && commands.contains(&"completions"), "{commands:?}");
    for shell in ["bash", "zsh", "fish"] {
        let script = String::from_utf8(ok(&["completions", shell]).stdout).unwrap();
        for name in &commands {
            assert!(script.contains(name), "{shell}'s completions lack `{name}`");
        }
    }
    let page = String::from_utf8(ok(&["man", "sequence"]).stdout).unwrap();
    assert!(page.contains(".TH facefactor-sequence"), "the page is titled after its command:\n{page}");
    for flag in ["blink\\-free", "head\\-motion", "\\-\\-labels"] {
        assert!(page.contains(flag), "sequence's page lacks {flag}");
    }
    let main = String::from_utf8(ok(&["man"]).stdout).unwrap();
    assert!(main.contains("stimuli") && main.contains("learn\\-speech"), "the main page lists the commands");
    let out = facefactor(&["man", "nonesuch"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("nonesuch") && err.contains("sequence"), "{err}");
}

#[test]
fn figures_and_phones_from_the_command_line_on_real_ema() {
    let Some(data) = hprc_dir() else { return };
    let dir = tempdir();
    let input = data.join("F01_B01_S01_R01_N.ema.csv").display().to_string();
    let labels = data.join("F01_B01_S01_R01_N.phones.csv");
    let model = dir.path().join("m.json").display().to_string();
    let mut args = vec!["fit", &input, "-o", &model];
    args.extend(HPRC_FLAGS);
    ok(&args);
    let figs = dir.path().join("figs");
    let out = ok(&["figures", &model, &input, "-o", &figs.display().to_string()]);
    let listed = String::from_utf8(out.stderr).unwrap();
    for name in
        ["jaw_scatter.svg", "jaw_scatter.png", "f5_vectors.svg", "variance.md", "variance.csv", "reconstruction.png"]
    {
        assert!(figs.join(name).is_file() && listed.contains(name), "{name}");
    }
    let phones_dir = dir.path().join("phones");
    ok(&["phones", &model, &input, "--labels", &labels.display().to_string(), "-o", &phones_dir.display().to_string()]);
    let table = std::fs::read_to_string(phones_dir.join("phones.csv")).unwrap();
    assert!(phones_dir.join("phones_lips.png").is_file() && phones_dir.join("phones_jaw_lips.svg").is_file());
    // Labels of another take (starting at 12 s) lie outside this recording: said, not silent.
    let late = dir.path().join("late.csv");
    std::fs::write(&late, "start,end,label\n12.0,12.1,AA1\n12.1,12.3,B\n").unwrap();
    let out = ok(&[
        "phones",
        &model,
        &input,
        "--labels",
        &late.display().to_string(),
        "-o",
        &dir.path().join("p2").display().to_string(),
    ]);
    let warned = String::from_utf8_lossy(&out.stderr);
    assert!(warned.contains("2 of 2 labels") && warned.contains("late.csv") && warned.contains("outside"), "{warned}");
    // AH0's mean f1 at the midpoints, computed here from `scores` and the label file.
    let scores = dir.path().join("s.csv");
    ok(&["scores", &model, &input, "-o", &scores.display().to_string()]);
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(&scores)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let mids: Vec<f64> = std::fs::read_to_string(&labels)
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| l.ends_with(",AH0"))
        .map(|l| {
            let f: Vec<f64> = l.split(',').take(2).map(|v| v.parse().unwrap()).collect();
            0.5 * (f[0] + f[1])
        })
        .collect();
    let f1_at = |t: f64| rows.iter().min_by(|a, b| (a[1] - t).abs().total_cmp(&(b[1] - t).abs())).unwrap()[2];
    let expected = mids.iter().map(|&t| f1_at(t)).sum::<f64>() / mids.len() as f64;
    let row: Vec<&str> = table.lines().find(|l| l.starts_with("AH0,")).expect("an AH0 row").split(',').collect();
    assert_eq!(row[1].parse::<usize>().unwrap(), mids.len());
    let got: f64 = row[3].parse().unwrap();
    assert!((got - expected).abs() < 1e-5, "AH0 f1 midpoint mean {got} vs {expected}");
}

#[test]
fn render_writes_a_png_of_the_asked_size_and_rig_eval_keeps_its_json_contract() {
    let dir = tempdir();
    let png = dir.path().join("f.png");
    let png_s = png.display().to_string();
    ok(&[
        "render",
        "--set",
        "f1=-2,f4=1",
        "--size",
        "96x64",
        "--view",
        "profile",
        "--overlay",
        "vectors:f4",
        "-o",
        &png_s,
    ]);
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (96, 64));

    let bad = facefactor(&["render", "--set", "f9=1", "-o", &png_s]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("no factor `f9`") && err.contains("f1, f2, f3, f4, f5"), "{err}");
    let bad = facefactor(&["render", "--size", "96by64", "-o", &png_s]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("WIDTHxHEIGHT"));
    // A shape prior belongs to a mesh: the default face has none.
    let bad = facefactor(&["render", "--prior", "shapes", "-o", &png_s]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--mesh"));

    let Some(ict) = crate::util::ict_dir() else { return };
    let binding = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let (mesh, binding) = (ict.join("generic_neutral_mesh.obj").display().to_string(), binding.display().to_string());
    let jaw_open = ict.join("jawOpen.obj").display().to_string();
    let rig_eval = |rest: &[&str]| -> Vec<String> {
        let mut args: Vec<String> =
            ["rig-eval", "--mesh", &mesh, "--binding", &binding, "--shape", &jaw_open].map(String::from).to_vec();
        args.extend(rest.iter().map(|s| s.to_string()));
        args
    };
    let pucker = ict.join("blendshapes/mouthPucker.obj.gz").display().to_string();
    let shapes_dir = ict.join("blendshapes").display().to_string();
    let args = rig_eval(&[&pucker, "--prior", &shapes_dir, &jaw_open, "--json"]);
    let out = ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    let shapes = json["shapes"].as_array().unwrap();
    let names: Vec<&str> = shapes.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["jawOpen", "mouthPucker"]);
    for s in shapes {
        let (rms, max) = (s["relative_rms"].as_f64().unwrap(), s["max_error"].as_f64().unwrap());
        assert!(rms > 0.0 && rms < 1.0 && max > 0.0, "{s}");
    }
    let empty = dir.path().join("no-shapes");
    std::fs::create_dir(&empty).unwrap();
    let args = rig_eval(&["--prior", &empty.display().to_string()]);
    refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), &["no-shapes", "no shapes"]);
    // ICT's other shapes explain the pucker's markers first (leave-one-out): within the goal.
    assert_eq!(json["prior"]["shapes"].as_array().unwrap().len(), 27);
    let pucker =
        (shapes[1]["relative_rms"].as_f64().unwrap(), shapes[1]["with_prior"]["relative_rms"].as_f64().unwrap());
    assert!(pucker.1 < 0.15 && pucker.1 < 0.6 * pucker.0, "mouthPucker without and with the prior: {pucker:?}");
}

/// Runs a command that must fail cleanly (exit 1, not a panic's 101 or an abort) with a message
/// holding every one of `words`.
fn refused(args: &[&str], words: &[&str]) {
    let out = facefactor(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: `{w}` not in: {err}");
    }
}

#[test]
fn hostile_inputs_are_refused_with_a_clear_error() {
    let dir = tempdir();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let write = |name: &str, text: &str| {
        std::fs::write(dir.path().join(name), text).unwrap();
        path(name)
    };
    refused(&["render", "--set", "f1=nan", "-o", &path("x.png")], &["nan", "finite"]);
    refused(&["synth", "--noise-mm", "nan", "-o", &path("x.csv")], &["--noise-mm"]);
    // Times so far away that the frame list would not fit in memory, or overflow.
    let far = write("far.json", r#"{"keys":[{"time":0,"values":{"f1":0}},{"time":1e9,"values":{"f1":1}}]}"#);
    refused(&["sequence", "--track", &far, "--frames", "0..2", "-o", &path("f")], &["at most", "frames"]);
    let near = write("near.json", r#"{"keys":[{"time":0,"values":{"f1":0}},{"time":1,"values":{"f1":1}}]}"#);
    refused(&["sequence", "--track", &near, "--duration", "1e20", "-o", &path("f")], &["at most"]);
    refused(
        &["sequence", "--track", &near, "--frames", "100..200", "-o", &path("f")],
        &["--frames 100..200", "31 frames"],
    );
    // Track CSVs: what the JSON refuses, the CSV refuses too.
    let negative = write("neg.csv", "time,f1\n-0.5,0\n0,1\n");
    refused(&["sequence", "--track", &negative, "-o", &path("f")], &["neg.csv:2", "negative"]);
    let twice = write("twice.csv", "time,f1,f1\n0,0,1\n");
    refused(&["sequence", "--track", &twice, "-o", &path("f")], &["twice.csv:1", "`f1` appears twice"]);
    // A WAV with no samples cannot set a sequence's length.
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    hound::WavWriter::create(dir.path().join("empty.wav"), spec).unwrap().finalize().unwrap();
    refused(
        &["sequence", "--track", &near, "--audio", &path("empty.wav"), "-o", &path("f")],
        &["empty.wav", "no samples"],
    );
    // A guide given twice.
    let input = synth_file(dir.path(), "s.csv", "300");
    refused(&["fit", &input, "--guide", "E7.z,E7.z"], &["given twice", "E7.z"]);
    refused(&["fit", &input, "--jaw", "E7", "--markers", "E7,C5,C5"], &["--markers", "C5 is given twice"]);
    // A shape with a coordinate that is not a number.
    let shape = write("nan.obj", "v 0 0 0\nv nan 1 0\n");
    let error = facefactor::rig::read_obj_positions(Path::new(&shape)).unwrap_err().to_string();
    assert!(error.contains("nan.obj:2") && error.contains("finite"), "{error}");
    assert!(!dir.path().join("x.png").exists() && !dir.path().join("f").exists(), "nothing written");
}

#[test]
fn readers_and_writers_say_what_is_wrong_in_words() {
    let dir = tempdir();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let input = synth_file(dir.path(), "s.csv", "300");
    // A folder that does not exist is named, not the temporary file inside it.
    refused(&["fit", &input, "--jaw", "E7", "-o", &path("no/such/m.json")], &["the folder", "does not exist"]);
    let out = facefactor(&["fit", &input, "--jaw", "E7", "-o", &path("no/such/m.json")]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("such/.tmp"));
    // A CSV with a header and no rows.
    std::fs::write(dir.path().join("header.csv"), "frame,time,A_x,A_y,A_z\n").unwrap();
    refused(&["fit", &path("header.csv")], &["header.csv", "no data rows"]);
    // A C3D whose header and POINT:RATE disagree.
    let c3d = dir.path().join("rates.c3d");
    let take = facefactor::mocap::read(Path::new(&input), &Default::default()).unwrap().markers;
    facefactor::mocap::write_c3d(&c3d, &take, &Default::default()).unwrap();
    let mut bytes = std::fs::read(&c3d).unwrap();
    bytes[20..24].copy_from_slice(&50f32.to_le_bytes());
    std::fs::write(&c3d, bytes).unwrap();
    refused(&["fit", &path("rates.c3d")], &["frame rate 50 Hz", "POINT:RATE 120 Hz", "disagree"]);
}

#[test]
fn the_default_anti_aliasing_is_fxaa_on_a_cpu_renderer_and_msaa_on_a_gpu() {
    let dir = tempdir();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let render = |name: &str, aa: &[&str]| {
        let mut args = vec!["render", "--set", "f1=-2", "--size", "160x120", "-o"];
        let out = path(name);
        args.push(&out);
        args.extend_from_slice(aa);
        ok(&args);
        image::open(&out).unwrap().to_rgba8()
    };
    let cpu = facefactor::gpu::Gpu::preferred_is_cpu().unwrap();
    let chosen: &[&str] = if cpu { &["--msaa", "1", "--fxaa"] } else { &["--msaa", "4"] };
    let other: &[&str] = if cpu { &["--msaa", "4"] } else { &["--msaa", "1", "--fxaa"] };
    let default = render("default.png", &[]);
    assert!(default == render("chosen.png", chosen), "the default render is {chosen:?}");
    assert!(default != render("other.png", other), "{other:?} draws differently");
    // A sequence records what it used.
    let track = path("keys.json");
    std::fs::write(&track, r#"{"keys": [{"time": 0, "values": {"f1": 1}}, {"time": 0.1, "values": {"f1": -1}}]}"#)
        .unwrap();
    let frames = path("frames");
    ok(&["sequence", "--track", &track, "--size", "64x48", "-o", &frames]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("frames/manifest.json")).unwrap()).unwrap();
    let (msaa, fxaa) = if cpu { (1, true) } else { (4, false) };
    assert_eq!((manifest["msaa"].as_u64(), manifest["fxaa"].as_bool()), (Some(msaa), Some(fxaa)));
}
