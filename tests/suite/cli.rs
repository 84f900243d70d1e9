//! The command line as a user runs it: the JSON contract, report, scores and synth, and errors
//! that name the file and leave nothing half-written.

use std::path::Path;
use std::process::{Command, Output};

use crate::util::{hprc_dir, tempdir};

fn facefactor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facefactor")).args(args).output().expect("runs")
}

fn ok(args: &[&str]) -> Output {
    let out = facefactor(args);
    assert!(out.status.success(), "facefactor {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn synth_file(dir: &Path, name: &str, frames: &str) -> String {
    let path = dir.join(name).display().to_string();
    ok(&["synth", "-o", &path, "--frames", frames, "--seed", "5"]);
    path
}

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
    assert_eq!(lines.next().unwrap(), "frame,time,f1,f2,f3,f4,f5");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(rows.len() > 550 && rows.len() <= 600, "{} rows", rows.len());
    // Frame times follow the 120 Hz rate; scores are in σ units (f1 of a new take of the same speaker).
    assert!((rows[1][1] - rows[1][0] / 120.0).abs() < 1e-6);
    let f1: Vec<f64> = rows.iter().map(|r| r[2]).collect();
    let sd = (f1.iter().map(|v| v * v).sum::<f64>() / f1.len() as f64).sqrt();
    assert!(sd > 0.5 && sd < 2.0, "f1 spread {sd}");
}

#[test]
fn hprc_fit_from_the_command_line() {
    let Some(dir) = hprc_dir() else { return };
    let input = dir.join("M01_B01_S01_R01_N.ema.csv").display().to_string();
    let out = ok(&[
        "fit",
        &input,
        "--axes",
        "x=y,y=x,z=z",
        "--no-align",
        "--jaw",
        "JAW",
        "--markers",
        "UL,LL,ML,JAW,JAWL",
        "--json",
    ]);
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
