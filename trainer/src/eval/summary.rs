//! Per-class statistics of the per-instance errors (`errors.json`), and their table.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;

use super::instance::InstanceResult;
use sarnet_renderer::Category;

/// Error statistics of one class (or of all instances).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Instances.
    pub instances: usize,
    /// Median rotation error, degrees.
    pub rotation_deg_median: f64,
    /// Mean rotation error, degrees.
    pub rotation_deg_mean: f64,
    /// Median translation error, cm.
    pub translation_cm_median: f64,
    /// Mean translation error, cm.
    pub translation_cm_mean: f64,
    /// Median of the largest relative size error, percent.
    pub size_percent_median: f64,
    /// Share of instances within 10° and 5 cm, percent.
    pub within_10deg_5cm_percent: f64,
    /// Instances whose rotation fell back to the identity (RANSAC failed).
    pub rotation_fallbacks: usize,
}

/// Statistics per class present and over all instances.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorSummary {
    /// By class name, only classes with instances.
    pub classes: BTreeMap<&'static str, ErrorStats>,
    /// Over all instances.
    pub all: ErrorStats,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Statistics of a list of instances (NaN fields for an empty list).
pub fn error_stats(list: &[&InstanceResult]) -> ErrorStats {
    let rot: Vec<f64> = list.iter().map(|i| i.rotation_error_deg).collect();
    let trans: Vec<f64> = list.iter().map(|i| i.translation_error_cm).collect();
    let within = list
        .iter()
        .filter(|i| i.rotation_error_deg <= 10.0 && i.translation_error_cm <= 5.0)
        .count();
    ErrorStats {
        instances: list.len(),
        rotation_deg_median: median(rot.clone()),
        rotation_deg_mean: mean(&rot),
        translation_cm_median: median(trans.clone()),
        translation_cm_mean: mean(&trans),
        size_percent_median: median(list.iter().map(|i| i.size_error_percent).collect()),
        within_10deg_5cm_percent: within as f64 * 100.0 / list.len() as f64,
        rotation_fallbacks: list
            .iter()
            .filter(|i| i.rotation_source == crate::pose::RotationSource::IdentityFallback)
            .count(),
    }
}

/// Summarises instances by class.
pub fn summarise(instances: &[InstanceResult]) -> ErrorSummary {
    let mut classes = BTreeMap::new();
    for class in Category::ALL {
        let list: Vec<&InstanceResult> = instances.iter().filter(|i| i.class() == class).collect();
        if !list.is_empty() {
            classes.insert(class.name(), error_stats(&list));
        }
    }
    ErrorSummary { classes, all: error_stats(&instances.iter().collect::<Vec<_>>()) }
}

impl ErrorSummary {
    /// A fixed-width text table, one row per class and one for all.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<8} {:>6} {:>10} {:>10} {:>10} {:>10} {:>9} {:>11}",
            "class", "n", "rot° med", "rot° mean", "cm med", "cm mean", "size% med", "≤10°,5cm %"
        );
        let rows = self.classes.iter().map(|(k, v)| (*k, v)).chain([("all", &self.all)]);
        for (name, e) in rows {
            let _ = writeln!(
                s,
                "{:<8} {:>6} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>9.1} {:>11.1}",
                name,
                e.instances,
                e.rotation_deg_median,
                e.rotation_deg_mean,
                e.translation_cm_median,
                e.translation_cm_mean,
                e.size_percent_median,
                e.within_10deg_5cm_percent
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_even_and_odd_lists() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(vec![]).is_nan());
    }
}
