//! Full disks and unwritable folders: each command that writes fails with an error naming the
//! path and the cause, a non-zero exit, and nothing half-written under a final name. The output
//! folder is a tmpfs of a few kilobytes (or a read-only one) in a private mount namespace
//! (`unshare -rm`), so the disk really is full; where namespaces are not allowed, `ulimit -f`
//! stands in for the full disk (a write beyond it fails with EFBIG) and `setpriv` as nobody (or
//! plain permissions, when not root) for the unwritable folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::util::{SPEAKER_FIT, ok, strings, tempdir, write_wav};

/// How the output folder is made hostile.
#[derive(Clone, Copy, Debug)]
enum Hostile {
    /// At most this many KiB can be written into it.
    Full(usize),
    ReadOnly,
}

/// How a hostile folder can be made on this machine, probed once.
#[derive(Clone, Copy, Debug)]
enum Sandbox {
    /// `unshare -rm` works: a real tmpfs, full or read-only.
    Namespace,
    /// `ulimit -f` for the full disk; permissions (as nobody, when root) for the read-only folder.
    Limits { root: bool },
}

impl Sandbox {
    fn probe() -> Sandbox {
        let works = |cmd: &mut Command| cmd.output().is_ok_and(|o| o.status.success());
        if works(Command::new("unshare").args(["-rm", "true"])) {
            Sandbox::Namespace
        } else {
            let root =
                Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
            Sandbox::Limits { root }
        }
    }
}

/// Runs facefactor on `args` with `out` made hostile; afterwards `out`'s contents (temporaries
/// included) are in the returned folder, copied before the namespace went away.
fn run_hostile(sandbox: Sandbox, out: &Path, hostile: Hostile, args: &[String]) -> (Output, PathBuf) {
    let snapshot = out.with_extension("after");
    std::fs::create_dir_all(out).unwrap();
    std::fs::create_dir_all(&snapshot).unwrap();
    let bin = env!("CARGO_BIN_EXE_facefactor");
    let script = match sandbox {
        Sandbox::Namespace => {
            let mount = match hostile {
                Hostile::Full(kib) => format!("mount -t tmpfs -o size={kib}k none \"$1\""),
                Hostile::ReadOnly => "mount -t tmpfs -o ro none \"$1\"".to_string(),
            };
            format!("{mount} || exit 90; out=$1 snap=$2; shift 2; \"$@\"; rc=$?; cp -a \"$out\"/. \"$snap\"/; exit $rc")
        }
        Sandbox::Limits { root } => {
            let (limit, drop) = match hostile {
                Hostile::Full(kib) => (format!("trap '' XFSZ; ulimit -f {}; ", kib * 2), ""),
                Hostile::ReadOnly if root => {
                    ("chmod 755 \"$1\"; ".to_string(), "setpriv --reuid=65534 --regid=65534 --clear-groups ")
                }
                Hostile::ReadOnly => ("chmod 555 \"$1\"; ".to_string(), ""),
            };
            format!("{limit}out=$1 snap=$2; shift 2; {drop}\"$@\"; rc=$?; cp -a \"$out\"/. \"$snap\"/; exit $rc")
        }
    };
    let output = Command::new("sh")
        .args(["-c", &script, "sh"])
        .arg(out)
        .arg(&snapshot)
        .arg(bin)
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .unwrap();
    assert_ne!(output.status.code(), Some(90), "could not mount a tmpfs: {}", String::from_utf8_lossy(&output.stderr));
    (output, snapshot)
}

/// The command failed, said why and where, and left only whole files under final names.
fn failed_cleanly(
    what: &str,
    output: &Output,
    snapshot: &Path,
    out: &Path,
    cause: &[&str],
    whole: impl Fn(&Path) -> bool,
) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{what}: exit 0 on a hostile folder");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert!(cause.iter().any(|c| stderr.contains(c)), "{what}: the cause is not named: {stderr}");
    assert!(stderr.contains(&*out.to_string_lossy()), "{what}: the path is not named: {stderr}");
    let temporary = |prefix: &str| out.join(prefix).to_string_lossy().into_owned();
    assert!(
        !stderr.contains(&temporary(".tmp")) && !stderr.contains(&temporary(".facefactor-")),
        "{what}: names a temporary: {stderr}"
    );
    for entry in std::fs::read_dir(snapshot).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "{what}: a temporary {name} was left behind");
        assert!(whole(&path), "{what}: {name} is half-written");
    }
}

const FULL: [&str; 2] = ["No space left on device", "File too large"];
const READ_ONLY: [&str; 2] = ["Read-only file system", "Permission denied"];

#[test]
fn commands_on_a_full_or_read_only_folder_fail_cleanly_naming_the_path() {
    let sandbox = Sandbox::probe();
    let dir = tempdir();
    let p = |name: &str| dir.path().join(name).display().to_string();
    ok(&["synth", "--frames", "2400", "-o", &p("rec.c3d")]);
    let model = p("model.json");
    ok(&[["fit", p("rec.c3d").as_str(), "-o", model.as_str()].as_slice(), &SPEAKER_FIT].concat());
    ok(&["synth", "--speech", "2", "-o", &p("takes")]);
    let take = |i: usize| {
        format!("{},{},{}", p("model.json"), p(&format!("takes/take0{i}.c3d")), p(&format!("takes/take0{i}.TextGrid")))
    };
    write_wav(&dir.path().join("audio.wav"), 1.0);
    std::fs::write(
        dir.path().join("track.json"),
        r#"{"keys": [{"time": 0, "values": {"f1": 0}}, {"time": 1, "values": {"f1": -2}}]}"#,
    )
    .unwrap();

    let json_whole = |path: &Path| serde_json::from_slice::<serde_json::Value>(&std::fs::read(path).unwrap()).is_ok();
    let png_whole = |path: &Path| path.extension().is_none_or(|e| e != "png") || image::open(path).is_ok();
    let any = |_: &Path| false; // a single-file command leaves nothing at all
    let sequence_whole = |path: &Path| {
        if path.is_dir() {
            std::fs::read_dir(path).unwrap().all(|e| {
                let f = e.unwrap().path();
                let n = f.file_name().unwrap().to_string_lossy().into_owned();
                !n.starts_with('.') && (if n.ends_with(".json") { json_whole(&f) } else { png_whole(&f) })
            })
        } else {
            false
        }
    };
    type Whole<'a> = &'a dyn Fn(&Path) -> bool;
    // (command, its output inside the hostile folder, KiB that fit, how a left file is checked)
    let cases: Vec<(&str, Vec<String>, usize, Whole)> = vec![
        ("synth", strings(&["synth", "--frames", "2400", "-o", "OUT/rec.c3d"]), 64, &any),
        (
            "fit",
            strings(&["fit", &p("rec.c3d"), "--reference", "A1,A2,A3,A4,A5,B5", "--jaw", "E7", "-o", "OUT/model.json"]),
            16,
            &any,
        ),
        (
            "learn-speech",
            strings(&["learn-speech", "--take", &take(1), "--take", &take(2), "-o", "OUT/speech.json"]),
            16,
            &any,
        ),
        (
            "speak",
            strings(&[
                "speak",
                "--labels",
                &p("takes/take01.TextGrid"),
                "--markers",
                "OUT/markers.csv",
                "-o",
                "OUT/track.csv",
            ]),
            8,
            &any,
        ),
        (
            "render",
            strings(&["render", &p("model.json"), "--shot", "face", "--size", "640x480", "-o", "OUT/face.png"]),
            64,
            &any,
        ),
        ("export", strings(&["export", &p("model.json"), "-o", "OUT/face.glb"]), 512, &any),
        (
            "sequence",
            strings(&[
                "sequence",
                &p("model.json"),
                "--track",
                &p("track.json"),
                "--fps",
                "24",
                "--size",
                "96x72",
                "--audio",
                &p("audio.wav"),
                "--video",
                "OUT/face.mp4",
                "-o",
                "OUT/frames",
            ]),
            40,
            &sequence_whole,
        ),
    ];
    for (name, args, kib, whole) in cases {
        for hostile in [Hostile::Full(kib), Hostile::ReadOnly] {
            let out = dir.path().join(format!("{name}-{hostile:?}").replace(['(', ')'], ""));
            let args: Vec<String> = args.iter().map(|a| a.replace("OUT", &out.display().to_string())).collect();
            let (output, snapshot) = run_hostile(sandbox, &out, hostile, &args);
            let cause: &[&str] = if matches!(hostile, Hostile::Full(_)) { &FULL } else { &READ_ONLY };
            failed_cleanly(&format!("{name} on {hostile:?}"), &output, &snapshot, &out, cause, whole);
        }
    }
}
