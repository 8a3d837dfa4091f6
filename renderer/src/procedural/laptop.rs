//! Laptop: an open laptop of two rounded slabs. The base lies flat and
//! runs toward +x from the hinge (along z, at the −x end); the screen rises
//! from the hinge leaning back toward −x.

use super::detmath::{radians, sin_cos};
use super::draw::Draw;
use super::mesh64::Mesh64;
use super::primitives::rounded_box;
use super::Detail;

/// Draws the parameters and builds the laptop (metres, base on y = 0 from
/// x = 0 to x = depth, centred in z).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let width = d.uniform("width", 0.28, 0.40);
    let depth = d.scaled("depth", width, 0.62, 0.75);
    let tb = d.uniform("base_thickness", 0.012, 0.025);
    let ts = d.scaled("screen_thickness", tb, 0.35, 0.8);
    let hs = d.scaled("screen_height", depth, 0.85, 1.02);
    let angle = d.uniform("opening_angle_deg", 95.0, 135.0);
    let rounding = d.uniform("edge_rounding", 0.3, 0.8);

    let (arc, cell) = (detail.n(0.25), width / detail.profile.max(4) as f64);
    let mut laptop =
        rounded_box([0.5 * depth, 0.5 * tb, 0.5 * width], rounding * 0.5 * tb, arc, cell)
            .translated([0.5 * depth, 0.5 * tb, 0.0]);
    // Screen frame: u up the screen at `angle` from +x, v out of its back;
    // (u, v, z) is right-handed, so the rotation keeps the orientation.
    let (s, c) = sin_cos(radians(angle));
    let (u, v) = ([c, s], [-s, c]);
    // Bottom of the display face (the hinge line), inside the base.
    let hinge = [ts, (0.55 * tb).max(0.8 * ts)];
    let center = [
        hinge[0] + 0.5 * hs * u[0] + 0.5 * ts * v[0],
        hinge[1] + 0.5 * hs * u[1] + 0.5 * ts * v[1],
    ];
    let screen = rounded_box([0.5 * hs, 0.5 * ts, 0.5 * width], rounding * 0.5 * ts, arc, cell)
        .map(|p| {
            [center[0] + p[0] * u[0] + p[1] * v[0], center[1] + p[0] * u[1] + p[1] * v[1], p[2]]
        });
    laptop.append(screen);
    laptop
}
