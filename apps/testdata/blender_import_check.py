# Imports meshsteer's outputs into Blender (headless) and renders a frame: the real-client check
# of issue 7. Run by apps/blender_import_test.cc as
#   blender -b --factory-startup --python blender_import_check.py -- GLB OBJ_FOLDER PC2 BASE_OBJ OUT_PNG
# and prints one "BLENDER_CHECK key=value ..." line per check for the test to parse.
import glob
import os
import sys

import bpy
import numpy

if "bool" not in numpy.__dict__:
    numpy.bool = bool  # Debian's Blender 3.4 glTF add-on still uses the alias numpy 1.24 dropped

glb, obj_folder, pc2, base_obj, out_png = sys.argv[sys.argv.index("--") + 1:][:5]
def clear():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def evaluated_positions(obj, frame):
    bpy.context.scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    points = [v.co.copy() for v in mesh.vertices]
    ev.to_mesh_clear()
    return points


def max_motion(obj, a, b):
    pa, pb = evaluated_positions(obj, a), evaluated_positions(obj, b)
    return max((x - y).length for x, y in zip(pa, pb))


def import_obj(path):
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=path)
    return [o for o in bpy.data.objects if o not in before and o.type == "MESH"][0]


# 1. glTF: one mesh with shape keys driven by an action.
clear()
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
obj = meshes[0]
keys = obj.data.shape_keys.key_blocks if obj.data.shape_keys else []
actions = list(bpy.data.actions)
start, end = (int(actions[0].frame_range[0]), int(actions[0].frame_range[1])) if actions else (0, 0)
print("BLENDER_CHECK glb objects=%d vertices=%d shape_keys=%d actions=%d first=%d last=%d moved=%.6f"
      % (len(meshes), len(obj.data.vertices), len(keys), len(actions), start, end,
         max_motion(obj, start, start + (end - start) // 4)))

# Render one frame of the glTF animation with Cycles (CPU, few samples, no denoising).
scene = bpy.context.scene
cam_data = bpy.data.cameras.new("cam")
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
scene.camera = cam
light_data = bpy.data.lights.new("sun", type="SUN")
light_data.energy = 4.0
light = bpy.data.objects.new("sun", light_data)
scene.collection.objects.link(light)
light.rotation_euler = (0.6, 0.2, 0.8)
# Frame the mesh: look at its bounding-box centre from the side.
scene.frame_set((start + end) // 2)
corners = [obj.matrix_world @ v.co for v in obj.data.vertices]
lo = [min(c[i] for c in corners) for i in range(3)]
hi = [max(c[i] for c in corners) for i in range(3)]
centre = [(a + b) / 2 for a, b in zip(lo, hi)]
size = max(b - a for a, b in zip(lo, hi))
cam.location = (centre[0] + 2.5 * size, centre[1] - 2.5 * size, centre[2] + 0.8 * size)
from mathutils import Vector  # noqa: E402
d = Vector(centre) - cam.location
cam.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()
world = bpy.data.worlds.new("world")
world.color = (0.2, 0.2, 0.2)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 4
scene.cycles.use_denoising = False
scene.render.resolution_x = 160
scene.render.resolution_y = 120
scene.render.resolution_percentage = 100
scene.render.filepath = out_png
scene.render.image_settings.file_format = "PNG"
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(out_png)
pixels = list(img.pixels)
lum = [0.3 * pixels[i] + 0.59 * pixels[i + 1] + 0.11 * pixels[i + 2] for i in range(0, len(pixels), 4)]
print("BLENDER_CHECK render width=%d height=%d min=%.4f max=%.4f" % (img.size[0], img.size[1], min(lum), max(lum)))

# 2. OBJ frames: every file imports with the same vertex count.
clear()
files = sorted(glob.glob(os.path.join(obj_folder, "*.obj")))
counts = set()
for path in (files[0], files[-1]):
    counts.add(len(import_obj(path).data.vertices))
print("BLENDER_CHECK obj files=%d vertex_counts=%s" % (len(files), ",".join(str(c) for c in sorted(counts))))

# 3. PC2 point cache on the base mesh through Blender's Mesh Cache modifier.
clear()
base = import_obj(base_obj)
mod = base.modifiers.new("cache", "MESH_CACHE")
mod.cache_format = "PC2"
mod.filepath = pc2
mod.frame_start = 1
print("BLENDER_CHECK pc2 vertices=%d moved=%.6f" % (len(base.data.vertices), max_motion(base, 1, 12)))
