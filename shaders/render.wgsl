// Depth, instance-id and NOCS-coordinate rendering for sarnet.
//
// Conventions (SARNET_SPEC.md §0, §6): the camera frame is OpenCV (x right,
// y down, z forward). A point projects to pixel u = fx*x/z + cx, v = fy*y/z + cy,
// where integer (u, v) is a pixel centre. Framebuffer pixel centres sit at
// (u + 0.5, v + 0.5), so the projection adds half a pixel before mapping
// to NDC.
//
// Depth: reversed infinite z. Clip z is the near-plane distance and clip w
// the camera z, so the depth buffer holds near / z, interpolated exactly
// (it is linear in screen space) with float32's relative precision at every
// distance. The renderer reads the depth buffer back and returns
// z = near / depth. No varying is needed for depth and mask images, which
// keeps per-triangle set-up on software rasterizers minimal.

struct Draw {
    // Object (normalized NOCS frame) to OpenCV camera, metres; includes the
    // NOCS scale. Column-major.
    model: mat4x4<f32>,
    // (2 fx / W, 2 (cx + 0.5) / W - 1, 2 fy / H, 2 (cy + 0.5) / H - 1)
    proj: vec4<f32>,
    // x: near plane (metres); y: 1.0 to write NOCS coordinates, 0.0 not.
    params: vec4<f32>,
    // x: the mask value this draw writes (object k has k + 1, 255 for the
    // support plane).
    ids: vec4<u32>,
};

@group(0) @binding(0) var<uniform> draw: Draw;

fn clip_position(position: vec3<f32>) -> vec4<f32> {
    let cam = draw.model * vec4<f32>(position, 1.0);
    let x_clip = draw.proj.x * cam.x + draw.proj.y * cam.z;
    let y_clip = -(draw.proj.z * cam.y + draw.proj.w * cam.z);
    return vec4<f32>(x_clip, y_clip, draw.params.x, cam.z);
}

@vertex
fn vs_depth_mask(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return clip_position(position);
}

@fragment
fn fs_depth_mask() -> @location(0) u32 {
    return draw.ids.x;
}

struct FullVertex {
    @builtin(position) clip: vec4<f32>,
    // Canonical NOCS coordinate + 0.5 (the coord.png convention).
    @location(0) nocs: vec3<f32>,
};

@vertex
fn vs_full(@location(0) position: vec3<f32>) -> FullVertex {
    var out: FullVertex;
    out.clip = clip_position(position);
    out.nocs = position + vec3<f32>(0.5, 0.5, 0.5);
    return out;
}

struct FullOut {
    @location(0) id: u32,
    @location(1) nocs: vec4<f32>,
};

@fragment
fn fs_full(in: FullVertex) -> FullOut {
    var out: FullOut;
    out.id = draw.ids.x;
    out.nocs = vec4<f32>(in.nocs * draw.params.y, 1.0);
    return out;
}
