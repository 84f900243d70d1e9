//! When the lower lip rests on the upper teeth: the `labiodental` channel of a said track, from
//! the phones. The factors say where the jaw and lips are; the contact of /f v/ is a gesture of
//! its own (see `appearance::labiodental`), made for each labiodental phone: the lip arrives
//! ahead of the frication (the gesture anticipates the sound, as the bilabial closure does) and
//! holds it over the phone's middle, then leaves.

use super::model::Voice;
use super::phoneset::{TimedPhone, inventory};

/// How long before a labiodental phone the lip sets out, and after it that it is back (s).
const TRAVEL_S: f64 = 0.06;
/// How far into the phone (at most a quarter of it) the contact is whole, and as far before its
/// end (s): it holds over at least the phone's middle half.
const SETTLE_S: f64 = 0.03;

/// Whether inventory phone `phone` is made with the lower lip on the upper teeth.
pub fn is_labiodental(phone: usize) -> bool {
    inventory().phones[phone].place.as_deref() == Some("labiodental")
}

/// The contact (0 … 1) at `times` (s) for `labels` said with `voice` (its rate and the face's
/// offset from the sound, as [`super::SpeechModel::say`] applies them): 1 over each labiodental
/// phone's middle, easing in from 60 ms before it and out as long after.
pub fn labiodental(labels: &[TimedPhone], voice: &Voice, times: &[f64]) -> Vec<f64> {
    let spans: Vec<(f64, f64)> =
        labels.iter().filter(|l| is_labiodental(l.2)).map(|&(a, b, _)| (a / voice.rate, b / voice.rate)).collect();
    times
        .iter()
        .map(|&t| {
            let t = t - voice.av_offset_s;
            spans
                .iter()
                .map(|&(a, b)| {
                    let settle = SETTLE_S.min((b - a) / 4.0);
                    ease(a - TRAVEL_S, a + settle, t) * (1.0 - ease(b - settle, b + TRAVEL_S, t))
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// 0 before `from`, 1 after `to`, a smooth step between.
fn ease(from: f64, to: f64, t: f64) -> f64 {
    let x = ((t - from) / (to - from)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contact_is_whole_at_each_labiodental_middle_and_gone_between() {
        let inv = inventory();
        let [f, ay, v] = ["F", "AY", "V"].map(|p| inv.index(p).unwrap());
        assert!(is_labiodental(f) && is_labiodental(v) && !is_labiodental(ay));
        let labels = [(0.10, 0.20, f), (0.20, 0.50, ay), (0.50, 0.56, v)];
        let voice = Voice::default();
        let times = [0.0, 0.15, 0.35, 0.53, 0.70];
        let w = labiodental(&labels, &voice, &times);
        assert_eq!(w, vec![0.0, 1.0, 0.0, 1.0, 0.0]);
        // Anticipation: rising before /f/ begins, and the rate and the offset move it.
        let before = labiodental(&labels, &voice, &[0.08])[0];
        assert!(before > 0.0 && before < 1.0, "{before}");
        let slow = Voice { rate: 0.5, av_offset_s: 0.1, ..Voice::default() };
        assert_eq!(labiodental(&labels, &slow, &[0.30 + 0.1, 0.05 + 0.1]), vec![1.0, 0.0]);
    }
}
