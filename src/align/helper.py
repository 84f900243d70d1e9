# facefactor's forced aligner: PocketSphinx 5 (its US-English acoustic model and CMUdict, shipped
# inside the `pocketsphinx` wheel; nothing is fetched) aligns a transcript to 16 kHz mono 16-bit
# audio at word and phone level. facefactor runs it as a helper process:
#   python3 helper.py AUDIO.raw WORDS.txt
# and reads one JSON object from its standard output: {"words": [{"word", "start", "frames",
# "score", "phones": [{"phone", "start", "frames", "score"}]}]} in 10 ms frames, or
# {"unknown": [WORD, ...]} for words its dictionary lacks; "aligner" names it and its version.
import json
import sys
from importlib.metadata import version

from pocketsphinx import Decoder


def main():
    raw_path, words_path = sys.argv[1], sys.argv[2]
    words = open(words_path, encoding="utf-8").read().split()
    decoder = Decoder(samprate=16000, bestpath=False, loglevel="FATAL")
    unknown = sorted({w for w in words if decoder.lookup_word(w) is None})
    if unknown:
        json.dump({"unknown": unknown}, sys.stdout)
        return
    raw = open(raw_path, "rb").read()
    decoder.set_align_text(" ".join(words))
    for _ in range(2):
        # First the words, then (set_alignment) their phones within them.
        decoder.start_utt()
        decoder.process_raw(raw, full_utt=True)
        decoder.end_utt()
        if _ == 0:
            decoder.set_alignment()
    alignment = decoder.get_alignment()
    if alignment is None:
        json.dump({"words": []}, sys.stdout)
        return
    out = []
    for w in alignment:
        phones = [{"phone": p.name, "start": p.start, "frames": p.duration, "score": p.score} for p in w]
        out.append({"word": w.name, "start": w.start, "frames": w.duration, "score": w.score, "phones": phones})
    json.dump({"words": out, "aligner": "PocketSphinx " + version("pocketsphinx") + ", US English"}, sys.stdout)


main()
