//! Free labels: per-vertex (or per-point) scores of labels outside the 18 of 3D
//! AffordanceNet, by name (OpenAD's and LASO's open vocabulary: `hang`, `sip`, ...).
//!
//! They travel beside the 18-channel arrays, never inside them, so every [N, 18] array and
//! file keeps its exact layout; an object or cloud without free labels has an empty
//! [`FreeLabels`] and writes exactly what it wrote before.

use serde::Serialize;

/// Scores of free labels by name, one column per label: `columns[k][i]` is label `names[k]`
/// at vertex (or point) `i`, in [0, 1].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FreeLabels {
    /// The labels' names, in file order; valid free-label names (see
    /// [`TaskLabel::parse`](super::label::TaskLabel::parse)), never one of the 18, unique.
    pub names: Vec<String>,
    /// One column of scores per name, each as long as the vertices (or points).
    pub columns: Vec<Vec<f32>>,
}

impl FreeLabels {
    /// No labels, ready for rows of `names` (a cloud about to take an object's hits).
    pub fn with_names(names: &[String]) -> FreeLabels {
        FreeLabels {
            names: names.to_vec(),
            columns: vec![Vec::new(); names.len()],
        }
    }

    /// True when there is no free label.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The scores of label `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f32]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| self.columns[k].as_slice())
    }

    /// Sets label `name`'s column, adding the label after the others when new.
    pub fn set(&mut self, name: &str, column: Vec<f32>) {
        match self.names.iter().position(|n| n == name) {
            Some(k) => self.columns[k] = column,
            None => {
                self.names.push(name.to_string());
                self.columns.push(column);
            }
        }
    }

    /// The mutable column of label `name`, created with `len` zeros when new.
    pub fn column_mut(&mut self, name: &str, len: usize) -> &mut Vec<f32> {
        let k = match self.names.iter().position(|n| n == name) {
            Some(k) => k,
            None => {
                self.set(name, vec![0.0; len]);
                self.names.len() - 1
            }
        };
        &mut self.columns[k]
    }

    /// Appends one row: each label of `source` (same names, in the same order) interpolated
    /// over the triangle with vertex indices `corners` and barycentric weights `bary`, as
    /// [`AffordanceLabels::at_triangle`](super::object::AffordanceLabels::at_triangle) does
    /// for the 18.
    pub fn push_at_triangle(&mut self, source: &FreeLabels, corners: [u32; 3], bary: [f32; 3]) {
        for (out, column) in self.columns.iter_mut().zip(&source.columns) {
            out.push(blend(corners.map(|v| column[v as usize]), bary));
        }
    }

    /// Appends one row: each label of `source` at its vertex `v`.
    pub fn push_vertex(&mut self, source: &FreeLabels, v: usize) {
        for (out, column) in self.columns.iter_mut().zip(&source.columns) {
            out.push(column[v]);
        }
    }

    /// The rows at `indices` (a cloud's sample: scores follow their points).
    pub fn select(&self, indices: &[usize]) -> FreeLabels {
        FreeLabels {
            names: self.names.clone(),
            columns: self
                .columns
                .iter()
                .map(|c| indices.iter().map(|&i| c[i]).collect())
                .collect(),
        }
    }

    /// Several views' rows as one. Views of one object share its names; views that do not
    /// (different objects) have no common label, and fuse to none, as the 18 of a view
    /// without labels do.
    pub fn fuse(parts: &[FreeLabels]) -> FreeLabels {
        let Some(first) = parts.first() else {
            return FreeLabels::default();
        };
        if parts.iter().any(|p| p.names != first.names) {
            return FreeLabels::default();
        }
        let mut out = FreeLabels::with_names(&first.names);
        for p in parts {
            for (o, c) in out.columns.iter_mut().zip(&p.columns) {
                o.extend_from_slice(c);
            }
        }
        out
    }

    /// The scores as one row-major [N, K] array (K = the number of labels), as the NPZ
    /// `free_labels` array holds them.
    pub fn rows(&self) -> Vec<f32> {
        let n = self.columns.first().map_or(0, Vec::len);
        (0..n)
            .flat_map(|i| self.columns.iter().map(move |c| c[i]))
            .collect()
    }

    /// The label names with their columns, in order: what a PLY writer takes as vertex
    /// properties after the 18.
    pub fn properties(&self) -> impl Iterator<Item = (String, Vec<f32>)> + '_ {
        self.names.iter().cloned().zip(self.columns.iter().cloned())
    }
}

/// A score at a point of a triangle: its corners' scores weighted by barycentric
/// coordinates, clamped to [0, 1] (rounding can carry a weighted sum of ones a hair past 1).
/// The one interpolation of the 18 and of free labels, so both read the same at a hit.
pub fn blend(corners: [f32; 3], bary: [f32; 3]) -> f32 {
    let mut s = 0.0;
    for (c, w) in corners.iter().zip(bary) {
        s += w * c;
    }
    s.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> FreeLabels {
        FreeLabels {
            names: vec!["hang".into(), "sip".into()],
            columns: vec![vec![0.0, 1.0, 0.5], vec![1.0, 0.0, 0.25]],
        }
    }

    #[test]
    fn rows_select_fuse_and_interpolate() {
        let f = two();
        assert_eq!(f.rows(), vec![0.0, 1.0, 1.0, 0.0, 0.5, 0.25]);
        assert_eq!(f.select(&[2, 0]).columns[1], vec![0.25, 1.0]);
        assert_eq!(
            FreeLabels::fuse(&[f.clone(), f.clone()]).columns[0].len(),
            6
        );
        assert!(FreeLabels::fuse(&[f.clone(), FreeLabels::default()]).is_empty());
        let mut hits = FreeLabels::with_names(&f.names);
        hits.push_at_triangle(&f, [0, 1, 2], [0.5, 0.5, 0.0]);
        assert_eq!(hits.column("hang"), Some(&[0.5][..]));
        assert_eq!(hits.column("sip"), Some(&[0.5][..]));
        assert_eq!(hits.column("pour"), None);
    }
}
