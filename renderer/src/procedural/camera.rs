//! Camera: a rounded body box (widest along z), a lens of revolution along
//! +x on the front face, a top hump (viewfinder) and hand grips on the
//! front, mirrored at both ends in z so the camera keeps its z → −z
//! symmetry.

use super::draw::Draw;
use super::mesh64::Mesh64;
use super::primitives::rounded_box;
use super::profile::Path2;
use super::revolve::{along_x, revolve};
use super::Detail;

/// Draws the parameters and builds the camera (metres, body centred at
/// the origin, lens toward +x).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let w = d.uniform("body_width", 0.11, 0.15);
    let hb = d.scaled("body_height", w, 0.5, 0.68);
    let db = d.scaled("body_depth", w, 0.25, 0.42);
    let rounding = d.uniform("body_rounding", 0.15, 0.5);
    let rl = d.scaled("lens_radius", hb, 0.25, 0.38);
    let ll = d.scaled("lens_length", w, 0.12, 0.4);
    let front = d.uniform("lens_front_ratio", 0.85, 1.2);
    let rmax = rl.max(rl * front);
    let ly = d.scaled("lens_offset_y", 0.48 * hb - rmax, -1.0, 0.6);
    let grip_w = w * d.raw(0.12, 0.2);
    let grip_w = d.record("grip_width", grip_w.min(0.5 * w - 1.1 * rmax));
    let grip_d = d.scaled("grip_depth", db, 0.2, 0.5);
    let grip_h = d.scaled("grip_height", hb, 0.7, 0.95);
    let hump_w = d.scaled("hump_width", w, 0.22, 0.4);
    let hump_h = d.scaled("hump_height", hb, 0.15, 0.35);
    let hump_d = d.scaled("hump_depth", db, 0.5, 0.9);

    let (arc, cell) = (detail.n(0.25), w / detail.profile.max(4) as f64);
    let body_half = [0.5 * db, 0.5 * hb, 0.5 * w];
    let mut camera = rounded_box(body_half, rounding * 0.5 * db.min(hb), arc, cell);

    // Lens: revolved about its own axis (local +y), then turned onto +x.
    let rf = rl * front;
    let (a0, a1, a2) = (0.25 * db, 0.5 * db + 0.55 * ll, 0.5 * db + ll);
    let recess = 0.15 * ll.min(rf);
    let mut p = Path2::new([0.0, a0]);
    p.line_to([rl, a0], 2)
        .line_to([rl, a1], detail.n(0.5))
        .line_to([rf, a1], 1)
        .corner_to([rf, a2], [0.85 * rf, a2], 0.1 * rf, detail.n(0.5), detail.n(0.25))
        .line_to([0.85 * rf, a2], 1)
        .line_to([0.8 * rf, a2 - recess], 1)
        .line_to([0.0, a2 - recess], detail.n(0.25));
    camera.append(along_x(revolve(p.points(), detail.ring()), [0.0, ly, 0.0]));

    // Top hump, centred in z.
    let hump_half = [0.5 * hump_d, 0.5 * (hump_h + 0.25 * hb), 0.5 * hump_w];
    let hump_r = 0.35 * hump_half.iter().copied().fold(f64::INFINITY, f64::min);
    camera.append(rounded_box(hump_half, hump_r, arc, cell).translated([
        0.0,
        0.5 * hb + hump_h - hump_half[1],
        0.0,
    ]));

    // Grips: from inside the body out of the front face, at both z ends.
    let grip_half = [0.5 * (grip_d + 0.25 * db), 0.5 * grip_h, 0.5 * grip_w];
    let grip_r = 0.35 * grip_half.iter().copied().fold(f64::INFINITY, f64::min);
    let gx = 0.5 * db + grip_d - grip_half[0];
    for side in [-1.0, 1.0] {
        let gz = side * (0.5 * w - grip_half[2]);
        camera.append(rounded_box(grip_half, grip_r, arc, cell).translated([gx, 0.0, gz]));
    }
    camera
}
