//! Dataset files that existing affordance training code reads unchanged.
//!
//! - [`pkl`]: 3D AffordanceNet's `full_shape_{split}_data.pkl` and `partial_{split}_data.pkl`,
//!   Python pickles (protocol 3) of a list of shape dicts whose arrays are real `numpy.ndarray`s;
//!   read back, from graspbed or from Python and NumPy, by [`read_pkl_cloud`].
//!   Its pickler also writes LASO's and OpenAD's layouts (`crate::data::dataset::format`):
//!   float32 and int64 arrays of any shape, lists and dicts of them.
//! - [`unpickle`]: the strict, data-only pickle reader under [`read_pkl_cloud`] (protocols 2
//!   to 5, NumPy 1 and 2 arrays; no other class is ever constructed).
//! - [`npz`]: one NumPy `.npz` archive per sample (points, normals, labels, category,
//!   intrinsics, camera pose), or any named arrays (`graspbed render --out view.npz`).
//! - [`jsonl`]: PAVLM-style instruction rows, one JSON object per line, pointing at the NPZ
//!   samples.
//!
//! Every writer is deterministic (the same input gives the same bytes, so shards can be
//! compared and cached by hash) and writes through [`crate::io::write_atomic`], so an
//! interrupted `gen` never leaves a truncated file behind. Encoding is separate from writing:
//! `encode_*` returns the bytes, `write_*` also names the file in its error.

pub mod jsonl;
pub mod npz;
pub mod pkl;
pub mod unpickle;

use std::path::{Path, PathBuf};

pub use jsonl::{InstructionRow, encode_jsonl, write_jsonl};
pub use npz::{
    NpyArray, NpyData, NpzSample, encode_array_npz, encode_sample_npz, write_array_npz,
    write_sample_npz,
};
pub use pkl::{
    BENCHMARK_LABEL_KEYS, PartialRecord, PickledCloud, ShapeRecord, benchmark_label_key,
    encode_full_shape_pkl, encode_partial_pkl, read_pkl_cloud, write_full_shape_pkl,
    write_partial_pkl,
};

/// Why data could not be encoded: the input is inconsistent with the file format.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// A cloud has a different number of label rows than points. The dataset formats need the
    /// benchmark's 18 scores for every point, so an unlabelled cloud cannot be written.
    #[error(
        "{item}: {points} points but {labels} label rows (every point needs its 18 affordance \
         scores; was the cloud rendered without ground truth?)"
    )]
    LabelCount {
        /// Which shape (and view) the cloud belongs to.
        item: String,
        /// Number of points.
        points: usize,
        /// Number of label rows.
        labels: usize,
    },
    /// A cloud has a different number of normals than points.
    #[error("{item}: {points} points but {normals} normals")]
    NormalCount {
        /// Which shape (and view) the cloud belongs to.
        item: String,
        /// Number of points.
        points: usize,
        /// Number of normals.
        normals: usize,
    },
    /// Two views of one shape share a view id; Python would silently keep only the last.
    #[error("shape `{shape_id}`: view id `{view_id}` appears twice")]
    DuplicateView {
        /// The shape.
        shape_id: String,
        /// The repeated view id.
        view_id: String,
    },
    /// An array's data does not fill its shape.
    #[error("array `{name}`: shape {shape:?} holds {expected} values but {actual} were given")]
    ArrayShape {
        /// The array's name.
        name: String,
        /// The declared shape.
        shape: Vec<usize>,
        /// Product of the shape.
        expected: usize,
        /// Number of values given.
        actual: usize,
    },
    /// An NPZ array name is empty or repeated (`np.load` would see only one of them).
    #[error("array name `{name}` is empty or appears twice in one archive")]
    ArrayName {
        /// The offending name.
        name: String,
    },
    /// One blob is over the 4 GiB that pickle protocol 3 and a non-ZIP64 archive can hold.
    #[error("{what} is {bytes} bytes, over the 4 GiB a single pickled array or NPZ entry holds")]
    TooLarge {
        /// What was too large.
        what: String,
        /// Its size.
        bytes: u64,
    },
    /// The NPY/ZIP encoder failed (in memory, so this means an invalid array, e.g. a string
    /// longer than its declared width).
    #[error("cannot encode array `{name}`: {source}")]
    Npy {
        /// The array's name.
        name: String,
        /// The encoder's error.
        #[source]
        source: std::io::Error,
    },
}

/// A dataset file that could not be written, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetIoError {
    /// The data does not fit the file's format.
    #[error("cannot write {}: {source}", path.display())]
    Encode {
        /// The file that was to be written.
        path: PathBuf,
        /// What is wrong with the data.
        #[source]
        source: EncodeError,
    },
    /// The file system refused the write.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file that was to be written.
        path: PathBuf,
        /// The file system's error.
        #[source]
        source: std::io::Error,
    },
}

/// Encodes with `encode` and writes the bytes atomically to `path`, naming `path` in any error.
fn write_encoded(
    path: &Path,
    encode: impl FnOnce() -> Result<Vec<u8>, EncodeError>,
) -> Result<(), DatasetIoError> {
    let bytes = encode().map_err(|source| DatasetIoError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    crate::io::write_atomic(path, &bytes).map_err(|source| DatasetIoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Checks that a cloud has one label row (and, when `need_normals`, one normal) per point.
fn check_cloud(
    item: impl FnOnce() -> String,
    cloud: &crate::sensor::PointCloud,
    need_normals: bool,
) -> Result<(), EncodeError> {
    let points = cloud.points.len();
    if cloud.labels.len() != points {
        return Err(EncodeError::LabelCount {
            item: item(),
            points,
            labels: cloud.labels.len(),
        });
    }
    if need_normals {
        check_normals(item, cloud)?;
    }
    Ok(())
}

/// One normal per point.
fn check_normals(
    item: impl FnOnce() -> String,
    cloud: &crate::sensor::PointCloud,
) -> Result<(), EncodeError> {
    let points = cloud.points.len();
    if cloud.normals.len() != points {
        return Err(EncodeError::NormalCount {
            item: item(),
            points,
            normals: cloud.normals.len(),
        });
    }
    Ok(())
}
