"""Reading sarnet scene files (the schema of renderer/src/scene/file.rs).

```json
{"camera": {"width": 640, "height": 480, "fx": 577.5, "fy": 577.5, "cx": 319.5, "cy": 239.5},
 "objects": [{"mesh": "path/model.obj", "category": "mug", "nocs_scale": 0.15,
              "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [0, 0, 0.6], "up_axis": "y"}],
 "plane": {"point": [0, 0.1, 0.6], "normal": [0, -1, 0], "size": 20}}
```

`camera` holds explicit intrinsics: the presets are resolved on the Rust
side (`sarnet crosscheck` writes every scene it hands over with explicit
intrinsics), so no preset table lives here. Mesh paths are relative to the
scene file. `procedural:CATEGORY:SEED` meshes exist only in
the Rust renderer: `sarnet crosscheck` writes them as OBJ files and hands
this script a rewritten scene.
"""

import json
import math
import os

DEFAULT_PLANE_SIZE = 20.0
MAX_OBJECTS = 254


class SceneError(ValueError):
    """A scene file is unreadable or invalid; the message names the file."""


class Intrinsics:
    """Pinhole intrinsics, OpenCV convention: integer (u, v) is a pixel
    centre and a camera point (x, y, z) projects to u = fx x / z + cx,
    v = fy y / z + cy."""

    def __init__(self, width, height, fx, fy, cx, cy):
        self.width, self.height = int(width), int(height)
        self.fx, self.fy, self.cx, self.cy = float(fx), float(fy), float(cx), float(cy)

    def as_dict(self):
        return {k: getattr(self, k) for k in ("width", "height", "fx", "fy", "cx", "cy")}


class SceneObject:
    """One object: mesh file (absolute path), category, NOCS scale (metres,
    bounding-box diagonal), object-to-camera rotation (row-major 3x3) and
    translation (metres), and the file's up axis ("y" or "z")."""

    def __init__(self, mesh, category, nocs_scale, rotation, translation, up_axis):
        self.mesh, self.category, self.nocs_scale = mesh, category, nocs_scale
        self.rotation, self.translation, self.up_axis = rotation, translation, up_axis

    def model_matrix(self):
        """Mesh (NOCS frame) to OpenCV camera, 4x4 row-major, scale included."""
        m = [[self.rotation[i][j] * self.nocs_scale for j in range(3)] + [self.translation[i]] for i in range(3)]
        return m + [[0.0, 0.0, 0.0, 1.0]]


class Scene:
    """A parsed scene: intrinsics, objects and the optional support plane
    (point, unit normal, size)."""

    def __init__(self, path, intrinsics, objects, plane):
        self.path, self.intrinsics, self.objects, self.plane = path, intrinsics, objects, plane


def _number(value, what, path):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError("%s: %s must be a finite number (got %r)" % (path, what, value))
    return float(value)


def _vector(value, n, what, path):
    if not isinstance(value, list) or len(value) != n:
        raise SceneError("%s: %s must be a list of %d numbers" % (path, what, n))
    return [_number(v, what, path) for v in value]


def _keys(obj, allowed, what, path):
    if not isinstance(obj, dict):
        raise SceneError("%s: %s must be a JSON object" % (path, what))
    unknown = sorted(set(obj) - set(allowed))
    if unknown:
        raise SceneError("%s: %s has unknown field(s) %s" % (path, what, ", ".join(unknown)))


def _intrinsics(cam, path):
    if isinstance(cam, dict) and "preset" in cam:
        raise SceneError(
            "%s: camera preset '%s': this script takes explicit intrinsics (width, height, fx, fy, cx, cy); "
            "sarnet crosscheck resolves presets before it hands a scene over" % (path, cam["preset"])
        )
    _keys(cam, ("width", "height", "fx", "fy", "cx", "cy"), "camera", path)
    missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in cam]
    if missing:
        raise SceneError("%s: camera lacks %s" % (path, ", ".join(missing)))
    k = Intrinsics(*[_number(cam[n], "camera." + n, path) for n in ("width", "height", "fx", "fy", "cx", "cy")])
    if not (1 <= k.width <= 8192 and 1 <= k.height <= 8192) or k.fx <= 0 or k.fy <= 0:
        raise SceneError("%s: camera needs a size of 1 to 8192 pixels and fx, fy > 0" % path)
    return k


def _rotation(value, what, path):
    if not isinstance(value, list) or len(value) != 3:
        raise SceneError("%s: %s must be a 3x3 list" % (path, what))
    r = [_vector(row, 3, what, path) for row in value]
    err = max(
        abs(sum(r[i][k] * r[j][k] for k in range(3)) - (1.0 if i == j else 0.0)) for i in range(3) for j in range(3)
    )
    if err > 1e-4:
        raise SceneError("%s: %s is not orthonormal (|R Rt - I| = %.2e)" % (path, what, err))
    det = (
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    )
    if det < 0:
        raise SceneError("%s: %s has determinant -1 (a reflection, not a rotation)" % (path, what))
    return r


def _object(o, index, base, path):
    what = "object %d" % index
    _keys(o, ("mesh", "category", "nocs_scale", "rotation", "translation", "up_axis"), what, path)
    for k in ("mesh", "category", "nocs_scale", "rotation", "translation"):
        if k not in o:
            raise SceneError("%s: %s lacks '%s'" % (path, what, k))
    mesh = o["mesh"]
    if not isinstance(mesh, str) or not mesh:
        raise SceneError("%s: %s: mesh must be a path" % (path, what))
    if mesh.startswith("procedural:"):
        raise SceneError(
            "%s: %s: '%s' is a procedural mesh, which only the Rust renderer can build; "
            "run `sarnet crosscheck`, which writes it as an OBJ file first" % (path, what, mesh)
        )
    if not isinstance(o["category"], str):
        raise SceneError("%s: %s: category must be a string (sarnet checked its name)" % (path, what))
    scale = _number(o["nocs_scale"], what + " nocs_scale", path)
    if scale <= 0:
        raise SceneError("%s: %s: nocs_scale must be a positive number of metres" % (path, what))
    up = str(o.get("up_axis", "y")).strip().lower().lstrip("+")
    if up not in ("y", "z"):
        raise SceneError("%s: %s: unknown up_axis %r (y or z)" % (path, what, o.get("up_axis")))
    return SceneObject(
        os.path.normpath(os.path.join(base, mesh)),
        o["category"],
        scale,
        _rotation(o["rotation"], what + " rotation", path),
        _vector(o["translation"], 3, what + " translation", path),
        up,
    )


def _plane(p, path):
    _keys(p, ("point", "normal", "size"), "plane", path)
    point = _vector(p.get("point"), 3, "plane.point", path)
    normal = _vector(p.get("normal"), 3, "plane.normal", path)
    size = _number(p.get("size", DEFAULT_PLANE_SIZE), "plane.size", path)
    length = math.sqrt(sum(v * v for v in normal))
    if not length > 1e-9 or size <= 0:
        raise SceneError("%s: plane needs a non-zero normal and a positive size" % path)
    return {"point": point, "normal": [v / length for v in normal], "size": size}


def read(path):
    """Reads and validates a scene file; raises SceneError naming it."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise SceneError("%s: cannot read scene: %s" % (path, e.strerror or e)) from e
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError("%s: invalid scene JSON: %s" % (path, e)) from e
    _keys(doc, ("camera", "objects", "plane"), "the scene", path)
    if "camera" not in doc or "objects" not in doc or not isinstance(doc["objects"], list):
        raise SceneError("%s: a scene needs 'camera' and a list of 'objects'" % path)
    if len(doc["objects"]) > MAX_OBJECTS:
        raise SceneError("%s: %d objects; at most %d fit in an 8-bit mask" % (path, len(doc["objects"]), MAX_OBJECTS))
    base = os.path.dirname(os.path.abspath(path))
    objects = [_object(o, i, base, path) for i, o in enumerate(doc["objects"])]
    plane = _plane(doc["plane"], path) if doc.get("plane") is not None else None
    return Scene(path, _intrinsics(doc["camera"], path), objects, plane)


def plane_corners(plane):
    """The support plane as a square of side `size` centred at `point`, the
    construction of the Rust renderer: a = normalize(n x h) size/2 with
    h = x-axis unless |n_x| >= 0.9 (then y-axis), b = n x a; corners
    p - a - b, p + a - b, p + a + b, p - a + b (two triangles 0-1-2, 0-2-3)."""
    n = plane["normal"]
    h = [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0]

    def cross(u, v):
        return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]

    a = cross(n, h)
    la = math.sqrt(sum(v * v for v in a))
    a = [v / la * plane["size"] / 2.0 for v in a]
    b = cross(n, a)
    p = plane["point"]
    return [
        [p[i] - a[i] - b[i] for i in range(3)],
        [p[i] + a[i] - b[i] for i in range(3)],
        [p[i] + a[i] + b[i] for i in range(3)],
        [p[i] - a[i] + b[i] for i in range(3)],
    ]
