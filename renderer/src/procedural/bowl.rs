//! Bowl: a closed shell of revolution (outer wall, rounded rim, inner wall
//! offset by the wall thickness) on a recessed foot ring; opens toward +y.

use super::detmath::sin_cos;
use super::draw::Draw;
use super::mesh64::Mesh64;
use super::profile::{cubic, left_normal, lerp, Path2, P2};
use super::revolve::revolve;
use super::Detail;

/// Draws the parameters and builds the bowl (metres, foot at y = 0).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let rim = d.uniform("rim_radius", 0.06, 0.11);
    let depth = d.scaled("depth", rim, 0.35, 0.75);
    let t = d.uniform("wall_thickness", 0.0025, 0.007);
    let foot_r = d.scaled("foot_radius", rim, 0.35, 0.6);
    let foot_h = d.uniform("foot_height", 0.003, 0.012);
    let foot_w = d.scaled("foot_width", foot_r, 0.12, 0.3);
    let k = d.uniform("profile_curvature", 0.0, 1.0);

    let y_rim = foot_h + depth;
    // Outer wall: blend of a cone (k = 0) and a quarter ellipse (k = 1).
    let (p0, p3) = ([foot_r, foot_h], [rim, y_rim]);
    const KAPPA: f64 = 0.552_284_749_8;
    let c1 = lerp(lerp(p0, p3, 1.0 / 3.0), [foot_r + KAPPA * (rim - foot_r), foot_h], k);
    let c2 = lerp(lerp(p0, p3, 2.0 / 3.0), [rim, y_rim - KAPPA * depth], k);
    let nw = detail.n(1.5);
    let wall: Vec<(P2, P2)> =
        (0..=nw).map(|i| cubic(p0, c1, c2, p3, i as f64 / nw as f64)).collect();
    // Inner wall: the outer one offset by t along its inward normal.
    let inner = |(q, dq): (P2, P2)| {
        let n = left_normal(dq);
        [q[0] + t * n[0], q[1] + t * n[1]]
    };

    let mut p = Path2::new([0.0, 0.5 * foot_h]);
    p.line_to([foot_r - foot_w, 0.5 * foot_h], 3)
        .line_to([foot_r - foot_w, 0.0], 1)
        .line_to([foot_r, 0.0], 2)
        .line_to(p0, 1);
    for &(q, _) in &wall[1..] {
        p.push(q);
    }
    // Rim: a half circle over the wall end, bulging along the wall tangent.
    let (o, i_top) = (p3, inner(wall[nw]));
    let m = lerp(o, i_top, 0.5);
    let up = {
        let dq = wall[nw].1;
        let l = (dq[0] * dq[0] + dq[1] * dq[1]).sqrt();
        [dq[0] / l, dq[1] / l]
    };
    let nr = detail.n(0.5);
    for j in 1..nr {
        let (s, c) = sin_cos(std::f64::consts::PI * j as f64 / nr as f64);
        p.push([
            m[0] + c * (o[0] - m[0]) + s * 0.5 * t * up[0],
            m[1] + c * (o[1] - m[1]) + s * 0.5 * t * up[1],
        ]);
    }
    for &w in wall.iter().rev() {
        p.push(inner(w));
    }
    let floor = p.last();
    p.line_to([0.0, floor[1]], 3);
    revolve(p.points(), detail.ring())
}
