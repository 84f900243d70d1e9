//! `facefactor stimuli`: an experiment's whole stimulus set from one design file, in one process
//! (one GPU device, each face bound once), resumable, and in shares for a cluster's job array.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, FromArgMatches};

use facefactor::output::sha256_hex;
use facefactor::stimuli::sound::{self, Sound};
use facefactor::stimuli::{self, Design, FRAMES_DIR, Level, Modality, Record, Stimulus};

use super::inputs::file_source;
use super::paths::OutDir;
use super::sequence::{self, Plan, Renderers, SequenceArgs};

#[derive(Args, Debug)]
pub struct StimuliArgs {
    /// The design (TOML): the items (what is said: labels with audio, audio with text, a track,
    /// or a recording with its model), the conditions (lists of levels, crossed) or the cells
    /// (listed), the render table (options every stimulus takes) and the audio table (rms_dbfs,
    /// noise, seed). docs/guide/stimuli.md describes every field.
    pub design: PathBuf,
    /// The set's folder: one folder per stimulus, frames/, trials.csv, trials.json and set.json.
    #[arg(short, long, required_unless_present = "list")]
    pub output: Option<OutDir>,
    /// Print the stimulus ids (of --shard's share, if given) and stop.
    #[arg(long)]
    pub list: bool,
    /// Make only share K of N (0-based: 0/4 … 3/4), e.g. one task of a job array. Shares write
    /// into one folder; the last to end writes the trial list.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Check that every stimulus is made and write the trial list (after shares that ended
    /// without it).
    #[arg(long, conflicts_with_all = ["shard", "list"])]
    pub finish: bool,
    /// Make the set in a folder that holds other files.
    #[arg(long)]
    pub force: bool,
    /// Threads encoding PNGs while the GPU renders (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
}

fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{text}` is not a share K/N (0 ≤ K < N), e.g. 0/4");
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Keys the set or the item sets, which a condition or [render] cannot.
const RESERVED: &[&str] = &[
    "output",
    "frames",
    "force",
    "video",
    "jobs",
    "audio",
    "labels",
    "track",
    "text",
    "transcript",
    "voice",
    "labels_out",
    "speech",
    "model",
];
/// Options naming files: relative to the design file.
const PATH_KEYS: &[&str] = &["mesh", "binding", "prior"];

/// The `sequence` command line that renders the frames of `stimulus`.
fn sequence_argv(
    design: &Design,
    stimulus: &Stimulus,
    track: Option<&Path>,
    frames: &Path,
    jobs: Option<usize>,
) -> Result<Vec<OsString>> {
    let item = &design.items[stimulus.item];
    let base = design.path.parent().unwrap_or(Path::new(""));
    let mut argv: Vec<OsString> = vec!["facefactor".into(), "sequence".into()];
    if let Some(model) = &item.model {
        argv.push(model.into());
    }
    let mut flag = |name: &str, value: &Path| {
        argv.push(format!("--{name}").into());
        argv.push(value.into());
    };
    match (&item.labels, &item.text, &item.transcript, &item.track, track) {
        (Some(labels), ..) => flag("labels", labels),
        (_, Some(text), ..) => flag("text", Path::new(text)),
        (_, _, Some(transcript), ..) => flag("transcript", transcript),
        (_, _, _, Some(track), _) => flag("track", track),
        (.., Some(scored)) => flag("track", scored),
        _ => unreachable!("Design::read requires a source"),
    }
    if let Some(speech) = &item.speech {
        flag("speech", speech);
    }
    if let Some(audio) = &item.audio {
        flag("audio", audio);
    }
    if let Some(mesh) = &item.mesh {
        flag("mesh", mesh);
    }
    if let Some(binding) = &item.binding {
        flag("binding", binding);
    }
    for window in &item.blink_free {
        flag("blink-free", Path::new(window));
    }
    let command = super::command();
    let sequence = command.find_subcommand("sequence").expect("sequence is a subcommand");
    for (key, level) in stimulus.options(design) {
        let where_ = || {
            let line = design.line_of(key).map_or(String::new(), |l| format!(":{l}"));
            format!("{}{line}: `{key}`", design.path.display())
        };
        let frozen = |level: &Level| match level.text.as_str() {
            "free" => Ok(false),
            "frozen" => Ok(true),
            other => bail!("{}: `{other}` is not a level here: free or frozen", where_()),
        };
        match key {
            "jaw" | "lips" => {
                if frozen(level)? {
                    argv.extend(["--only".into(), if key == "jaw" { "lips" } else { "jaw" }.into()]);
                }
                continue;
            }
            "av_offset_ms" => {
                argv.extend(["--av-offset".into(), level.text.clone().into()]);
                continue;
            }
            _ => {}
        }
        if (key == "mesh" && item.mesh.is_some()) || (key == "binding" && item.binding.is_some()) {
            bail!("{}: item `{}` gives its own {key}; give it per item or for the set, not both", where_(), item.name);
        }
        if RESERVED.contains(&key) {
            bail!("{}: set by each item or by the set itself, not by a condition or [render]", where_());
        }
        let long = key.replace('_', "-");
        let Some(arg) = sequence.get_arguments().find(|a| a.get_long() == Some(long.as_str())) else {
            bail!(
                "{}: `sequence` has no option --{long} (a condition is any option of `facefactor sequence --help`, with _ for -, or jaw, lips, av_offset_ms, modality, snr_db)",
                where_()
            );
        };
        let takes_value = arg.get_num_args().is_none_or(|n| n.takes_values());
        match &level.value {
            toml::Value::Boolean(b) if !takes_value => {
                if *b {
                    argv.push(format!("--{long}").into());
                }
            }
            _ if !takes_value => bail!("{}: a switch: true or false", where_()),
            toml::Value::Array(values) => {
                argv.push(format!("--{long}").into());
                for v in values {
                    let text = match v {
                        toml::Value::String(s) => s.clone(),
                        other => other.to_string(),
                    };
                    argv.push(if PATH_KEYS.contains(&key) { base.join(text).into() } else { text.into() });
                }
            }
            _ => {
                argv.push(format!("--{long}").into());
                argv.push(if PATH_KEYS.contains(&key) {
                    base.join(&level.text).into()
                } else {
                    level.text.clone().into()
                });
            }
        }
    }
    if let Some(jobs) = jobs {
        argv.extend(["--jobs".into(), jobs.to_string().into()]);
    }
    argv.push("-o".into());
    argv.push(frames.into());
    Ok(argv)
}

/// The sequence arguments and manipulations of one stimulus's frames, as `sequence` parses them.
fn sequence_args(argv: &[OsString], id: &str) -> Result<(SequenceArgs, Vec<facefactor::anim::Manipulation>)> {
    let matches = super::command().try_get_matches_from(argv).map_err(|e| {
        let text = e.render().to_string();
        let first = text.lines().next().unwrap_or_default().trim_start_matches("error: ").to_string();
        anyhow::anyhow!("stimulus `{id}`: `sequence` refuses its options: {first}")
    })?;
    let sub = matches.subcommand_matches("sequence").expect("the sequence subcommand");
    super::paths::check(&super::command(), "sequence", sub).with_context(|| format!("stimulus `{id}`"))?;
    let args = SequenceArgs::from_arg_matches(sub)?;
    let manipulations = sequence::manipulations(sub)?;
    Ok((args, manipulations))
}

/// Has the voice of each item with one say its words, and makes the item one of labels with
/// their audio (temporary files, kept as long as the returned value, by item): its sound is the
/// voice's, mixed and levelled as a recording is.
fn voice_items(design: &mut Design) -> Result<HashMap<usize, super::align::LabelsToSay>> {
    let mut said = HashMap::new();
    for (i, item) in design.items.iter_mut().enumerate().filter(|(_, item)| item.voice.is_some()) {
        let words = super::align::WordsArgs {
            text: item.text.take(),
            transcript: item.transcript.take(),
            voice: item.voice.clone(),
            pitch: 50,
            ..super::align::WordsArgs::default()
        };
        let labels =
            super::align::labels_to_say(None, &words, None, 1.0).with_context(|| format!("item `{}`", item.name))?;
        item.labels = Some(labels.path.clone());
        item.audio = labels.voiced.as_ref().map(|(wav, _)| wav.clone());
        said.insert(i, labels);
    }
    Ok(said)
}

/// A seed for the noise of `item` at `snr` in a set seeded `seed`.
fn noise_seed(seed: u64, item: &str, snr: &str) -> u64 {
    let hash = sha256_hex(format!("{seed}/{item}/{snr}").as_bytes());
    u64::from_str_radix(&hash[..16], 16).expect("hex")
}

/// The sound of a stimulus, made once per item and SNR in a run (each recording decoded once).
struct Sounds<'a> {
    design: &'a Design,
    decoded: HashMap<usize, Sound>,
    made: HashMap<(usize, String), Sound>,
    noise: Option<Sound>,
}

impl Sounds<'_> {
    fn get(&mut self, stimulus: &Stimulus) -> Result<&Sound> {
        let snr_text = stimulus.snr_db.map_or("none".to_string(), |s| s.to_string());
        let key = (stimulus.item, snr_text.clone());
        if !self.made.contains_key(&key) {
            let item = &self.design.items[stimulus.item];
            let speech: &Sound = match self.decoded.entry(stimulus.item) {
                Entry::Occupied(decoded) => decoded.into_mut(),
                Entry::Vacant(slot) => {
                    let path = item.audio.as_ref().expect("Design::read gives sound only to items with audio");
                    slot.insert(sound::read(path)?)
                }
            };
            let audio = &self.design.audio;
            let noise = match stimulus.snr_db {
                None => None,
                Some(snr) => {
                    let seed = noise_seed(audio.seed, &item.name, &snr_text);
                    let frames = speech.frames();
                    let samples = match &audio.noise {
                        Some(file) => {
                            if self.noise.is_none() {
                                self.noise = Some(sound::read(file)?);
                            }
                            sound::noise_segment(self.noise.as_ref().expect("read above"), frames, seed)
                        }
                        None => sound::shaped_noise(&sound::long_term_spectrum(&speech.mono()), frames, seed),
                    };
                    Some((samples, snr))
                }
            };
            let mixed =
                sound::mix(speech, noise.as_ref().map(|(n, s)| (n.as_slice(), *s)), audio.rms_dbfs, &stimulus.id)?;
            self.made.insert(key.clone(), mixed);
        }
        Ok(&self.made[&key])
    }
}

/// What a stimulus is made from, by hash: its frames' manifest, its sound's source and settings.
fn recipe(
    design: &Design,
    stimulus: &Stimulus,
    frames_manifest: Option<&str>,
    audio_sha: Option<&str>,
    noise_sha: Option<&str>,
) -> String {
    let sound = match (stimulus.modality.has_sound(), audio_sha) {
        (true, Some(audio_sha)) => Some(serde_json::json!({
            "audio": audio_sha,
            "rms_dbfs": design.audio.rms_dbfs,
            "snr_db": stimulus.snr_db,
            "noise": stimulus.snr_db.map(|_| noise_sha.unwrap_or("speech-shaped")),
            "seed": design.audio.seed,
        })),
        _ => None,
    };
    let recipe = serde_json::json!({
        "facefactor_version": env!("CARGO_PKG_VERSION"),
        "modality": format!("{:?}", stimulus.modality),
        "frames": frames_manifest.map(|m| sha256_hex(m.as_bytes())),
        "sound": sound,
    });
    sha256_hex(recipe.to_string().as_bytes())
}

/// Stimuli that share one frames folder: they differ only in modality and SNR.
struct Group {
    visual: String,
    members: Vec<usize>,
    /// Whether any of them is a video; a group of sounds alone renders no frame.
    video: bool,
}

fn groups(design: &Design) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for (i, s) in design.stimuli.iter().enumerate() {
        match groups.iter_mut().find(|g| g.visual == s.visual) {
            Some(g) => {
                g.members.push(i);
                g.video |= s.modality.has_video();
            }
            None => groups.push(Group { visual: s.visual.clone(), members: vec![i], video: s.modality.has_video() }),
        }
    }
    groups
}

pub fn run(args: &StimuliArgs) -> Result<()> {
    let mut design = Design::read(&args.design)?;
    let chosen: Vec<usize> = match args.shard {
        Some((k, n)) => stimuli::shard_of(&design, k, n),
        None => (0..design.stimuli.len()).collect(),
    };
    if args.list {
        for &i in &chosen {
            println!("{}", design.stimuli[i].id);
        }
        return Ok(());
    }
    let dir: &Path = args.output.as_deref().expect("clap requires -o without --list");
    for item in &design.items {
        for file in item.files() {
            if let (Ok(f), Ok(d)) = (file.canonicalize(), dir.canonicalize())
                && f.starts_with(&d)
            {
                bail!(
                    "{} is inside the set folder {}: keep the design's inputs outside it",
                    file.display(),
                    dir.display()
                );
            }
        }
    }
    let voiced = voice_items(&mut design)?;
    let noise_sha = design.audio.noise.as_deref().map(file_source).transpose()?.map(|p| p.sha256);
    let audio_sha: Vec<Option<String>> = design
        .items
        .iter()
        .map(|item| item.audio.as_deref().map(file_source).transpose().map(|p| p.map(|p| p.sha256)))
        .collect::<Result<_>>()?;

    // Every stimulus checked and planned before any renders: a level `sequence` refuses stops here.
    let scratch = tempfile::tempdir().context("making a temporary folder for the scored recordings")?;
    let mut tracks: HashMap<usize, PathBuf> = HashMap::new();
    let groups = groups(&design);
    let mut parsed = Vec::new();
    for group in &groups {
        let first = &design.stimuli[group.members[0]];
        let item = &design.items[first.item];
        if let (Some(recording), Some(model)) = (&item.recording, &item.model)
            && !tracks.contains_key(&first.item)
        {
            let scored =
                super::commands::scores_csv(model, recording, None).with_context(|| format!("item `{}`", item.name))?;
            let path = scratch.path().join(format!("{}.csv", stimuli::design::file_safe(&item.name)));
            std::fs::write(&path, &scored.csv).with_context(|| format!("writing {}", path.display()))?;
            tracks.insert(first.item, path);
        }
        let frames = dir.join(FRAMES_DIR).join(&group.visual);
        let argv = sequence_argv(&design, first, tracks.get(&first.item).map(PathBuf::as_path), &frames, args.jobs)?;
        parsed.push(sequence_args(&argv, &first.id)?);
    }
    let mut plans: Vec<Plan> = Vec::new();
    for ((seq, manipulations), group) in parsed.iter().zip(&groups) {
        let first = &design.stimuli[group.members[0]];
        let mut plan = sequence::plan(seq, manipulations).with_context(|| format!("stimulus `{}`", first.id))?;
        if let Some(recording) = &design.items[first.item].recording {
            plan.manifest.track.path = Some(recording.display().to_string());
        }
        // A voice's labels and sound are temporary files: the manifest names the words and the
        // voice instead of their paths, so that a rerun finds the frames it made.
        if let (Some(said), Some(speech)) = (voiced.get(&first.item), plan.manifest.speech.as_mut()) {
            speech.labels.path = None;
            speech.aligned = said.aligned.clone();
            if let Some(audio) = plan.manifest.audio.as_mut() {
                audio.path = None;
            }
        }
        plans.push(plan);
    }

    stimuli::prepare(dir, &design, args.force)?;
    let mut recipes = vec![String::new(); design.stimuli.len()];
    for (group, plan) in groups.iter().zip(&plans) {
        let manifest = serde_json::to_string(&plan.manifest).expect("serialises");
        for &i in &group.members {
            let s = &design.stimuli[i];
            let frames = s.modality.has_video().then_some(manifest.as_str());
            recipes[i] = recipe(&design, s, frames, audio_sha[s.item].as_deref(), noise_sha.as_deref());
        }
    }
    // What is made already, each stimulus's file read once; what this run makes.
    let mut records: Vec<Option<Record>> =
        design.stimuli.iter().zip(&recipes).map(|(s, r)| stimuli::finished(dir, &s.id, r)).collect();
    let mut todo = vec![false; design.stimuli.len()];
    if !args.finish {
        for &i in &chosen {
            todo[i] = records[i].is_none();
        }
    }
    let to_make = todo.iter().filter(|&&t| t).count();
    let renders = |g: &Group| g.video && g.members.iter().any(|&i| todo[i]);
    let frames_todo: usize =
        groups.iter().zip(&plans).filter(|(g, _)| renders(g)).map(|(_, p)| p.manifest.frame_count).sum();
    eprintln!(
        "{} stimuli ({to_make} of them to make, {frames_todo} frames to render) from {}",
        chosen.len(),
        args.design.display()
    );

    let bar = progress_bar(frames_todo as u64, to_make);
    let mut renderers = Renderers::default();
    let mut sounds = Sounds { design: &design, decoded: HashMap::new(), made: HashMap::new(), noise: None };
    let start = Instant::now();
    let mut render_s = 0.0;
    let mut made = 0usize;
    for (group, plan) in groups.iter().zip(&plans) {
        if !group.members.iter().any(|&i| todo[i]) {
            continue;
        }
        if group.video {
            // The frames folder is the set's own: a changed input replaces its frames.
            plan.prepare_dir(true)?;
            let t = Instant::now();
            plan.render(&mut renderers, false, &|| bar.inc(1))?;
            render_s += t.elapsed().as_secs_f64();
        }
        for &i in group.members.iter().filter(|&&i| todo[i]) {
            let s = &design.stimuli[i];
            let folder = dir.join(&s.id);
            std::fs::create_dir_all(&folder).with_context(|| format!("making {}", folder.display()))?;
            let (file, duration_s) = match s.modality {
                Modality::Audio => {
                    let file = folder.join("stimulus.wav");
                    let sound = sounds.get(s)?;
                    sound::write_wav(&file, sound)?;
                    (file, sound.duration_s())
                }
                Modality::AudioVisual => {
                    let file = folder.join("stimulus.mp4");
                    let sound = sounds.get(s)?;
                    let wav = tempfile::Builder::new()
                        .prefix(".sound-")
                        .suffix(".wav")
                        .tempfile_in(&folder)
                        .with_context(|| format!("a temporary file in {}", folder.display()))?;
                    sound::write_wav(wav.path(), sound)?;
                    plan.encode_video(Some((wav.path(), sound.duration_s())), &file)?;
                    (file, sound.duration_s())
                }
                Modality::Visual => {
                    let file = folder.join("stimulus.mp4");
                    plan.encode_video(None, &file)?;
                    let m = &plan.manifest;
                    let duration = plan.audio.as_ref().map_or(m.frame_count as f64 / m.fps, |a| a.1);
                    (file, duration)
                }
            };
            let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
            let relative = |p: &Path| p.strip_prefix(dir).unwrap_or(p).to_string_lossy().into_owned();
            let record = Record {
                id: s.id.clone(),
                item: design.items[s.item].name.clone(),
                levels: s.levels.iter().map(|(k, l)| (k.clone(), l.text.clone())).collect(),
                file: relative(&file),
                frames: if s.modality.has_video() { format!("{FRAMES_DIR}/{}", group.visual) } else { String::new() },
                frame_count: if s.modality.has_video() { plan.manifest.frame_count } else { 0 },
                duration_s,
                sha256: sha256_hex(&bytes),
                recipe: recipes[i].clone(),
            };
            stimuli::write_record(dir, &record)?;
            records[i] = Some(record);
            made += 1;
            bar.set_message(format!("{made}/{to_make} stimuli"));
        }
    }
    bar.finish_and_clear();
    if made > 0 {
        let total = start.elapsed().as_secs_f64();
        eprintln!("{made} stimuli made in {total:.1} s ({render_s:.1} s of it rendering frames)");
    }
    finish(dir, &design, records, &recipes, args.finish || args.shard.is_none())
}

/// Writes the trial list once every stimulus of the design is made; says what is missing when
/// `required` (one process, or --finish), and leaves it to a later share otherwise. `records`
/// holds what this run found or made; the rest, which other shares may have made meanwhile, is
/// looked for again.
fn finish(
    dir: &Path,
    design: &Design,
    mut records: Vec<Option<Record>>,
    recipes: &[String],
    required: bool,
) -> Result<()> {
    for (i, record) in records.iter_mut().enumerate() {
        if record.is_none() {
            *record = stimuli::finished(dir, &design.stimuli[i].id, &recipes[i]);
        }
    }
    let missing: Vec<&str> =
        design.stimuli.iter().zip(&records).filter(|(_, r)| r.is_none()).map(|(s, _)| s.id.as_str()).collect();
    if !missing.is_empty() {
        if required {
            bail!(
                "{} of {} stimuli are not made yet (first: {}): run the shares that make them, then --finish",
                missing.len(),
                design.stimuli.len(),
                missing[0]
            );
        }
        eprintln!(
            "this share is made; {} stimuli of other shares are still to come (the last share to end writes the trial list, or run --finish)",
            missing.len()
        );
        return Ok(());
    }
    let records: Vec<Record> = records.into_iter().flatten().collect();
    stimuli::write_trials(dir, design, &records)?;
    for name in stimuli::remove_stale(dir, design)? {
        eprintln!("removed {name}: the design no longer has it");
    }
    eprintln!("{} stimuli listed in {}", records.len(), dir.join("trials.csv").display());
    Ok(())
}

fn progress_bar(frames: u64, stimuli: usize) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() || frames == 0 {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(frames);
    let style =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {msg}  {elapsed} elapsed, {eta} left")
            .expect("a valid template");
    bar.set_style(style);
    bar.set_message(format!("0/{stimuli} stimuli"));
    bar
}
