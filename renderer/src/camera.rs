//! Pinhole intrinsics in the OpenCV convention, with the presets of the
//! NOCS CAMERA data, the NOCS Real275 camera and a RealSense D435.

use serde::{Deserialize, Serialize};

/// Pinhole intrinsics. Pixel (u, v) with integer u, v is the centre of the
/// pixel in column u and row v; a camera-frame point (x, y, z) projects to
/// u = fx·x/z + cx, v = fy·y/z + cy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Named intrinsics presets, all 640x480.
pub const PRESETS: [(&str, Intrinsics); 3] = [
    ("camera", Intrinsics { width: 640, height: 480, fx: 577.5, fy: 577.5, cx: 319.5, cy: 239.5 }),
    (
        "real",
        Intrinsics {
            width: 640,
            height: 480,
            fx: 591.0125,
            fy: 590.16775,
            cx: 322.525,
            cy: 244.11084,
        },
    ),
    (
        "d435",
        Intrinsics {
            width: 640,
            height: 480,
            fx: 606.9066,
            fy: 606.2557,
            cx: 319.9248,
            cy: 240.7983,
        },
    ),
];

impl Intrinsics {
    /// A preset by name: `camera`, `real` or `d435`.
    pub fn preset(name: &str) -> Option<Intrinsics> {
        PRESETS.iter().find(|(n, _)| n.eq_ignore_ascii_case(name.trim())).map(|(_, k)| *k)
    }

    /// Parses a preset name or `fx,fy,cx,cy` (640x480) or
    /// `width,height,fx,fy,cx,cy`.
    pub fn parse(spec: &str) -> Result<Intrinsics, String> {
        if let Some(k) = Self::preset(spec) {
            return Ok(k);
        }
        let nums: Result<Vec<f64>, _> = spec.split(',').map(|s| s.trim().parse::<f64>()).collect();
        let k = match nums.as_deref() {
            Ok([fx, fy, cx, cy]) => Intrinsics { width: 640, height: 480, fx: *fx, fy: *fy, cx: *cx, cy: *cy },
            Ok([w, h, fx, fy, cx, cy]) => {
                Intrinsics { width: *w as u32, height: *h as u32, fx: *fx, fy: *fy, cx: *cx, cy: *cy }
            }
            _ => {
                return Err(format!(
                    "bad intrinsics '{spec}': expected camera, real, d435, fx,fy,cx,cy or width,height,fx,fy,cx,cy"
                ))
            }
        };
        k.validate()?;
        Ok(k)
    }

    /// Checks that the intrinsics can be rendered: a size of 1 to 8192
    /// pixels, finite values, focal lengths that give a field of view between
    /// about 0.1° and 179° (0.005 to 500 image widths, heights), and a
    /// principal point within one image size of the image.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 || self.width > 8192 || self.height > 8192 {
            return Err(format!(
                "image size {}x{} must be between 1 and 8192",
                self.width, self.height
            ));
        }
        let all = [self.fx, self.fy, self.cx, self.cy];
        if !all.iter().all(|v| v.is_finite()) || self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(format!("intrinsics must be finite with fx, fy > 0 (got {all:?})"));
        }
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        for (name, f, side) in [("fx", self.fx, w), ("fy", self.fy, h)] {
            if !(0.005 * side..=500.0 * side).contains(&f) {
                return Err(format!(
                    "{name} = {f} is outside 0.005 to 500 times the image side ({side} px): \
                     a field of view from about 0.1° to 179°"
                ));
            }
        }
        for (name, c, side) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            if !(-side..=2.0 * side).contains(&c) {
                return Err(format!(
                    "{name} = {c} puts the principal point more than an image side ({side} px) \
                     outside the image"
                ));
            }
        }
        Ok(())
    }

    /// Projects a camera-frame point to (u, v); None behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 0.0).then(|| [self.fx * p[0] / p[2] + self.cx, self.fy * p[1] / p[2] + self.cy])
    }

    /// Back-projects pixel (u, v) at depth z (metres along the optical axis).
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }

    /// Unit-depth ray direction (z = 1) through pixel (u, v).
    pub fn ray(&self, u: f64, v: f64) -> [f64; 3] {
        self.back_project(u, v, 1.0)
    }

    /// The projection constants the shader uses:
    /// (2 fx / W, 2 (cx + ½) / W − 1, 2 fy / H, 2 (cy + ½) / H − 1).
    pub fn clip_constants(&self) -> [f32; 4] {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        [
            (2.0 * self.fx / w) as f32,
            (2.0 * (self.cx + 0.5) / w - 1.0) as f32,
            (2.0 * self.fy / h) as f32,
            (2.0 * (self.cy + 0.5) / h - 1.0) as f32,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_and_parsing() {
        assert_eq!(Intrinsics::preset("camera").unwrap().fx, 577.5);
        assert_eq!(Intrinsics::parse("REAL").unwrap().cy, 244.11084);
        let k = Intrinsics::parse("600,601,320,240").unwrap();
        assert_eq!((k.width, k.fy), (640, 601.0));
        assert!(Intrinsics::parse("1,2,3").is_err());
        assert!(Intrinsics::parse("0,600,320,240").is_err());
        let e = Intrinsics::parse("1e30,600,320,240").unwrap_err();
        assert!(e.contains("fx = 1000000000000000000000000000000"), "{e}");
        assert!(Intrinsics::parse("600,600,5000,240").unwrap_err().contains("cx = 5000"));
    }

    #[test]
    fn project_and_back_project_round_trip() {
        let k = Intrinsics::preset("d435").unwrap();
        let p = [0.1, -0.05, 0.8];
        let uv = k.project(p).unwrap();
        let q = k.back_project(uv[0], uv[1], p[2]);
        for a in 0..3 {
            assert!((p[a] - q[a]).abs() < 1e-12);
        }
        // The principal point is the pixel the optical axis hits.
        assert_eq!(k.project([0.0, 0.0, 1.0]).unwrap(), [k.cx, k.cy]);
    }
}
