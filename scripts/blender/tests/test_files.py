"""EXR and PNG files, scene parsing and the pass conversion."""

import json
import os
import struct
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from sarnet_blender import exr, png, scene  # noqa: E402


def two_part_exr(a, b):
    """A hand-built multi-part uncompressed EXR: part 0 'L.Depth' with FLOAT
    channel 'L.Depth.Z', part 1 'L.Index' with FLOAT channel 'L.Index.X'."""
    h, w = a.shape
    window = struct.pack("<iiii", 0, 0, w - 1, h - 1)

    def header(name, channel):
        chlist = channel.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) + b"\0"
        return b"".join([
            exr._attr("channels", "chlist", chlist),
            exr._attr("chunkCount", "int", struct.pack("<i", h)),
            exr._attr("compression", "compression", b"\0"),
            exr._attr("dataWindow", "box2i", window),
            exr._attr("displayWindow", "box2i", window),
            exr._attr("lineOrder", "lineOrder", b"\0"),
            exr._attr("name", "string", name.encode()),
            exr._attr("type", "string", b"scanlineimage"),
            b"\0",
        ])

    head = struct.pack("<iI", exr.MAGIC, 2 | 0x1000) + header("L.Depth", "L.Depth.Z") + header("L.Index", "L.Index.X") + b"\0"
    chunks = []
    for part, img in enumerate((a, b)):
        for y in range(h):
            chunks.append(struct.pack("<iii", part, y, 4 * w) + img[y].astype("<f4").tobytes())
    return head + b"\0" * (8 * 2 * h) + b"".join(chunks)


class Files(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = lambda n: os.path.join(self.dir.name, n)

    def tearDown(self):
        self.dir.cleanup()

    def test_depth_exr_round_trip(self):
        depth = np.arange(12, dtype=np.float32).reshape(3, 4) * 0.1234567
        exr.write_depth(self.path("d.exr"), depth)
        back = exr.read(self.path("d.exr"))
        self.assertEqual(list(back), ["Z"])
        np.testing.assert_array_equal(back["Z"], depth)
        self.assertEqual(os.listdir(self.dir.name), ["d.exr"])

    def test_multi_part_files_and_channel_lookup(self):
        a = np.array([[1.0, 2.0], [3.0, 1e10]], np.float32)
        b = np.array([[0.0, 1.0], [2.0, 0.0]], np.float32)
        with open(self.path("m.exr"), "wb") as f:
            f.write(two_part_exr(a, b))
        images = exr.read(self.path("m.exr"))
        np.testing.assert_array_equal(exr.find_channel(images, [".Depth.Z"], "m"), a)
        np.testing.assert_array_equal(exr.find_channel(images, [".Index.X"], "m"), b)
        with self.assertRaises(exr.ExrError) as e:
            exr.find_channel(images, [".Mist.Z"], "m.exr")
        self.assertIn("L.Depth.Z", str(e.exception))

    def test_compressed_exr_is_refused_clearly(self):
        data = bytearray(exr.encode_depth(np.zeros((2, 2), np.float32)))
        i = data.index(b"compression\0compression\0") + len(b"compression\0compression\0") + 4
        data[i] = 3  # ZIP
        with open(self.path("z.exr"), "wb") as f:
            f.write(data)
        with self.assertRaises(exr.ExrError) as e:
            exr.read(self.path("z.exr"))
        self.assertIn("z.exr", str(e.exception))
        self.assertIn("ZIP", str(e.exception))

    def test_png_round_trip(self):
        mask = np.array([[255, 1, 2], [3, 255, 254]], np.uint8)
        png.write_gray8(self.path("m.png"), mask)
        np.testing.assert_array_equal(png.read_gray8(self.path("m.png")), mask)

    def test_scene_parsing(self):
        good = {
            "camera": {"width": 640, "height": 480, "fx": 591.0125, "fy": 590.16775, "cx": 322.525, "cy": 244.11084},
            "objects": [{"mesh": "m/a.obj", "category": "mug", "nocs_scale": 0.2,
                         "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "translation": [0, 0, 0.7], "up_axis": "z"}],
            "plane": {"point": [0, 0.1, 0.6], "normal": [0, -2, 0]},
        }
        with open(self.path("s.json"), "w") as f:
            json.dump(good, f)
        s = scene.read(self.path("s.json"))
        self.assertEqual(s.intrinsics.fx, 591.0125)
        self.assertEqual(s.objects[0].mesh, os.path.join(self.dir.name, "m", "a.obj"))
        self.assertEqual(s.objects[0].up_axis, "z")
        self.assertEqual(s.plane["normal"], [0.0, -1.0, 0.0])
        self.assertEqual(s.plane["size"], 20.0)
        self.assertEqual(s.objects[0].model_matrix()[2], [0.0, 0.0, 0.2, 0.7])
        # The renderer's square: a = (0, 0, 10), b = (-10, 0, 0) for n = -y.
        self.assertEqual(scene.plane_corners(s.plane)[0], [10.0, 0.1, 0.6 - 10.0])
        bad_cases = [
            ({"objects": [dict(good["objects"][0], mesh="procedural:mug:1")]}, "sarnet crosscheck"),
            ({"objects": [dict(good["objects"][0], colour=1)]}, "colour"),
            ({"objects": [dict(good["objects"][0], rotation=[[1, 0, 0], [0, 1, 0], [0, 0, -1]])]}, "determinant"),
            ({"camera": {"preset": "real"}}, "explicit intrinsics"),
        ]
        for change, needle in bad_cases:
            with open(self.path("bad.json"), "w") as f:
                json.dump(dict(good, **change), f)
            with self.assertRaises(scene.SceneError) as e:
                scene.read(self.path("bad.json"))
            self.assertIn("bad.json", str(e.exception))
            self.assertIn(needle, str(e.exception))

    def test_pass_conversion(self):
        from sarnet_blender import render

        z = np.array([[1e10, 0.5], [0.7, np.inf]], np.float32)
        ids = np.array([[0.0, 2.0], [0.0, 1.0]], np.float32)
        depth, mask = render.convert(z, ids)
        np.testing.assert_array_equal(depth, np.array([[0.0, 0.5], [0.7, 0.0]], np.float32))
        np.testing.assert_array_equal(mask, np.array([[255, 2], [255, 255]], np.uint8))


if __name__ == "__main__":
    unittest.main()
