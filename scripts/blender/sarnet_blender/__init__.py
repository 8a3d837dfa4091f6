"""Blender (bpy) side of sarnet's cross-check: renders sarnet scene files with
Cycles into sarnet's file conventions (depth.exr with channel Z in metres,
0 where empty; mask.png with object k as k + 1 and 255 as background).

Modules without bpy (scene, camera, exr, png, files) import with any
Python that has numpy; `meshes`, `build` and `render` need bpy.
"""

BPY_VERSION = "5.0.1"
