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

# facefactor's close-up, as the GLB carries it; a GLB without one is framed by its bounding box
# seen from the front (Blender's -y is glTF's +z).
carried = next((o for o in bpy.data.objects if o.type == "CAMERA" and o.name.startswith("camera_face")), None)
camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
camera.data.lens_unit = "FOV"
camera.data.sensor_fit = "VERTICAL"
if carried is not None:
    camera.data.angle = carried.data.angle_y
    camera.matrix_world = carried.matrix_world.copy()
else:
    corners = [obj.matrix_world @ Vector(c) for obj in faces for c in obj.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, extent = (lo + hi) / 2, max(hi.x - lo.x, hi.z - lo.z)
    camera.data.angle = math.radians(30)
    camera.location = centre + Vector((0, -2.2 * extent, 0))
    camera.rotation_euler = (math.radians(90), 0, 0)
scene.collection.objects.link(camera)
scene.camera = camera
# facefactor's lights (shaders/face.wgsl). A Cycles sun of strength S lights a white diffuse
# surface facing it to S/π, and a uniform world of colour c lights one to c: so the key and fill
# are π times facefactor's, and the world is its sky (seen only as light; the camera sees the
# backdrop). glTF's +x, +y, +z are Blender's +x, +z, -y.
def sun(name, colour, strength, towards, angle):
    light = bpy.data.objects.new(name, bpy.data.lights.new(name, "SUN"))
    light.data.color, light.data.energy, light.data.angle = colour, strength, math.radians(angle)
    x, y, z = towards
    # A sun shines along its local -z: turn -z to point from the light toward the head.
    light.rotation_euler = Vector((-x, z, -y)).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(light)
sun("key", (1.0, 0.94, 0.86), 1.05 * math.pi, (-0.45, 0.55, 0.70), 10)
sun("fill", (0.50, 0.58, 0.72), 0.35 * math.pi, (0.70, 0.05, 0.55), 30)
world = bpy.data.worlds.new("world")
world.use_nodes = True
nodes, links = world.node_tree.nodes, world.node_tree.links
sky, backdrop = nodes.new("ShaderNodeBackground"), nodes.new("ShaderNodeBackground")
sky.inputs["Color"].default_value = (0.23, 0.22, 0.245, 1.0)  # the sky and the bounce, averaged
backdrop.inputs["Color"].default_value = (0.024, 0.028, 0.035, 1.0)
path, mix = nodes.new("ShaderNodeLightPath"), nodes.new("ShaderNodeMixShader")
links.new(path.outputs["Is Camera Ray"], mix.inputs["Fac"])
links.new(sky.outputs["Background"], mix.inputs[1])
links.new(backdrop.outputs["Background"], mix.inputs[2])
links.new(mix.outputs["Shader"], nodes["World Output"].inputs["Surface"])
scene.world = world

# Cycles on the CPU: it draws the importer's materials whole (vertex colours times textures, so
# the irises show), where Workbench shows one or the other.
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 32
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
scene.view_settings.view_transform = "Standard"  # plain sRGB, as facefactor writes (not Filmic)

scene.render.resolution_x = scene.render.resolution_y = size
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
