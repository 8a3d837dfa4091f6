//! Surfaces of revolution about the +Y axis from a 2D (r, y) profile.

use super::mesh64::Mesh64;
use super::profile::{is_simple_polygon, P2};
use super::rings::{circle, ring_stack};

/// Revolves a meridian profile of (r, y) points about the Y axis into a
/// closed surface with `segments` vertices per ring (a multiple of 4;
/// angle 0 at +X, vertex (r·cos θ, y, r·sin θ)).
///
/// The profile must start and end on the axis (r = 0 exactly: these become
/// single pole vertices with triangle fans, so no face is degenerate), have
/// r > 0 everywhere else, and run counter-clockwise in the (r, y) half
/// plane: from the bottom pole outward, up along the outside, back to the
/// axis at the top. Shells (bowl, mug) go down their inner wall to an inner
/// pole above the outer one.
pub(crate) fn revolve(profile: &[P2], segments: usize) -> Mesh64 {
    let n = profile.len();
    assert!(n >= 3, "a revolution profile needs at least 3 points");
    assert!(
        profile[0][0] == 0.0 && profile[n - 1][0] == 0.0,
        "profile must start and end on the axis"
    );
    assert!(
        profile[1..n - 1].iter().all(|p| p[0] > 0.0),
        "profile must stay off the axis between its poles"
    );
    assert!(is_simple_polygon(profile), "profile crosses itself: {profile:?}");
    assert!(signed_area(profile) > 0.0, "profile must run counter-clockwise");
    let circ = circle(segments);
    let rings: Vec<Vec<[f64; 3]>> = profile[1..n - 1]
        .iter()
        .map(|&[r, y]| circ.iter().map(|&[c, s]| [r * c, y, r * s]).collect())
        .collect();
    ring_stack([0.0, profile[0][1], 0.0], &rings, [0.0, profile[n - 1][1], 0.0])
}

/// Twice the signed area of the closed polygon (positive: counter-clockwise).
fn signed_area(pts: &[P2]) -> f64 {
    let n = pts.len();
    (0..n).map(|i| pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1]).sum()
}

/// Turns a part revolved about +Y so its axis runs along +X through
/// `origin`: (x, y, z) ↦ origin + (y, −x, z), a proper rotation about z
/// (so the outward orientation and the z → −z mirror symmetry are kept).
pub(crate) fn along_x(part: Mesh64, origin: [f64; 3]) -> Mesh64 {
    part.map(|p| [origin[0] + p[1], origin[1] - p[0], origin[2] + p[2]])
}
