//! The target formulas of SARNET_SPEC.md §2.3 and the rotations the scene
//! sampler composes (the frames themselves are `crate::frames`).

use nalgebra::{Matrix3, Vector3};

/// The symmetric partner of a normalized point (SARNET_SPEC.md §2.3 step
/// 6): `R·D·Rᵀ·(p − OC) + OC`, i.e. into the object frame, apply D about
/// the object origin, and back.
pub fn sym_point(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    d: &Matrix3<f64>,
    oc: &Vector3<f64>,
) -> Vector3<f64> {
    r * d * r.transpose() * (p - oc) + oc
}

/// |R·Rᵀ − I| (max entry) and |det R − 1|: how far R is from a rotation.
pub fn rotation_error(r: &Matrix3<f64>) -> (f64, f64) {
    ((r * r.transpose() - Matrix3::identity()).abs().max(), (r.determinant() - 1.0).abs())
}

/// Rotation about +y by `angle` radians.
pub fn rot_y(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about +z by `angle` radians.
pub fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A row-major 3x3 array from a matrix.
pub fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn sym_point_applies_d_in_the_object_frame() {
        let r = *Rotation3::from_euler_angles(0.5, 0.2, -0.7).matrix();
        let oc = Vector3::new(0.1, -0.3, 0.2);
        let d = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        let o = Vector3::new(0.3, 0.1, -0.2);
        let p = r * o + oc;
        let q = sym_point(&p, &r, &d, &oc);
        assert!((q - (r * Vector3::new(-0.3, 0.1, 0.2) + oc)).abs().max() < 1e-14);
        // D is an involution here: applying twice gives the point back.
        assert!((sym_point(&q, &r, &d, &oc) - p).abs().max() < 1e-14);
        // The half turn commutes with azimuth: R·Ry(θ) gives the same SC.
        let r2 = r * rot_y(0.9);
        assert!((sym_point(&p, &r2, &d, &oc) - q).abs().max() < 1e-12);
    }
}
