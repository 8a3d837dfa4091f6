"""Loading mesh files with Blender's own importers and normalizing them into
the NOCS canonical frame exactly as sarnet does
(renderer/src/mesh/normalize.rs):

1. all mesh parts of the file, with their node/object transforms, in the
   file's own axes and units (the importers' axis conversions are undone:
   the OBJ importer is told to keep the file's axes, and the glTF importer's
   fixed Y-up to Z-up turn (x, y, z) -> (x, -z, y) is inverted);
2. the up-axis change: "z" maps (x, y, z) -> (x, z, -y);
3. the tight bounding box of the vertices used by faces of non-zero area
   is centred at the origin and scaled to diagonal 1 (in float64).

Polygons with more than three corners are split as a fan from their first
corner, as the OBJ loader of the Rust renderer does.
"""

import os

import bpy
import numpy as np


class MeshLoadError(ValueError):
    """A mesh file could not be loaded; the message names it."""


# Blender world coordinates of an imported glTF -> glTF file coordinates:
# the importer maps file (x, y, z) to Blender (x, -z, y).
_GLTF_TO_FILE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_UP_Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _import(path):
    """Imports a file; returns (new objects, Blender-to-file axis matrix)."""
    ext = os.path.splitext(path)[1].lower()
    before = set(bpy.data.objects)
    try:
        if ext == ".obj":
            # forward Y, up Z is Blender's own frame: no axis conversion.
            bpy.ops.wm.obj_import(
                filepath=path,
                forward_axis="Y",
                up_axis="Z",
                global_scale=1.0,
                clamp_size=0.0,
                use_split_objects=False,
                use_split_groups=False,
                validate_meshes=False,
            )
            to_file = np.eye(3)
        elif ext in (".gltf", ".glb"):
            bpy.ops.import_scene.gltf(filepath=path, merge_vertices=False, import_shading="FLAT")
            to_file = _GLTF_TO_FILE
        else:
            raise MeshLoadError("%s: unsupported mesh format '%s' (obj, gltf, glb)" % (path, ext))
    except RuntimeError as e:
        raise MeshLoadError("%s: Blender could not import it: %s" % (path, str(e).strip())) from e
    new = [o for o in bpy.data.objects if o not in before]
    return new, to_file


def _triangles(mesh):
    """Fan-triangulated faces of a Blender mesh as an (n, 3) int array."""
    n_poly = len(mesh.polygons)
    starts = np.empty(n_poly, np.int64)
    totals = np.empty(n_poly, np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    mesh.polygons.foreach_get("loop_total", totals)
    loops = np.empty(len(mesh.loops), np.int64)
    mesh.loops.foreach_get("vertex_index", loops)
    tris = []
    for corner in range(1, int(totals.max(initial=0)) - 1):
        sel = totals > corner + 1
        s = starts[sel]
        tris.append(np.stack([loops[s], loops[s + corner], loops[s + corner + 1]], axis=1))
    return np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)


def _remove(objects):
    meshes = {o.data for o in objects if o.type == "MESH"}
    for o in objects:
        bpy.data.objects.remove(o, do_unlink=True)
    for m in meshes:
        if m.users == 0:
            bpy.data.meshes.remove(m)
    for m in list(bpy.data.materials):
        if m.users == 0:
            bpy.data.materials.remove(m)
    for im in list(bpy.data.images):
        if im.users == 0:
            bpy.data.images.remove(im)


def load_file_frame(path):
    """All triangles of a mesh file in the file's own axes and units:
    (vertices (n, 3) float64, triangles (m, 3) int64)."""
    if not os.path.isfile(path):
        raise MeshLoadError("%s: mesh file not found" % path)
    objects, to_file = _import(path)
    try:
        verts, tris, base = [], [], 0
        for o in objects:
            if o.type != "MESH" or len(o.data.polygons) == 0:
                continue
            mesh = o.data
            co = np.empty(len(mesh.vertices) * 3, np.float32)
            mesh.vertices.foreach_get("co", co)
            co = co.reshape(-1, 3).astype(np.float64)
            world = np.array(o.matrix_world, dtype=np.float64)
            p = co @ world[:3, :3].T + world[:3, 3]
            verts.append(p @ to_file.T)
            tris.append(_triangles(mesh) + base)
            base += len(co)
        if not tris:
            raise MeshLoadError("%s: Blender imported no faces from it" % path)
        return np.concatenate(verts), np.concatenate(tris)
    finally:
        _remove(objects)


def normalize(verts, tris, up_axis, path):
    """The NOCS normalization of sarnet: up-axis change, then the tight box
    of the vertices of non-degenerate faces centred and scaled to diagonal 1.
    Returns (normalized vertices, kept triangles, extents)."""
    if up_axis == "z":
        verts = verts @ _UP_Z_TO_Y.T
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    tris = tris[area2 > 0.0]
    if len(tris) == 0:
        raise MeshLoadError("%s: every face has zero area" % path)
    used = verts[np.unique(tris)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    if not (diag > 0.0 and np.isfinite(diag)):
        raise MeshLoadError("%s: its bounding box has zero or non-finite size" % path)
    centre = 0.5 * (lo + hi)
    return (verts - centre) / diag, tris, (hi - lo) / diag


def load_normalized(path, up_axis):
    """Loads and normalizes a mesh file: (vertices, triangles, extents)."""
    verts, tris = load_file_frame(path)
    return normalize(verts, tris, up_axis, path)


def make_mesh(name, verts, tris):
    """A Blender mesh datablock of the given triangles."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(verts, np.float32).ravel())
    mesh.loops.add(3 * len(tris))
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(tris, np.int32).ravel())
    mesh.polygons.add(len(tris))
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * len(tris), 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    return mesh
