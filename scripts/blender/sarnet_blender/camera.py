"""OpenCV intrinsics to a Blender camera, and back.

sarnet's convention (renderer/src/camera.rs): integer (u, v) is the centre
of the pixel in column u, row v (row 0 at the top); a camera point
(x, y, z) in the OpenCV frame (x right, y down, z forward) projects to
u = fx x / z + cx, v = fy y / z + cy. So the left image edge is u = -0.5
and the image centre is ((W - 1) / 2, (H - 1) / 2).

Cycles (intern/cycles/blender/camera.cpp, `blender_camera_viewplane`), with
`sensor_fit = 'HORIZONTAL'`, sensor width s, focal length `lens` (mm), pixel
aspect (ax, ay) and shift (sx, sy):
  * the view plane at unit distance spans s / lens horizontally over W
    pixels, so fx = lens W / s;
  * pixel rows are ay / ax times as tall as columns are wide, so
    fy = fx ax / ay;
  * the shift moves the view plane by sx W columns and by sy W ax / ay
    rows (shift is in units of the fitted dimension, the width), and
    Cycles samples pixel x at raster x + 1/2 with the filter centred there.
Hence the optical axis meets the image at
  cx = (W - 1) / 2 - sx W,   cy = (H - 1) / 2 + sy W ax / ay
(positive shift_y moves the view up, i.e. the axis down the image).

The Z pass of Cycles is planar depth along the camera's view axis (camera z),
the same quantity as sarnet's depth.
"""

import math

SENSOR_WIDTH_MM = 36.0


def blender_camera(intrinsics, sensor_width=SENSOR_WIDTH_MM):
    """Blender camera and render settings reproducing `intrinsics` exactly:
    {lens, sensor_width, sensor_fit, shift_x, shift_y, pixel_aspect_x,
    pixel_aspect_y, resolution_x, resolution_y}. Blender's pixel aspects
    must be >= 1, so the larger of the two is fy/fx or fx/fy and the other 1."""
    k = intrinsics
    w, h = k.width, k.height
    if k.fy >= k.fx:
        ax, ay = k.fy / k.fx, 1.0
    else:
        ax, ay = 1.0, k.fx / k.fy
    return {
        "sensor_fit": "HORIZONTAL",
        "sensor_width": sensor_width,
        "lens": k.fx * sensor_width / w,
        "shift_x": ((w - 1) / 2.0 - k.cx) / w,
        "shift_y": (k.cy - (h - 1) / 2.0) * ay / (w * ax),
        "pixel_aspect_x": ax,
        "pixel_aspect_y": ay,
        "resolution_x": w,
        "resolution_y": h,
    }


def intrinsics_of(params):
    """(fx, fy, cx, cy) that Cycles realizes for Blender camera `params`
    (the inverse of `blender_camera`, derived from Cycles' formulas)."""
    w, h = params["resolution_x"], params["resolution_y"]
    ax, ay = params["pixel_aspect_x"], params["pixel_aspect_y"]
    fx = params["lens"] * w / params["sensor_width"]
    fy = fx * ax / ay
    cx = (w - 1) / 2.0 - params["shift_x"] * w
    cy = (h - 1) / 2.0 + params["shift_y"] * w * ax / ay
    return fx, fy, cx, cy


def cycles_ray(params, x, y):
    """Direction (camera frame, OpenCV axes, z = 1) of the ray Cycles
    shoots through raster position (x, y), measured in pixels from the top
    left image corner; implements the view plane of Cycles' camera sync
    independently of `blender_camera` (for tests)."""
    w, h = params["resolution_x"], params["resolution_y"]
    ax, ay = params["pixel_aspect_x"], params["pixel_aspect_y"]
    aspect = (w * ax) / (h * ay)
    # View plane [-aspect, aspect] x [-1, 1], shifted by 2 aspect shift.
    left = -aspect + 2.0 * aspect * params["shift_x"]
    right = aspect + 2.0 * aspect * params["shift_x"]
    bottom = -1.0 + 2.0 * aspect * params["shift_y"]
    top = 1.0 + 2.0 * aspect * params["shift_y"]
    fov = 2.0 * math.atan(0.5 * params["sensor_width"] / params["lens"] / aspect)
    t = math.tan(fov / 2.0)
    sx = left + (right - left) * x / w
    sy = top - (top - bottom) * y / h
    # Blender's camera looks along -Z with +Y up; OpenCV has +Z forward, +Y down.
    return (sx * t, -sy * t, 1.0)


# Camera object matrix (world = OpenCV camera frame): Blender's camera looks
# down its local -Z with +Y up; rotating 180 degrees about X maps local -Z to
# world +Z (forward) and local +Y to world -Y (up in the image).
CAMERA_MATRIX_WORLD = (
    (1.0, 0.0, 0.0, 0.0),
    (0.0, -1.0, 0.0, 0.0),
    (0.0, 0.0, -1.0, 0.0),
    (0.0, 0.0, 0.0, 1.0),
)
