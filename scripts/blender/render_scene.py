#!/usr/bin/env python3
"""Render sarnet scene files with Blender Cycles, in sarnet's conventions.

Run it with the Python of a virtual environment that has bpy from PyPI
(scripts/setup_blender.sh installs bpy 5.0.1 into .venv):

    .venv/bin/python scripts/blender/render_scene.py --scene scene.json --out DIR
    .venv/bin/python scripts/blender/render_scene.py --jobs jobs.json --summary summary.json

Each scene gets DIR/depth.exr (float32 channel Z, planar depth in metres, 0
where empty), DIR/mask.png (uint8, object k = k + 1, 255 background) and
DIR/blender.json (Blender camera values, timings). A jobs file renders many
scenes in one Blender session (one start-up): {"jobs": [{"scene": PATH,
"out": DIR}, ...]}, relative paths being relative to the jobs file.

Scenes follow the schema of renderer/src/scene/file.rs, except that
`procedural:` meshes are refused: `sarnet crosscheck` writes them as OBJ
files and passes a rewritten scene. Exit status: 0 on success, 1 on an error
(printed as one line on stderr, naming the file), 2 on bad arguments.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Render sarnet scene files with Blender Cycles into depth.exr and mask.png.",
        epilog="Needs bpy (pip install bpy==5.0.1; see scripts/setup_blender.sh).",
    )
    p.add_argument("--scene", help="one scene JSON file (use with --out)")
    p.add_argument("--out", help="output directory of --scene (created)")
    p.add_argument(
        "--jobs",
        help='JSON file {"jobs": [{"scene": PATH, "out": DIR}, ...]}: many scenes, one Blender start-up',
    )
    p.add_argument("--summary", help="write a JSON summary (start-up time, per-scene records) to this file")
    p.add_argument("--threads", type=int, default=0, help="Cycles render threads (0 = all cores, the default)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    a = p.parse_args(argv)
    if bool(a.scene) != bool(a.out):
        p.error("--scene and --out go together")
    if bool(a.scene) == bool(a.jobs):
        p.error("give either --scene and --out, or --jobs")
    if a.threads < 0:
        p.error("--threads must be 0 or more")
    return a


def read_jobs(path):
    """(scene, out) pairs of a jobs file; relative paths are relative to it."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError("%s: cannot read jobs file: %s" % (path, e)) from e
    items = doc.get("jobs") if isinstance(doc, dict) else None
    if not isinstance(items, list) or not all(isinstance(j, dict) and "scene" in j and "out" in j for j in items):
        raise ValueError('%s: expected {"jobs": [{"scene": PATH, "out": DIR}, ...]}' % path)
    base = os.path.dirname(os.path.abspath(path))
    return [(os.path.join(base, j["scene"]), os.path.join(base, j["out"])) for j in items]


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        import bpy  # noqa: F401  (checked before the heavier imports)
    except ImportError:
        sys.stderr.write(
            "error: %s has no bpy module; run scripts/setup_blender.sh (bpy 5.0.1 into .venv) "
            "or point SARNET_BLENDER_PYTHON at a Python that has it\n" % sys.executable
        )
        return 1
    import sarnet_blender
    from sarnet_blender import exr, meshes, render, scene
    from sarnet_blender.files import write_bytes_atomic

    if bpy.app.version_string != sarnet_blender.BPY_VERSION:
        sys.stderr.write(
            "warning: bpy %s, but sarnet pins %s; results may differ\n"
            % (bpy.app.version_string, sarnet_blender.BPY_VERSION)
        )
    log = None if a.quiet else (lambda m: sys.stderr.write("render_scene: %s\n" % m))
    try:
        jobs = read_jobs(a.jobs) if a.jobs else [(a.scene, a.out)]
        summary = render.render_jobs(jobs, a.threads, log)
        if a.summary:
            write_bytes_atomic(a.summary, (json.dumps(summary, indent=2) + "\n").encode())
    except (scene.SceneError, meshes.MeshLoadError, exr.ExrError, ValueError, OSError, RuntimeError) as e:
        sys.stderr.write("error: %s\n" % e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
