//! The benchmark's metrics, computed as 3D AffordanceNet's released evaluation code does:
//! per sample (one cloud, one label) AP (scikit-learn's `average_precision_score`: tied scores
//! form one step, no interpolation), ROC AUC (`roc_auc_score`: ties count half) and aIoU (the
//! mean IoU of `pred >= t` with the ground truth over thresholds `t`), on the ground truth
//! binarised at >= 0.5; a sample without a positive point is skipped for AP, AUC and aIoU, and
//! AUC also skips a sample whose points are all positive. A label's value is the mean over its
//! remaining samples; the headline is the plain mean over labels. MSE compares with the soft
//! ground truth: per label the mean squared error over all points of its samples, then summed
//! over labels.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A point is in the region when its ground-truth score is at least this.
pub const REGION_THRESHOLD: f64 = 0.5;

/// The thresholds of aIoU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IouThresholds {
    /// The released code's `linspace(0, 1, 20)`.
    Code20,
    /// The paper's `t = i / 100, i = 0..99`.
    Paper100,
}

impl std::str::FromStr for IouThresholds {
    type Err = String;

    /// `20` (the released code's) or `100` (the paper's).
    fn from_str(s: &str) -> Result<IouThresholds, String> {
        match s {
            "20" => Ok(IouThresholds::Code20),
            "100" => Ok(IouThresholds::Paper100),
            _ => Err(format!(
                "`{s}`: aIoU uses 20 (the released code) or 100 (the paper) thresholds"
            )),
        }
    }
}

impl IouThresholds {
    /// The threshold values.
    pub fn values(self) -> Vec<f64> {
        match self {
            IouThresholds::Code20 => (0..20).map(|i| i as f64 / 19.0).collect(),
            IouThresholds::Paper100 => (0..100).map(|i| i as f64 / 100.0).collect(),
        }
    }
}

/// scikit-learn's `average_precision_score` for one sample; `None` without a positive.
pub fn average_precision(positive: &[bool], scores: &[f64]) -> Option<f64> {
    let total_pos = positive.iter().filter(|&&p| p).count();
    if total_pos == 0 {
        return None;
    }
    let order = descending(scores);
    let (mut tp, mut fp, mut ap, mut prev_recall) = (0usize, 0usize, 0.0f64, 0.0f64);
    let mut k = 0;
    while k < order.len() {
        // One step per distinct score: tied points enter the curve together.
        let s = scores[order[k]];
        while k < order.len() && scores[order[k]] == s {
            if positive[order[k]] {
                tp += 1;
            } else {
                fp += 1;
            }
            k += 1;
        }
        let recall = tp as f64 / total_pos as f64;
        let precision = tp as f64 / (tp + fp) as f64;
        ap += (recall - prev_recall) * precision;
        prev_recall = recall;
    }
    Some(ap)
}

/// scikit-learn's `roc_auc_score` for one sample (ties count half); `None` unless there are
/// both positive and negative points.
pub fn roc_auc(positive: &[bool], scores: &[f64]) -> Option<f64> {
    let n_pos = positive.iter().filter(|&&p| p).count();
    let n_neg = positive.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return None;
    }
    // Mann-Whitney U with average ranks for ties.
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    let mut rank_sum_pos = 0.0f64;
    let mut k = 0;
    while k < order.len() {
        let mut j = k;
        while j < order.len() && scores[order[j]] == scores[order[k]] {
            j += 1;
        }
        let average_rank = (k + 1 + j) as f64 / 2.0;
        for &i in &order[k..j] {
            if positive[i] {
                rank_sum_pos += average_rank;
            }
        }
        k = j;
    }
    let u = rank_sum_pos - (n_pos * (n_pos + 1)) as f64 / 2.0;
    Some(u / (n_pos as f64 * n_neg as f64))
}

/// aIoU for one sample: the mean over `thresholds` of IoU(scores >= t, positive); `None`
/// without a positive.
pub fn aiou(positive: &[bool], scores: &[f64], thresholds: &[f64]) -> Option<f64> {
    if !positive.iter().any(|&p| p) || thresholds.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    for &t in thresholds {
        let (mut inter, mut union) = (0usize, 0usize);
        for (&p, &s) in positive.iter().zip(scores) {
            let predicted = s >= t;
            inter += (predicted && p) as usize;
            union += (predicted || p) as usize;
        }
        sum += inter as f64 / union as f64;
    }
    Some(sum / thresholds.len() as f64)
}

fn descending(scores: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    order
}

/// One label's metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct LabelMetrics {
    /// Mean AP over the samples with a positive point.
    pub AP: Option<f64>,
    /// Mean AUC over the samples with both classes.
    pub AUC: Option<f64>,
    /// Mean aIoU over the samples with a positive point.
    pub aIoU: Option<f64>,
    /// Mean squared error against the soft ground truth over all points of the label's samples.
    pub MSE: Option<f64>,
    /// Samples of this label.
    pub n_samples: usize,
}

/// The benchmark's table: headline means over labels and the per-label values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct MetricsReport {
    /// Mean over labels of their AP.
    pub mAP: Option<f64>,
    /// Mean over labels of their AUC.
    pub AUC: Option<f64>,
    /// Mean over labels of their aIoU.
    pub aIoU: Option<f64>,
    /// Sum over labels of their MSE.
    pub MSE: Option<f64>,
    /// Per label name.
    pub per_label: BTreeMap<String, LabelMetrics>,
}

/// One evaluated sample: its label, soft ground truth and predicted scores per point.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// The label's name.
    pub label: &'a str,
    /// Ground-truth scores in [0, 1].
    pub gt: &'a [f64],
    /// Predicted scores.
    pub pred: &'a [f64],
}

/// Why samples could not be evaluated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MetricsError {
    /// A sample's ground truth and prediction differ in length.
    #[error("sample {index}: {gt} ground-truth values but {pred} predictions")]
    Length {
        /// The sample.
        index: usize,
        /// Ground-truth length.
        gt: usize,
        /// Prediction length.
        pred: usize,
    },
    /// A value is NaN or infinite.
    #[error("sample {index}: a {what} value is NaN or infinite")]
    NonFinite {
        /// The sample.
        index: usize,
        /// `ground-truth` or `predicted`.
        what: &'static str,
    },
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Evaluates `samples` as the benchmark does (see the module docs).
pub fn evaluate(
    samples: &[Sample],
    thresholds: IouThresholds,
) -> Result<MetricsReport, MetricsError> {
    let ts = thresholds.values();
    #[derive(Default)]
    struct Acc {
        ap: Vec<f64>,
        auc: Vec<f64>,
        iou: Vec<f64>,
        se: f64,
        points: usize,
        n: usize,
    }
    let mut acc: BTreeMap<&str, Acc> = BTreeMap::new();
    for (index, s) in samples.iter().enumerate() {
        if s.gt.len() != s.pred.len() {
            return Err(MetricsError::Length {
                index,
                gt: s.gt.len(),
                pred: s.pred.len(),
            });
        }
        if !s.gt.iter().all(|v| v.is_finite()) {
            return Err(MetricsError::NonFinite {
                index,
                what: "ground-truth",
            });
        }
        if !s.pred.iter().all(|v| v.is_finite()) {
            return Err(MetricsError::NonFinite {
                index,
                what: "predicted",
            });
        }
        let positive: Vec<bool> = s.gt.iter().map(|&g| g >= REGION_THRESHOLD).collect();
        let a = acc.entry(s.label).or_default();
        a.n += 1;
        a.ap.extend(average_precision(&positive, s.pred));
        a.auc.extend(roc_auc(&positive, s.pred));
        a.iou.extend(aiou(&positive, s.pred, &ts));
        a.se +=
            s.gt.iter()
                .zip(s.pred)
                .map(|(g, p)| (p - g) * (p - g))
                .sum::<f64>();
        a.points += s.gt.len();
    }
    let per_label: BTreeMap<String, LabelMetrics> = acc
        .iter()
        .map(|(label, a)| {
            let metrics = LabelMetrics {
                AP: mean(&a.ap),
                AUC: mean(&a.auc),
                aIoU: mean(&a.iou),
                MSE: (a.points > 0).then(|| a.se / a.points as f64),
                n_samples: a.n,
            };
            (label.to_string(), metrics)
        })
        .collect();
    let over = |f: fn(&LabelMetrics) -> Option<f64>| {
        mean(&per_label.values().filter_map(f).collect::<Vec<_>>())
    };
    let mse: Vec<f64> = per_label.values().filter_map(|m| m.MSE).collect();
    Ok(MetricsReport {
        mAP: over(|m| m.AP),
        AUC: over(|m| m.AUC),
        aIoU: over(|m| m.aIoU),
        MSE: (!mse.is_empty()).then(|| mse.iter().sum()),
        per_label,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ap_auc_and_aiou_on_small_cases() {
        let pos = [true, false, true, false];
        // A perfect ranking.
        let s = [0.9, 0.1, 0.8, 0.2];
        assert_eq!(average_precision(&pos, &s), Some(1.0));
        assert_eq!(roc_auc(&pos, &s), Some(1.0));
        // All tied: AP is the positive rate, AUC one half.
        let t = [0.5; 4];
        assert_eq!(average_precision(&pos, &t), Some(0.5));
        assert_eq!(roc_auc(&pos, &t), Some(0.5));
        // No positive: skipped; all positive: AUC skipped.
        assert_eq!(average_precision(&[false; 3], &[0.1, 0.2, 0.3]), None);
        assert_eq!(roc_auc(&[true; 3], &[0.1, 0.2, 0.3]), None);
        // aIoU at one threshold.
        assert_eq!(aiou(&pos, &s, &[0.5]), Some(1.0));
        assert_eq!(aiou(&pos, &t, &[0.5]), Some(0.5));
        assert_eq!(IouThresholds::Code20.values().len(), 20);
        assert_eq!(IouThresholds::Paper100.values()[99], 0.99);
    }

    #[test]
    fn labels_are_averaged_and_mse_summed() {
        let gt = [1.0, 0.0];
        let perfect = [1.0, 0.0];
        let wrong = [0.0, 1.0];
        let samples = [
            Sample {
                label: "grasp",
                gt: &gt,
                pred: &perfect,
            },
            Sample {
                label: "cut",
                gt: &gt,
                pred: &wrong,
            },
        ];
        let r = evaluate(&samples, IouThresholds::Code20).unwrap();
        assert_eq!(r.per_label["grasp"].AP, Some(1.0));
        assert_eq!(r.per_label["cut"].AP, Some(0.5));
        assert_eq!(r.mAP, Some(0.75));
        assert_eq!(r.MSE, Some(1.0), "0 for grasp plus 1 for cut");
        let bad = [Sample {
            label: "grasp",
            gt: &gt,
            pred: &[0.5],
        }];
        assert!(matches!(
            evaluate(&bad, IouThresholds::Code20),
            Err(MetricsError::Length { .. })
        ));
        let nan = [Sample {
            label: "grasp",
            gt: &gt,
            pred: &[f64::NAN, 0.0],
        }];
        assert!(matches!(
            evaluate(&nan, IouThresholds::Code20),
            Err(MetricsError::NonFinite { .. })
        ));
    }
}
