//! The OpenCV (CV) and SAR-Net (GL) camera frames (SARNET_SPEC.md §0), and
//! the back-projection of a depth pixel into the GL frame that the dataset
//! builder and prediction share.
//!
//! CV: x right, y down, z forward; the renderer, scene files and the stored
//! `pose_cv` use it. GL: x right, y up, z toward the viewer; everything the
//! network sees is in it. `p_GL = F · p_CV` with `F = diag(1, −1, −1)`, a
//! half turn about x (det +1). `F` is its own inverse, so every conversion
//! here works in both directions.

use crate::camera::Intrinsics;
use nalgebra::{Matrix3, Matrix4, Vector3};

/// The frame flip `F = diag(1, −1, −1)`.
pub fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// A CV-frame point, direction or translation in the GL frame: `(x, −y, −z)`.
pub fn cv_to_gl(p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, -p.y, -p.z)
}

/// A GL-frame point, direction or translation in the CV frame (the same flip).
pub fn gl_to_cv(p: Vector3<f64>) -> Vector3<f64> {
    cv_to_gl(p)
}

/// An object-to-camera rotation from the CV to the GL frame: `F · R`.
/// (Computed as the matrix product, which the stored training targets were
/// made with; for finite rotations it equals [`flip_rotation`] but may write
/// +0 where that keeps −0.)
pub fn rotation_cv_to_gl(r_cv: &Matrix3<f64>) -> Matrix3<f64> {
    flip() * r_cv
}

/// Flips an object-to-camera linear map (rotation, possibly scaled) between
/// the frames exactly: rows 1 and 2 negated (`F · M`).
pub fn flip_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let mut out = *m;
    out.rows_mut(1, 2).neg_mut();
    out
}

/// Flips an object-to-camera 4x4 pose between the frames: `diag(F, 1) · T`
/// (rows 1 and 2 of the 3x4 part negated; the bottom row is untouched).
pub fn flip_pose(t: &Matrix4<f64>) -> Matrix4<f64> {
    let mut out = *t;
    out.rows_mut(1, 2).neg_mut();
    out
}

/// Pixel (u, v) (integer = pixel centre) at depth `z` (metres along the
/// optical axis) back-projected through `k` into the GL frame. Training
/// samples and predictions both make their clouds with this.
pub fn back_project_gl(k: &Intrinsics, u: f64, v: f64, z: f64) -> Vector3<f64> {
    cv_to_gl(Vector3::from(k.back_project(u, v, z)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn flip_is_an_involution_and_a_rotation() {
        let f = flip();
        assert_eq!(f * f, Matrix3::identity());
        assert!((f.determinant() - 1.0).abs() < 1e-15);
        let p = Vector3::new(0.1, -0.2, 0.7);
        assert_eq!(gl_to_cv(cv_to_gl(p)), p);
        assert_eq!(cv_to_gl(p), f * p);
        let m = Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0);
        assert_eq!(flip_rotation(&m), f * m);
        assert_eq!(rotation_cv_to_gl(&m), f * m);
        let mut t = Matrix4::identity();
        t.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
        t.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
        let ft = flip_pose(&t);
        assert_eq!(ft.fixed_view::<3, 3>(0, 0).into_owned(), f * m);
        assert_eq!(ft.fixed_view::<3, 1>(0, 3).into_owned(), f * p);
        assert_eq!(ft.row(3), t.row(3));
    }

    #[test]
    fn poses_and_points_convert_consistently() {
        let r_cv = *Rotation3::from_euler_angles(0.3, -1.1, 2.0).matrix();
        let t_cv = Vector3::new(0.1, -0.2, 0.9);
        let r_gl = rotation_cv_to_gl(&r_cv);
        assert!((r_gl.determinant() - 1.0).abs() < 1e-12);
        assert!((rotation_cv_to_gl(&r_gl) - r_cv).abs().max() < 1e-15);
        let p = Vector3::new(0.02, 0.03, -0.01);
        // Mapping a point then converting equals converting the pose.
        let a = cv_to_gl(r_cv * p + t_cv);
        let b = r_gl * p + cv_to_gl(t_cv);
        assert!((a - b).abs().max() < 1e-15);
        // A point in front of the camera has z > 0 in CV, z < 0 in GL.
        assert!(cv_to_gl(t_cv).z < 0.0 && cv_to_gl(t_cv).y > 0.0);
    }

    #[test]
    fn back_projection_lands_on_the_pixel_ray() {
        let k = Intrinsics::preset("d435").unwrap();
        let q = back_project_gl(&k, 100.0, 50.0, 0.8);
        assert_eq!(q.z, -0.8);
        let uv = k.project([q.x, -q.y, -q.z]).unwrap();
        assert!((uv[0] - 100.0).abs() < 1e-9 && (uv[1] - 50.0).abs() < 1e-9);
    }
}
