//! Meshes' own textures and material colours in the colour image: an OBJ
//! quad textured with four known colours shows each one where its texture
//! coordinates put it; a glTF with an embedded texture is drawn in the
//! texture's colours; depth and mask are the same bytes whether the
//! appearance was loaded or not.

mod mesh_fixtures;
mod render_common;

use mesh_fixtures::fixture;
use render_common::renderer;
use sarnet_renderer::gpu::{DrawItem, FrameRequest, Light, Material, Outputs, Shading};
use sarnet_renderer::mesh::load::{load_normalized, LoadOptions};
use sarnet_renderer::scene::model_matrix;
use sarnet_renderer::Intrinsics;
use std::path::{Path, PathBuf};

/// NOCS +y up and +z towards the camera become OpenCV −y and −z.
const FACING: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

/// Unlit: ambient 1, no lights, no highlight, so a pixel is its albedo re-encoded.
fn flat(albedo: [f32; 3]) -> Shading {
    let off = Light { towards: [0.0, 0.0, -1.0], intensity: 0.0 };
    Shading {
        lights: [off, off],
        ambient: 1.0,
        shininess: 16.0,
        materials: vec![Material { albedo, specular: 0.0 }],
        background: [0, 0, 0],
    }
}

/// The four texels of the 2 × 2 texture, row by row from the top.
const TEXELS: [[u8; 3]; 4] = [[200, 30, 40], [20, 180, 60], [40, 50, 220], [250, 240, 230]];

/// A unit quad in the x–y plane whose texture coordinates cover the
/// texture once (OBJ's v runs up the image), with `map_Kd` naming a 2 × 2 PNG.
fn textured_quad(dir: &Path) -> PathBuf {
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb(TEXELS[(2 * y + x) as usize]));
    img.save(dir.join("checker.png")).unwrap();
    std::fs::write(dir.join("quad.mtl"), "newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n").unwrap();
    let obj = "mtllib quad.mtl\n\
               v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
               usemtl checker\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
    let path = dir.join("quad.obj");
    std::fs::write(&path, obj).unwrap();
    path
}

fn load(path: &Path, appearance: bool) -> sarnet_renderer::mesh::TriMesh {
    load_normalized(path, &LoadOptions { appearance, ..Default::default() }).unwrap().mesh
}

#[test]
fn an_obj_texture_lands_where_its_coordinates_put_it() {
    let dir = tempfile::tempdir().unwrap();
    let quad = load(&textured_quad(dir.path()), true);
    let surface = quad.surface.as_ref().expect("the quad's material is read");
    assert_eq!(surface.textures.len(), 1);
    let mut r = renderer();
    let k = Intrinsics { width: 80, height: 80, fx: 100.0, fy: 100.0, cx: 39.5, cy: 39.5 };
    let mesh = r.upload(&quad);
    // The normalized quad has diagonal 1, side 1/√2: at 100 / (58 √2) m it spans 58
    // pixels, so texel centres fall 14.5 pixels from the image centre (39.5, 39.5).
    let distance = 100.0 / (58.0 * std::f64::consts::SQRT_2);
    let model = model_matrix(&FACING, 1.0, &[0.0, 0.0, distance]);
    let item = DrawItem { mesh: &mesh, model, mask_id: 1, nocs: false };
    let request = FrameRequest { intrinsics: k, items: vec![item], shading: Some(flat([0.3; 3])) };
    let color = r.render(&request, Outputs { nocs: false, color: true }).unwrap().color.unwrap();
    // Texel centres: top-left, top-right, bottom-left, bottom-right (within 3
    // levels: bilinear weights are computed in fixed point by software rasterizers).
    for (i, (u, v)) in [(25, 25), (54, 25), (25, 54), (54, 54)].into_iter().enumerate() {
        let p = 3 * (v * 80 + u);
        for ch in 0..3 {
            let (got, want) = (i32::from(color[p + ch]), i32::from(TEXELS[i][ch]));
            assert!(
                (got - want).abs() <= 3,
                "texel {i} at ({u}, {v}) channel {ch}: {got}, expected {want}"
            );
        }
    }
    // Without its appearance the quad takes the draw's albedo: 0.3 → √0.3 · 255 = 140.
    let plain = r.upload(&load(&dir.path().join("quad.obj"), false));
    let item = DrawItem { mesh: &plain, model, mask_id: 1, nocs: false };
    let request = FrameRequest { intrinsics: k, items: vec![item], shading: Some(flat([0.3; 3])) };
    let color = r.render(&request, Outputs { nocs: false, color: true }).unwrap().color.unwrap();
    let p = 3 * (25 * 80 + 25);
    assert!((i32::from(color[p]) - 140).abs() <= 1, "{}", color[p]);
}

#[test]
fn a_gltf_embedded_texture_colours_the_object_and_depth_and_mask_stay_the_same() {
    // Khronos' water bottle: a red base-colour texture (187, 0, 0) with a white cap.
    let path = fixture("gltf/khronos_waterbottle/WaterBottle.glb");
    let textured = load(&path, true);
    let plain = load(&path, false);
    assert_eq!(textured.indices.len(), plain.indices.len());
    let mut r = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    let model = model_matrix(&FACING, 0.3, &[0.0, 0.0, 0.6]);
    let outputs = Outputs { nocs: true, color: true };
    let grey = flat([0.5; 3]);
    let frames: Vec<_> = [&textured, &plain]
        .into_iter()
        .map(|m| {
            let mesh = r.upload(m);
            let item = DrawItem { mesh: &mesh, model, mask_id: 1, nocs: true };
            let request =
                FrameRequest { intrinsics: k, items: vec![item], shading: Some(grey.clone()) };
            r.render(&request, outputs).unwrap()
        })
        .collect();
    assert_eq!(frames[0].depth, frames[1].depth, "depth changed with the appearance");
    assert_eq!(frames[0].mask, frames[1].mask, "mask changed with the appearance");
    assert_eq!(frames[0].nocs, frames[1].nocs, "NOCS map changed with the appearance");
    let object: Vec<usize> =
        (0..frames[0].mask.len()).filter(|&i| frames[0].mask[i] == 1).collect();
    assert!(object.len() > 5000, "{} object pixels", object.len());
    let mean = |color: &[u8], ch: usize| {
        object.iter().map(|&i| f64::from(color[3 * i + ch])).sum::<f64>() / object.len() as f64
    };
    let (tex, grey) = (frames[0].color.as_ref().unwrap(), frames[1].color.as_ref().unwrap());
    let (red, green) = (mean(tex, 0), mean(tex, 1));
    // Mostly the red body, some white cap; the plain render is the uniform grey √0.5.
    assert!(red > 140.0 && green < 0.5 * red, "textured mean red {red:.1}, green {green:.1}");
    assert!((mean(grey, 0) - mean(grey, 1)).abs() < 0.5 && (mean(grey, 0) - 180.3).abs() < 1.5);
}
