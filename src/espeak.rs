//! Words alone in, a voice out: eSpeak NG says the words and reports each phone as it starts, so
//! the sound and the phone labels the face says come from one synthesis and agree to the sample.
//!
//! The library is Debian's `libespeak-ng1` (`scripts/setup` installs it). It is loaded at run
//! time, so the build needs nothing of it and every other command runs without it. Its phones
//! arrive in IPA and are read through the inventory's IPA spellings (`speech::phoneset`); one
//! that spells several phones (ɑːɹ) is split evenly among them. eSpeak keeps one global state, so
//! every synthesis holds a lock.

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::sync::{Mutex, OnceLock};

use crate::anim::Interval;
use crate::speech::{PhoneSet, inventory};

#[derive(Debug, thiserror::Error)]
pub enum VoiceError {
    #[error("eSpeak NG is not installed ({0}): run scripts/setup, or `apt-get install libespeak-ng1` (Debian, Ubuntu)")]
    NotInstalled(String),
    #[error("eSpeak NG could not start: its data (espeak-ng-data) is missing")]
    Start,
    #[error("eSpeak NG has no voice `{0}` (`espeak-ng --voices` lists them, e.g. en-us, en-gb, en-us+f3)")]
    UnknownVoice(String),
    #[error("eSpeak NG failed to say the words (its error {0})")]
    Synthesis(i32),
    #[error("eSpeak NG said /{0}/, which no phone of the inventory spells")]
    UnknownPhone(String),
    #[error("the words hold nothing to say")]
    Silent,
}

/// How the voice speaks.
#[derive(Clone, Debug, PartialEq)]
pub struct VoiceSettings {
    /// An eSpeak NG voice, e.g. `en-us`, `en-gb`, `en-us+f3`.
    pub voice: String,
    /// Speaking rate in words per minute (eSpeak's default is 175).
    pub words_per_minute: u32,
    /// Pitch, 0 to 99 (eSpeak's default is 50).
    pub pitch: u32,
}

impl Default for VoiceSettings {
    fn default() -> Self {
        VoiceSettings { voice: "en-us".into(), words_per_minute: DEFAULT_WPM, pitch: 50 }
    }
}

/// eSpeak NG's own speaking rate, in words per minute.
pub const DEFAULT_WPM: u32 = 175;

/// What the voice said: its sound, and its words and phones (ARPAbet, silences `sil`) with the
/// times at which it said them.
#[derive(Clone, Debug)]
pub struct Spoken {
    pub samples: Vec<i16>,
    pub rate_hz: u32,
    pub words: Vec<Interval>,
    pub phones: Vec<Interval>,
    /// The engine and its version, e.g. "eSpeak NG 1.51".
    pub engine: String,
}

impl Spoken {
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / self.rate_hz as f64
    }

    /// The sound as a 16-bit mono WAV file.
    pub fn wav(&self) -> Vec<u8> {
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: self.rate_hz,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut bytes = std::io::Cursor::new(Vec::new());
        let mut writer = hound::WavWriter::new(&mut bytes, spec).expect("a WAV header fits in memory");
        for &s in &self.samples {
            writer.write_sample(s).expect("memory takes every sample");
        }
        writer.finalize().expect("memory takes the header");
        bytes.into_inner()
    }
}

/// Says `text` with the voice.
pub fn say(text: &str, settings: &VoiceSettings) -> Result<Spoken, VoiceError> {
    let engine = engine()?;
    let _one_at_a_time = engine.lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let name = CString::new(settings.voice.as_str()).map_err(|_| VoiceError::UnknownVoice(settings.voice.clone()))?;
    let text_c = CString::new(text.replace('\0', " ")).map_err(|_| VoiceError::Silent)?;
    let mut heard = Heard::default();
    // SAFETY: the functions are libespeak-ng's, with the signatures of its speak_lib.h; the lock
    // keeps its global state to one caller, and `heard` outlives the synchronous synthesis that
    // writes it through the callback's user data.
    unsafe {
        // By voice or file name (en-us, en-us+f3), else by language (en-gb), as espeak-ng's own
        // command line does.
        if (engine.set_voice_by_name)(name.as_ptr()) != 0 {
            let by_language = VoiceSpec {
                name: std::ptr::null(),
                languages: name.as_ptr(),
                identifier: std::ptr::null(),
                gender: 0,
                age: 0,
                variant: 0,
                spare_byte: 0,
                score: 0,
                spare: std::ptr::null_mut(),
            };
            if (engine.set_voice_by_properties)(&by_language) != 0 {
                return Err(VoiceError::UnknownVoice(settings.voice.clone()));
            }
        }
        (engine.set_parameter)(PARAMETER_RATE, settings.words_per_minute as c_int, 0);
        (engine.set_parameter)(PARAMETER_PITCH, settings.pitch.min(99) as c_int, 0);
        (engine.set_synth_callback)(collect);
        let bytes = text_c.as_bytes_with_nul();
        let status = (engine.synth)(
            bytes.as_ptr().cast(),
            bytes.len(),
            0,
            POSITION_CHARACTER,
            0,
            CHARS_UTF8,
            std::ptr::null_mut(),
            (&mut heard as *mut Heard).cast(),
        );
        if status != 0 {
            return Err(VoiceError::Synthesis(status));
        }
        (engine.synchronize)();
    }
    heard.spoken(text, engine.rate_hz as u32, &engine.version)
}

/// What the callback gathers: the samples and the phone and word events with their samples.
#[derive(Default)]
struct Heard {
    samples: Vec<i16>,
    /// (sample, IPA) at each phone's start.
    phones: Vec<(usize, String)>,
    /// (sample, first character, characters) at each word's start; characters count from 1.
    words: Vec<(usize, usize, usize)>,
}

impl Heard {
    fn spoken(self, text: &str, rate_hz: u32, engine: &str) -> Result<Spoken, VoiceError> {
        let end = self.samples.len();
        let seconds = |sample: usize| sample.min(end) as f64 / rate_hz as f64;
        let mut phones: Vec<Interval> = Vec::new();
        for (i, (start, ipa)) in self.phones.iter().enumerate() {
            let stop = self.phones.get(i + 1).map_or(end, |p| p.0);
            if stop <= *start {
                continue;
            }
            let parts = arpabet(ipa)?;
            let share = (stop - start) as f64 / parts.len() as f64;
            for (k, label) in parts.into_iter().enumerate() {
                let from = seconds(start + (k as f64 * share).round() as usize);
                let to = seconds(start + ((k + 1) as f64 * share).round() as usize);
                match phones.last_mut() {
                    Some(last) if last.label == SILENCE && label == SILENCE => last.end_s = to,
                    _ => phones.push(Interval { start_s: from, end_s: to, label }),
                }
            }
        }
        // Before the first phone and after the last: silence.
        if let Some(first) = phones.first()
            && first.start_s > 0.0
        {
            phones.insert(0, Interval { start_s: 0.0, end_s: first.start_s, label: SILENCE.into() });
        }
        if phones.iter().all(|p| p.label == SILENCE) {
            return Err(VoiceError::Silent);
        }
        let chars: Vec<char> = text.chars().collect();
        let mut words: Vec<Interval> = Vec::new();
        for (i, &(start, first, count)) in self.words.iter().enumerate() {
            let stop = self.words.get(i + 1).map_or(end, |w| w.0);
            let spoken: Vec<&Interval> = phones
                .iter()
                .filter(|p| p.label != SILENCE && p.start_s >= seconds(start) && p.start_s < seconds(stop))
                .collect();
            let (Some(a), Some(b)) = (spoken.first(), spoken.last()) else { continue };
            let word: String = chars.iter().skip(first.saturating_sub(1)).take(count).collect();
            let word = word.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'').to_lowercase();
            words.push(Interval { start_s: a.start_s, end_s: b.end_s, label: word });
        }
        Ok(Spoken { samples: self.samples, rate_hz, words, phones, engine: engine.to_string() })
    }
}

const SILENCE: &str = "sil";

/// The ARPAbet phones an IPA string of eSpeak's spells, longest spelling first ("aɪ" before "a");
/// a pause (eSpeak's `_`, or nothing) is silence.
fn arpabet(ipa: &str) -> Result<Vec<String>, VoiceError> {
    let inventory = inventory();
    // eSpeak's reduced vowel ᵻ (the second of "roses") is the inventory's ɪ.
    let chars: Vec<char> =
        ipa.chars().map(|c| if c == 'ᵻ' { 'ɪ' } else { c }).filter(|c| !IGNORED.contains(c)).collect();
    if chars.iter().all(|&c| c == '_' || c == ':') {
        return Ok(vec![SILENCE.into()]);
    }
    let mut parts = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let found = (i + 1..=chars.len()).rev().find_map(|j| {
            let s: String = chars[i..j].iter().collect();
            inventory.lookup(PhoneSet::Ipa, &s).map(|k| (j, k))
        });
        match found {
            Some((j, k)) => {
                parts.push(inventory.phones[k].symbol.clone());
                i = j;
            }
            None => return Err(VoiceError::UnknownPhone(ipa.to_string())),
        }
    }
    Ok(parts)
}

/// Marks that carry no phone of their own: stress, length, syllabicity, ties.
const IGNORED: [char; 7] = ['ˈ', 'ˌ', 'ː', 'ˑ', '\u{0329}', '\u{0361}', '\u{035C}'];

// --- libespeak-ng, as its speak_lib.h declares it ---

const OUTPUT_SYNCHRONOUS: c_int = 2;
const INITIALIZE_PHONEME_EVENTS: c_int = 0x0001;
const INITIALIZE_PHONEME_IPA: c_int = 0x0002;
const INITIALIZE_DONT_EXIT: c_int = 0x8000;
const POSITION_CHARACTER: c_int = 1;
const CHARS_UTF8: c_uint = 1;
const PARAMETER_RATE: c_int = 1;
const PARAMETER_PITCH: c_int = 3;
const EVENT_LIST_TERMINATED: c_int = 0;
const EVENT_WORD: c_int = 1;
const EVENT_PHONEME: c_int = 7;

#[repr(C)]
struct Event {
    kind: c_int,
    unique_identifier: c_uint,
    text_position: c_int,
    length: c_int,
    audio_position: c_int,
    sample: c_int,
    user_data: *mut c_void,
    id: EventId,
}

#[repr(C)]
union EventId {
    number: c_int,
    name: *const c_char,
    string: [u8; 8],
}

/// speak_lib.h's `espeak_VOICE`: what a voice is chosen by.
#[repr(C)]
struct VoiceSpec {
    name: *const c_char,
    languages: *const c_char,
    identifier: *const c_char,
    gender: u8,
    age: u8,
    variant: u8,
    spare_byte: u8,
    score: c_int,
    spare: *mut c_void,
}

type Callback = unsafe extern "C" fn(*mut i16, c_int, *mut Event) -> c_int;

/// The loaded library's entry points, its sample rate and version.
struct Engine {
    _library: libloading::Library,
    set_voice_by_name: unsafe extern "C" fn(*const c_char) -> c_int,
    set_voice_by_properties: unsafe extern "C" fn(*const VoiceSpec) -> c_int,
    set_parameter: unsafe extern "C" fn(c_int, c_int, c_int) -> c_int,
    set_synth_callback: unsafe extern "C" fn(Callback),
    synth: unsafe extern "C" fn(*const c_void, usize, c_uint, c_int, c_uint, c_uint, *mut c_uint, *mut c_void) -> c_int,
    synchronize: unsafe extern "C" fn() -> c_int,
    rate_hz: c_int,
    version: String,
    lock: Mutex<()>,
}

/// The library, loaded and started once per process.
fn engine() -> Result<&'static Engine, VoiceError> {
    static ENGINE: OnceLock<Result<Engine, VoiceError>> = OnceLock::new();
    match ENGINE.get_or_init(load) {
        Ok(engine) => Ok(engine),
        Err(VoiceError::NotInstalled(why)) => Err(VoiceError::NotInstalled(why.clone())),
        Err(_) => Err(VoiceError::Start),
    }
}

fn load() -> Result<Engine, VoiceError> {
    const NAMES: [&str; 4] = ["libespeak-ng.so.1", "libespeak-ng.so", "libespeak-ng.1.dylib", "libespeak-ng.dll"];
    let mut why = String::new();
    // SAFETY: loading libespeak-ng runs no code of it beyond its initialisers; each symbol is
    // read with the type speak_lib.h gives it.
    unsafe {
        let library = NAMES
            .iter()
            .find_map(|name| match libloading::Library::new(name) {
                Ok(l) => Some(l),
                Err(e) => {
                    if why.is_empty() {
                        why = e.to_string();
                    }
                    None
                }
            })
            .ok_or(VoiceError::NotInstalled(why))?;
        let initialize: unsafe extern "C" fn(c_int, c_int, *const c_char, c_int) -> c_int =
            function(&library, b"espeak_Initialize\0")?;
        let info: unsafe extern "C" fn(*mut *const c_char) -> *const c_char = function(&library, b"espeak_Info\0")?;
        let rate_hz = initialize(
            OUTPUT_SYNCHRONOUS,
            0,
            std::ptr::null(),
            INITIALIZE_PHONEME_EVENTS | INITIALIZE_PHONEME_IPA | INITIALIZE_DONT_EXIT,
        );
        if rate_hz <= 0 {
            return Err(VoiceError::Start);
        }
        let version = info(std::ptr::null_mut());
        let version =
            if version.is_null() { "?".into() } else { CStr::from_ptr(version).to_string_lossy().into_owned() };
        Ok(Engine {
            set_voice_by_name: function(&library, b"espeak_SetVoiceByName\0")?,
            set_voice_by_properties: function(&library, b"espeak_SetVoiceByProperties\0")?,
            set_parameter: function(&library, b"espeak_SetParameter\0")?,
            set_synth_callback: function(&library, b"espeak_SetSynthCallback\0")?,
            synth: function(&library, b"espeak_Synth\0")?,
            synchronize: function(&library, b"espeak_Synchronize\0")?,
            rate_hz,
            version: format!("eSpeak NG {version}"),
            lock: Mutex::new(()),
            _library: library,
        })
    }
}

/// The library's function `name`, as the type `T` its header gives it.
///
/// # Safety
/// `T` must be the function's true type.
unsafe fn function<T: Copy>(library: &libloading::Library, name: &[u8]) -> Result<T, VoiceError> {
    // SAFETY: as the caller promises.
    unsafe { library.get::<T>(name).map(|f| *f).map_err(|e| VoiceError::NotInstalled(e.to_string())) }
}

/// eSpeak's callback: a block of samples and the events within it, ended by a terminator.
unsafe extern "C" fn collect(wav: *mut i16, count: c_int, events: *mut Event) -> c_int {
    // SAFETY: eSpeak passes `count` samples at `wav` (or none) and an event list ended by
    // EVENT_LIST_TERMINATED; every entry, the terminator too, carries the user data `say` passed:
    // its `Heard`.
    unsafe {
        let Some(heard) = events.as_ref().and_then(|e| (e.user_data as *mut Heard).as_mut()) else { return 0 };
        let mut event = events;
        while (*event).kind != EVENT_LIST_TERMINATED {
            let e = &*event;
            let sample = e.sample.max(0) as usize;
            match e.kind {
                EVENT_PHONEME => {
                    let bytes = e.id.string;
                    let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
                    let ipa = String::from_utf8_lossy(&bytes[..len]).into_owned();
                    // A switch of language, e.g. "(en)" before a foreign word, is not a phone.
                    if !ipa.starts_with('(') {
                        heard.phones.push((sample, ipa));
                    }
                }
                EVENT_WORD => heard.words.push((sample, e.text_position.max(0) as usize, e.length.max(0) as usize)),
                _ => {}
            }
            event = event.add(1);
        }
        if !wav.is_null() && count > 0 {
            heard.samples.extend_from_slice(std::slice::from_raw_parts(wav, count as usize));
        }
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn espeak_ipa_reads_as_arpabet() {
        let read = |ipa: &str| arpabet(ipa).unwrap().join(" ");
        assert_eq!(read("aɪ"), "AY");
        assert_eq!(read("ˈæ"), "AE");
        assert_eq!(read("ɑːɹ"), "AA R");
        assert_eq!(read("oʊ"), "OW");
        assert_eq!(read("ᵻ"), "IH");
        assert_eq!(read("_:"), "sil");
        assert_eq!(read(""), "sil");
        assert!(matches!(arpabet("ʘ"), Err(VoiceError::UnknownPhone(_))));
    }

    /// The voice says the words' phones in order, and each phone starts where the sound does:
    /// the first after the silence before the voice, the last ending where it falls silent.
    #[test]
    fn the_voice_says_the_phones_of_the_words_where_its_sound_is() {
        let spoken = say("Five fine vans", &VoiceSettings::default()).unwrap();
        let phones: Vec<&str> = spoken.phones.iter().map(|p| p.label.as_str()).filter(|l| *l != "sil").collect();
        assert_eq!(phones.join(" "), "F AY V F AY N V AE N Z");
        let words: Vec<&str> = spoken.words.iter().map(|w| w.label.as_str()).collect();
        assert_eq!(words, ["five", "fine", "vans"]);
        // Contiguous, from 0 to the sound's end.
        assert_eq!(spoken.phones[0].start_s, 0.0);
        for pair in spoken.phones.windows(2) {
            assert!((pair[0].end_s - pair[1].start_s).abs() < 1e-9 && pair[0].start_s < pair[0].end_s, "{pair:?}");
        }
        assert!((spoken.phones.last().unwrap().end_s - spoken.duration_s()).abs() < 1e-9);
        // The sound's energy (10 ms windows, above −40 dB of the loudest) begins and ends within
        // 20 ms of the first and last phones said.
        let window = spoken.rate_hz as usize / 100;
        let energy: Vec<f64> = spoken
            .samples
            .chunks(window)
            .map(|c| c.iter().map(|&s| (s as f64).powi(2)).sum::<f64>() / c.len() as f64)
            .collect();
        let peak = energy.iter().cloned().fold(0.0, f64::max);
        let loud: Vec<usize> = (0..energy.len()).filter(|&i| energy[i] > peak * 1e-4).collect();
        let (onset, offset) = (loud[0] as f64 * 0.01, (loud[loud.len() - 1] + 1) as f64 * 0.01);
        let said: Vec<&Interval> = spoken.phones.iter().filter(|p| p.label != "sil").collect();
        assert!(
            (said[0].start_s - onset).abs() < 0.02,
            "first phone at {:.3} s, sound from {onset:.3} s",
            said[0].start_s
        );
        let last = said[said.len() - 1].end_s;
        assert!((last - offset).abs() < 0.02, "last phone to {last:.3} s, sound to {offset:.3} s");
    }
}
