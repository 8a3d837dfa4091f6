//! The summary metrics: `metrics.json` and the text table (spec §5.7 "printed metrics").

use super::evaluate::{Curves, EvalResult};
use super::{Error, Result};
use sarnet_renderer::Category;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A summary metric: an IoU threshold or a (degrees, cm) pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SummaryMetric {
    /// 3D IoU > 0.25.
    Iou25,
    /// 3D IoU > 0.50.
    Iou50,
    /// 3D IoU > 0.75.
    Iou75,
    /// ≤ 5°, ≤ 2 cm.
    Deg5Cm2,
    /// ≤ 5°, ≤ 5 cm.
    Deg5Cm5,
    /// ≤ 10°, ≤ 2 cm.
    Deg10Cm2,
    /// ≤ 10°, ≤ 5 cm.
    Deg10Cm5,
    /// ≤ 10°, ≤ 10 cm (mAP only).
    Deg10Cm10,
}

/// AP or accuracy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Statistic {
    /// Score-ranked VOC all-point average precision.
    Ap,
    /// Unranked accuracy (matched / predictions scored).
    Acc,
}

impl SummaryMetric {
    /// The mAP metrics, in print order.
    pub const AP: [SummaryMetric; 8] = [
        SummaryMetric::Iou25,
        SummaryMetric::Iou50,
        SummaryMetric::Iou75,
        SummaryMetric::Deg5Cm2,
        SummaryMetric::Deg5Cm5,
        SummaryMetric::Deg10Cm2,
        SummaryMetric::Deg10Cm5,
        SummaryMetric::Deg10Cm10,
    ];
    /// The accuracy metrics (the mAP list without 10°10cm).
    pub const ACC: [SummaryMetric; 7] = {
        let mut acc = [SummaryMetric::Iou25; 7];
        let mut i = 0;
        while i < acc.len() {
            acc[i] = Self::AP[i];
            i += 1;
        }
        acc
    };

    /// Key in `metrics.json`: `iou25`, …, `5deg2cm`, ….
    pub fn key(self) -> &'static str {
        match self {
            SummaryMetric::Iou25 => "iou25",
            SummaryMetric::Iou50 => "iou50",
            SummaryMetric::Iou75 => "iou75",
            SummaryMetric::Deg5Cm2 => "5deg2cm",
            SummaryMetric::Deg5Cm5 => "5deg5cm",
            SummaryMetric::Deg10Cm2 => "10deg2cm",
            SummaryMetric::Deg10Cm5 => "10deg5cm",
            SummaryMetric::Deg10Cm10 => "10deg10cm",
        }
    }

    /// `Some(τ)` for an IoU metric.
    pub fn iou(self) -> Option<f64> {
        match self {
            SummaryMetric::Iou25 => Some(0.25),
            SummaryMetric::Iou50 => Some(0.5),
            SummaryMetric::Iou75 => Some(0.75),
            _ => None,
        }
    }

    /// `Some((degrees, cm))` for a pose metric.
    pub fn pose(self) -> Option<(f64, f64)> {
        match self {
            SummaryMetric::Deg5Cm2 => Some((5.0, 2.0)),
            SummaryMetric::Deg5Cm5 => Some((5.0, 5.0)),
            SummaryMetric::Deg10Cm2 => Some((10.0, 2.0)),
            SummaryMetric::Deg10Cm5 => Some((10.0, 5.0)),
            SummaryMetric::Deg10Cm10 => Some((10.0, 10.0)),
            _ => None,
        }
    }
}

/// Per-class values of one metric in percent; `null` for a class without GT.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClassValues {
    /// bottle
    pub bottle: Option<f64>,
    /// bowl
    pub bowl: Option<f64>,
    /// camera
    pub camera: Option<f64>,
    /// can
    pub can: Option<f64>,
    /// laptop
    pub laptop: Option<f64>,
    /// mug
    pub mug: Option<f64>,
    /// Mean over the classes with GT.
    pub mean: Option<f64>,
}

impl ClassValues {
    /// The value of `class`, or of the mean for `None`.
    pub fn get(&self, class: Option<Category>) -> Option<f64> {
        match class {
            Some(Category::Bottle) => self.bottle,
            Some(Category::Bowl) => self.bowl,
            Some(Category::Camera) => self.camera,
            Some(Category::Can) => self.can,
            Some(Category::Laptop) => self.laptop,
            Some(Category::Mug) => self.mug,
            None => self.mean,
        }
    }
}

/// One table of `metrics.json` (`mAP` or `acc`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricTable {
    /// IoU > 0.25
    pub iou25: ClassValues,
    /// IoU > 0.50
    pub iou50: ClassValues,
    /// IoU > 0.75
    pub iou75: ClassValues,
    /// 5°, 2 cm
    #[serde(rename = "5deg2cm")]
    pub deg5cm2: ClassValues,
    /// 5°, 5 cm
    #[serde(rename = "5deg5cm")]
    pub deg5cm5: ClassValues,
    /// 10°, 2 cm
    #[serde(rename = "10deg2cm")]
    pub deg10cm2: ClassValues,
    /// 10°, 5 cm
    #[serde(rename = "10deg5cm")]
    pub deg10cm5: ClassValues,
    /// 10°, 10 cm (mAP only; absent from `acc`).
    #[serde(rename = "10deg10cm", default, skip_serializing_if = "Option::is_none")]
    pub deg10cm10: Option<ClassValues>,
}

impl MetricTable {
    /// The values of `metric` (`None` for 10°10cm in the accuracy table).
    pub fn get(&self, metric: SummaryMetric) -> Option<&ClassValues> {
        match metric {
            SummaryMetric::Iou25 => Some(&self.iou25),
            SummaryMetric::Iou50 => Some(&self.iou50),
            SummaryMetric::Iou75 => Some(&self.iou75),
            SummaryMetric::Deg5Cm2 => Some(&self.deg5cm2),
            SummaryMetric::Deg5Cm5 => Some(&self.deg5cm5),
            SummaryMetric::Deg10Cm2 => Some(&self.deg10cm2),
            SummaryMetric::Deg10Cm5 => Some(&self.deg10cm5),
            SummaryMetric::Deg10Cm10 => self.deg10cm10.as_ref(),
        }
    }
}

/// The content of `metrics.json`: `{"mAP": {...}, "acc": {...}}`, values in percent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsJson {
    /// Score-ranked AP per metric and class.
    #[serde(rename = "mAP")]
    pub map: MetricTable,
    /// Accuracy per metric and class (no 10deg10cm).
    pub acc: MetricTable,
}

impl EvalResult {
    /// The value of a summary metric for a class (`None` = mean), as a fraction in [0, 1].
    pub fn value(
        &self,
        stat: Statistic,
        metric: SummaryMetric,
        class: Option<Category>,
    ) -> Option<f64> {
        let curves = self.curves(class)?;
        pick(curves, &self.thresholds, stat, metric)
    }

    fn class_values(&self, stat: Statistic, metric: SummaryMetric) -> ClassValues {
        let v = |c: Option<Category>| self.value(stat, metric, c).map(|x| x * 100.0);
        ClassValues {
            bottle: v(Some(Category::Bottle)),
            bowl: v(Some(Category::Bowl)),
            camera: v(Some(Category::Camera)),
            can: v(Some(Category::Can)),
            laptop: v(Some(Category::Laptop)),
            mug: v(Some(Category::Mug)),
            mean: v(None),
        }
    }

    fn table_of(&self, stat: Statistic) -> MetricTable {
        let v = |m| self.class_values(stat, m);
        MetricTable {
            iou25: v(SummaryMetric::Iou25),
            iou50: v(SummaryMetric::Iou50),
            iou75: v(SummaryMetric::Iou75),
            deg5cm2: v(SummaryMetric::Deg5Cm2),
            deg5cm5: v(SummaryMetric::Deg5Cm5),
            deg10cm2: v(SummaryMetric::Deg10Cm2),
            deg10cm5: v(SummaryMetric::Deg10Cm5),
            deg10cm10: (stat == Statistic::Ap).then(|| v(SummaryMetric::Deg10Cm10)),
        }
    }

    /// The summary for `metrics.json` (serialise with `serde_json`).
    pub fn to_metrics_json(&self) -> MetricsJson {
        MetricsJson { map: self.table_of(Statistic::Ap), acc: self.table_of(Statistic::Acc) }
    }

    /// Writes [`EvalResult::to_metrics_json`] pretty-printed to `path`, atomically
    /// (a temporary file in the same folder, then a rename).
    pub fn write_metrics_json(&self, path: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(&self.to_metrics_json())
            .map_err(|source| Error::Json { source })?;
        text.push('\n');
        write_atomic(path, text.as_bytes())
    }

    /// The summary as a text table: one row per metric (mAP rows, then Acc rows), one
    /// column per class plus the mean; values in percent, `-` for a class without GT.
    pub fn table(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!("{:<14}", "metric"));
        for c in Category::ALL {
            out.push_str(&format!("{:>8}", c.name()));
        }
        out.push_str(&format!("{:>8}\n", "mean"));
        let rows = SummaryMetric::AP
            .iter()
            .map(|&m| (Statistic::Ap, m))
            .chain(SummaryMetric::ACC.iter().map(|&m| (Statistic::Acc, m)));
        for (stat, m) in rows {
            let name = match stat {
                Statistic::Ap => "mAP",
                Statistic::Acc => "Acc",
            };
            out.push_str(&format!("{:<14}", format!("{name} {}", m.key())));
            let vals = self.class_values(stat, m);
            for c in Category::ALL.map(Some).into_iter().chain([None]) {
                match vals.get(c) {
                    Some(v) => out.push_str(&format!("{v:>8.1}")),
                    None => out.push_str(&format!("{:>8}", "-")),
                }
            }
            out.push('\n');
        }
        out.push_str(&format!("{:<14}", "#GT"));
        for c in Category::ALL {
            out.push_str(&format!("{:>8}", self.class(c).num_gt));
        }
        out.push_str(&format!("{:>8}\n", self.classes.iter().map(|c| c.num_gt).sum::<usize>()));
        out
    }
}

fn pick(c: &Curves, t: &super::Thresholds, stat: Statistic, metric: SummaryMetric) -> Option<f64> {
    if let Some(tau) = metric.iou() {
        let k = t.iou_index(tau)?;
        return Some(match stat {
            Statistic::Ap => c.iou_ap[k],
            Statistic::Acc => c.iou_acc[k],
        });
    }
    let (deg, cm) = metric.pose()?;
    let (d, s) = (t.degree_index(deg)?, t.cm_index(cm)?);
    Some(match stat {
        Statistic::Ap => c.pose_ap[d][s],
        Statistic::Acc => c.pose_acc[d][s],
    })
}

/// Writes `bytes` to `path` atomically (see `sarnet_renderer::atomic_file`).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    sarnet_renderer::atomic_file::write_bytes_atomic(path, bytes)
        .map_err(crate::model::error::Error::write(path))?;
    Ok(())
}
