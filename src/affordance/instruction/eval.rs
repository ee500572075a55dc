//! Measuring a resolver on a labelled instruction file (`label<TAB>text`, see
//! tests/data/instructions/README.md): top-1 accuracy per label, the share of non-instructions
//! resolved to unknown, a reliability table and the expected calibration error; and fitting
//! the confidence model on such a file.
//!
//! Use [`evaluate`] to report on a file and [`fit_calibration`] to fit [`Calibration`] on the
//! tuning part only; never fit on the part that measures.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::resolver::{Calibration, Resolver};
use crate::asset::label::Affordance;

/// A labelled instruction file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InstructionFileError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file (a `Display` of it: the error names it).
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not `label<TAB>text`.
    #[error("{path}:{line}: {message}")]
    Format {
        /// The file.
        path: String,
        /// The line number (1-based).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// One line of a labelled file.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledLine {
    /// The expected label; `None` for `unknown`.
    pub label: Option<Affordance>,
    /// The instruction.
    pub text: String,
    /// Its line number (1-based).
    pub line: usize,
}

/// Reads `label<TAB>text` lines; `#` lines and blank lines are skipped; `unknown` is `None`.
pub fn read_labelled(path: &Path) -> Result<Vec<LabelledLine>, InstructionFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| InstructionFileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_labelled(&text, path)
}

/// [`read_labelled`] on text already read; `path` names it in errors.
pub fn parse_labelled(text: &str, path: &Path) -> Result<Vec<LabelledLine>, InstructionFileError> {
    let mut out = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |message: String| InstructionFileError::Format {
            path: path.display().to_string(),
            line: n + 1,
            message,
        };
        let (label, text) = line
            .split_once('\t')
            .ok_or_else(|| err("expected `label<TAB>text`".into()))?;
        let label = match label.trim() {
            "unknown" => None,
            other => Some(
                Affordance::parse(other)
                    .ok_or_else(|| err(format!("`{other}` is not an affordance label")))?,
            ),
        };
        out.push(LabelledLine {
            label,
            text: text.trim().to_string(),
            line: n + 1,
        });
    }
    Ok(out)
}

/// Accuracy on one label.
#[derive(Clone, Debug, Serialize)]
pub struct LabelRow {
    /// The label; `None` is the non-instructions' row (right = resolved to unknown).
    pub label: Option<Affordance>,
    /// Lines with this label.
    pub lines: usize,
    /// Lines resolved to it.
    pub right: usize,
}

/// One bin of the reliability table.
#[derive(Clone, Debug, Serialize)]
pub struct Bin {
    /// Lower edge of the confidence bin.
    pub from: f32,
    /// Upper edge.
    pub to: f32,
    /// Resolutions with a label whose confidence fell in the bin.
    pub count: usize,
    /// Their mean confidence.
    pub confidence: f64,
    /// The share of them that were right.
    pub accuracy: f64,
}

/// A resolver measured on a labelled file.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Instructions (lines with a label) resolved to their label, top-1.
    pub instructions_right: usize,
    /// Instructions.
    pub instructions: usize,
    /// Non-instructions resolved to unknown.
    pub unknown_right: usize,
    /// Non-instructions.
    pub unknowns: usize,
    /// Per label, in channel order, then the non-instructions.
    pub per_label: Vec<LabelRow>,
    /// Ten bins of width 0.1 over the confidence of every resolution that named a label.
    pub reliability: Vec<Bin>,
    /// Expected calibration error over those resolutions: sum over bins of
    /// count/total * |accuracy - confidence|.
    pub ece: f64,
    /// The lines resolved wrongly: text, expected, got, confidence.
    pub errors: Vec<(String, Option<Affordance>, Option<Affordance>, f32)>,
}

fn pct(a: usize, b: usize) -> f64 {
    if b == 0 {
        0.0
    } else {
        100.0 * a as f64 / b as f64
    }
}

fn name(l: Option<Affordance>) -> &'static str {
    l.map_or("unknown", Affordance::name)
}

impl Evaluation {
    /// Top-1 accuracy over the instructions, in [0, 1].
    pub fn accuracy(&self) -> f64 {
        pct(self.instructions_right, self.instructions) / 100.0
    }

    /// Share of non-instructions resolved to unknown, in [0, 1].
    pub fn unknown_rate(&self) -> f64 {
        pct(self.unknown_right, self.unknowns) / 100.0
    }

    /// The report as text; `errors` adds the wrong lines.
    pub fn to_text(&self, errors: bool) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "top-1 over instructions: {:.1} % ({}/{})",
            100.0 * self.accuracy(),
            self.instructions_right,
            self.instructions
        );
        let _ = writeln!(
            s,
            "non-instructions unknown: {:.1} % ({}/{})",
            100.0 * self.unknown_rate(),
            self.unknown_right,
            self.unknowns
        );
        let _ = writeln!(s, "expected calibration error: {:.3}", self.ece);
        let _ = writeln!(
            s,
            "\n| label | lines | right | accuracy |\n|---|---:|---:|---:|"
        );
        for r in &self.per_label {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.0} % |",
                name(r.label),
                r.lines,
                r.right,
                pct(r.right, r.lines)
            );
        }
        let _ = writeln!(
            s,
            "\n| confidence | resolutions | mean confidence | accuracy |\n|---|---:|---:|---:|"
        );
        for b in &self.reliability {
            if b.count > 0 {
                let _ = writeln!(
                    s,
                    "| {:.1}-{:.1} | {} | {:.2} | {:.2} |",
                    b.from, b.to, b.count, b.confidence, b.accuracy
                );
            }
        }
        if errors && !self.errors.is_empty() {
            let _ = writeln!(s, "\nwrong:");
            for (text, want, got, c) in &self.errors {
                let _ = writeln!(
                    s,
                    "  {:<10} got {:<10} {c:.2}  {text:?}",
                    name(*want),
                    name(*got)
                );
            }
        }
        s
    }
}

/// Measures `resolver` on `lines`.
pub fn evaluate(resolver: &Resolver, lines: &[LabelledLine]) -> Evaluation {
    let mut per_label: Vec<LabelRow> = Affordance::ALL
        .into_iter()
        .map(Some)
        .chain([None])
        .map(|label| LabelRow {
            label,
            lines: 0,
            right: 0,
        })
        .collect();
    let mut bins = vec![(0usize, 0.0f64, 0usize); 10];
    let mut errors = Vec::new();
    for line in lines {
        let r = resolver.resolve(&line.text);
        let right = r.label == line.label;
        let row = line.label.map_or(18, Affordance::channel);
        per_label[row].lines += 1;
        per_label[row].right += usize::from(right);
        if r.label.is_some() {
            let b = ((r.confidence * 10.0) as usize).min(9);
            bins[b].0 += 1;
            bins[b].1 += f64::from(r.confidence);
            bins[b].2 += usize::from(right);
        }
        if !right {
            errors.push((line.text.clone(), line.label, r.label, r.confidence));
        }
    }
    let labelled: usize = bins.iter().map(|b| b.0).sum();
    let reliability: Vec<Bin> = bins
        .iter()
        .enumerate()
        .map(|(i, &(count, conf, right))| Bin {
            from: i as f32 / 10.0,
            to: (i + 1) as f32 / 10.0,
            count,
            confidence: if count == 0 { 0.0 } else { conf / count as f64 },
            accuracy: if count == 0 {
                0.0
            } else {
                right as f64 / count as f64
            },
        })
        .collect();
    let ece = if labelled == 0 {
        0.0
    } else {
        reliability
            .iter()
            .map(|b| b.count as f64 / labelled as f64 * (b.accuracy - b.confidence).abs())
            .sum()
    };
    let unknown = &per_label[18];
    let (unknown_right, unknowns) = (unknown.right, unknown.lines);
    let instructions = per_label[..18].iter().map(|r| r.lines).sum();
    let instructions_right = per_label[..18].iter().map(|r| r.right).sum();
    per_label.retain(|r| r.lines > 0);
    Evaluation {
        instructions_right,
        instructions,
        unknown_right,
        unknowns,
        per_label,
        reliability,
        ece,
        errors,
    }
}

/// Fits the confidence model on `lines` (the tuning part): logistic regression of
/// "resolution right" on the calibration's two features over the lines that resolve to a
/// label, by Newton's method with a small ridge so it is defined on separable data.
/// Deterministic.
///
/// The tuning lines alone would teach it little: the cues were tuned until nearly all of them
/// are right, so every confidence would be fit to about 1. Each line therefore also enters
/// with one word left out, once per word (together weighing as much as the line itself):
/// text with a piece of its evidence missing, as unseen phrasings often are, which is where
/// the resolver errs and the confidence has to fall.
pub fn fit_calibration(resolver: &Resolver, lines: &[LabelledLine]) -> Calibration {
    let mut data: Vec<([f64; 3], f64, f64)> = Vec::new();
    let mut sample = |text: &str, label: Option<Affordance>, weight: f64| {
        if let Some((s, rival)) = resolver.raw(text) {
            let right = resolver.resolve(text).label == label;
            let x = [1.0, f64::from(s.ln()), f64::from((s - rival) / s)];
            data.push((x, if right { 1.0 } else { 0.0 }, weight));
        }
    };
    for l in lines {
        sample(&l.text, l.label, 1.0);
        let words: Vec<&str> = l.text.split_whitespace().collect();
        if words.len() > 1 {
            for skip in 0..words.len() {
                let text: Vec<&str> = words
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != skip)
                    .map(|(_, w)| *w)
                    .collect();
                sample(&text.join(" "), l.label, 1.0 / words.len() as f64);
            }
        }
    }
    let mut w = [0.0f64; 3];
    let ridge = 1.0;
    for _ in 0..50 {
        let mut grad = [0.0f64; 3];
        let mut hess = [[0.0f64; 3]; 3];
        for (x, y, weight) in &data {
            let z: f64 = (0..3).map(|i| w[i] * x[i]).sum();
            let p = 1.0 / (1.0 + (-z).exp());
            for i in 0..3 {
                grad[i] += weight * (p - y) * x[i];
                for j in 0..3 {
                    hess[i][j] += weight * p * (1.0 - p) * x[i] * x[j];
                }
            }
        }
        for i in 0..3 {
            grad[i] += ridge * w[i];
            hess[i][i] += ridge;
        }
        let Some(step) = solve3(hess, grad) else {
            break;
        };
        for i in 0..3 {
            w[i] -= step[i];
        }
        if step.iter().map(|s| s.abs()).sum::<f64>() < 1e-9 {
            break;
        }
    }
    Calibration {
        bias: w[0] as f32,
        log_score: w[1] as f32,
        margin: w[2] as f32,
    }
}

/// Solves a 3x3 system by Cramer's rule; `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < 1e-12 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *o = det(m) / d;
    }
    Some(out)
}
