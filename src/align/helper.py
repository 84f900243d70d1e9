# facefactor's forced aligner: PocketSphinx 5 (its US-English acoustic model and CMUdict, shipped
# inside the `pocketsphinx` wheel; nothing is fetched) aligns a transcript to 16 kHz mono 16-bit
# audio at word and phone level. facefactor runs it as a helper process:
#   python3 helper.py AUDIO.raw WORDS.txt [PRONUNCIATIONS.txt]
# and reads one JSON object from its standard output: {"words": [{"word", "start", "frames",
# "fit", "phones": [{"phone", "start", "frames"}]}]} in 10 ms frames, or {"unknown": [WORD, ...]}
# for words its dictionary lacks, or {"words": [], "failed": true} where the words cannot be said
# in the audio at all; "aligner" names it and its version. PRONUNCIATIONS.txt adds words the
# dictionary lacks, a line each: the word, then its phones (ARPAbet, no stress).
#
# A word's fit: how much worse the audio fits its phones than the best phones of a free phone loop
# over the same frames, as the mean per-frame log-likelihood ratio (natural log of PocketSphinx's
# scaled acoustic probabilities, times 1000). 0: as good as free recognition; a word that is not
# what was said falls far below (calibrated on HPRC in docs/guide/speech.md).
import json
import math
import sys
from importlib.metadata import version

from pocketsphinx import Decoder


def main():
    raw_path, words_path = sys.argv[1], sys.argv[2]
    words = open(words_path, encoding="utf-8").read().split()
    decoder = Decoder(samprate=16000, bestpath=False, loglevel="FATAL")
    if len(sys.argv) > 3:
        added = [line.split() for line in open(sys.argv[3], encoding="utf-8") if line.strip()]
        for i, (word, *phones) in enumerate(added):
            decoder.add_word(word, " ".join(phones), i == len(added) - 1)
    unknown = sorted({w for w in words if decoder.lookup_word(w) is None})
    if unknown:
        json.dump({"unknown": unknown}, sys.stdout)
        return
    raw = open(raw_path, "rb").read()

    def decode():
        decoder.start_utt()
        decoder.process_raw(raw, full_utt=True)
        decoder.end_utt()

    # The words, their acoustic probabilities, then (set_alignment) their phones within them.
    decoder.set_align_text(" ".join(words))
    decode()
    segments = decoder.seg()
    if segments is None:
        json.dump({"words": [], "failed": True}, sys.stdout)
        return
    forced = {s.start_frame: math.log(max(s.ascore, 1e-300)) for s in segments}
    decoder.set_alignment()
    decode()
    alignment = decoder.get_alignment()
    if alignment is None:
        json.dump({"words": [], "failed": True}, sys.stdout)
        return
    # The free phone loop (uniform phone probabilities): the best the audio fits any phones.
    decoder.add_allphone_file("free", None)
    decoder.activate_search("free")
    decode()
    free = [(s.start_frame, s.end_frame, math.log(max(s.ascore, 1e-300))) for s in decoder.seg() or []]

    def fit(start, frames):
        end = start + frames - 1
        best = sum(p * (min(end, b) - max(start, a) + 1) / (b - a + 1) for a, b, p in free if min(end, b) >= max(start, a))
        return 1000.0 * (forced.get(start, best) - best) / max(frames, 1)

    out = []
    for w in alignment:
        phones = [{"phone": p.name, "start": p.start, "frames": p.duration} for p in w]
        out.append({"word": w.name, "start": w.start, "frames": w.duration, "fit": fit(w.start, w.duration), "phones": phones})
    json.dump({"words": out, "aligner": "PocketSphinx " + version("pocketsphinx") + ", US English"}, sys.stdout)


main()
