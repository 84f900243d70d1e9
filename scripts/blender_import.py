"""Import a facefactor glTF export into Blender so that its factors play as facefactor plays them.

    blender --python scripts/blender_import.py -- face.glb [--fps 30]

Blender's glTF importer turns each morph target into a shape key and the weights animation into
shape-key curves, but gives every key the slider range [min(0, rest weight), 1] and clamps the key
to that range when it evaluates: a factor at -2σ (an open jaw) would play as 0 and one at +2σ as 1.
This widens every facefactor key to Blender's limits, [-10, 10] σ, and sets the scene's frame
range to the animation. It also works around Blender 3.4's importer needing `numpy.bool`, which
numpy 1.24 removed.
"""

import sys

import bpy
import numpy

SLIDER_LIMIT = 10.0  # the widest range Blender allows a shape key


def import_face(path, fps=None):
    """Imports the file; returns the objects that carry facefactor's shape keys."""
    if "bool" not in numpy.__dict__:
        numpy.bool = bool  # Blender 3.4's importer still uses the removed alias
    if fps:
        bpy.context.scene.render.fps = int(round(fps))
    bpy.ops.import_scene.gltf(filepath=path)
    faces = []
    for obj in bpy.context.scene.objects:
        keys = obj.data.shape_keys if obj.type == "MESH" else None
        if keys is None:
            continue
        for block in keys.key_blocks[1:]:  # the first is the basis
            block.slider_min = -SLIDER_LIMIT
            block.slider_max = SLIDER_LIMIT
        faces.append(obj)
        action = keys.animation_data.action if keys.animation_data else None
        if action is not None:
            start, end = action.frame_range
            bpy.context.scene.frame_start = int(start)
            bpy.context.scene.frame_end = int(round(end))
    return faces


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    if not argv:
        sys.exit("usage: blender --python scripts/blender_import.py -- face.glb [--fps N]")
    fps = float(argv[argv.index("--fps") + 1]) if "--fps" in argv else None
    imported = import_face(argv[0], fps)
    print(f"facefactor: {len(imported)} object(s) with factor shape keys, widened to ±{SLIDER_LIMIT:g}")
