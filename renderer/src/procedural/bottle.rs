//! Bottle: a solid of revolution with a (possibly pinched) body, a domed
//! or conical shoulder, a neck and a lip; neck at +y.

use super::draw::Draw;
use super::mesh64::Mesh64;
use super::profile::{lerp, Path2};
use super::revolve::revolve;
use super::Detail;

/// Draws the parameters and builds the bottle (metres, base at y = 0).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let r = d.uniform("body_radius", 0.025, 0.045);
    let h = d.uniform("body_height", 0.08, 0.18);
    let shoulder = d.uniform("shoulder_height", 0.015, 0.06);
    let curv = d.uniform("shoulder_curvature", 0.0, 1.0);
    let neck_r = d.scaled("neck_radius", r, 0.28, 0.5);
    let neck_h = d.uniform("neck_height", 0.01, 0.05);
    let lip_h = d.uniform("lip_height", 0.002, 0.007);
    let lip_w = d.scaled("lip_width", neck_r, 0.06, 0.25);
    let bevel = d.scaled("base_bevel", r, 0.08, 0.3);
    let waist = d.uniform("waist", 0.0, 0.08);
    let punt = d.scaled("punt_depth", r, 0.0, 0.25);

    let y_neck = h + shoulder;
    let y_top = y_neck + neck_h + lip_h;
    let rf = 0.5 * (r - bevel);
    let mut p = Path2::new([0.0, punt]);
    p.cubic_to([0.4 * rf, punt], [0.75 * rf, 0.0], [rf, 0.0], detail.n(0.25)).corner_to(
        [r, 0.0],
        [r, h],
        bevel,
        2,
        detail.n(0.4),
    );
    // Body wall; the pinch makes its middle radius r·(1 − waist).
    let (w0, w1) = (p.last(), [r, h]);
    let wr = r * (1.0 - 4.0 / 3.0 * waist);
    p.cubic_to(
        [wr, lerp(w0, w1, 1.0 / 3.0)[1]],
        [wr, lerp(w0, w1, 2.0 / 3.0)[1]],
        w1,
        detail.n(1.0),
    );
    // Shoulder: blend of a cone (curvature 0) and a dome (curvature 1).
    let (s0, s1) = ([r, h], [neck_r, y_neck]);
    let c1 = lerp(lerp(s0, s1, 1.0 / 3.0), [r, h + 0.55 * shoulder], curv);
    let c2 = lerp(lerp(s0, s1, 2.0 / 3.0), [neck_r + 0.55 * (r - neck_r), y_neck], curv);
    p.cubic_to(c1, c2, s1, detail.n(1.0))
        .line_to([neck_r, y_neck + neck_h], detail.n(0.4))
        .line_to([neck_r + lip_w, y_neck + neck_h], 1)
        .line_to([neck_r + lip_w, y_top], 2)
        .line_to([0.0, y_top], 2);
    revolve(p.points(), detail.ring())
}
