//! Centroid / max-radius normalisation (SARNET_SPEC.md §0 frame "P", §2.3
//! and §4 steps 4 and 7): the training samples' clouds and the clouds fed
//! to the network at prediction are normalised by this one definition.

use nalgebra::Vector3;

/// A normalisation frame `p = (q − centre) / scale`, with `centre` the centroid of a cloud
/// and `scale` the largest distance of any of its points from that centroid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// Centroid `c` of the cloud.
    pub centre: Vector3<f64>,
    /// Max radius `s` about the centroid.
    pub scale: f64,
}

impl Normalisation {
    /// The identity frame (centre 0, scale 1): for a cloud that was not normalised first.
    pub const IDENTITY: Normalisation =
        Normalisation { centre: Vector3::new(0.0, 0.0, 0.0), scale: 1.0 };

    /// Computes the frame of `points`. `None` for an empty cloud, a cloud whose points are
    /// all equal (`s = 0`) or non-finite values.
    pub fn fit(points: &[Vector3<f64>]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let centre = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        let scale = points.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        (scale > 0.0 && scale.is_finite() && centre.iter().all(|v| v.is_finite()))
            .then_some(Self { centre, scale })
    }

    /// `(q − c) / s`.
    pub fn normalise(&self, q: &Vector3<f64>) -> Vector3<f64> {
        (q - self.centre) / self.scale
    }

    /// `c + s · p`, the inverse of [`Normalisation::normalise`].
    pub fn denormalise(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.centre + self.scale * p
    }

    /// Normalises every point of a cloud.
    pub fn normalise_all(&self, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        points.iter().map(|q| self.normalise(q)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_cloud_has_zero_mean_and_unit_radius() {
        let pts: Vec<_> =
            (0..9).map(|i| Vector3::new(i as f64, (i * i) as f64 * 0.1, -2.0)).collect();
        let n = Normalisation::fit(&pts).unwrap();
        let p = n.normalise_all(&pts);
        let mean = p.iter().sum::<Vector3<f64>>() / p.len() as f64;
        assert!(mean.norm() < 1e-12);
        let r = p.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!((r - 1.0).abs() < 1e-12);
        assert!((n.denormalise(&p[4]) - pts[4]).norm() < 1e-12);
        assert!(Normalisation::fit(&[]).is_none());
        assert!(Normalisation::fit(&[Vector3::new(1.0, 1.0, 1.0); 3]).is_none());
    }
}
