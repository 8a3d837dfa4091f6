//! Umeyama's closed-form least-squares similarity transform.
//!
//! Given corresponding points `x_i` (source) and `y_i` (target), with means `μ_x`, `μ_y`,
//! covariance `Σ = (1/n) Σ_i (y_i − μ_y)(x_i − μ_x)ᵀ = U D Vᵀ` (singular values in
//! descending order) and source variance `σ² = (1/n) Σ_i ‖x_i − μ_x‖²`:
//!
//! * if `det(U)·det(V) < 0` the last singular value and the last column of `U` are negated
//!   (the reflection fix), so `R = U Vᵀ` is a proper rotation;
//! * `s = (Σ_k D_k) / σ²` with the sign-fixed `D`;
//! * `t = μ_y − s R μ_x`.

use nalgebra::{Matrix3, Matrix4, Vector3, SVD};

/// Relative size of the second singular value below which the covariance is treated as
/// rank ≤ 1 (all points equal or collinear), where the rotation is not determined.
const RANK_TOL: f64 = 1e-9;

/// A similarity transform `p ↦ s · R · p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Uniform scale `s` (positive for a well-posed fit).
    pub scale: f64,
    /// Proper rotation `R` (det +1).
    pub rotation: Matrix3<f64>,
    /// Translation `t`.
    pub translation: Vector3<f64>,
}

impl Similarity {
    /// Applies the transform to a point.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * p) + self.translation
    }

    /// The scaled rotation `s · R`.
    pub fn scaled_rotation(&self) -> Matrix3<f64> {
        self.rotation * self.scale
    }

    /// The homogeneous 4x4 matrix `[[sR, t], [0, 0, 0, 1]]`.
    pub fn matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.scaled_rotation());
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }
}

/// Fits the similarity mapping `source[i]` onto `target[i]` (least squares, Umeyama 1991).
///
/// Returns `None` (never panics) when the fit is not determined: fewer than 2 points,
/// different lengths, non-finite input, all source points equal (zero variance), or a
/// covariance of rank ≤ 1 (all points equal or collinear, so the rotation about the
/// line is arbitrary). Coplanar points (rank 2) are fine thanks to the reflection fix.
pub fn umeyama(source: &[Vector3<f64>], target: &[Vector3<f64>]) -> Option<Similarity> {
    let n = source.len();
    if n < 2 || target.len() != n {
        return None;
    }
    if source.iter().chain(target).any(|p| !p.iter().all(|v| v.is_finite())) {
        return None;
    }
    let inv_n = 1.0 / n as f64;
    let mu_s = source.iter().sum::<Vector3<f64>>() * inv_n;
    let mu_t = target.iter().sum::<Vector3<f64>>() * inv_n;

    let mut cov = Matrix3::zeros();
    let mut var_s = 0.0;
    for (x, y) in source.iter().zip(target) {
        let dx = x - mu_s;
        let dy = y - mu_t;
        cov += dy * dx.transpose();
        var_s += dx.norm_squared();
    }
    cov *= inv_n;
    var_s *= inv_n;
    if !(var_s > 0.0) {
        return None;
    }

    let svd = SVD::try_new(cov, true, true, 1e-15, 10_000)?;
    let mut u = svd.u?;
    let v_t = svd.v_t?;
    let mut d = svd.singular_values;
    if !(d[0] > 0.0) || d[1] <= RANK_TOL * d[0] {
        return None;
    }
    if u.determinant() * v_t.determinant() < 0.0 {
        d[2] = -d[2];
        for r in 0..3 {
            u[(r, 2)] = -u[(r, 2)];
        }
    }
    let rotation = u * v_t;
    let scale = d.sum() / var_s;
    let translation = mu_t - scale * (rotation * mu_s);
    Some(Similarity { scale, rotation, translation })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};

    fn cloud() -> Vec<Vector3<f64>> {
        (0..40)
            .map(|i| {
                let f = i as f64;
                Vector3::new((f * 0.37).sin(), (f * 0.91).cos() * 0.7, (f * 0.13).sin() * 1.3)
            })
            .collect()
    }

    #[test]
    fn recovers_known_similarity() {
        let axis = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        let r = Rotation3::from_axis_angle(&axis, 1.1).into_inner();
        let (s, t) = (0.37, Vector3::new(0.2, -0.1, 0.9));
        let src = cloud();
        let dst: Vec<_> = src.iter().map(|p| s * (r * p) + t).collect();
        let fit = umeyama(&src, &dst).unwrap();
        assert!((fit.rotation - r).norm() < 1e-10);
        assert!((fit.scale - s).abs() < 1e-12);
        assert!((fit.translation - t).norm() < 1e-12);
        assert!((fit.matrix().fixed_view::<3, 3>(0, 0) - fit.scaled_rotation()).norm() == 0.0);
        assert!((fit.apply(&src[3]) - dst[3]).norm() < 1e-12);
    }

    #[test]
    fn reflection_is_fixed_for_planar_points() {
        // Coplanar points (z = 0) mirrored in z: the best *rotation* is still proper.
        let src: Vec<_> =
            (0..10).map(|i| Vector3::new((i as f64).cos(), (i as f64 * 1.7).sin(), 0.0)).collect();
        let r = Rotation3::from_euler_angles(0.2, -0.4, 0.9).into_inner();
        let dst: Vec<_> = src.iter().map(|p| r * p).collect();
        let fit = umeyama(&src, &dst).unwrap();
        assert!((fit.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!((fit.rotation - r).norm() < 1e-9);
        // An actual reflection of a 3D cloud gives a proper rotation, not a mirror.
        let src = cloud();
        let mirrored: Vec<_> = src.iter().map(|p| Vector3::new(p.x, p.y, -p.z)).collect();
        let fit = umeyama(&src, &mirrored).unwrap();
        assert!((fit.rotation.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_give_none() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        assert!(umeyama(&[p; 5], &[p; 5]).is_none());
        let line: Vec<_> = (0..6).map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.5)).collect();
        assert!(umeyama(&line, &line).is_none());
        assert!(umeyama(&[p], &[p]).is_none());
        assert!(umeyama(&[p, p * 2.0], &[p]).is_none());
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(umeyama(&[p, nan, p * 3.0], &[p, p, p]).is_none());
    }
}
