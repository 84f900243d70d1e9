//! Stimulus sets: a design file made into a set of stimuli and its trial list, checked on the
//! written files: names and rows, the sound's level and SNR (measured, not taken from the code),
//! skipping what is made, kills and shares ending byte for byte as one uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::{facefactor, ok, start, tempdir};

/// A speech-like sound: harmonics of 120 Hz to 4 kHz falling at 6 dB per octave, their level
/// swinging at a syllable rate of 4 Hz, with silence at both ends (2 s at 16 kHz).
fn write_voice(path: &Path) {
    crate::util::write_wav_of(path, 2.0, |t| {
        let on = if (0.2..1.8).contains(&t) { 0.5 - 0.5 * (std::f64::consts::TAU * 4.0 * t).cos() } else { 0.0 };
        let voice: f64 = (1..=33).map(|k| (std::f64::consts::TAU * 120.0 * k as f64 * t).sin() / k as f64).sum();
        3000.0 * on * voice
    });
}

/// Phone labels for the voice: a short utterance the built-in speaker says.
const LABELS: &str = "start_s,end_s,label\n0.0,0.2,sp\n0.2,0.4,B\n0.4,0.7,AA\n0.7,0.9,M\n0.9,1.2,UW\n1.2,1.4,F\n1.4,1.8,IY\n1.8,2.0,sp\n";

/// A folder with the item's files and a design crossing `conditions` (TOML lines).
fn design(dir: &Path, conditions: &str) -> PathBuf {
    write_voice(&dir.join("voice.wav"));
    std::fs::write(dir.join("voice.csv"), LABELS).unwrap();
    let path = dir.join("design.toml");
    std::fs::write(
        &path,
        format!(
            "[[items]]\nname = \"bam\"\nlabels = \"voice.csv\"\naudio = \"voice.wav\"\n\n[conditions]\n{conditions}\n[render]\nsize = \"48x36\"\nfps = 12\n"
        ),
    )
    .unwrap();
    path
}

/// Every file under `dir` (but temporaries), by relative path.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            if path.is_dir() {
                stack.push(path);
            } else {
                let relative = path.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                files.push((relative, std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// A WAV's samples (16-bit) in ±1.
fn samples(path: &Path) -> Vec<f64> {
    let mut r = hound::WavReader::open(path).unwrap();
    r.samples::<i16>().map(|s| s.unwrap() as f64 / 32768.0).collect()
}

/// An MP4's sound, decoded by ffmpeg (16 kHz mono, as float).
fn mp4_sound(path: &Path) -> Vec<f64> {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(path)
        .args(["-f", "f32le", "-ac", "1", "-ar", "16000", "-"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out.stdout.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect()
}

fn rms_db(x: &[f64]) -> f64 {
    10.0 * (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).log10()
}

fn stderr(args: &[&str]) -> String {
    String::from_utf8_lossy(&ok(args).stderr).into_owned()
}

#[test]
fn a_set_is_made_with_its_trial_list_level_and_snr() {
    let dir = tempdir();
    let design = design(dir.path(), "av_offset_ms = [0, 150]\nmodality = [\"av\", \"v\", \"a\"]\nsnr_db = [inf, 0]\n");
    let set = dir.path().join("set");
    let (d, s) = (design.to_str().unwrap(), set.to_str().unwrap());
    stderr(&["stimuli", d, "-o", s]);

    let csv = std::fs::read_to_string(set.join("trials.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "id,item,av_offset_ms,modality,snr_db,file,frames,frame_count,duration_s,sha256");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12, "2 offsets × 3 modalities × 2 SNRs");
    assert_eq!(rows[0][0], "bam__av_offset_ms=0__modality=av__snr_db=inf");
    assert_eq!(rows[11][0], "bam__av_offset_ms=150__modality=a__snr_db=0");
    let trials: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(set.join("trials.json")).unwrap()).unwrap();
    assert_eq!(trials.as_array().unwrap().len(), 12);
    for row in &rows {
        let file = set.join(row[5]);
        let sha = facefactor::output::sha256_hex(&std::fs::read(&file).unwrap());
        assert_eq!(row[9], sha, "{}: the listed SHA-256 is the file's", row[0]);
        let duration: f64 = row[8].parse().unwrap();
        assert!((duration - 2.0).abs() < 1e-6, "{}: lasts {duration} s", row[0]);
        match row[3] {
            "a" => {
                assert!(row[5].ends_with("stimulus.wav") && row[6].is_empty() && row[7] == "0");
                let sound = samples(&file);
                assert!((rms_db(&sound) + 23.0).abs() < 0.5, "{}: {:.2} dB", row[0], rms_db(&sound));
            }
            modality => {
                assert!(row[5].ends_with("stimulus.mp4"), "{}", row[0]);
                assert_eq!(row[7], "24", "2 s at 12 fps");
                let frames = set.join(row[6]);
                assert!(frames.join("manifest.json").is_file() && frames.join("frame_000023.png").is_file());
                if modality == "av" {
                    // AAC keeps the level within its coding error.
                    let sound = mp4_sound(&file);
                    assert!((rms_db(&sound) + 23.0).abs() < 0.5, "{}: {:.2} dB", row[0], rms_db(&sound));
                }
            }
        }
    }
    // The mixed sound's speech-to-noise ratio, from the written files: the clean stimulus's part
    // of the mix (least squares), against the rest.
    let clean = samples(&set.join("bam__av_offset_ms=0__modality=a__snr_db=inf/stimulus.wav"));
    let mixed = samples(&set.join("bam__av_offset_ms=0__modality=a__snr_db=0/stimulus.wav"));
    let gain = mixed.iter().zip(&clean).map(|(m, c)| m * c).sum::<f64>() / clean.iter().map(|c| c * c).sum::<f64>();
    let speech: f64 = clean.iter().map(|c| (gain * c).powi(2)).sum();
    let noise: f64 = mixed.iter().zip(&clean).map(|(m, c)| (m - gain * c).powi(2)).sum();
    let snr = 10.0 * (speech / noise).log10();
    assert!(snr.abs() < 0.5, "asked 0 dB, measured {snr:.2} dB");
    // Silent video and the sound's offset: v stimuli share their frames with av ones, and the
    // sound of an `a` stimulus does not depend on the face's offset.
    assert_eq!(rows[0][6], rows[2][6]);
    assert_eq!(rows[4][9], rows[10][9]);

    // A rerun makes nothing; a changed level remakes only its cells and removes the old ones.
    let before = tree(&set);
    assert!(stderr(&["stimuli", d, "-o", s]).contains("(0 of them to make, 0 frames"));
    assert!(tree(&set) == before, "a rerun changed the set");
    let design2 = design.with_file_name("design.toml");
    let text = std::fs::read_to_string(&design2).unwrap().replace("[0, 150]", "[0, 300]");
    std::fs::write(&design2, text).unwrap();
    let log = stderr(&["stimuli", d, "-o", s]);
    assert!(log.contains("(6 of them to make, 24 frames"), "{log}");
    assert!(
        !set.join("bam__av_offset_ms=150__modality=a__snr_db=0").exists()
            && !set.join("frames/bam__av_offset_ms=150").exists()
    );
    let after = tree(&set);
    for (name, bytes) in &before {
        if name.contains("av_offset_ms=0") {
            assert!(after.iter().any(|(n, b)| n == name && b == bytes), "{name} was remade");
        }
    }
}

#[test]
fn levels_that_sequence_refuses_stop_the_set_before_it_starts() {
    let dir = tempdir();
    let set = dir.path().join("set");
    for (conditions, expected) in [
        ("colour = [\"red\"]\n", "design.toml:7: `colour`: `sequence` has no option --colour"),
        ("exaggerate = [\"loud\"]\n", "loud"),
        ("jaw = [\"open\"]\n", "`open` is not a level here: free or frozen"),
        ("view = [\"sideways\"]\n", "`sequence` refuses its options"),
        ("output = [\"x\"]\n", "set by each item or by the set itself"),
    ] {
        let design = design(dir.path(), conditions);
        let out = facefactor(&["stimuli", design.to_str().unwrap(), "-o", set.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && text.contains(expected), "{conditions}: {text}");
        assert!(!set.exists(), "{conditions}: the set folder was made");
    }
    // An item's own binding, and the set's too.
    let binding = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/default-face-hprc.json");
    let both = dir.path().join("both.toml");
    std::fs::write(
        &both,
        format!(
            "[[items]]\nname = \"bam\"\nlabels = \"voice.csv\"\naudio = \"voice.wav\"\nbinding = \"{}\"\n[render]\nbinding = \"{}\"\n",
            binding.display(),
            binding.display()
        ),
    )
    .unwrap();
    let out = facefactor(&["stimuli", both.to_str().unwrap(), "-o", set.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && text.contains("item `bam` gives its own binding"), "{text}");
    assert!(!set.exists());
    // An item's blink-free window is `sequence`'s --blink-free, refused as it refuses it.
    let windows = dir.path().join("windows.toml");
    std::fs::write(&windows, "[[items]]\nname = \"bam\"\nlabels = \"voice.csv\"\naudio = \"voice.wav\"\nblink_free = [\"0.2..0.6\", \"1.5..1.2\"]\n")
        .unwrap();
    let out = facefactor(&["stimuli", windows.to_str().unwrap(), "-o", set.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && text.contains("stimulus `bam`") && text.contains("1.5..1.2"), "{text}");
    assert!(!set.exists());
    // A folder of someone else's files is not a set's.
    std::fs::create_dir(&set).unwrap();
    std::fs::write(set.join("notes.txt"), "mine").unwrap();
    let design = design(dir.path(), "jaw = [\"free\"]\n");
    let out = facefactor(&["stimuli", design.to_str().unwrap(), "-o", set.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds files that facefactor did not write"));
    assert_eq!(std::fs::read_to_string(set.join("notes.txt")).unwrap(), "mine");
}

#[test]
fn killed_and_sharded_sets_end_as_one_uninterrupted_run() {
    let dir = tempdir();
    let design = design(dir.path(), "av_offset_ms = [0, 100, 200]\nmodality = [\"av\", \"a\"]\nsnr_db = [6]\n");
    let d = design.to_str().unwrap();
    let reference_dir = dir.path().join("reference");
    let started = std::time::Instant::now();
    ok(&["stimuli", d, "-o", reference_dir.to_str().unwrap()]);
    let full = started.elapsed();
    let reference = tree(&reference_dir);

    // Killed at moments spread over a run, then rerun: the same set, byte for byte.
    for i in 0..4 {
        let out = dir.path().join(format!("killed{i}"));
        let mut child = start(&["stimuli", d, "-o", out.to_str().unwrap()]);
        std::thread::sleep(full.mul_f64((i as f64 + 0.5) / 4.0));
        let _ = child.kill();
        child.wait().unwrap();
        ok(&["stimuli", d, "-o", out.to_str().unwrap()]);
        assert!(tree(&out) == reference, "killed after {:?}: the rerun differs", full.mul_f64((i as f64 + 0.5) / 4.0));
    }

    // Three shares at once into one folder: their lists partition the set, and the last to end
    // writes the trial list.
    let mut listed: Vec<String> = Vec::new();
    for k in 0..3 {
        let out = ok(&["stimuli", d, "--list", "--shard", &format!("{k}/3")]);
        listed.extend(String::from_utf8_lossy(&out.stdout).lines().map(String::from));
    }
    let all =
        String::from_utf8_lossy(&ok(&["stimuli", d, "--list"]).stdout).lines().map(String::from).collect::<Vec<_>>();
    listed.sort();
    let mut sorted = all.clone();
    sorted.sort();
    assert_eq!(listed, sorted, "the shares' lists partition the set");
    let shared = dir.path().join("shared");
    let s = shared.to_str().unwrap();
    let children: Vec<_> = (0..3).map(|k| start(&["stimuli", d, "-o", s, "--shard", &format!("{k}/3")])).collect();
    for child in children {
        let done = child.wait_with_output().unwrap();
        assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    }
    assert!(shared.join("trials.csv").is_file(), "the last share wrote the trial list");
    ok(&["stimuli", d, "-o", s, "--finish"]);
    assert!(tree(&shared) == reference, "the shares' set differs from one run");
}

/// Stops the one-node cluster of `scripts/slurm-local` however the test ends.
struct Cluster(PathBuf);

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-local"))
            .arg("stop")
            .arg(&self.0)
            .status();
    }
}

#[test]
fn a_slurm_job_array_makes_the_set_that_one_process_makes() {
    let dir = tempdir();
    let design = design(dir.path(), "av_offset_ms = [0, 150, 300]\nmodality = [\"av\", \"a\"]\n");
    let d = design.to_str().unwrap();
    let reference = dir.path().join("reference");
    ok(&["stimuli", d, "-o", reference.to_str().unwrap()]);
    let set = dir.path().join("set");
    let bin = env!("CARGO_BIN_EXE_facefactor");

    let cluster = dir.path().join("cluster");
    let started = Command::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-local"))
        .arg("start")
        .arg(&cluster)
        .output()
        .unwrap();
    if !started.status.success() {
        eprintln!(
            "Slurm cannot start here ({}): the four shares run as plain processes instead",
            String::from_utf8_lossy(&started.stderr).trim()
        );
        let shares: Vec<_> =
            (0..4).map(|k| start(&["stimuli", d, "-o", set.to_str().unwrap(), "--shard", &format!("{k}/4")])).collect();
        for share in shares {
            assert!(share.wait_with_output().unwrap().status.success());
        }
    } else {
        let _stop = Cluster(cluster.clone());
        let conf = String::from_utf8_lossy(&started.stdout).trim().to_string();
        // The guide's recipe (docs/guide/stimuli.md): one array task per share, each rendering its share into one folder.
        let job = dir.path().join("job.sh");
        std::fs::write(
            &job,
            format!("#!/bin/bash\nexec {bin} stimuli {d} -o {} --shard $SLURM_ARRAY_TASK_ID/4\n", set.display()),
        )
        .unwrap();
        let log = dir.path().join("task-%a.log");
        // A node that never takes the jobs must fail the test, not hang it.
        let out = Command::new("timeout")
            .args(["600", "sbatch", "--array=0-3", "--wait", "--parsable", "-o"])
            .arg(&log)
            .arg(&job)
            .env("SLURM_CONF", &conf)
            .env("XDG_RUNTIME_DIR", std::env::temp_dir())
            .output()
            .unwrap();
        let logs: String = (0..4)
            .map(|k| std::fs::read_to_string(dir.path().join(format!("task-{k}.log"))).unwrap_or_default())
            .collect();
        assert!(out.status.success(), "sbatch: {}\n{logs}", String::from_utf8_lossy(&out.stderr));
    }
    assert!(set.join("trials.csv").is_file(), "the last task wrote the trial list");
    assert!(tree(&set) == tree(&reference), "the job array's set differs from one process's");
}

#[test]
fn an_item_of_words_alone_is_said_by_its_voice() {
    let dir = tempdir();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let words = "Five fine vans fly over the valley";
    std::fs::write(
        p("design.toml"),
        format!(
            "[[items]]\nname = \"vans\"\ntext = \"{words}\"\nvoice = \"espeak\"\n\n[conditions]\nmodality = [\"av\", \"a\"]\n\n[render]\nsize = \"48x36\"\nfps = 12\n"
        ),
    )
    .unwrap();
    stderr(&["stimuli", &p("design.toml"), "-o", &p("set")]);
    // The voice on its own, said by `speak`: the stimuli's sound is it, levelled.
    ok(&["speak", "--text", words, "--voice", "espeak", "--audio-out", &p("alone.wav"), "-o", &p("alone.csv")]);
    let alone = samples(Path::new(&p("alone.wav")));
    let csv = std::fs::read_to_string(dir.path().join("set/trials.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "id,item,modality,file,frames,frame_count,duration_s,sha256");
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let rate = hound::WavReader::open(p("alone.wav")).unwrap().spec().sample_rate as f64;
    for row in &rows {
        let duration: f64 = row[6].parse().unwrap();
        assert!((duration - alone.len() as f64 / rate).abs() < 1e-3, "{}: lasts {duration} s", row[0]);
    }
    let heard = samples(&dir.path().join("set").join(rows[1][3]));
    assert_eq!(heard.len(), alone.len(), "the sound is the voice's, sample for sample");
    let gain = heard.iter().zip(&alone).map(|(h, a)| h * a).sum::<f64>() / alone.iter().map(|a| a * a).sum::<f64>();
    let rest: f64 = heard.iter().zip(&alone).map(|(h, a)| (h - gain * a).powi(2)).sum();
    let voice: f64 = alone.iter().map(|a| (gain * a).powi(2)).sum();
    assert!(10.0 * (voice / rest).log10() > 40.0, "the stimulus's sound is not the voice levelled");
    assert!((rms_db(&heard) + 23.0).abs() < 0.5, "levelled to the set's −23 dBFS: {:.2}", rms_db(&heard));
    // The voice says the same again: a rerun makes nothing.
    assert!(stderr(&["stimuli", &p("design.toml"), "-o", &p("set")]).contains("(0 of them to make, 0 frames"));
    // A voice makes the sound: it goes with words and without audio.
    write_voice(&dir.path().join("voice.wav"));
    for (extra, says) in [
        ("text = \"hello\"\nvoice = \"espeak\"\naudio = \"voice.wav\"\n", "give audio or voice, not both"),
        ("labels = \"voice.csv\"\naudio = \"voice.wav\"\nvoice = \"espeak\"\n", "a voice says words"),
    ] {
        std::fs::write(dir.path().join("voice.csv"), LABELS).unwrap();
        std::fs::write(p("bad.toml"), format!("[[items]]\nname = \"x\"\n{extra}")).unwrap();
        let out = facefactor(&["stimuli", &p("bad.toml"), "-o", &p("bad")]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("bad.toml:1: item `x`") && err.contains(says), "{err}");
    }
}
