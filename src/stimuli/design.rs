//! The design file: items (what is said) crossed with conditions (how it is shown and heard), each
//! cell one stimulus with a name made from its item and levels.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A design file that cannot be used, with the line the problem is on where there is one.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map_or(String::new(), |l| format!(":{l}")))]
pub struct DesignError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

/// What an item says and how: phone labels with their audio, audio with its words, words alone
/// said by a voice, a track, or a recording scored with its model. Paths are relative to the
/// design file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Item {
    pub name: String,
    /// Phone labels said with `speech` (`sequence --labels`).
    pub labels: Option<PathBuf>,
    /// The item's sound: the stimulus lasts as long as it.
    pub audio: Option<PathBuf>,
    /// The words said in `audio`, aligned to it (`sequence --text`).
    pub text: Option<String>,
    /// A file holding the words said in `audio` (`sequence --transcript`).
    pub transcript: Option<PathBuf>,
    /// Words alone: the voice that says `text` or `transcript` and makes the item's sound,
    /// `espeak` or `espeak:VOICE` (`sequence --voice`); no `audio` then.
    pub voice: Option<String>,
    /// The speech model saying the labels or words [default: the built-in speaker's].
    pub speech: Option<PathBuf>,
    /// The face model (from `fit`): what a track or recording drives; for labels, the face
    /// saying them [default: the speech model's own].
    pub model: Option<PathBuf>,
    /// A track to play (`sequence --track`).
    pub track: Option<PathBuf>,
    /// A recording scored with `model`: the speaker's own motion replayed.
    pub recording: Option<PathBuf>,
    /// The face mesh this item's model drives (with `binding`) [default: the set's, or the
    /// default head].
    pub mesh: Option<PathBuf>,
    /// Where this item's model's markers sit on the mesh: items of different speakers each bring
    /// their own.
    pub binding: Option<PathBuf>,
    /// Windows (`"START..END"`, s) natural blinks keep out of, e.g. the critical word's interval
    /// (`sequence --blink-free`).
    #[serde(default)]
    pub blink_free: Vec<String>,
}

impl Item {
    /// The files the item names, for the check that the set folder holds none of them.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        [
            &self.labels,
            &self.audio,
            &self.transcript,
            &self.speech,
            &self.model,
            &self.track,
            &self.recording,
            &self.mesh,
            &self.binding,
        ]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
    }
}

/// How every stimulus's sound is made: its loudness, and the noise mixed in at `snr_db`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AudioSettings {
    /// Every sound's RMS level (all samples, all channels), in dB re full scale.
    #[serde(default = "default_rms_dbfs")]
    pub rms_dbfs: f64,
    /// A noise recording to mix in; without one, noise shaped like each item's own long-term
    /// spectrum.
    pub noise: Option<PathBuf>,
    /// Seeds the noise (with each item's name and level): a set is made again exactly.
    #[serde(default)]
    pub seed: u64,
}

fn default_rms_dbfs() -> f64 {
    -23.0
}

impl Default for AudioSettings {
    fn default() -> Self {
        AudioSettings { rms_dbfs: default_rms_dbfs(), noise: None, seed: 0 }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignFile {
    items: Vec<Item>,
    #[serde(default)]
    conditions: toml::Table,
    cells: Option<Vec<toml::Table>>,
    #[serde(default)]
    render: toml::Table,
    #[serde(default)]
    audio: AudioSettings,
}

/// One level of a condition as the design gives it, and as text (in names, the trial list and
/// the command line).
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub text: String,
    pub value: toml::Value,
}

/// What the viewer gets: video with its sound, silent video, or the sound alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Modality {
    AudioVisual,
    Visual,
    Audio,
}

impl Modality {
    pub fn has_video(self) -> bool {
        self != Modality::Audio
    }
    pub fn has_sound(self) -> bool {
        self != Modality::Visual
    }
}

/// The conditions the set itself applies (to the sound and the kind of file); every other key
/// is an option of `sequence`.
pub const MODALITY: &str = "modality";
pub const SNR_DB: &str = "snr_db";

/// One stimulus: an item at one level of each condition.
#[derive(Clone, Debug, PartialEq)]
pub struct Stimulus {
    /// The item's name and levels, as a file name: `birch__av_offset_ms=-160__modality=av`.
    pub id: String,
    pub item: usize,
    /// Each condition's level, in the design's order of conditions.
    pub levels: Vec<(String, Level)>,
    pub modality: Modality,
    /// Noise mixed in at this speech-to-noise ratio; `None` for none (or an infinite ratio).
    pub snr_db: Option<f64>,
    /// What the frames depend on: the item and the levels other than modality and SNR. Stimuli
    /// that differ only there share their frames.
    pub visual: String,
}

impl Stimulus {
    /// The options this stimulus gives `sequence`: the `[render]` table's, then its levels but
    /// the set's own.
    pub fn options<'a>(&'a self, design: &'a Design) -> Vec<(&'a str, &'a Level)> {
        let render = design.render.iter().map(|(k, l)| (k.as_str(), l));
        let levels = self.levels.iter().filter(|(k, _)| k != MODALITY && k != SNR_DB).map(|(k, l)| (k.as_str(), l));
        render.chain(levels).collect()
    }
}

/// A design read and crossed: its items and every stimulus, in the order they are listed.
#[derive(Clone, Debug)]
pub struct Design {
    pub path: PathBuf,
    pub sha256: String,
    pub items: Vec<Item>,
    /// The conditions' names, in the design's order (the trial list's columns).
    pub conditions: Vec<String>,
    /// Options every stimulus takes.
    pub render: Vec<(String, Level)>,
    pub audio: AudioSettings,
    pub stimuli: Vec<Stimulus>,
    text: String,
}

/// Names that become file and folder names: letters, digits and `.` `_` `+` `-` stay, anything
/// else becomes `-`.
pub fn file_safe(text: &str) -> String {
    text.chars().map(|c| if c.is_ascii_alphanumeric() || "._+-".contains(c) { c } else { '-' }).collect()
}

/// The line (1-based) of byte `at` in `text`.
fn line_at(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

/// The first line assigning `key` (`key =` or `[key]`) after the header `section`, if any.
fn line_of_key(text: &str, section: Option<&str>, key: &str) -> Option<usize> {
    let mut in_section = section.is_none();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with('[') {
            let header = line.trim_matches(['[', ']', ' ']);
            in_section = section.is_none_or(|s| header == s);
            continue;
        }
        let Some((name, _)) = line.split_once('=') else { continue };
        if in_section && name.trim().trim_matches(['"', '\'']) == key {
            return Some(i + 1);
        }
    }
    None
}

/// A level's text: numbers as TOML writes them, strings as they are, lists comma-joined.
fn level_text(value: &toml::Value) -> Option<String> {
    match value {
        toml::Value::String(s) => Some(s.clone()),
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::Float(f) if f.is_infinite() => Some(if *f > 0.0 { "inf".into() } else { "-inf".into() }),
        toml::Value::Float(f) if f.is_finite() => Some(f.to_string()),
        toml::Value::Boolean(b) => Some(b.to_string()),
        toml::Value::Array(a) => {
            let parts: Option<Vec<String>> =
                a.iter().map(|v| if v.is_array() || v.is_table() { None } else { level_text(v) }).collect();
            parts.map(|p| p.join(","))
        }
        _ => None,
    }
}

impl Design {
    /// Reads and checks the design at `path`: every item's files exist, every level is of a
    /// known kind, and no two stimuli get one name. (Whether `sequence` takes each level is
    /// checked by the caller, which knows its options.)
    pub fn read(path: &Path) -> Result<Design, DesignError> {
        let fail = |line: Option<usize>, message: String| DesignError { path: path.into(), line, message };
        let bytes = std::fs::read(path).map_err(|e| fail(None, e.to_string()))?;
        let text =
            crate::text::decode(&bytes).ok_or_else(|| fail(None, "not a text file (a design is TOML)".into()))?;
        Design::parse(path, &text, crate::output::sha256_hex(&bytes))
    }

    /// `read` on text already in memory (`path` names it in messages and anchors relative paths).
    pub fn parse(path: &Path, text: &str, sha256: String) -> Result<Design, DesignError> {
        let fail = |line: Option<usize>, message: String| DesignError { path: path.into(), line, message };
        let file: DesignFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_at(text, s.start));
            fail(line, e.message().trim().to_string())
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };

        let mut items = file.items;
        if items.is_empty() {
            return Err(fail(None, "no [[items]]: a design needs at least one".into()));
        }
        let mut names: Vec<String> = Vec::new();
        for (n, item) in items.iter_mut().enumerate() {
            let at = || text.match_indices("[[items]]").nth(n).map(|(i, _)| line_at(text, i));
            let item_fail = |message: String| fail(at(), format!("item `{}`: {message}", item.name));
            if item.name.trim().is_empty() {
                return Err(fail(at(), "an item needs a name".into()));
            }
            let safe = file_safe(&item.name);
            if names.contains(&safe) {
                return Err(item_fail("two items have this name (as a file name)".into()));
            }
            names.push(safe);
            let sources = [
                item.labels.is_some(),
                item.text.is_some() || item.transcript.is_some(),
                item.track.is_some(),
                item.recording.is_some(),
            ];
            match sources.iter().filter(|&&s| s).count() {
                1 => {}
                0 => {
                    return Err(item_fail(
                        "says nothing: give labels (with audio), audio with text or transcript, a track, or a recording with its model".into(),
                    ));
                }
                _ => {
                    return Err(item_fail(
                        "give one of labels, text/transcript, track and recording (they are different ways to say it)"
                            .into(),
                    ));
                }
            }
            if item.text.is_some() && item.transcript.is_some() {
                return Err(item_fail("give text or transcript, not both".into()));
            }
            match (&item.voice, item.text.is_some() || item.transcript.is_some(), &item.audio) {
                (Some(_), false, _) => return Err(item_fail("a voice says words: give text or transcript".into())),
                (Some(_), true, Some(_)) => {
                    return Err(item_fail("the voice makes its sound: give audio or voice, not both".into()));
                }
                (None, true, None) => {
                    return Err(item_fail(
                        "its words are aligned to its audio: give audio, or a voice to say them (voice = \"espeak\")"
                            .into(),
                    ));
                }
                _ => {}
            }
            if item.recording.is_some() && item.model.is_none() {
                return Err(item_fail("a recording is scored with its face model: give model".into()));
            }
            if item.speech.is_some() && item.track.is_some() {
                return Err(item_fail("a track plays as it is: speech applies to labels and words".into()));
            }
            if item.speech.is_some() && item.recording.is_some() {
                return Err(item_fail("a recording is replayed as scored: speech applies to labels and words".into()));
            }
            for file in [
                &mut item.labels,
                &mut item.audio,
                &mut item.transcript,
                &mut item.speech,
                &mut item.model,
                &mut item.track,
                &mut item.recording,
                &mut item.mesh,
                &mut item.binding,
            ]
            .into_iter()
            .flatten()
            {
                *file = base.join(&*file);
                if !file.is_file() {
                    return Err(item_fail(format!("{}: no such file", file.display())));
                }
            }
        }

        let conditions_line = |key: &str| line_of_key(text, Some("conditions"), key).or(line_of_key(text, None, key));
        let read_level = |key: &str, value: &toml::Value, line: Option<usize>| -> Result<Level, DesignError> {
            let text = level_text(value).ok_or_else(|| {
                fail(line, format!("`{key}`: a level is a string, a number, true/false or a list of them"))
            })?;
            Ok(Level { text, value: value.clone() })
        };

        // The crossed conditions, or the cells listed one by one.
        let mut conditions: Vec<String> = Vec::new();
        let mut cells: Vec<Vec<Level>> = Vec::new();
        match file.cells {
            Some(listed) => {
                if !file.conditions.is_empty() {
                    return Err(fail(
                        text.find("[conditions]").map(|at| line_at(text, at)),
                        "give [conditions] (crossed) or [[cells]] (listed), not both".into(),
                    ));
                }
                for cell in &listed {
                    for key in cell.keys() {
                        if !conditions.contains(key) {
                            conditions.push(key.clone());
                        }
                    }
                }
                for (n, cell) in listed.iter().enumerate() {
                    let at = text.match_indices("[[cells]]").nth(n).map(|(i, _)| line_at(text, i));
                    let mut levels = Vec::new();
                    for key in &conditions {
                        let value = cell.get(key).ok_or_else(|| {
                            fail(
                                at,
                                format!(
                                    "this cell lacks `{key}`, which another cell gives: each cell gives every condition"
                                ),
                            )
                        })?;
                        levels.push(read_level(key, value, at)?);
                    }
                    cells.push(levels);
                }
            }
            None => {
                let mut lists: Vec<Vec<Level>> = Vec::new();
                for (key, value) in &file.conditions {
                    let line = conditions_line(key);
                    let toml::Value::Array(values) = value else {
                        return Err(fail(
                            line,
                            format!("`{key}`: a condition is a list of levels, e.g. {key} = [...]"),
                        ));
                    };
                    if values.is_empty() {
                        return Err(fail(line, format!("`{key}`: no levels")));
                    }
                    let mut levels: Vec<Level> = Vec::new();
                    for v in values {
                        let level = read_level(key, v, line)?;
                        if levels.iter().any(|l| file_safe(&l.text) == file_safe(&level.text)) {
                            return Err(fail(line, format!("`{key}`: the level `{}` is given twice", level.text)));
                        }
                        levels.push(level);
                    }
                    conditions.push(key.clone());
                    lists.push(levels);
                }
                // The product, the last condition changing fastest.
                cells.push(Vec::new());
                for levels in &lists {
                    cells = cells
                        .into_iter()
                        .flat_map(|cell| {
                            levels.iter().map(move |l| {
                                let mut c = cell.clone();
                                c.push(l.clone());
                                c
                            })
                        })
                        .collect();
                }
            }
        }

        let mut render = Vec::new();
        for (key, value) in &file.render {
            let line = line_of_key(text, Some("render"), key);
            if conditions.contains(key) {
                return Err(fail(line, format!("`{key}` is both a condition and a [render] setting")));
            }
            if key == MODALITY || key == SNR_DB {
                return Err(fail(line, format!("`{key}` is a condition: give it under [conditions] as a list")));
            }
            render.push((key.clone(), read_level(key, value, line)?));
        }
        let audio = file.audio;
        if !(audio.rms_dbfs.is_finite() && (-60.0..=-6.0).contains(&audio.rms_dbfs)) {
            return Err(fail(
                line_of_key(text, Some("audio"), "rms_dbfs"),
                format!("rms_dbfs = {}: a level from -60 to -6 dB re full scale", audio.rms_dbfs),
            ));
        }
        let audio = AudioSettings { noise: audio.noise.map(|n| base.join(n)), ..audio };
        if let Some(noise) = &audio.noise
            && !noise.is_file()
        {
            return Err(fail(line_of_key(text, Some("audio"), "noise"), format!("{}: no such file", noise.display())));
        }

        let mut stimuli = Vec::new();
        for (i, item) in items.iter().enumerate() {
            for cell in &cells {
                let levels: Vec<(String, Level)> = conditions.iter().cloned().zip(cell.iter().cloned()).collect();
                let stimulus = stimulus(i, item, levels).map_err(|m| fail(conditions_line(m.0), m.1))?;
                stimuli.push(stimulus);
            }
        }
        let mut ids: Vec<&str> = stimuli.iter().map(|s| s.id.as_str()).collect();
        ids.sort_unstable();
        if let Some(pair) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(fail(
                None,
                format!(
                    "two stimuli would both be named `{}`: make their levels differ in letters and digits",
                    pair[0]
                ),
            ));
        }
        Ok(Design { path: path.into(), sha256, items, conditions, render, audio, stimuli, text: text.to_string() })
    }

    /// The line giving condition or setting `key`, for messages about its levels.
    pub fn line_of(&self, key: &str) -> Option<usize> {
        ["conditions", "cells", "render"].iter().find_map(|s| line_of_key(&self.text, Some(s), key))
    }
}

/// The stimulus of `item` at `levels`, or the condition and what is wrong with its level.
fn stimulus(index: usize, item: &Item, levels: Vec<(String, Level)>) -> Result<Stimulus, (&'static str, String)> {
    let mut modality = if item.audio.is_some() { Modality::AudioVisual } else { Modality::Visual };
    let mut snr_db = None;
    for (key, level) in &levels {
        if key == MODALITY {
            modality = match level.text.as_str() {
                "av" => Modality::AudioVisual,
                "v" => Modality::Visual,
                "a" => Modality::Audio,
                other => {
                    return Err((
                        MODALITY,
                        format!("modality `{other}`: one of av (video with sound), v (silent video), a (sound only)"),
                    ));
                }
            };
        } else if key == SNR_DB {
            let snr = match &level.value {
                toml::Value::Integer(i) => *i as f64,
                toml::Value::Float(f) => *f,
                _ => return Err((SNR_DB, format!("snr_db `{}`: a number of dB (inf for no noise)", level.text))),
            };
            if snr.is_nan() || snr == f64::NEG_INFINITY || (snr.is_finite() && !(-40.0..=60.0).contains(&snr)) {
                return Err((SNR_DB, format!("snr_db {}: from -40 to 60 dB, or inf for no noise", level.text)));
            }
            snr_db = snr.is_finite().then_some(snr);
        }
    }
    if modality.has_sound() && item.audio.is_none() && item.voice.is_none() {
        return Err((
            MODALITY,
            format!(
                "item `{}` has no audio (nor a voice): its stimuli can only be silent video (modality v)",
                item.name
            ),
        ));
    }
    if snr_db.is_some() && item.audio.is_none() {
        return Err((SNR_DB, format!("item `{}` has no audio to mix noise into", item.name)));
    }
    let name = |skip_set: bool| {
        let mut name = file_safe(&item.name);
        for (key, level) in &levels {
            if skip_set && (key == MODALITY || key == SNR_DB) {
                continue;
            }
            name.push_str(&format!("__{}={}", file_safe(key), file_safe(&level.text)));
        }
        name
    };
    Ok(Stimulus { id: name(false), item: index, visual: name(true), levels, modality, snr_db })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A design in a folder with the files it names (`a.csv`, `a.wav`, `t.json`).
    fn parse(toml: &str) -> Result<Design, DesignError> {
        let dir = tempfile::tempdir().unwrap();
        for name in ["a.csv", "a.wav", "t.json"] {
            std::fs::write(dir.path().join(name), "x").unwrap();
        }
        let path = dir.path().join("design.toml");
        Design::parse(&path, toml, "0".into())
    }

    fn message(toml: &str) -> String {
        let e = parse(toml).unwrap_err();
        format!("{}|{}", e.line.map_or("-".into(), |l| l.to_string()), e.message)
    }

    const ITEM: &str = "[[items]]\nname = \"birch\"\nlabels = \"a.csv\"\naudio = \"a.wav\"\n";

    #[test]
    fn conditions_cross_in_order_and_name_each_cell() {
        let design = parse(&format!(
            "{ITEM}[[items]]\nname = \"sole\"\ntrack = \"t.json\"\n\n[conditions]\nexaggerate = [0.7, 1]\nview = [\"front\", \"yaw=30\"]\n"
        ))
        .unwrap();
        assert_eq!(design.conditions, ["exaggerate", "view"]);
        let ids: Vec<&str> = design.stimuli.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "birch__exaggerate=0.7__view=front",
                "birch__exaggerate=0.7__view=yaw-30",
                "birch__exaggerate=1__view=front",
                "birch__exaggerate=1__view=yaw-30",
                "sole__exaggerate=0.7__view=front",
                "sole__exaggerate=0.7__view=yaw-30",
                "sole__exaggerate=1__view=front",
                "sole__exaggerate=1__view=yaw-30",
            ]
        );
        // An item with audio is heard and seen; one without is seen.
        assert_eq!(design.stimuli[0].modality, Modality::AudioVisual);
        assert_eq!(design.stimuli[4].modality, Modality::Visual);
    }

    #[test]
    fn modality_and_snr_share_frames() {
        let design =
            parse(&format!("{ITEM}[conditions]\njaw = [\"free\"]\nmodality = [\"av\", \"a\"]\nsnr_db = [inf, -3]\n"))
                .unwrap();
        assert_eq!(design.stimuli.len(), 4);
        assert!(design.stimuli.iter().all(|s| s.visual == "birch__jaw=free"));
        assert_eq!(design.stimuli[1].snr_db, Some(-3.0));
        assert_eq!(design.stimuli[0].snr_db, None);
        assert_eq!(design.stimuli[2].modality, Modality::Audio);
    }

    #[test]
    fn listed_cells_are_taken_as_given() {
        let design = parse(&format!(
            "{ITEM}[[cells]]\njaw = \"free\"\nav_offset_ms = 0\n[[cells]]\njaw = \"frozen\"\nav_offset_ms = 150\n"
        ))
        .unwrap();
        let ids: Vec<&str> = design.stimuli.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, ["birch__jaw=free__av_offset_ms=0", "birch__jaw=frozen__av_offset_ms=150"]);
        assert!(
            message(&format!("{ITEM}[[cells]]\njaw = \"free\"\n[[cells]]\nview = \"front\"\n"))
                .contains("lacks `view`")
        );
    }

    #[test]
    fn bad_designs_are_refused_with_their_line() {
        let cases = [
            (format!("{ITEM}[conditons]\njaw = [\"free\"]\n"), "5|", "unknown field `conditons`"),
            ("[[items]]\nname = \"x\"\naudio = \"a.wav\"\n".to_string(), "1|", "says nothing"),
            ("[[items]]\nname = \"x\"\nlabels = \"missing.csv\"\n".to_string(), "1|", "missing.csv: no such file"),
            (format!("{ITEM}[conditions]\njaw = [\"free\", \"free\"]\n"), "6|", "given twice"),
            (format!("{ITEM}[conditions]\njaw = \"free\"\n"), "6|", "a list of levels"),
            (format!("{ITEM}[conditions]\nmodality = [\"audio\"]\n"), "6|", "one of av"),
            (format!("{ITEM}[conditions]\nsnr_db = [100]\n"), "6|", "from -40 to 60"),
            (format!("{ITEM}[conditions]\nview = [\"a b\", \"a-b\"]\n"), "6|", "given twice"),
            (format!("{ITEM}[conditions]\nsize = [\"1x1\"]\n[render]\nsize = \"2x2\"\n"), "8|", "both a condition"),
            (format!("{ITEM}[audio]\nrms_dbfs = 0\n"), "6|", "from -60 to -6"),
            (
                "[[items]]\nname = \"x\"\ntrack = \"t.json\"\n[conditions]\nmodality = [\"av\"]\n".to_string(),
                "5|",
                "has no audio",
            ),
            (format!("{ITEM}{ITEM}"), "5|", "two items have this name"),
            (format!("{ITEM}[conditions]\njaw = [\"free\"]\n[[cells]]\njaw = \"free\"\n"), "5|", "not both"),
        ];
        for (toml, line, text) in cases {
            let got = message(&toml);
            assert!(
                got.starts_with(line) && got.contains(text),
                "{toml}\nexpected line {line} and `{text}`, got `{got}`"
            );
        }
    }
}
