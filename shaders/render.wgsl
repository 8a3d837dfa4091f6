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
//
// Colour (fs_*_color): a lit, shaded RGB image of the same geometry.
// Lambertian diffuse from two directional lights (a key and a fill) plus
// an ambient term, and a Blinn-Phong highlight of the key light (Schlick's
// rational form of the power, cheaper than pow on software rasterizers); the
// normal is the triangle's own (from the screen-space derivatives of the
// camera-space position), turned towards the camera because meshes from
// the wild are drawn two-sided. The result is gamma-encoded with exponent
// 1/2 (a square root) into RGBA8.
//
// Textured colour (vs_textured, fs_*_color_textured): meshes whose file
// gives materials carry per-vertex texture coordinates, a texture layer
// and a material colour (group 1 holds the mesh's texture array). The
// albedo is the material colour times the texel, decoded with gamma 2 (the
// inverse of the output encoding), or the draw's per-instance albedo for
// vertices whose material gives no colour (factor.a = 0).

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
    // rgb: linear albedo of this draw; w: specular strength.
    albedo: vec4<f32>,
    // xyz: direction towards light k in the OpenCV camera frame (unit);
    // w: its intensity (0 = off).
    light0: vec4<f32>,
    light1: vec4<f32>,
    // x: ambient intensity; y: specular exponent.
    shading: vec4<f32>,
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
    // OpenCV camera-frame position, metres (for shading).
    @location(1) cam: vec3<f32>,
};

@vertex
fn vs_full(@location(0) position: vec3<f32>) -> FullVertex {
    var out: FullVertex;
    out.clip = clip_position(position);
    out.nocs = position + vec3<f32>(0.5, 0.5, 0.5);
    out.cam = (draw.model * vec4<f32>(position, 1.0)).xyz;
    return out;
}

fn shade(cam: vec3<f32>, albedo: vec3<f32>) -> vec4<f32> {
    var n = normalize(cross(dpdx(cam), dpdy(cam)));
    let v = normalize(-cam);
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    // Key light: diffuse and a Blinn-Phong highlight; fill light: diffuse only.
    let key = draw.light0;
    let nl = dot(n, key.xyz);
    let h = normalize(key.xyz + v);
    // Schlick's rational stand-in for pow(t, m): t / (m − m·t + t), no exp or log.
    let t = max(dot(n, h), 0.0);
    let m = draw.shading.y;
    let specular = select(0.0, t / (m - m * t + t) * key.w, nl > 0.0);
    let diffuse = max(nl, 0.0) * key.w + max(dot(n, draw.light1.xyz), 0.0) * draw.light1.w;
    let linear = albedo * (draw.shading.x + diffuse) + vec3<f32>(draw.albedo.w * specular);
    // Display gamma 2: a square root, far cheaper than pow on software rasterizers.
    return vec4<f32>(sqrt(clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);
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

struct ColorVertex {
    @builtin(position) clip: vec4<f32>,
    @location(1) cam: vec3<f32>,
};

// Colour without the NOCS map: only the camera-space position is interpolated.
@vertex
fn vs_color(@location(0) position: vec3<f32>) -> ColorVertex {
    var out: ColorVertex;
    out.clip = clip_position(position);
    out.cam = (draw.model * vec4<f32>(position, 1.0)).xyz;
    return out;
}

struct ColorOut {
    @location(0) id: u32,
    @location(1) color: vec4<f32>,
};

@fragment
fn fs_color(in: ColorVertex) -> ColorOut {
    var out: ColorOut;
    out.id = draw.ids.x;
    out.color = shade(in.cam, draw.albedo.rgb);
    return out;
}

struct FullColorOut {
    @location(0) id: u32,
    @location(1) nocs: vec4<f32>,
    @location(2) color: vec4<f32>,
};

@fragment
fn fs_full_color(in: FullVertex) -> FullColorOut {
    var out: FullColorOut;
    out.id = draw.ids.x;
    out.nocs = vec4<f32>(in.nocs * draw.params.y, 1.0);
    out.color = shade(in.cam, draw.albedo.rgb);
    return out;
}

@group(1) @binding(0) var surface_texture: texture_2d_array<f32>;
@group(1) @binding(1) var surface_sampler: sampler;

struct TexturedVertex {
    @builtin(position) clip: vec4<f32>,
    @location(0) nocs: vec3<f32>,
    @location(1) cam: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // The texture layer (-1: none) and the material colour (a: 1 to use it).
    @location(3) @interpolate(flat) layer: i32,
    @location(4) @interpolate(flat) factor: vec4<f32>,
};

@vertex
fn vs_textured(
    @location(0) position: vec3<f32>,
    @location(1) uv_layer: vec4<f32>,
    @location(2) factor: vec4<f32>,
) -> TexturedVertex {
    var out: TexturedVertex;
    out.clip = clip_position(position);
    out.nocs = position + vec3<f32>(0.5, 0.5, 0.5);
    out.cam = (draw.model * vec4<f32>(position, 1.0)).xyz;
    out.uv = uv_layer.xy;
    out.layer = i32(uv_layer.z);
    out.factor = factor;
    return out;
}

fn textured_albedo(in: TexturedVertex) -> vec3<f32> {
    let texel = textureSample(surface_texture, surface_sampler, in.uv, max(in.layer, 0)).rgb;
    let decoded = select(vec3<f32>(1.0), texel * texel, in.layer >= 0);
    return mix(draw.albedo.rgb, in.factor.rgb * decoded, in.factor.a);
}

@fragment
fn fs_color_textured(in: TexturedVertex) -> ColorOut {
    var out: ColorOut;
    out.id = draw.ids.x;
    out.color = shade(in.cam, textured_albedo(in));
    return out;
}

@fragment
fn fs_full_color_textured(in: TexturedVertex) -> FullColorOut {
    var out: FullColorOut;
    out.id = draw.ids.x;
    out.nocs = vec4<f32>(in.nocs * draw.params.y, 1.0);
    out.color = shade(in.cam, textured_albedo(in));
    return out;
}
