"""Mesh import through Blender's importers: the file's own coordinates
come back (axis conversions undone, glTF node transforms applied), and the
NOCS normalization."""

import base64
import json
import os
import struct
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import bpy  # noqa: E402

from sarnet_blender import meshes  # noqa: E402

TRIANGLE = np.array([[0.1, 0.2, 0.3], [1.5, 0.25, -0.5], [0.4, 2.0, 0.9]])


def gltf_with_node_transform(path):
    """A .gltf with one triangle under a node translated (1, 2, 3), rotated
    90 degrees about +z and scaled 2."""
    data = TRIANGLE.astype("<f4").tobytes() + struct.pack("<3H", 0, 1, 2) + b"\0\0"
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [1, 2, 3], "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476],
                   "scale": [2, 2, 2]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": TRIANGLE.min(axis=0).tolist(), "max": TRIANGLE.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
    }
    with open(path, "w") as f:
        json.dump(doc, f)


class Meshes(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        bpy.ops.wm.read_factory_settings(use_empty=True)

    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def test_obj_keeps_the_file_axes_and_splits_polygons_as_fans(self):
        path = os.path.join(self.dir.name, "quad.obj")
        with open(path, "w") as f:
            f.write("v 0 0 0\nv 1 0 0\nv 1 2 0.5\nv 0 2 3\nf 1 2 3 4\n")
        verts, tris = meshes.load_file_frame(path)
        self.assertEqual(tris.tolist(), [[0, 1, 2], [0, 2, 3]])
        np.testing.assert_allclose(verts, [[0, 0, 0], [1, 0, 0], [1, 2, 0.5], [0, 2, 3]], atol=1e-7)
        self.assertEqual(len(bpy.data.objects), 0)

    def test_gltf_gives_file_coordinates_with_node_transforms(self):
        path = os.path.join(self.dir.name, "tri.gltf")
        gltf_with_node_transform(path)
        verts, tris = meshes.load_file_frame(path)
        # Rotation 90 degrees about z: (x, y, z) -> (-y, x, z); then scale and translate.
        expected = np.stack([-TRIANGLE[:, 1], TRIANGLE[:, 0], TRIANGLE[:, 2]], axis=1) * 2 + [1, 2, 3]
        order = np.argsort(verts[tris[0]][:, 0])
        np.testing.assert_allclose(verts[tris[0]][order], expected[np.argsort(expected[:, 0])], atol=1e-5)

    def test_normalization_matches_sarnet(self):
        # A box 1 x 2 x 3 (z tallest) given +Z up: +Z becomes +Y.
        verts = np.array([[1.0, 1.0, 1.0], [2.0, 3.0, 1.0], [1.0, 3.0, 4.0], [9.0, 9.0, 9.0]])
        tris = np.array([[0, 1, 2], [3, 3, 3]])
        v, t, ext = meshes.normalize(verts, tris, "z", "box")
        self.assertEqual(t.tolist(), [[0, 1, 2]])  # the zero-area face is dropped
        used = v[:3]
        np.testing.assert_allclose(0.5 * (used.min(0) + used.max(0)), 0.0, atol=1e-15)
        self.assertAlmostEqual(float(np.linalg.norm(used.max(0) - used.min(0))), 1.0)
        np.testing.assert_allclose(ext / ext[0], [1.0, 3.0, 2.0])
        with self.assertRaises(meshes.MeshLoadError):
            meshes.load_file_frame(os.path.join(self.dir.name, "missing.obj"))


if __name__ == "__main__":
    unittest.main()
