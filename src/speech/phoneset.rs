//! Phone sets: ARPAbet (with or without stress digits), IPA as aligners write it, and MOCHA's
//! labels, mapped onto one inventory by the table in `assets/speech/phones.csv`, with each phone's
//! phonological features (for predicting targets of phones no take showed).

use std::collections::HashMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

/// The table: the inventory and the other sets' spellings of each phone.
const TABLE: &str = include_str!("../../assets/speech/phones.csv");

/// A phone in time: start and end (seconds) and its index in the inventory.
pub type TimedPhone = (f64, f64, usize);

/// The inventory's symbol for rest (silences, pauses, breaths, noise, empty labels).
pub const SILENCE: &str = "sil";

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PhoneSet {
    /// Chosen from the labels: the set that recognises most of them.
    #[default]
    Auto,
    /// CMU/HPRC ARPAbet, any case, stress digits allowed (`AH0`, `iy`).
    Arpabet,
    /// IPA as the Montreal Forced Aligner or WebMAUS writes it (`ɪ`, `tʃ`, `aj`, `tʰ`, `iː`).
    Ipa,
    /// MOCHA-TIMIT's labels (`@`, `ii`, `uh`, `dh`…).
    Mocha,
}

impl PhoneSet {
    /// How messages name the set.
    pub fn name(self) -> &'static str {
        match self {
            PhoneSet::Auto => "auto",
            PhoneSet::Arpabet => "ARPAbet",
            PhoneSet::Ipa => "IPA",
            PhoneSet::Mocha => "MOCHA",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Vowel,
    Consonant,
    Silence,
}

/// One phone of the inventory and its features.
#[derive(Clone, Debug)]
pub struct Phone {
    pub symbol: String,
    pub kind: Kind,
    /// Vowel height (0 low … 1 high), backness (0 front … 1 back), rounding (0 … 1).
    pub vowel: [f64; 3],
    pub place: Option<String>,
    pub manner: Option<String>,
    /// A consonant that is also made with the lips.
    pub labial: bool,
}

pub struct Inventory {
    pub phones: Vec<Phone>,
    /// Spelling (normalised per set) → index into `phones`.
    spellings: HashMap<(PhoneSet, String), usize>,
    silences: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum PhoneError {
    #[error(
        "label '{label}' at {start_s:.3}–{end_s:.3} s is not a phone of the {set:?} set (see assets/speech/phones.csv; --unknown map:{label}=PHONE or --unknown nearest read it anyway)"
    )]
    Unknown { label: String, start_s: f64, end_s: f64, set: PhoneSet },
}

const PLACES: [&str; 8] =
    ["bilabial", "labiodental", "dental", "alveolar", "postalveolar", "palatal", "velar", "glottal"];
const MANNERS: [&str; 6] = ["stop", "fricative", "affricate", "nasal", "approximant", "lateral"];

/// The inventory, parsed once. The table is part of the program, so a malformed row is a bug.
pub fn inventory() -> &'static Inventory {
    static INVENTORY: OnceLock<Inventory> = OnceLock::new();
    INVENTORY.get_or_init(|| parse(TABLE).expect("assets/speech/phones.csv is well formed"))
}

fn parse(text: &str) -> Result<Inventory, String> {
    let mut rows = text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header: Vec<&str> = rows.next().ok_or("no header")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or(format!("no column {name}"));
    let [phone, arpabet, ipa, mocha, kind, height, backness, round, place, manner, labial] =
        ["phone", "arpabet", "ipa", "mocha", "kind", "height", "backness", "round", "place", "manner", "labial"]
            .map(col);
    let (phone, arpabet, ipa, mocha, kind) = (phone?, arpabet?, ipa?, mocha?, kind?);
    let (height, backness, round, place, manner, labial) = (height?, backness?, round?, place?, manner?, labial?);
    let mut inv = Inventory { phones: Vec::new(), spellings: HashMap::new(), silences: Vec::new() };
    for row in rows {
        let f: Vec<&str> = row.split(',').collect();
        if f.len() != header.len() {
            return Err(format!("row `{row}` has {} fields", f.len()));
        }
        let number = |c: usize| f[c].parse::<f64>().unwrap_or(0.0);
        let words = |c: usize| f[c].split_whitespace().map(str::to_string).collect::<Vec<_>>();
        let kind = match f[kind] {
            "vowel" => Kind::Vowel,
            "consonant" => Kind::Consonant,
            "silence" => Kind::Silence,
            other => return Err(format!("kind `{other}`")),
        };
        let known = |list: &[&str], c: usize| -> Result<Option<String>, String> {
            match f[c] {
                "" => Ok(None),
                v if list.contains(&v) => Ok(Some(v.to_string())),
                v => Err(format!("`{v}` in row `{row}`")),
            }
        };
        let i = inv.phones.len();
        let symbol = f[phone].to_string();
        // Silences are spelled alike in every set.
        let sets: &[PhoneSet] = if kind == Kind::Silence {
            inv.silences.extend(std::iter::once(symbol.clone()).chain(words(arpabet)).chain(words(mocha)));
            &[]
        } else {
            &[PhoneSet::Arpabet, PhoneSet::Ipa, PhoneSet::Mocha]
        };
        for &set in sets {
            let own: Vec<String> = match set {
                PhoneSet::Arpabet => std::iter::once(symbol.clone()).chain(words(arpabet)).collect(),
                PhoneSet::Ipa => words(ipa),
                _ => words(mocha),
            };
            for s in own {
                if inv.spellings.insert((set, normalise(set, &s)), i).is_some() {
                    return Err(format!("{set:?} spelling `{s}` is given twice"));
                }
            }
        }
        inv.phones.push(Phone {
            symbol,
            kind,
            vowel: [number(height), number(backness), number(round)],
            place: known(&PLACES, place)?,
            manner: known(&MANNERS, manner)?,
            labial: f[labial] == "1",
        });
    }
    Ok(inv)
}

/// A label as its set compares it: ARPAbet upper-cased without stress digits; IPA without the
/// marks of length, aspiration, secondary articulation, syllabicity and dentality; MOCHA as is.
fn normalise(set: PhoneSet, label: &str) -> String {
    let label = label.trim();
    match set {
        PhoneSet::Arpabet => label.trim_end_matches(|c: char| c.is_ascii_digit()).to_ascii_uppercase(),
        PhoneSet::Ipa => label
            .chars()
            .filter(|c| {
                !matches!(
                    c,
                    'ː' | 'ˑ'
                        | 'ʰ'
                        | 'ʷ'
                        | 'ʲ'
                        | 'ˠ'
                        | 'ˤ'
                        | '\u{0329}'
                        | '\u{032A}'
                        | '\u{0303}'
                        | '\u{0361}'
                        | '\u{035C}'
                        | 'ˈ'
                        | 'ˌ'
                )
            })
            .collect(),
        _ => label.to_string(),
    }
}

impl Inventory {
    pub fn index(&self, symbol: &str) -> Option<usize> {
        self.phones.iter().position(|p| p.symbol == symbol)
    }

    pub fn silence(&self) -> usize {
        self.index(SILENCE).expect("the table has sil")
    }

    pub fn is_silence(&self, label: &str) -> bool {
        let l = label.trim();
        l.is_empty() || self.silences.iter().any(|s| s.eq_ignore_ascii_case(l))
    }

    /// The inventory index of `label` in `set` (silences in every set), if it is one.
    pub fn lookup(&self, set: PhoneSet, label: &str) -> Option<usize> {
        if self.is_silence(label) {
            return Some(self.silence());
        }
        self.spellings.get(&(set, normalise(set, label))).copied()
    }

    /// The set that recognises most of `labels` (ARPAbet on a tie, then IPA).
    pub fn detect<'a>(&self, labels: impl IntoIterator<Item = &'a str> + Clone) -> PhoneSet {
        let mut best = (PhoneSet::Arpabet, 0);
        for set in [PhoneSet::Arpabet, PhoneSet::Ipa, PhoneSet::Mocha] {
            let known = labels.clone().into_iter().filter(|l| self.lookup(set, l).is_some()).count();
            if known > best.1 {
                best = (set, known);
            }
        }
        best.0
    }

    /// The sets other than `used` that recognise every one of `labels`: where reading them as
    /// `used` was a choice.
    pub fn also_valid<'a>(&self, labels: impl IntoIterator<Item = &'a str> + Clone, used: PhoneSet) -> Vec<PhoneSet> {
        [PhoneSet::Arpabet, PhoneSet::Ipa, PhoneSet::Mocha]
            .into_iter()
            .filter(|&set| set != used && labels.clone().into_iter().all(|l| self.lookup(set, l).is_some()))
            .collect()
    }

    /// The phonological features of phone `i`, for a linear prediction of what a phone does:
    /// a constant, vowel, consonant and silence indicators, vowel height, backness and rounding,
    /// one indicator per place and per manner, and lip involvement.
    pub fn features(&self, i: usize) -> Vec<f64> {
        let p = &self.phones[i];
        let mut x = vec![1.0];
        x.extend([Kind::Vowel, Kind::Consonant, Kind::Silence].map(|k| f64::from(u8::from(p.kind == k))));
        x.extend(p.vowel);
        x.extend(PLACES.map(|pl| f64::from(u8::from(p.place.as_deref() == Some(pl)))));
        x.extend(MANNERS.map(|m| f64::from(u8::from(p.manner.as_deref() == Some(m)))));
        x.push(f64::from(u8::from(p.labial)));
        x
    }
}

/// What to do with a label no phone set knows.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum UnknownLabels {
    /// Refuse the labels, naming the label and its times.
    #[default]
    Refuse,
    /// Read each label given (as the file spells it) as the inventory's phone; refuse others.
    Map(Vec<(String, usize)>),
    /// Read it as the nearest phone: the same label in another set, else its letters alone, else
    /// its longest known beginning, else silence.
    Nearest,
}

impl UnknownLabels {
    /// `refuse`, `nearest`, or `map:LABEL=PHONE,…` (the phones in ARPAbet).
    pub fn parse(text: &str) -> Result<UnknownLabels, String> {
        match text.trim() {
            "refuse" => Ok(UnknownLabels::Refuse),
            "nearest" => Ok(UnknownLabels::Nearest),
            other => {
                let pairs = other.strip_prefix("map:").ok_or_else(|| {
                    format!("`{other}`: give refuse, nearest or map:LABEL=PHONE,… (e.g. map:dx=D,q=T)")
                })?;
                let inv = inventory();
                let map = pairs
                    .split(',')
                    .filter(|p| !p.trim().is_empty())
                    .map(|pair| {
                        let (label, phone) = pair
                            .split_once('=')
                            .ok_or_else(|| format!("`{pair}`: a mapping is LABEL=PHONE (e.g. dx=D)"))?;
                        let index = inv.lookup(PhoneSet::Arpabet, phone.trim()).ok_or_else(|| {
                            format!(
                                "`{pair}`: `{}` is not an ARPAbet phone of the inventory (e.g. D, AH, sil)",
                                phone.trim()
                            )
                        })?;
                        Ok((label.trim().to_string(), index))
                    })
                    .collect::<Result<Vec<_>, String>>()?;
                if map.is_empty() {
                    return Err("map: give at least one LABEL=PHONE".into());
                }
                Ok(UnknownLabels::Map(map))
            }
        }
    }
}

impl Inventory {
    /// The phone nearest to a `label` that `set` does not know, and how it was found.
    fn nearest(&self, set: PhoneSet, label: &str) -> (usize, &'static str) {
        const SETS: [PhoneSet; 3] = [PhoneSet::Arpabet, PhoneSet::Ipa, PhoneSet::Mocha];
        let anywhere = |l: &str| {
            std::iter::once(set).chain(SETS.into_iter().filter(|&s| s != set)).find_map(|s| self.lookup(s, l))
        };
        if let Some(i) = SETS.into_iter().filter(|&s| s != set).find_map(|s| self.lookup(s, label)) {
            return (i, "the same label in another set");
        }
        let letters: String = label.chars().filter(|c| c.is_alphabetic() || "@ɪʊəɛɔæɑʌɜ".contains(*c)).collect();
        if !letters.is_empty()
            && let Some(i) = anywhere(&letters)
        {
            return (i, "its letters alone");
        }
        let chars: Vec<char> = letters.chars().collect();
        for end in (1..chars.len()).rev() {
            if let Some(i) = anywhere(&chars[..end].iter().collect::<String>()) {
                return (i, "its longest known beginning");
            }
        }
        (self.silence(), "nothing like it: silence")
    }
}

/// Labels mapped to the inventory: `(start, end, phone index)`, in time order. `set` Auto picks
/// the set that recognises most labels. A label no set knows is refused.
pub fn map_labels(
    intervals: &[crate::anim::Interval],
    set: PhoneSet,
) -> Result<(PhoneSet, Vec<TimedPhone>), PhoneError> {
    map_labels_with(intervals, set, &UnknownLabels::Refuse).map(|(set, phones, _)| (set, phones))
}

/// [`map_labels`], with labels no set knows read as `unknown` says; the third part names each
/// such label with the phone it was read as (`dx → D (the same label in another set)`).
pub fn map_labels_with(
    intervals: &[crate::anim::Interval],
    set: PhoneSet,
    unknown: &UnknownLabels,
) -> Result<(PhoneSet, Vec<TimedPhone>, Vec<String>), PhoneError> {
    let inv = inventory();
    let set = if set == PhoneSet::Auto { inv.detect(intervals.iter().map(|i| i.label.as_str())) } else { set };
    let mut out = Vec::with_capacity(intervals.len());
    let mut read_as: Vec<String> = Vec::new();
    for iv in intervals {
        let phone = match (inv.lookup(set, &iv.label), unknown) {
            (Some(phone), _) => phone,
            (None, UnknownLabels::Map(map)) if map.iter().any(|(l, _)| *l == iv.label.trim()) => {
                let phone = map.iter().find(|(l, _)| *l == iv.label.trim()).map(|m| m.1).expect("found");
                note(&mut read_as, format!("{} → {} (as mapped)", iv.label.trim(), inv.phones[phone].symbol));
                phone
            }
            (None, UnknownLabels::Nearest) => {
                let (phone, how) = inv.nearest(set, iv.label.trim());
                note(&mut read_as, format!("{} → {} ({how})", iv.label.trim(), inv.phones[phone].symbol));
                phone
            }
            (None, _) => {
                return Err(PhoneError::Unknown { label: iv.label.clone(), start_s: iv.start_s, end_s: iv.end_s, set });
            }
        };
        out.push((iv.start_s, iv.end_s, phone));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((set, out, read_as))
}

/// Adds `line` to `notes` unless it is there.
fn note(notes: &mut Vec<String>, line: String) {
    if !notes.contains(&line) {
        notes.push(line);
    }
}
