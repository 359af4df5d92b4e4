# Run by tests/blender/run.sh inside headless Blender:
#   blender -b --factory-startup --python import_check.py -- FILE.bvh PREFIX COUNT
# Blender's own BVH importer reads FILE onto an armature whose bones carry the file's joint
# names, each starting with PREFIX and COUNT of them, animated over every frame; the feet come
# down to the floor the hips stand above. Exits 1 naming what differs.
import builtins
import sys

import bpy
import io_anim_bvh.import_bvh

# Debian 12's Blender 3.4 opens the file in mode "rU", which its Python 3.11 refuses
# ("ValueError: invalid mode: 'rU'"); the importer gets an open() without the U.
io_anim_bvh.import_bvh.open = lambda file, mode="r", *a, **k: builtins.open(file, mode.replace("U", ""), *a, **k)

path, prefix, count = sys.argv[sys.argv.index("--") + 1:][:3]
with open(path) as f:
    lines = [line.split() for line in f]
joints = [w[1] for w in lines if w and w[0] in ("ROOT", "JOINT")]
frames = next(int(w[1]) for w in lines if w and w[0] == "Frames:")


def fail(message):
    print("blender test: FAIL: " + message)
    sys.exit(1)


bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path, global_scale=0.01, update_scene_fps=True, update_scene_duration=True)
armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
if len(armatures) != 1:
    fail(f"{len(armatures)} armatures imported")
arm = armatures[0]
bones = sorted(b.name for b in arm.data.bones)
if bones != sorted(joints):
    fail(f"bones {bones} are not the file's joints {sorted(joints)}")
if len(bones) != int(count) or not all(b.startswith(prefix) for b in bones):
    fail(f"expected {count} bones named {prefix}..., got {bones}")
start, end = arm.animation_data.action.frame_range
if int(end - start) + 1 != frames:
    fail(f"action spans frames {start}-{end}, the file has {frames}")
scene = bpy.context.scene
lowest, hips = 1e9, []
for frame in range(int(start), int(end) + 1):
    scene.frame_set(frame)
    for side in ("Left", "Right"):
        foot = arm.pose.bones[prefix + side + "Foot"]
        lowest = min(lowest, (arm.matrix_world @ foot.head).z)
    hips.append((arm.matrix_world @ arm.pose.bones[prefix + "Hips"].head).z)
hips.sort()
if not (0 <= lowest < 0.2 and 0.7 < hips[len(hips) // 2] < 1.3):
    fail(f"lowest ankle {lowest:.3f} m, median hips {hips[len(hips) // 2]:.3f} m above the floor")
print(f"blender test: ok: {len(bones)} bones, {frames} frames, lowest ankle {lowest:.3f} m, "
      f"median hips {hips[len(hips) // 2]:.3f} m")
