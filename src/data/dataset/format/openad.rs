//! OpenAD's layout (Open-Vocabulary Affordance Detection in 3D Point Clouds, IROS 2023), as
//! its loader (`AffordNetDataset` in `dataset/AffordanceNet.py`), trainer and loss read it:
//!
//! - `full_shape_{split}_data.pkl` and `partial_view_{split}_data.pkl`: 3D AffordanceNet's
//!   list of shape dicts (`shape_id`, `semantic class`, `affordance`, then `full_shape` or
//!   `partial` keyed by view id), but each cloud's `label` is **one class index per point**,
//!   an int64 array `[N]` into the 19 classes of OpenAD's configs (the 18 labels in channel
//!   order, then `none`), which the loader reshapes to `[N, 1]` and the trainer casts to
//!   long for its NLL loss;
//! - `full_shape_weights.npy` and `partial_view_weights.npy`: float32 `[19]` class weights
//!   that its loss (`EstimationLoss` in `loss.py`) loads from the config's `weights_dir`.
//!
//! OpenAD's released data was converted from 3D AffordanceNet's soft scores by a script that
//! is not published; graspbed's conversion is [`class_index`] and its weights
//! [`class_weights`].

use std::path::Path;

use super::{Gathered, GatheredShape, GenError, encode_error, write_file};
use crate::data::dataset::split::Part;
use crate::sensor::PointCloud;
use crate::sensor::io::EncodeError;
use crate::sensor::io::npz::encode_f32_npy;
use crate::sensor::io::pkl::Pickler;

/// The classes OpenAD's configs list, in order: the 18 labels then `none`.
pub const CLASSES: usize = 19;

/// The index of `none`, the last class.
pub const NONE: i64 = 18;

/// A point's score must reach this to take a label's class; below it on every label the
/// point is `none`. One half, as LASO's and 3D AffordanceNet's evaluations binarise scores.
pub const LABEL_THRESHOLD: f32 = 0.5;

/// A point's class: the label with the highest score (the lowest channel on a tie), when that
/// score reaches [`LABEL_THRESHOLD`], else [`NONE`].
pub fn class_index(scores: &[f32; 18]) -> i64 {
    let mut best = 0;
    for (c, &s) in scores.iter().enumerate() {
        if s > scores[best] {
            best = c;
        }
    }
    if scores[best] >= LABEL_THRESHOLD {
        best as i64
    } else {
        NONE
    }
}

/// Class weights from the class counts of a split: `(max frequency / frequency)^(1/3)`, the
/// damped inverse frequency of PointNet++'s semantic-segmentation training, so rare labels
/// weigh more without swamping the loss; a class no point has gets 1 (it contributes no
/// term to the loss anyway).
pub fn class_weights(counts: &[u64; CLASSES]) -> [f32; CLASSES] {
    let most = counts.iter().copied().max().unwrap_or(0);
    let mut w = [1.0f32; CLASSES];
    for (w, &n) in w.iter_mut().zip(counts) {
        if n > 0 {
            *w = (most as f64 / n as f64).cbrt() as f32;
        }
    }
    w
}

/// Which clouds of a shape a file holds.
#[derive(Clone, Copy, PartialEq)]
enum Setting {
    Full,
    Partial,
}

impl Setting {
    /// The name in OpenAD's file names (`full_shape_`, `partial_view_`).
    fn file_stem(self) -> &'static str {
        match self {
            Setting::Full => "full_shape",
            Setting::Partial => "partial_view",
        }
    }

    /// The shape's `(view id, cloud)` pairs in this setting (no view id for a full shape).
    fn clouds(self, s: &GatheredShape) -> Vec<(Option<&str>, &PointCloud)> {
        match self {
            Setting::Full => s.full.iter().map(|c| (None, c)).collect(),
            Setting::Partial => s.views.iter().map(|(v, c)| (Some(v.as_str()), c)).collect(),
        }
    }
}

/// Writes both settings' pickles for every part and their class weights (from train) into
/// `out`.
pub fn write(out: &Path, samples: &Gathered) -> Result<(), GenError> {
    for setting in [Setting::Full, Setting::Partial] {
        for part in Part::ALL {
            let path = out.join(format!("{}_{}_data.pkl", setting.file_stem(), part.name()));
            let shapes: Vec<_> = samples
                .part(part)
                .map(|s| (s, setting.clouds(s)))
                .filter(|(_, clouds)| !clouds.is_empty())
                .collect();
            let bytes = encode(setting, &shapes).map_err(|e| encode_error(&path, e))?;
            write_file(&path, &bytes)?;
        }
        let mut counts = [0u64; CLASSES];
        for s in samples.part(Part::Train) {
            for (_, cloud) in setting.clouds(s) {
                for row in &cloud.labels {
                    counts[class_index(row) as usize] += 1;
                }
            }
        }
        let path = out.join(format!("{}_weights.npy", setting.file_stem()));
        let bytes = encode_f32_npy(&class_weights(&counts)).map_err(|e| encode_error(&path, e))?;
        write_file(&path, &bytes)?;
    }
    Ok(())
}

/// A shape and its clouds in one setting.
type Clouds<'a> = (&'a GatheredShape, Vec<(Option<&'a str>, &'a PointCloud)>);

/// One file of `setting`: a record per shape with clouds in it.
fn encode(setting: Setting, shapes: &[Clouds]) -> Result<Vec<u8>, EncodeError> {
    let mut p = Pickler::new();
    p.list(shapes, |p, (s, clouds)| {
        let id = &s.meta.shape_id;
        p.record_head(id, s.meta.category);
        let cloud_dict = |p: &mut Pickler, cloud: &PointCloud| {
            p.begin_dict();
            p.str("coordinate");
            p.f32_array(
                || format!("shape `{id}` coordinates"),
                &[cloud.points.len(), 3],
                cloud.points.iter().flatten().copied(),
            )?;
            p.str("label");
            p.i64_array(
                || format!("shape `{id}` labels"),
                &[cloud.labels.len()],
                cloud.labels.iter().map(class_index),
            )?;
            p.end_dict();
            Ok::<(), EncodeError>(())
        };
        match setting {
            Setting::Full => {
                p.str("full_shape");
                cloud_dict(p, clouds[0].1)?;
            }
            Setting::Partial => {
                p.str("partial");
                p.dict(clouds, |p, (view, cloud)| {
                    p.str(view.unwrap_or_default());
                    cloud_dict(p, cloud)
                })?;
            }
        }
        p.end_dict();
        Ok(())
    })?;
    Ok(p.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_takes_its_strongest_label_or_none() {
        let mut s = [0.0f32; 18];
        assert_eq!(class_index(&s), NONE);
        s[3] = 0.4;
        assert_eq!(class_index(&s), NONE);
        s[5] = 0.9;
        assert_eq!(class_index(&s), 5);
        s[2] = 0.9;
        assert_eq!(class_index(&s), 2, "a tie goes to the lower channel");
    }

    #[test]
    fn rare_classes_weigh_more() {
        let mut counts = [0u64; CLASSES];
        counts[NONE as usize] = 800;
        counts[0] = 100;
        let w = class_weights(&counts);
        assert_eq!(w[NONE as usize], 1.0);
        assert!((w[0] - 2.0).abs() < 1e-6);
        assert_eq!(w[1], 1.0);
    }
}
