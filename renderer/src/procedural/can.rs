//! Can: a solid of revolution with a domed bottom on a bevelled standing
//! ring, a necked-in top, a rolled rim and a recessed lid.

use super::draw::Draw;
use super::mesh64::Mesh64;
use super::profile::Path2;
use super::revolve::revolve;
use super::Detail;

/// Draws the parameters and builds the can (metres, base at y = 0).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let r = d.uniform("radius", 0.025, 0.045);
    let h = d.scaled("height", 2.0 * r, 0.75, 2.0);
    let bottom_inset = d.scaled("bottom_inset", r, 0.08, 0.2);
    let bevel_h = d.uniform("bottom_bevel_height", 0.004, 0.014);
    let dome = d.scaled("dome_depth", r - bottom_inset, 0.1, 0.35);
    let neck_inset = d.scaled("neck_inset", r, 0.04, 0.14);
    let neck_h = d.uniform("neck_height", 0.006, 0.016);
    let rim_r = d.uniform("rim_thickness", 0.0024, 0.005) / 2.0;
    let lid_depth = d.offset("lid_depth", 2.0 * rim_r, 0.001, 0.005);

    let rs = r - bottom_inset;
    let rt = r - neck_inset;
    let mut p = Path2::new([0.0, dome]);
    p.cubic_to([0.6 * rs, dome], [0.95 * rs, 0.2 * dome], [rs, 0.0], detail.n(0.75))
        .cubic_to([rs + 0.2 * bottom_inset, 0.0], [r, 0.5 * bevel_h], [r, bevel_h], detail.n(0.5))
        .line_to([r, h - neck_h], detail.n(1.0))
        .cubic_to([r, h - 0.5 * neck_h], [rt, h - 0.6 * neck_h], [rt, h - rim_r], detail.n(0.5))
        .arc([rt - rim_r, h - rim_r], rim_r, 0.0, std::f64::consts::PI, detail.n(0.5))
        .line_to([rt - 2.0 * rim_r, h - lid_depth], 2)
        .line_to([0.0, h - lid_depth], detail.n(0.25));
    revolve(p.points(), detail.ring())
}
