//! The dataset layouts `gen --format` and `gen-merge --format` write: one writer per
//! benchmark's loader, all fed the same gathered samples ([`Gathered`]), so the layouts differ
//! only in how they lay the same clouds out, never in which clouds they hold.
//!
//! - [`affordancenet`]: 3D AffordanceNet's pickles and PAVLM's JSONL (the default).
//! - [`laso`]: LASO's `anno_{split}.pkl`, `objects_{split}.pkl` and `Affordance-Question.csv`.
//! - [`openad`]: OpenAD's `full_shape_` / `partial_view_{split}_data.pkl` with one class index
//!   per point, and its class-weight files.
//!
//! What each project's loader reads, and where graspbed's files differ, is in docs/dataset.md.

pub mod affordancenet;
pub mod laso;
pub mod openad;

use std::path::Path;

use super::generate::GenError;
use super::layout::InstanceMeta;
use super::split::Part;
use crate::sensor::PointCloud;
use crate::sensor::io::DatasetIoError;

/// A dataset layout, by the project whose loader reads it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// 3D AffordanceNet's pickles and PAVLM's JSONL rows.
    #[default]
    AffordanceNet,
    /// LASO's annotation, object and question files.
    Laso,
    /// OpenAD's pickles (class indices per point) and class weights.
    OpenAd,
}

impl Format {
    /// Every format, as `--format` lists them.
    pub const ALL: [Format; 3] = [Format::AffordanceNet, Format::Laso, Format::OpenAd];

    /// The name `--format` takes.
    pub fn name(self) -> &'static str {
        match self {
            Format::AffordanceNet => "affordancenet",
            Format::Laso => "laso",
            Format::OpenAd => "openad",
        }
    }

    /// Writes this layout of `samples` into `out`; `seed` seeds whatever the layout draws
    /// (LASO's question order).
    pub fn write(self, out: &Path, samples: &Gathered, seed: u64) -> Result<(), GenError> {
        match self {
            Format::AffordanceNet => affordancenet::write(out, samples),
            Format::Laso => laso::write(out, samples, seed),
            Format::OpenAd => openad::write(out, samples),
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;

    fn from_str(s: &str) -> Result<Format, String> {
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
                format!("`{s}` is not a dataset format ({})", names.join(", "))
            })
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One instance's samples, as every writer takes them.
pub struct GatheredShape {
    /// Its metadata.
    pub meta: InstanceMeta,
    /// Its full-shape cloud, when rendered.
    pub full: Option<PointCloud>,
    /// Its partial views, `(view id, cloud)`, sorted by view id.
    pub views: Vec<(String, PointCloud)>,
}

/// Every instance of the dataset, sorted by shape id: the one input of every writer, built
/// once by the merge stage whatever the shards were.
pub struct Gathered {
    /// The instances, sorted by shape id.
    pub shapes: Vec<GatheredShape>,
}

impl Gathered {
    /// The instances of one part of the split, in shape-id order.
    pub fn part(&self, part: Part) -> impl Iterator<Item = &GatheredShape> {
        self.shapes.iter().filter(move |s| s.meta.part == part)
    }
}

/// Writes `bytes` atomically to `path`, naming the file in the error.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), GenError> {
    crate::io::write_atomic(path, bytes).map_err(|source| {
        GenError::Write(DatasetIoError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Names `path` in an encoding error.
fn encode_error(path: &Path, source: crate::sensor::io::EncodeError) -> GenError {
    GenError::Write(DatasetIoError::Encode {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_parse_by_name_and_refuse_others() {
        for f in Format::ALL {
            assert_eq!(f.name().parse::<Format>(), Ok(f));
        }
        let err = "pavlm".parse::<Format>().unwrap_err();
        assert!(err.contains("affordancenet, laso, openad"), "{err}");
    }
}
