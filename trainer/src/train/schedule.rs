//! Learning-rate schedule of the reference (spec §3.6): `lr0 = 1e-4 · batch / 8` unless given,
//! then StepLR ×0.75 every 4 epochs: `lr(e) = lr0 · 0.75^⌊e/4⌋` for 0-based epoch e.

/// StepLR with the reference's constants.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepLr {
    /// Learning rate of epoch 0.
    pub lr0: f64,
    /// Epochs between decays (4).
    pub step_epochs: u64,
    /// Decay factor (0.75).
    pub gamma: f64,
}

impl StepLr {
    /// The reference schedule for `batch`, or starting at `lr` when given.
    pub fn reference(batch: usize, lr: Option<f64>) -> Self {
        StepLr { lr0: lr.unwrap_or(1e-4 * batch as f64 / 8.0), step_epochs: 4, gamma: 0.75 }
    }

    /// The learning rate of 0-based `epoch`.
    pub fn lr(&self, epoch: u64) -> f64 {
        self.lr0 * self.gamma.powi((epoch / self.step_epochs) as i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_values() {
        let s = StepLr::reference(32, None);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-3 * b;
        assert!(close(s.lr(0), 4e-4) && close(s.lr(3), 4e-4));
        assert!(close(s.lr(4), 3e-4));
        assert!(close(s.lr(8), 2.25e-4));
        assert!(close(s.lr(20), 9.49e-5));
        assert!(close(s.lr(99), 4.0136e-7));
        assert_eq!(StepLr::reference(32, Some(1e-3)).lr(0), 1e-3);
    }
}
