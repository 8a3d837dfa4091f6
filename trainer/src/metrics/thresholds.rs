//! The evaluation thresholds (spec §5.2).

use serde::{Deserialize, Serialize};

/// IoU, rotation and translation thresholds of the NOCS evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// 3D IoU: 0.00, 0.01, …, 1.00 (101 values, computed as `i · 0.01` with the last set
    /// to exactly 1, the way numpy's `linspace` does).
    pub iou: Vec<f64>,
    /// Degrees: 0, 1, …, 60, then 360 ("any rotation").
    pub degrees: Vec<f64>,
    /// Centimetres: 0, 0.5, …, 10, then 100 ("any translation").
    pub cm: Vec<f64>,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self::nocs()
    }
}

impl Thresholds {
    /// The NOCS / SAR-Net thresholds.
    pub fn nocs() -> Self {
        let iou = (0..=100).map(|i| if i == 100 { 1.0 } else { i as f64 * 0.01 }).collect();
        let degrees = (0..=60).map(f64::from).chain([360.0]).collect();
        let cm = (0..=20).map(|i| f64::from(i) * 0.5).chain([100.0]).collect();
        Self { iou, degrees, cm }
    }

    /// Index of the IoU threshold equal to `value` (within 1e-9).
    pub fn iou_index(&self, value: f64) -> Option<usize> {
        position(&self.iou, value)
    }

    /// Index of the degree threshold equal to `value` (within 1e-9).
    pub fn degree_index(&self, value: f64) -> Option<usize> {
        position(&self.degrees, value)
    }

    /// Index of the cm threshold equal to `value` (within 1e-9).
    pub fn cm_index(&self, value: f64) -> Option<usize> {
        position(&self.cm, value)
    }
}

fn position(list: &[f64], value: f64) -> Option<usize> {
    list.iter().position(|&v| (v - value).abs() < 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nocs_thresholds() {
        let t = Thresholds::nocs();
        assert_eq!((t.iou.len(), t.degrees.len(), t.cm.len()), (101, 62, 22));
        assert_eq!(t.iou_index(0.1), Some(10));
        assert_eq!(t.iou[10], 0.1);
        assert_eq!((t.iou[25], t.iou[50], t.iou[75], t.iou[100]), (0.25, 0.5, 0.75, 1.0));
        assert_eq!((t.degrees[60], t.degrees[61]), (60.0, 360.0));
        assert_eq!((t.cm[4], t.cm[20], t.cm[21]), (2.0, 10.0, 100.0));
        assert_eq!(t.cm_index(5.0), Some(10));
    }
}
