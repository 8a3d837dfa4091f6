"""The intrinsics <-> Blender camera mapping, against an independent
implementation of Cycles' view plane (camera.cycles_ray)."""

import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from sarnet_blender import camera  # noqa: E402
from sarnet_blender.scene import Intrinsics  # noqa: E402

CASES = [
    Intrinsics(640, 480, 577.5, 577.5, 319.5, 239.5),
    Intrinsics(640, 480, 600.25, 598.5, 321.75, 242.125),
    Intrinsics(320, 240, 300.0, 340.0, 150.3, 130.7),
    Intrinsics(200, 150, 250.0, 250.0, 99.5, 74.5),
    Intrinsics(100, 300, 410.0, 405.0, 12.0, 290.0),
]


class CameraMapping(unittest.TestCase):
    def test_round_trip(self):
        for k in CASES:
            fx, fy, cx, cy = camera.intrinsics_of(camera.blender_camera(k))
            for got, want in ((fx, k.fx), (fy, k.fy), (cx, k.cx), (cy, k.cy)):
                self.assertAlmostEqual(got, want, places=9)

    def test_cycles_rays_through_pixel_centres_follow_opencv(self):
        # Cycles samples pixel (i, j) at raster (i + 1/2, j + 1/2) from the top
        # left corner; sarnet's pixel centre (u, v) = (i, j) has the ray
        # ((u - cx) / fx, (v - cy) / fy, 1).
        for k in CASES:
            p = camera.blender_camera(k)
            for u, v in ((0, 0), (k.width - 1, 0), (0, k.height - 1), (k.width // 3, k.height // 2)):
                x, y, z = camera.cycles_ray(p, u + 0.5, v + 0.5)
                self.assertAlmostEqual(x, (u - k.cx) / k.fx, places=12)
                self.assertAlmostEqual(y, (v - k.cy) / k.fy, places=12)
                self.assertEqual(z, 1.0)

    def test_known_values(self):
        p = camera.blender_camera(Intrinsics(640, 480, 577.5, 577.5, 319.5, 239.5))
        self.assertEqual((p["shift_x"], p["shift_y"]), (0.0, 0.0))
        self.assertAlmostEqual(p["lens"], 577.5 * 36.0 / 640.0)
        self.assertEqual((p["pixel_aspect_x"], p["pixel_aspect_y"]), (1.0, 1.0))
        # fy > fx: taller pixels through pixel_aspect_x (Blender needs >= 1).
        p = camera.blender_camera(Intrinsics(320, 240, 300.0, 340.0, 150.3, 130.7))
        self.assertAlmostEqual(p["pixel_aspect_x"], 340.0 / 300.0)
        self.assertEqual(p["pixel_aspect_y"], 1.0)
        # The principal point right of centre shifts the view left.
        self.assertLess(camera.blender_camera(Intrinsics(100, 100, 90, 90, 60.0, 49.5))["shift_x"], 0.0)


if __name__ == "__main__":
    unittest.main()
