"""Rendering scene files with Cycles into sarnet's file conventions.

Per scene, into its output directory:
  depth.exr    one FLOAT channel `Z`: planar depth along the optical axis in
               metres, 0 where nothing is hit;
  mask.png     uint8: object k of the scene is k + 1, 255 elsewhere (plane and
               background);
  blender.json the Blender camera values used, triangle count and timings.
"""

import json
import os
import time

import bpy
import numpy as np

from . import build, exr, png
from . import scene as scene_file
from .files import write_bytes_atomic

# Cycles writes 1e10 into the Z pass where a ray hits nothing.
EMPTY_DEPTH_THRESHOLD = 1.0e9
MASK_BACKGROUND = 255


def convert(depth, index):
    """Blender's Z and Object Index passes to sarnet's depth (0 = empty)
    and mask (k + 1 for object k, 255 elsewhere)."""
    depth = np.asarray(depth, np.float32)
    empty = ~np.isfinite(depth) | (depth >= EMPTY_DEPTH_THRESHOLD) | (depth <= 0.0)
    depth = np.where(empty, np.float32(0.0), depth).astype(np.float32)
    ids = np.rint(np.asarray(index, np.float64))
    mask = np.where((ids >= 1) & (ids <= 254) & ~empty, ids, MASK_BACKGROUND).astype(np.uint8)
    return depth, mask


def render_one(sc, cache, scene_path, out_dir):
    """Renders one scene file into `out_dir` (created); returns its record."""
    t0 = time.perf_counter()
    scene = scene_file.read(scene_path)
    os.makedirs(out_dir, exist_ok=True)
    camera = build.set_camera(sc, scene.intrinsics)
    triangles, extents = build.populate(sc, scene, cache)
    raw = os.path.join(out_dir, ".blender_passes.exr")
    sc.render.filepath = raw
    t1 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    t2 = time.perf_counter()
    if not os.path.isfile(raw):
        raise RuntimeError("%s: Blender wrote no image to %s" % (scene_path, raw))
    images = exr.read(raw)
    z = exr.find_channel(images, [".Depth.Z", ".Z"], raw)
    ids = exr.find_channel(images, [".Object Index.X", ".IndexOB.X"], raw)
    k = scene.intrinsics
    if z.shape != (k.height, k.width):
        raise RuntimeError("%s: Blender rendered %s, expected %dx%d" % (raw, z.shape, k.width, k.height))
    depth, mask = convert(z, ids)
    exr.write_depth(os.path.join(out_dir, "depth.exr"), depth)
    png.write_gray8(os.path.join(out_dir, "mask.png"), mask)
    os.remove(raw)
    t3 = time.perf_counter()
    record = {
        "scene": os.path.abspath(scene_path),
        "out": os.path.abspath(out_dir),
        "blender": bpy.app.version_string,
        "intrinsics": k.as_dict(),
        "blender_camera": camera,
        "triangles": triangles,
        "extents": extents,
        "visible_pixels": [int((mask == i + 1).sum()) for i in range(len(scene.objects))],
        "seconds": {"build": t1 - t0, "render": t2 - t1, "write": t3 - t2, "total": t3 - t0},
    }
    text = json.dumps(record, indent=2) + "\n"
    write_bytes_atomic(os.path.join(out_dir, "blender.json"), text.encode())
    return record


def render_jobs(jobs, threads=0, log=None):
    """Renders (scene path, output directory) pairs in one Blender session.
    Returns {"startup_s", "jobs": [records]}; stops at the first error."""
    t0 = time.perf_counter()
    sc = build.configure(threads)
    cache = build.MeshCache()
    startup = time.perf_counter() - t0
    records = []
    for i, (scene_path, out_dir) in enumerate(jobs):
        record = render_one(sc, cache, scene_path, out_dir)
        records.append(record)
        if log is not None:
            log("%d/%d %s: %.3f s (render %.3f s)" % (
                i + 1, len(jobs), scene_path, record["seconds"]["total"], record["seconds"]["render"]))
    return {"blender": bpy.app.version_string, "startup_s": startup, "jobs": records}
