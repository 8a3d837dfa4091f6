//! Deterministic trigonometry: sine and cosine from +, −, × and rounding
//! only, so the generated meshes are bit-identical on every platform (the
//! system libm may differ in the last bit between targets).

use std::f64::consts::FRAC_PI_2;

/// π/2 split into a head exact in 33 bits and a tail (fdlibm's split), so
/// `x − k·π/2` is accurate for the small arguments used here.
// fdlibm's split of π/2, digits as published (they round to the intended bits).
#[allow(clippy::excessive_precision)]
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
#[allow(clippy::excessive_precision)]
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;

/// Taylor coefficients of sin(r)/r and cos(r) in powers of r².
const SIN_TAYLOR: [f64; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
const COS_TAYLOR: [f64; 9] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `c[0] + x·(c[1] + x·(c[2] + …))`, innermost first (Horner).
fn horner(x: f64, c: &[f64]) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| ci + x * acc)
}

/// (sin x, cos x) to about 1 ulp for |x| < 1e6, computed identically on
/// every platform.
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    let k = (x / FRAC_PI_2).round();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    // Taylor series on |r| ≤ π/4; the first omitted terms are below 1e-18.
    let s = r * horner(r2, &SIN_TAYLOR);
    let c = horner(r2, &COS_TAYLOR);
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Degrees to radians.
pub(crate) fn radians(deg: f64) -> f64 {
    deg * (std::f64::consts::PI / 180.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_std() {
        let mut x = -20.0;
        while x < 20.0 {
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() < 4e-16, "sin {x}");
            assert!((c - x.cos()).abs() < 4e-16, "cos {x}");
            x += 0.001_37;
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}
