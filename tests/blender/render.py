"""Renders a facefactor GLB in headless Blender at a time of its animation, from the front, after
importing it as scripts/blender_import.py does (for the docs' comparison picture).

    blender -b --factory-startup --python tests/blender/render.py -- face.glb out.png FPS TIME SIZE
"""

import math
import os
import sys

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1 :]
glb, out, fps, time, size = argv[0], argv[1], float(argv[2]), float(argv[3]), int(argv[4])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from blender_import import import_face  # noqa: E402

bpy.ops.wm.read_factory_settings(use_empty=True)
faces = import_face(glb, fps)
scene = bpy.context.scene
frame = time * scene.render.fps
scene.frame_set(int(frame), subframe=frame - int(frame))

# Frame the face: its bounding box seen from the front (Blender's -y is glTF's +z).
corners = [obj.matrix_world @ Vector(c) for obj in faces for c in obj.bound_box]
lo = Vector([min(c[i] for c in corners) for i in range(3)])
hi = Vector([max(c[i] for c in corners) for i in range(3)])
centre, extent = (lo + hi) / 2, max(hi.x - lo.x, hi.z - lo.z)
camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
camera.data.lens_unit = "FOV"
camera.data.angle = math.radians(30)
camera.location = centre + Vector((0, -2.2 * extent, 0))
camera.rotation_euler = (math.radians(90), 0, 0)
scene.collection.objects.link(camera)
scene.camera = camera
key = bpy.data.objects.new("key", bpy.data.lights.new("key", "SUN"))
key.data.energy = 3.0
key.data.angle = math.radians(25)  # a soft key, as facefactor's shadows are
key.rotation_euler = (math.radians(60), math.radians(-20), math.radians(-25))
scene.collection.objects.link(key)
fill = bpy.data.objects.new("fill", bpy.data.lights.new("fill", "SUN"))
fill.data.energy = 1.2
fill.data.angle = math.radians(40)
fill.rotation_euler = (math.radians(75), math.radians(15), math.radians(35))
scene.collection.objects.link(fill)
world = bpy.data.worlds.new("world")
world.color = (0.024, 0.028, 0.035)
scene.world = world

# Cycles on the CPU: it draws the importer's materials whole (vertex colours times textures, so
# the irises show), where Workbench shows one or the other.
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 32
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise

scene.render.resolution_x = scene.render.resolution_y = size
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
