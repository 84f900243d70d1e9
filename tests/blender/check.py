"""Imports a facefactor GLB in headless Blender, as scripts/blender_import.py does for users, and
writes what Blender made of it as JSON: the shape keys, their curves sampled at given times, and the
evaluated mesh (rest and deformed vertex positions, Blender axes) at each time.

    blender -b --factory-startup --python tests/blender/check.py -- [--plain] face.glb out.json FPS T1 [T2 ...]

--plain: Blender's own importer as shipped, nothing of ours run after it (the scene's frame rate
set before, and the importer's own `numpy.bool` bug on Debian's numpy worked around).
"""

import json
import os
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1 :]
plain = argv[0] == "--plain"
if plain:
    argv = argv[1:]
glb, out, fps, times = argv[0], argv[1], float(argv[2]), [float(t) for t in argv[3:]]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from blender_import import import_face  # noqa: E402

bpy.ops.wm.read_factory_settings(use_empty=True)
if plain:
    import numpy

    if "bool" not in numpy.__dict__:
        numpy.bool = bool
    bpy.context.scene.render.fps = int(round(fps))
    bpy.ops.import_scene.gltf(filepath=glb)
    faces = [o for o in bpy.context.scene.objects if o.type == "MESH" and o.data.shape_keys is not None]
else:
    faces = import_face(glb, fps)
scene = bpy.context.scene
report = {"fps": scene.render.fps, "objects": []}
for obj in faces:
    keys = obj.data.shape_keys
    blocks = keys.key_blocks
    action = keys.animation_data.action if keys.animation_data else None
    entry = {
        "name": obj.name,
        "shape_keys": [b.name for b in blocks[1:]],
        "slider_ranges": [[b.slider_min, b.slider_max] for b in blocks[1:]],
        "curves": {},
        "rest": [list(obj.matrix_world @ v.co) for v in blocks[0].data],
        "evaluated": [],
    }
    if action is not None:
        for curve in action.fcurves:
            entry["curves"][curve.data_path] = [curve.evaluate(t * scene.render.fps) for t in times]
    for t in times:
        frame = t * scene.render.fps
        scene.frame_set(int(frame), subframe=frame - int(frame))
        evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        mesh = evaluated.to_mesh()
        entry["evaluated"].append([list(evaluated.matrix_world @ v.co) for v in mesh.vertices])
        evaluated.to_mesh_clear()
    report["objects"].append(entry)
with open(out, "w") as f:
    json.dump(report, f)
