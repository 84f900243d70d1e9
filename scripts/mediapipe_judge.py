"""An outside judge of the mouth: MediaPipe Face Mesh (PyPI `mediapipe` 0.10.14, trained on
photographs of real faces) reads facefactor's renders as it would read a person.

    pip install mediapipe==0.10.14 && python3 scripts/mediapipe_judge.py [--bin target/release/facefactor] [--shadows]

Per head (the default head; the ICT FaceKit head when ../shared/data has it, and ICT driven with
its own jaw and mouth shapes as a prior, `ict_prior`) it reports
- the inner-lip aperture (landmarks 13–14) over the eye-corner distance (33–263) at f1 = +2 … −3σ
  from the front, which should grow as the jaw opens (`monotone`), and the same signed, negative
  where 14 lies above 13 as lips pressed together put it (`monotone_signed`);
- on the HPRC F01 resynthesis (640×480 frames, the worked example of docs/guide/sequences.md), the Pearson r of that
  aperture with the EMA lip aperture (UL.z − LL.z), and of the chin drop (landmarks 1–152, over the
  eye-corner distance) with the EMA jaw height (JAW.z);
- beside them, what bounds those readings independently of MediaPipe: the same correlations for
  the model's own reconstruction of UL.z − LL.z and JAW.z from the scores the frames were drawn
  with (`r_aperture_model`, `r_jaw_model`: what a head that draws its driver faithfully reads),
  and for the lips' opening measured in the frames' pixels, the longest run of
  pixels that are neither skin nor lip in the mouth's centre column (`r_aperture_pixels`).
It prints one JSON object. Not part of the test command (MediaPipe is a Python tool).
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import warnings

import numpy as np
from PIL import Image

warnings.filterwarnings("ignore")
import mediapipe as mp  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "..", "shared", "data")
F1_VALUES = [2.0, 1.0, 0.0, -1.0, -2.0, -3.0]


def landmarks(mesh, path):
    image = np.array(Image.open(path).convert("RGB"))
    found = mesh.process(image).multi_face_landmarks
    if not found:
        return None
    h, w = image.shape[:2]
    return [(p.x * w, p.y * h) for p in found[0].landmark]


def measures(points):
    """(inner-lip aperture, chin drop, signed aperture), all over the eye-corner distance; None if
    no face. The signed aperture is negative where landmark 14 lies above 13 (lips pressed
    together, which the unsigned distance reads as a little open)."""
    if points is None:
        return None
    eyes = math.dist(points[33], points[263])
    signed = math.copysign(math.dist(points[13], points[14]), points[14][1] - points[13][1])
    return math.dist(points[13], points[14]) / eyes, math.dist(points[1], points[152]) / eyes, signed / eyes


def lip_gap(path, points):
    """The opening between the lips in the frame's pixels, over the eye-corner distance: the
    longest run of rows between the outer-lip landmarks 0 and 17, in a 5-pixel column through the
    inner-lip landmarks, that are neither skin nor lip: teeth (red not well above green, as it is
    on skin and lips in these renders) or the dark mouth. None if no face."""
    if points is None:
        return None
    image = np.asarray(Image.open(path).convert("RGB")).astype(float)
    x = int(round((points[13][0] + points[14][0]) / 2))
    top, bottom = max(int(points[0][1]), 0), int(points[17][1]) + 1
    column = image[top:bottom, max(x - 2, 0):x + 3].mean(axis=1)
    best = run = 0
    for opening in (column[:, 0] - column[:, 1] < 30) | (column[:, 0] < 100):
        run = run + 1 if opening else 0
        best = max(best, run)
    return best / math.dist(points[33], points[263])


def model_at(model_path, scores_path, times):
    """The model's own UL.z − LL.z and JAW.z (mm) from the scores, linearly interpolated at `times`."""
    model = json.load(open(model_path))
    with open(scores_path) as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    scores = np.array([[float(r[f"f{k + 1}"]) for k in range(len(model["factors"]))] for r in rows])
    index = {(v["marker"], v["axis"]): i for i, v in enumerate(model["variables"])}
    loading = np.array([f["loading"] for f in model["factors"]]).T * np.array(model["scale"])[:, None]

    def height(marker):
        i = index[(marker, 2)]
        return model["mean"][i] + scores @ loading[i]

    return np.interp(times, t, height("UL") - height("LL")), np.interp(times, t, height("JAW"))


def pearson(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    keep = np.isfinite(a) & np.isfinite(b)
    return float(np.corrcoef(a[keep], b[keep])[0, 1]) if keep.sum() > 2 else float("nan")


def run(binary, *args):
    subprocess.run([binary, *args], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "facefactor"))
    parser.add_argument("--shadows", action="store_true", help="render with the key light's shadows")
    args = parser.parse_args()
    light = ["--shadows"] if args.shadows else []
    heads = {"default": ([], ["--binding", os.path.join(ROOT, "assets", "bindings", "default-face-hprc.json")])}
    ict = os.path.join(DATA, "ict-facekit", "generic_neutral_mesh.obj")
    if os.path.exists(ict):
        heads["ict"] = (
            ["--mesh", ict, "--binding", os.path.join(ROOT, "assets", "bindings", "ict-facekit.json")],
            ["--mesh", ict, "--binding", os.path.join(ROOT, "assets", "bindings", "ict-facekit-hprc.json")],
        )
        shapes = os.path.join(DATA, "ict-facekit", "blendshapes")
        if os.path.isdir(shapes):
            prior = ["--prior", shapes, os.path.join(DATA, "ict-facekit", "jawOpen.obj")]
            heads["ict_prior"] = (heads["ict"][0] + prior, heads["ict"][1] + prior)
    take = os.path.join(DATA, "hprc-ema", "F01_B01_S01_R01_N")
    report = {}
    with tempfile.TemporaryDirectory() as tmp, mp.solutions.face_mesh.FaceMesh(
        static_image_mode=True, max_num_faces=1
    ) as mesh:
        model = os.path.join(tmp, "f01.json")
        scores = os.path.join(tmp, "f01-scores.csv")
        have_take = os.path.exists(take + ".ema.csv")
        if have_take:
            fit = ["fit", take + ".ema.csv", "--axes", "x=-y,y=x,z=z", "--no-align", "--jaw", "JAW"]
            run(args.bin, *fit, "--markers", "UL,LL,ML,JAW,JAWL", "-o", model)
            run(args.bin, "scores", model, take + ".ema.csv", "-o", scores)
        for name, (layout_rig, hprc_rig) in heads.items():
            entry = {"aperture_by_f1": {}, "signed_aperture_by_f1": {}}
            for f1 in F1_VALUES:
                still = os.path.join(tmp, f"{name}_{f1}.png")
                run(args.bin, "render", *layout_rig, *light, "--set", f"f1={f1}", "--shot", "face", "--size", "640x640", "-o", still)
                m = measures(landmarks(mesh, still))
                entry["aperture_by_f1"][f"{f1:+g}"] = None if m is None else round(m[0], 4)
                entry["signed_aperture_by_f1"][f"{f1:+g}"] = None if m is None else round(m[2], 4)
            for key, flag in (("aperture_by_f1", "monotone"), ("signed_aperture_by_f1", "monotone_signed")):
                values = [entry[key][f"{f:+g}"] for f in F1_VALUES]
                entry[flag] = all(a is not None and b is not None and a <= b for a, b in zip(values, values[1:]))
            if have_take:
                frames = os.path.join(tmp, f"{name}_frames")
                run(args.bin, "sequence", model, "--track", scores, *hprc_rig, *light, "--audio", take + ".wav",
                    "--shot", "face", "--size", "640x480", "--msaa", "1", "-o", frames)
                manifest = json.load(open(os.path.join(frames, "manifest.json")))
                paths = [os.path.join(frames, f"frame_{i:06d}.png") for i in range(manifest["frame_count"])]
                found = [landmarks(mesh, p) for p in paths]
                judged = [measures(points) for points in found]
                gaps = [lip_gap(p, points) for p, points in zip(paths, found)]
                aperture, chin = ema_at(take + ".ema.csv", manifest["times_s"])
                model_aperture, model_jaw = model_at(model, scores, manifest["times_s"])
                seen = [j for j in judged if j is not None]
                entry["hprc_frames"] = len(judged)
                entry["hprc_frames_with_a_face"] = len(seen)
                entry["r_aperture"] = round(pearson([j[0] if j else np.nan for j in judged], aperture), 3)
                # The chin drops as the jaw height falls: the correlation is negative; report its size.
                entry["r_chin_drop"] = round(-pearson([j[1] if j else np.nan for j in judged], chin), 3)
                entry["r_aperture_model"] = round(pearson(model_aperture, aperture), 3)
                entry["r_jaw_model"] = round(pearson(model_jaw, chin), 3)
                entry["r_aperture_pixels"] = round(pearson([np.nan if g is None else g for g in gaps], aperture), 3)
            report[name] = entry
    json.dump(report, sys.stdout, indent=2)
    print()


def ema_at(path, times):
    """UL.z − LL.z and JAW.z of the EMA recording, linearly interpolated at `times` (s)."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time_s"]) for r in rows])
    col = lambda name: np.array([float(r[name]) if r[name] not in ("", "NaN", "nan") else np.nan for r in rows])
    aperture = col("UL_pz") - col("LL_pz")
    jaw = col("JAW_pz")
    return np.interp(times, t, aperture), np.interp(times, t, jaw)


if __name__ == "__main__":
    main()
