"""Building a sarnet scene in Blender: render settings, the camera and the
objects, all in the OpenCV camera frame (Blender world = camera frame).

Cycles renders one sample per pixel with a box filter of width 0.01 pixel,
so every pixel is sampled within 0.005 pixel of its centre, which is what
sarnet's rasterizer samples. Passes: Depth (planar camera z, 1e10 where
nothing is hit) and Object Index (object k has pass index k + 1, the plane
and the background 0), written uncompressed as a multi-layer EXR.

Measured (tests/crosscheck_camera.rs, scripts/blender/tests): Cycles samples
+0.0007 pixel in u and -0.0003 pixel in v from sarnet's pixel centres on
average, every sample within 0.006 pixel.
"""

import bpy
from mathutils import Matrix

from . import camera as cam_math
from . import meshes
from . import scene as scene_file

# sarnet's renderer clips at 1 cm (renderer/src/gpu/pipeline.rs) and has no
# far plane; Cycles gets the same near clip and a far one beyond any scene.
CLIP_START = 0.01
CLIP_END = 1.0e4


def configure(threads=0):
    """Empty file, Cycles on the CPU, exact-sample settings, passes, EXR
    output. `threads` 0 lets Cycles use every core."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    cy = sc.cycles
    cy.device = "CPU"
    cy.samples = 1
    cy.use_adaptive_sampling = False
    cy.use_denoising = False
    cy.pixel_filter_type = "BOX"
    cy.filter_width = 0.01
    cy.seed = 0
    cy.use_animated_seed = False
    cy.max_bounces = 0
    cy.caustics_reflective = False
    cy.caustics_refractive = False
    sc.render.use_motion_blur = False
    sc.render.use_compositing = False
    sc.render.use_sequencer = False
    sc.render.resolution_percentage = 100
    sc.render.film_transparent = False
    if threads > 0:
        sc.render.threads_mode = "FIXED"
        sc.render.threads = threads
    layer = sc.view_layers[0]
    layer.use_pass_combined = True
    layer.use_pass_z = True
    layer.use_pass_object_index = True
    settings = sc.render.image_settings
    settings.media_type = "MULTI_LAYER_IMAGE"
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    settings.exr_codec = "NONE"
    # One interleaved part: Blender 5.0.1's multi-part writer fails with
    # "Conflicting attributes found for header :: ViewLayer.Depth
    # 'pixelAspectRatio'" when the pixel aspect is not 1 (fx != fy).
    settings.use_exr_interleave = True
    cam_data = bpy.data.cameras.new("sarnet_camera")
    cam_obj = bpy.data.objects.new("sarnet_camera", cam_data)
    sc.collection.objects.link(cam_obj)
    cam_obj.matrix_world = Matrix(cam_math.CAMERA_MATRIX_WORLD)
    sc.camera = cam_obj
    return sc


def set_camera(sc, intrinsics):
    """Applies intrinsics to the scene camera; returns the Blender values."""
    p = cam_math.blender_camera(intrinsics)
    cam = sc.camera.data
    cam.type = "PERSP"
    cam.lens_unit = "MILLIMETERS"
    cam.sensor_fit = p["sensor_fit"]
    cam.sensor_width = p["sensor_width"]
    cam.lens = p["lens"]
    cam.shift_x = p["shift_x"]
    cam.shift_y = p["shift_y"]
    cam.clip_start = CLIP_START
    cam.clip_end = CLIP_END
    cam.dof.use_dof = False
    sc.render.resolution_x = p["resolution_x"]
    sc.render.resolution_y = p["resolution_y"]
    sc.render.pixel_aspect_x = p["pixel_aspect_x"]
    sc.render.pixel_aspect_y = p["pixel_aspect_y"]
    # Blender stores these in float32: report what it holds.
    stored = dict(p)
    for key in ("lens", "sensor_width", "shift_x", "shift_y"):
        stored[key] = getattr(cam, key)
    stored["pixel_aspect_x"] = sc.render.pixel_aspect_x
    stored["pixel_aspect_y"] = sc.render.pixel_aspect_y
    return stored


class MeshCache:
    """Normalized meshes as Blender datablocks, keyed by (path, up axis), kept
    across the scenes of one run so a mesh is imported once."""

    def __init__(self):
        self.meshes = {}

    def get(self, path, up_axis):
        key = (path, up_axis)
        if key not in self.meshes:
            verts, tris, extents = meshes.load_normalized(path, up_axis)
            mesh = meshes.make_mesh("sarnet_mesh_%d" % len(self.meshes), verts, tris)
            mesh.use_fake_user = True
            self.meshes[key] = (mesh, [float(e) for e in extents])
        return self.meshes[key]


def clear_objects(sc):
    """Removes every object but the camera (cached meshes stay)."""
    for o in list(sc.collection.objects):
        if o is not sc.camera:
            data = o.data
            bpy.data.objects.remove(o, do_unlink=True)
            if data is not None and data.users == 0 and not data.use_fake_user:
                bpy.data.meshes.remove(data)


def populate(sc, scene, cache):
    """Adds the scene's objects (pass index k + 1) and its plane (index 0).
    Returns (triangles, per-object extents)."""
    clear_objects(sc)
    triangles, extents = 0, []
    for k, o in enumerate(scene.objects):
        try:
            mesh, ext = cache.get(o.mesh, o.up_axis)
        except meshes.MeshLoadError as e:
            raise meshes.MeshLoadError("%s: object %d: %s" % (scene.path, k, e)) from e
        ob = bpy.data.objects.new("object_%d" % k, mesh)
        ob.matrix_world = Matrix(o.model_matrix())
        ob.pass_index = k + 1
        sc.collection.objects.link(ob)
        triangles += len(mesh.polygons)
        extents.append(ext)
    if scene.plane is not None:
        corners = scene_file.plane_corners(scene.plane)
        mesh = bpy.data.meshes.new("sarnet_plane")
        mesh.from_pydata(corners, [], [(0, 1, 2), (0, 2, 3)])
        ob = bpy.data.objects.new("plane", mesh)
        ob.pass_index = 0
        sc.collection.objects.link(ob)
        triangles += 2
    return triangles, extents
