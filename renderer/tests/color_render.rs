//! The colour image: a real shaded render of the same geometry. Depth and
//! mask are the same bytes with and without it, a lit plane has the
//! Lambertian value the shading model gives, and background pixels get the
//! request's background.

mod render_common;

use render_common::renderer;
use sarnet_renderer::gpu::{DrawItem, FrameRequest, Light, Material, Outputs, Shading};
use sarnet_renderer::procedural;
use sarnet_renderer::scene::{model_matrix, plane_mesh};
use sarnet_renderer::{Category, Intrinsics};

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn shading(light_deg: f64, albedo: f32) -> Shading {
    let a = light_deg.to_radians();
    Shading {
        // Towards the light: tilted by `a` from the camera axis (−z) in the x–z plane.
        lights: [
            Light { towards: [a.sin() as f32, 0.0, -a.cos() as f32], intensity: 1.0 },
            Light { towards: [0.0, 0.0, -1.0], intensity: 0.0 },
        ],
        ambient: 0.0,
        shininess: 16.0,
        materials: vec![Material { albedo: [albedo; 3], specular: 0.0 }],
        background: [7, 8, 9],
    }
}

#[test]
fn a_plane_facing_the_camera_has_the_lambertian_value_and_depth_and_mask_do_not_change() {
    let mut r = renderer();
    let k = Intrinsics { width: 64, height: 48, fx: 60.0, fy: 60.0, cx: 31.5, cy: 23.5 };
    // A plane 0.5 m in front of the camera, facing it, covering the middle of the image.
    let plane = r.upload(&plane_mesh([0.0, 0.0, 0.5], [0.0, 0.0, -1.0], 0.2));
    let item = DrawItem {
        mesh: &plane,
        model: model_matrix(&I3, 1.0, &[0.0; 3]),
        mask_id: 1,
        nocs: false,
    };
    for (deg, albedo) in [(0.0, 0.5f32), (60.0, 0.8), (95.0, 0.8)] {
        let request =
            FrameRequest { intrinsics: k, items: vec![item], shading: Some(shading(deg, albedo)) };
        let plain = r.render(&request, Outputs::default()).unwrap();
        let lit = r.render(&request, Outputs { nocs: false, color: true }).unwrap();
        assert_eq!(plain.depth, lit.depth);
        assert_eq!(plain.mask, lit.mask);
        assert!(plain.color.is_none());
        let color = lit.color.expect("colour image");
        // Centre pixel: the plane. Expected: (albedo · cos θ)^(1/2), 8 bits.
        let c = 3 * (24 * 64 + 32);
        let lambert = (albedo as f64 * deg.to_radians().cos()).max(0.0);
        let want = 255.0 * lambert.sqrt();
        for ch in 0..3 {
            let got = f64::from(color[c + ch]);
            assert!((got - want).abs() <= 1.5, "{deg}°: channel {ch} is {got}, expected {want:.1}");
        }
        // Corner pixel: nothing drawn, the background.
        assert_eq!(&color[..3], &[7, 8, 9]);
    }
}

#[test]
fn a_mug_is_shaded_across_its_surface_and_the_same_request_gives_the_same_bytes() {
    let mut r = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    let mug = r.upload_closed(&procedural::generate(Category::Mug, 0).mesh);
    let model = model_matrix(&I3, 0.2, &[0.0, 0.0, 0.6]);
    let item = DrawItem { mesh: &mug, model, mask_id: 1, nocs: true };
    let mut s = Shading::neutral();
    s.materials = vec![Material { albedo: [0.2, 0.3, 0.7], specular: 0.3 }];
    let request = FrameRequest { intrinsics: k, items: vec![item], shading: Some(s) };
    let outputs = Outputs { nocs: true, color: true };
    let a = r.render(&request, outputs).unwrap();
    let b = r.render(&request, outputs).unwrap();
    assert_eq!(a.color, b.color);
    let color = a.color.unwrap();
    let blue: Vec<u8> =
        a.mask.iter().enumerate().filter(|(_, &m)| m == 1).map(|(i, _)| color[3 * i + 2]).collect();
    assert!(blue.len() > 1000);
    let (lo, hi) = (*blue.iter().min().unwrap(), *blue.iter().max().unwrap());
    // Shading varies across the curved surface: bright facing the key light, dark away.
    assert!(hi > 150 && hi - lo > 60, "blue channel spans {lo}..{hi}");
}
