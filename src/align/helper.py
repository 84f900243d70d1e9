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
import multiprocessing
import os
import sys
from importlib.metadata import version

from pocketsphinx import Decoder


# Long recordings are aligned in chunks, since PocketSphinx's search grows faster than the audio:
# a window of WINDOW frames is aligned with the words its share of the recording should hold, the
# words up to the last pause in its first part are kept as one chunk, and the window moves on
# there. Each chunk is then aligned whole (words, phones, fit) in a pool of processes, while the
# next are found; "progress DONE TOTAL" lines on standard error count the seconds aligned.
WINDOW = 3000
FRAME_BYTES = 320  # 10 ms of 16 kHz 16-bit samples


def new_decoder(added):
    decoder = Decoder(samprate=16000, bestpath=False, loglevel="FATAL")
    for i, (word, *phones) in enumerate(added):
        decoder.add_word(word, " ".join(phones), i == len(added) - 1)
    decoder.add_allphone_file("free", None)
    return decoder


def decode(decoder, raw):
    decoder.start_utt()
    decoder.process_raw(raw, full_utt=True)
    decoder.end_utt()


def align_words(decoder, raw, words):
    """The words' segments (start frame, end frame, name, log acoustic score), or None."""
    decoder.set_align_text(" ".join(words))
    decode(decoder, raw)
    segments = decoder.seg()
    if segments is None:
        return None
    return [(s.start_frame, s.end_frame, s.word, math.log(max(s.ascore, 1e-300))) for s in segments]


def plan_chunks(decoder, raw, words):
    """Yields (first frame, frames, first word, words) of each chunk in turn."""
    total = len(raw) // FRAME_BYTES
    at, i = 0, 0
    while total - at > WINDOW * 3 // 2 and len(words) - i > 1:
        # The words the window's share of the audio should hold; fewer or more where they cannot
        # be said in it (the speech runs faster or slower there).
        share = WINDOW * (len(words) - i) / (total - at)
        audio = raw[at * FRAME_BYTES : (at + WINDOW) * FRAME_BYTES]
        for scale in (1.0, 0.9, 1.1, 0.8, 1.2, 0.7):
            segments = align_words(decoder, audio, words[i : i + max(1, round(share * scale))])
            if segments is not None:
                break
        if segments is None:
            break
        # The last pause in the window's first 60 %, and the words before it.
        cut, count, said = None, 0, 0
        for start, end, word, _ in segments:
            if word.startswith("<") or word.startswith("["):
                if end - start >= 5 and (start + end) // 2 <= WINDOW * 3 // 5 and said > 0:
                    cut, count = (start + end) // 2, said
            elif word != "(NULL)":
                said += 1
        if cut is None:
            break
        yield at, cut, i, count
        at, i = at + cut, i + count
    yield at, total - at, i, len(words) - i


def align_chunk(decoder, raw, words, offset):
    """The chunk's words with their phones and fits, frames from the recording's start; None
    where the words cannot be said in it."""
    segments = align_words(decoder, raw, words)
    if segments is None:
        return None
    forced = {start: score for start, _, _, score in segments}
    decoder.set_alignment()
    decode(decoder, raw)
    alignment = decoder.get_alignment()
    if alignment is None:
        return None
    # The free phone loop (uniform phone probabilities): the best the audio fits any phones.
    decoder.activate_search("free")
    decode(decoder, raw)
    free = [(s.start_frame, s.end_frame, math.log(max(s.ascore, 1e-300))) for s in decoder.seg() or []]

    def fit(start, frames):
        end = start + frames - 1
        best = sum(p * (min(end, b) - max(start, a) + 1) / (b - a + 1) for a, b, p in free if min(end, b) >= max(start, a))
        return 1000.0 * (forced.get(start, best) - best) / max(frames, 1)

    out = []
    for w in alignment:
        phones = [{"phone": p.name, "start": p.start + offset, "frames": p.duration} for p in w]
        out.append(
            {"word": w.name, "start": w.start + offset, "frames": w.duration, "fit": fit(w.start, w.duration), "phones": phones}
        )
    return out


worker = None


def start_worker(added):
    global worker
    worker = new_decoder(added)


def run_chunk(job):
    raw, words, offset = job
    return align_chunk(worker, raw, words, offset)


def main():
    raw_path, words_path = sys.argv[1], sys.argv[2]
    words = open(words_path, encoding="utf-8").read().split()
    added = []
    if len(sys.argv) > 3:
        added = [line.split() for line in open(sys.argv[3], encoding="utf-8") if line.strip()]
    decoder = new_decoder(added)
    unknown = sorted({w for w in words if decoder.lookup_word(w) is None})
    if unknown:
        json.dump({"unknown": unknown}, sys.stdout)
        return
    raw = open(raw_path, "rb").read()
    total = len(raw) // FRAME_BYTES
    if total <= WINDOW * 3 // 2:
        results = [align_chunk(decoder, raw, words, 0)]
    else:
        # Chunks are aligned two at a time while the next are found.
        context = multiprocessing.get_context("fork")
        with context.Pool(max(1, min(2, os.cpu_count() or 1)), start_worker, (added,)) as pool:
            pending = []
            for at, frames, i, count in plan_chunks(decoder, raw, words):
                job = (raw[at * FRAME_BYTES : (at + frames) * FRAME_BYTES], words[i : i + count], at)
                pending.append((frames, pool.apply_async(run_chunk, (job,))))
            results, done = [], 0
            for frames, result in pending:
                results.append(result.get())
                done += frames
                print(f"progress {done // 100} {total // 100}", file=sys.stderr, flush=True)
    if any(r is None for r in results):
        json.dump({"words": [], "failed": True}, sys.stdout)
        return
    out = [w for r in results for w in r]
    json.dump({"words": out, "aligner": "PocketSphinx " + version("pocketsphinx") + ", US English"}, sys.stdout)


main()
