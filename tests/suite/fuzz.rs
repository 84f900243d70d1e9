//! The fuzzer's saved corpus (`fuzz/corpus/TARGET`, written by `scripts/fuzz`) and every crash it
//! found (`fuzz/crashes/TARGET`) replayed through the same entry point as the AFL++ harness: CI's
//! short regression run of each target.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use facefactor::fuzzing::{Target, run};

use crate::util::tempdir;

/// A debug build is slower than the harness's release build, whose limit is 1 s.
const HANG: Duration = Duration::from_secs(10);

fn inputs(folder: &str, target: Target) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join(folder).join(target.name());
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries.map(|e| e.expect("a corpus entry").path()).filter(|p| p.is_file()).collect(),
        Err(_) => vec![],
    };
    files.sort();
    files
}

/// Runs one input; returns whether it was accepted, or a message naming the file.
fn replay(target: Target, path: &Path, scratch: &Path) -> Result<bool, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let start = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| run(target, &data, scratch)));
    let took = start.elapsed();
    match outcome {
        Ok(Ok(accepted)) if took < HANG => Ok(accepted),
        Ok(Ok(_)) => Err(format!("{}: took {took:?}", path.display())),
        Ok(Err(e)) => Err(format!("{}: scratch file: {e}", path.display())),
        Err(_) => Err(format!("{}: panicked", path.display())),
    }
}

#[test]
fn every_target_replays_its_corpus_without_a_panic_or_hang_and_accepts_some_of_it() {
    let scratch = tempdir();
    let mut failures = vec![];
    for target in Target::ALL {
        let corpus = inputs("corpus", target);
        assert!(corpus.len() >= 5, "fuzz/corpus/{} holds {} inputs: run scripts/fuzz", target.name(), corpus.len());
        let mut accepted = 0;
        for path in &corpus {
            match replay(target, path, scratch.path()) {
                Ok(true) => accepted += 1,
                Ok(false) => {}
                Err(message) => failures.push(message),
            }
        }
        // A harness that refuses everything would fuzz only the first check of each reader.
        assert!(accepted > 0, "no input of fuzz/corpus/{} is accepted", target.name());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_crash_the_fuzzer_found_is_now_a_clean_error() {
    let scratch = tempdir();
    let failures: Vec<String> = Target::ALL
        .into_iter()
        .flat_map(|t| inputs("crashes", t).into_iter().map(move |p| (t, p)))
        .filter_map(|(t, p)| replay(t, &p, scratch.path()).err())
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
