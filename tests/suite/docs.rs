//! The documentation's commands, run as written. Every `sh` block of the README and of each guide
//! page runs, in the page's order and in one shell (a variable set in one block holds in the
//! next), in a scratch folder laid out as a fresh clone after the two set-up commands: the
//! repository's `assets` and `scripts`, `../shared/data` beside it, and the built `facefactor`
//! first on PATH. Each page starts from nothing, so a reader can begin at any page. A fence
//! `sh no_run` is shown and not run (a window, a cluster, a campaign of minutes, the set-up and
//! test commands themselves); a `text output` fence after a block lists lines that the block's
//! output must hold, in order (`...` skips lines), so the numbers the text prints are the ones the
//! commands print; a fence `LANG file=PATH` is a file the text shows whole, written there for
//! the commands (and equal to the committed file where there is one).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::tempdir;

/// One fenced block: where it starts (1-based line of its fence), its info string and its text.
#[derive(Debug)]
struct Block {
    line: usize,
    info: String,
    text: String,
}

fn blocks(markdown: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in markdown.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => {
                open = Some(Block { line: i + 1, info: info.trim().to_string(), text: String::new() })
            }
            (Some(_), Some(rest)) if rest.trim().is_empty() => out.extend(open.take()),
            (Some(block), _) => {
                block.text.push_str(line);
                block.text.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "a fence is never closed");
    out
}

/// The pages whose commands run, relative to the repository: the README and every guide page.
fn pages() -> Vec<PathBuf> {
    let root = repo();
    let mut pages = vec![PathBuf::from("README.md"), PathBuf::from("docs/validation.md")];
    let mut guide: Vec<PathBuf> = std::fs::read_dir(root.join("docs/guide"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| p.strip_prefix(&root).unwrap().to_path_buf())
        .collect();
    guide.sort();
    pages.extend(guide);
    pages
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// What a page's run found: blocks run and shown only.
struct Ran {
    run: usize,
    shown: usize,
}

/// Runs one page's blocks and checks their outputs; panics naming the page, the block's line and
/// its output where one fails.
fn run_page(page: &Path) -> Ran {
    let root = repo();
    let markdown = std::fs::read_to_string(root.join(page)).unwrap();
    let blocks = blocks(&markdown);
    let scratch = tempdir();
    let clone = scratch.path().join("facefactor");
    let bin = scratch.path().join("bin");
    std::fs::create_dir_all(&clone).unwrap();
    std::fs::create_dir_all(&bin).unwrap();
    for dir in ["assets", "scripts"] {
        std::os::unix::fs::symlink(root.join(dir), clone.join(dir)).unwrap();
    }
    // The example files, copied: a page's `file=` block writes there.
    std::fs::create_dir_all(clone.join("docs/examples")).unwrap();
    for entry in std::fs::read_dir(root.join("docs/examples")).unwrap() {
        let entry = entry.unwrap().path();
        std::fs::copy(&entry, clone.join("docs/examples").join(entry.file_name().unwrap())).unwrap();
    }
    std::os::unix::fs::symlink(root.join("../shared"), scratch.path().join("shared")).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_facefactor"), bin.join("facefactor")).unwrap();
    let outputs = scratch.path().join("outputs");
    std::fs::create_dir_all(&outputs).unwrap();

    // One script: each block's output to its own file, the block being run noted before it starts.
    let mut script = String::from("set -euo pipefail\nexec 3>&1 4>&2\n");
    let mut run = Vec::new();
    let mut shown = 0;
    for (i, block) in blocks.iter().enumerate() {
        let words: Vec<&str> = block.info.split_whitespace().collect();
        match words.as_slice() {
            ["sh"] => {
                let out = outputs.join(format!("{i}.txt"));
                writeln!(script, "echo {} > {}", block.line, outputs.join("current").display()).unwrap();
                writeln!(script, "exec >{} 2>&1", out.display()).unwrap();
                writeln!(script, "SECONDS=0").unwrap();
                script.push_str(&block.text);
                writeln!(script, "exec 1>&3 2>&4").unwrap();
                writeln!(script, "echo \"{}:{}: $SECONDS s\" >&2", page.display(), block.line).unwrap();
                run.push(i);
            }
            ["sh", "no_run"] => shown += 1,
            [_, file] if file.starts_with("file=") => {
                // A file the text shows whole, in the scratch clone for the commands that read it
                // (equal to the committed one: `every_page_is_run_and_every_shell_block_is_tagged`).
                let path = &file["file=".len()..];
                let to = clone.join(path);
                std::fs::create_dir_all(to.parent().unwrap()).unwrap();
                std::fs::write(to, &block.text).unwrap();
            }
            ["sh", ..] => {
                panic!("{}:{}: unknown fence `{}` (`sh` or `sh no_run`)", page.display(), block.line, block.info)
            }
            _ => {}
        }
    }
    writeln!(script, "echo done > {}", outputs.join("current").display()).unwrap();
    if run.is_empty() {
        return Ran { run: 0, shown };
    }
    let status = Command::new("timeout")
        .args(["1200", "bash", "-c", &script])
        .current_dir(&clone)
        .env("PATH", format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default()))
        .status()
        .expect("bash runs");
    let current = std::fs::read_to_string(outputs.join("current")).unwrap_or_default();
    if !status.success() {
        let line: usize = current.trim().parse().unwrap_or(0);
        let i = blocks.iter().position(|b| b.line == line).unwrap_or(0);
        let output = std::fs::read_to_string(outputs.join(format!("{i}.txt"))).unwrap_or_default();
        panic!(
            "{}:{line}: the block failed ({status}):\n{}\n--- its output:\n{output}",
            page.display(),
            blocks[i].text
        );
    }
    // Each `text output` block after a run block: its lines in the run block's output, in order.
    for &i in &run {
        let next = blocks.get(i + 1);
        let Some(expected) = next.filter(|b| b.info.split_whitespace().eq(["text", "output"])) else { continue };
        let printed = std::fs::read_to_string(outputs.join(format!("{i}.txt"))).unwrap();
        let printed: Vec<String> = printed.lines().map(squeeze).collect();
        let mut at = 0;
        for want in expected.text.lines().map(squeeze).filter(|l| !l.is_empty() && l != "...") {
            match printed[at..].iter().position(|l| *l == want) {
                Some(p) => at += p + 1,
                None => panic!(
                    "{}:{}: the block printed no line `{want}` (after its line {at}); it printed:\n{}",
                    page.display(),
                    expected.line,
                    printed.join("\n")
                ),
            }
        }
    }
    Ran { run: run.len(), shown }
}

/// A line with its runs of spaces made one, for output compared as the text shows it.
fn squeeze(line: &str) -> String {
    line.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn check(page: &str) {
    if crate::util::hprc_dir().is_none() || crate::util::ict_dir().is_none() {
        return;
    }
    let ran = run_page(Path::new(page));
    eprintln!("{page}: {} blocks run, {} shown only", ran.run, ran.shown);
}

#[test]
fn the_fence_reader_finds_blocks_and_their_info() {
    let md = "text\n```sh\na\nb\n```\n\n```text output\nx\n```\n```sh no_run\nc\n```\n";
    let b = blocks(md);
    assert_eq!(b.len(), 3);
    assert_eq!((b[0].line, b[0].info.as_str(), b[0].text.as_str()), (2, "sh", "a\nb\n"));
    assert_eq!((b[1].info.as_str(), b[1].text.as_str()), ("text output", "x\n"));
    assert_eq!((b[2].line, b[2].info.as_str()), (10, "sh no_run"));
}

/// Every page is run by one of the tests below, every page's command blocks say whether they
/// run, and every file a page shows whole that is committed is shown as it is: a new page, an
/// untagged shell block or an example file edited on one side cannot slip past.
#[test]
fn every_page_is_run_and_every_shell_block_is_tagged() {
    let tested = [
        "README.md",
        "docs/validation.md",
        "docs/guide/export.md",
        "docs/guide/face.md",
        "docs/guide/files.md",
        "docs/guide/recordings.md",
        "docs/guide/sequences.md",
        "docs/guide/setup.md",
        "docs/guide/speech.md",
        "docs/guide/stimuli.md",
        "docs/guide/testing.md",
        "docs/guide/viewer.md",
    ];
    let pages: Vec<String> = pages().iter().map(|p| p.display().to_string()).collect();
    assert_eq!(pages, tested, "a page without its test below");
    let (mut run, mut shown) = (0, 0);
    for page in &pages {
        for block in blocks(&std::fs::read_to_string(repo().join(page)).unwrap()) {
            let first = block.info.split_whitespace().next().unwrap_or("");
            assert!(
                !["bash", "shell", "console", "zsh"].contains(&first),
                "{page}:{}: a shell block fenced `{}`: fence it `sh` (run) or `sh no_run`",
                block.line,
                block.info
            );
            if let Some(path) = block.info.split_whitespace().nth(1).and_then(|w| w.strip_prefix("file="))
                && let Ok(committed) = std::fs::read_to_string(repo().join(path))
            {
                assert_eq!(block.text, committed, "{page}:{}: the text shows {path} other than it is", block.line);
            }
            match block.info.as_str() {
                "sh" => run += 1,
                "sh no_run" => shown += 1,
                _ => {}
            }
        }
    }
    eprintln!("{} pages: {run} blocks run, {shown} shown only", pages.len());
    assert!(run > shown, "most blocks run: {run} run, {shown} shown only");
}

// The pages' runs take about 8 minutes together on a 2-core machine (lavapipe renders every
// sequence and stimulus set they make), so `cargo test` leaves them to `.ci/run`, which runs them
// with `cargo test docs:: -- --ignored`.

#[test]
#[ignore = "runs the README's commands (minutes); .ci/run runs it"]
fn readme_commands_run_as_written() {
    check("README.md");
}

#[test]
#[ignore = "runs the validation page's commands; .ci/run runs it"]
fn validation_commands_run_as_written() {
    check("docs/validation.md");
}

#[test]
#[ignore = "runs the export guide's commands (minutes); .ci/run runs it"]
fn export_guide_commands_run_as_written() {
    check("docs/guide/export.md");
}

#[test]
#[ignore = "runs the face guide's commands (minutes); .ci/run runs it"]
fn face_guide_commands_run_as_written() {
    check("docs/guide/face.md");
}

#[test]
#[ignore = "runs the files guide's commands (minutes); .ci/run runs it"]
fn files_guide_commands_run_as_written() {
    check("docs/guide/files.md");
}

#[test]
#[ignore = "runs the recordings guide's commands (minutes); .ci/run runs it"]
fn recordings_guide_commands_run_as_written() {
    check("docs/guide/recordings.md");
}

#[test]
#[ignore = "runs the sequences guide's commands (minutes); .ci/run runs it"]
fn sequences_guide_commands_run_as_written() {
    check("docs/guide/sequences.md");
}

#[test]
#[ignore = "runs the setup guide's commands (minutes); .ci/run runs it"]
fn setup_guide_commands_run_as_written() {
    check("docs/guide/setup.md");
}

#[test]
#[ignore = "runs the speech guide's commands (minutes); .ci/run runs it"]
fn speech_guide_commands_run_as_written() {
    check("docs/guide/speech.md");
}

#[test]
#[ignore = "runs the stimuli guide's commands (minutes); .ci/run runs it"]
fn stimuli_guide_commands_run_as_written() {
    check("docs/guide/stimuli.md");
}

#[test]
#[ignore = "runs the testing guide's commands (minutes); .ci/run runs it"]
fn testing_guide_commands_run_as_written() {
    check("docs/guide/testing.md");
}

#[test]
#[ignore = "runs the viewer guide's commands (minutes); .ci/run runs it"]
fn viewer_guide_commands_run_as_written() {
    check("docs/guide/viewer.md");
}
