//! A user's files are never destroyed: an output that is an input (however spelled) or another
//! output is refused before any work; devices, FIFOs, standard output and links are written
//! through, never replaced; folders holding a user's files are not written over. One test per
//! finding of the hostile-user review (issue 33, part 1).

use std::path::{Path, PathBuf};

use crate::util::{facefactor, ok, tempdir, write_wav};

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A small labelled utterance the built-in speaker says.
fn labels(dir: &Path) -> PathBuf {
    let path = dir.join("utt.csv");
    std::fs::write(&path, "start,end,label\n0,0.1,sil\n0.1,0.2,M\n0.2,0.45,AA1\n0.45,0.5,sp\n").unwrap();
    path
}

/// Runs a command that must be refused: it fails, names what it says, and leaves every file of
/// `kept` byte for byte as it was.
fn refused(args: &[&str], says: &[&str], kept: &[&Path]) {
    let before: Vec<Vec<u8>> = kept.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let out = facefactor(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "facefactor {args:?} should be refused");
    for word in says {
        assert!(err.contains(word), "facefactor {args:?}: the error should say `{word}`:\n{err}");
    }
    for (p, b) in kept.iter().zip(&before) {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
}

#[test]
fn an_output_that_is_an_input_is_refused_however_spelled() {
    let dir = tempdir();
    let d = dir.path();
    let rec = d.join("rec.c3d");
    ok(&["synth", "-o", &s(&rec), "--frames", "300", "--seed", "2"]);
    // fit rec.c3d -o rec.c3d, and spelled another way.
    refused(&["fit", &s(&rec), "-o", &s(&rec)], &["--output", "is the input", "rec.c3d"], &[&rec]);
    let other_spelling = d.join(".").join("sub/..").join("rec.c3d");
    std::fs::create_dir(d.join("sub")).unwrap();
    refused(&["fit", &s(&rec), "-o", &s(&other_spelling)], &["is the input"], &[&rec]);

    // scores M rec.csv -o rec.csv
    let csv = d.join("rec.csv");
    ok(&["synth", "-o", &s(&csv), "--frames", "300", "--seed", "2"]);
    refused(&["scores", &s(&csv), &s(&csv), "-o", &s(&csv)], &["--output", "is the input"], &[&csv]);

    // speak --labels X -o X; speak --audio a.wav -o a.wav (through a link to it)
    let labels = labels(d);
    refused(&["speak", "--labels", &s(&labels), "-o", &s(&labels)], &["--output", "--labels"], &[&labels]);
    let wav = d.join("a.wav");
    write_wav(&wav, 0.5);
    let link = d.join("track.csv");
    std::os::unix::fs::symlink(&wav, &link).unwrap();
    refused(
        &["speak", "--labels", &s(&labels), "--audio", &s(&wav), "-o", &s(&link)],
        &["--output", "--audio"],
        &[&wav],
    );

    // sequence --audio v.wav --video v.wav
    refused(
        &["sequence", "--labels", &s(&labels), "--audio", &s(&wav), "--video", &s(&wav), "-o", &s(&d.join("f"))],
        &["--video", "--audio"],
        &[&wav],
    );
    assert!(!d.join("f").exists(), "refused before any work: no frame folder");

    // learn-speech --take f.json,… -o f.json
    let model = d.join("f.json");
    std::fs::write(&model, "{}").unwrap();
    let take = format!("{},{},{}", s(&model), s(&rec), s(&labels));
    refused(&["learn-speech", "--take", &take, "-o", &s(&model)], &["--output", "--take"], &[&model]);
}

#[test]
fn two_outputs_on_one_path_are_refused() {
    let dir = tempdir();
    let labels = labels(dir.path());
    let out = dir.path().join("x.csv");
    let out_other = dir.path().join("sub/../x.csv");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    refused(
        &["speak", "--labels", &s(&labels), "--markers", &s(&out), "-o", &s(&out_other)],
        &["--markers", "--output", "one file"],
        &[],
    );
    assert!(!out.exists());
}

#[test]
fn an_output_named_for_another_format_is_refused() {
    let dir = tempdir();
    let labels = labels(dir.path());
    let wav = dir.path().join("x.wav");
    refused(&["speak", "--labels", &s(&labels), "-o", &s(&wav)], &["WAV", "writes CSV"], &[]);
    assert!(!wav.exists());
}

#[test]
fn a_missing_output_folder_is_reported_before_any_work() {
    let dir = tempdir();
    let labels = labels(dir.path());
    let out = dir.path().join("nowhere/t.csv");
    refused(&["speak", "--labels", &s(&labels), "-o", &s(&out)], &["nowhere", "does not exist"], &[]);
    let video = dir.path().join("nowhere/v.mp4");
    let frames = dir.path().join("frames");
    refused(&["sequence", "--labels", &s(&labels), "--video", &s(&video), "-o", &s(&frames)], &["nowhere"], &[]);
    assert!(!frames.exists(), "refused before the frames");
}

#[test]
fn standard_output_and_dash_are_written_through() {
    let dir = tempdir();
    let labels = labels(dir.path());
    for target in ["-", "/dev/stdout"] {
        let out = ok(&["speak", "--labels", &s(&labels), "-o", target]);
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.starts_with("frame,time,f1"), "-o {target} prints the track:\n{text}");
        assert!(text.lines().count() > 40, "{text}");
    }
}

#[test]
fn a_device_is_written_through_and_stays_a_device() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempdir();
    let labels = labels(dir.path());
    // /dev/full refuses every byte: an error, and the device is still a device (the old atomic
    // rename left it a CSV file when run as root).
    let out = facefactor(&["speak", "--labels", &s(&labels), "-o", "/dev/full"]);
    assert!(!out.status.success(), "writing to /dev/full cannot succeed");
    assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device());
    ok(&["speak", "--labels", &s(&labels), "-o", "/dev/null"]);
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
}

#[test]
fn a_fifo_is_written_through() {
    use std::io::Read;
    let dir = tempdir();
    let labels = labels(dir.path());
    let fifo = dir.path().join("pipe");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut text = String::new();
            std::fs::File::open(fifo).unwrap().read_to_string(&mut text).unwrap();
            text
        })
    };
    ok(&["speak", "--labels", &s(&labels), "-o", &s(&fifo)]);
    let text = reader.join().unwrap();
    assert!(text.starts_with("frame,time,f1"), "{text}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "still a FIFO");
}

#[test]
fn a_link_keeps_pointing_at_its_target_which_is_replaced() {
    let dir = tempdir();
    let labels = labels(dir.path());
    std::fs::create_dir(dir.path().join("real")).unwrap();
    let target = dir.path().join("real/track.csv");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("track.csv");
    std::os::unix::fs::symlink("real/track.csv", &link).unwrap();
    ok(&["speak", "--labels", &s(&labels), "-o", &s(&link)]);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link is kept");
    let text = std::fs::read_to_string(&target).unwrap();
    assert!(text.starts_with("frame,time,f1"), "the target holds the new track: {text}");
    // A dangling link: the file it names is made.
    std::fs::remove_file(&target).unwrap();
    ok(&["speak", "--labels", &s(&labels), "-o", &s(&link)]);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(target.is_file());
}

#[test]
fn export_html_does_not_write_over_a_users_page() {
    let dir = tempdir();
    let web = dir.path().join("web");
    std::fs::create_dir(&web).unwrap();
    let index = web.join("index.html");
    std::fs::write(&index, "<p>my own page</p>").unwrap();
    refused(&["export", "--html", &s(&web)], &["index.html", "--force"], &[&index]);
    assert!(!web.join("face.glb").exists(), "refused before writing anything");
    // With --force it is replaced; after that the folder is facefactor's, and a rerun needs no --force.
    ok(&["export", "--html", &s(&web), "--force", "--occlusion", "false"]);
    assert!(std::fs::read_to_string(&index).unwrap().contains("three"));
    ok(&["export", "--html", &s(&web), "--occlusion", "false"]);
    // A file the user edits afterwards is theirs again.
    std::fs::write(&index, "<p>edited</p>").unwrap();
    refused(&["export", "--html", &s(&web), "--occlusion", "false"], &["index.html"], &[&index]);
}

#[test]
fn a_foreign_frame_in_a_folder_without_a_manifest_is_not_taken_as_frame_zero() {
    let dir = tempdir();
    let labels = labels(dir.path());
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let foreign = frames.join("frame_000000.png");
    std::fs::write(&foreign, b"not ours").unwrap();
    refused(
        &["sequence", "--labels", &s(&labels), "--size", "64x36", "-o", &s(&frames)],
        &["did not write", "frame_000000.png", "--force"],
        &[&foreign],
    );
    assert!(!frames.join("manifest.json").exists());
}
