//! NumPy `.npz` archives: one labelled sample per file, or any named arrays.
//!
//! # The format
//!
//! An `.npz` is a ZIP archive with one `NAME.npy` entry per array, exactly what `np.savez`
//! writes and `np.load` reads (`np.load(f)["points"]`). Entries are stored uncompressed, in
//! the order given, each with the fixed timestamp 1980-01-01 00:00:00 and mode 0644, so the
//! same arrays always give the same bytes. Every array is C order; floats are little-endian
//! `<f4` unless the caller picks another [`NpyData`].
//!
//! A sample archive ([`encode_sample_npz`]) holds, in this order:
//!
//! | name | dtype | shape | content |
//! |---|---|---|---|
//! | `points` | `<f4` | `[N, 3]` | points, m |
//! | `normals` | `<f4` | `[N, 3]` | unit normals |
//! | `labels` | `<f4` | `[N, 18]` | soft scores in the benchmark's channel order ([`Affordance::ALL`](crate::asset::label::Affordance::ALL)) |
//! | `category` | `<U{len}` | `[]` | the class as [`Category::benchmark_name`] (`"Mug"`, `"TrashCan"`) |
//! | `intrinsics` | `<f4` | `[3, 3]` | `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, pixels |
//! | `camera_pose` | `<f4` | `[4, 4]` | camera-to-world transform; camera frame x right, y down, z forward (OpenCV) |
//!
//! `category` is a 0-d unicode array, which is what `np.savez(f, category="Mug")` itself
//! writes: `str(npz["category"])` (or `npz["category"].item()`) is `"Mug"`, with no bytes to
//! decode and no `allow_pickle=True` needed. The class name matches the `"semantic class"`
//! of the 3D AffordanceNet pickles.

use std::collections::HashSet;
use std::io::{Cursor, Write};
use std::path::Path;

use npyz::WriterBuilder;
use npyz::npz::NpzWriter;
use npyz::zip::DateTime;
use npyz::zip::write::FileOptions;
use npyz::{DType, TypeStr};

use super::{DatasetIoError, EncodeError, check_cloud, check_normals, write_encoded};
use crate::asset::FreeLabels;
use crate::asset::label::Category;
use crate::sensor::PointCloud;

/// The values of an [`NpyArray`], in C order.
#[derive(Clone, Debug, PartialEq)]
pub enum NpyData {
    /// `<f4`.
    F32(Vec<f32>),
    /// `<f8`.
    F64(Vec<f64>),
    /// `<i4`.
    I32(Vec<i32>),
    /// `<i8`.
    I64(Vec<i64>),
    /// `|u1` (masks, 8-bit images).
    U8(Vec<u8>),
    /// `|b1`.
    Bool(Vec<bool>),
    /// `<U{w}`, with `w` the longest string's length in code points (NumPy's own choice).
    Str(Vec<String>),
}

impl NpyData {
    fn len(&self) -> usize {
        match self {
            NpyData::F32(v) => v.len(),
            NpyData::F64(v) => v.len(),
            NpyData::I32(v) => v.len(),
            NpyData::I64(v) => v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::Bool(v) => v.len(),
            NpyData::Str(v) => v.len(),
        }
    }

    fn byte_len(&self) -> u64 {
        let n = self.len() as u64;
        match self {
            NpyData::F32(_) | NpyData::I32(_) => n * 4,
            NpyData::F64(_) | NpyData::I64(_) => n * 8,
            NpyData::U8(_) | NpyData::Bool(_) => n,
            NpyData::Str(v) => n * 4 * str_width(v) as u64,
        }
    }
}

/// Width of a `<U` dtype holding every string (at least 1: NumPy has no `<U0` arrays on disk).
fn str_width(strings: &[String]) -> usize {
    strings
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0)
        .max(1)
}

/// One array for an NPZ archive: a shape and its values in C order.
///
/// Build it with [`NpyArray::new`] (checked), or with the constructors for fixed-size rows,
/// which cannot mismatch.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    shape: Vec<usize>,
    data: NpyData,
}

impl NpyArray {
    /// An array of `shape` holding `data` in C order; `name` only labels the error when the
    /// number of values is not the product of the shape (an empty shape is a 0-d scalar).
    pub fn new(name: &str, shape: &[usize], data: NpyData) -> Result<NpyArray, EncodeError> {
        let expected: usize = shape.iter().product();
        if expected != data.len() {
            return Err(EncodeError::ArrayShape {
                name: name.to_string(),
                shape: shape.to_vec(),
                expected,
                actual: data.len(),
            });
        }
        Ok(NpyArray {
            shape: shape.to_vec(),
            data,
        })
    }

    /// An `[N, K]` float32 array from `N` rows (points, normals, label rows).
    pub fn from_rows<const K: usize>(rows: &[[f32; K]]) -> NpyArray {
        NpyArray {
            shape: vec![rows.len(), K],
            data: NpyData::F32(rows.iter().flatten().copied().collect()),
        }
    }

    /// A `[R, C]` float32 matrix, row-major (`m[row][col]` is `array[row, col]` in NumPy).
    pub fn from_matrix<const R: usize, const C: usize>(m: &[[f32; C]; R]) -> NpyArray {
        NpyArray {
            shape: vec![R, C],
            data: NpyData::F32(m.iter().flatten().copied().collect()),
        }
    }

    /// A 0-d unicode string array (`str(npz[name])` gives `s` back).
    pub fn scalar_str(s: &str) -> NpyArray {
        NpyArray {
            shape: vec![],
            data: NpyData::Str(vec![s.to_string()]),
        }
    }

    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// The array's values, in C order.
    pub fn data(&self) -> &NpyData {
        &self.data
    }
}

/// One labelled sample for its own `.npz` (see the module docs for the arrays it holds).
#[derive(Clone, Copy, Debug)]
pub struct NpzSample<'a> {
    /// The cloud; it needs one normal per point and one label row per point, or no label
    /// rows at all for an object without labels.
    pub cloud: &'a PointCloud,
    /// The object's class (`None` for an object without one: written as `unknown`).
    pub category: Option<Category>,
    /// Pinhole matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, row-major, in pixels.
    pub intrinsics: [[f32; 3]; 3],
    /// Camera-to-world transform, row-major, with the OpenCV camera frame (x right, y down,
    /// z forward).
    pub camera_pose: [[f32; 4]; 4],
}

impl NpzSample<'_> {
    /// The sample's arrays in archive order. Append extra arrays (a depth image, a mask) and
    /// pass the list to [`write_array_npz`] to store them alongside.
    ///
    /// A cloud without label rows (an object without labels, such as a scanned mesh) is
    /// written without the `labels` array and with `has_labels = 0`; labelled samples carry
    /// `has_labels = 1`.
    pub fn to_arrays(&self) -> Result<Vec<(&'static str, NpyArray)>, EncodeError> {
        let labelled = !self.cloud.labels.is_empty() || self.cloud.points.is_empty();
        if labelled {
            check_cloud(|| "sample".to_string(), self.cloud, true)?;
        } else {
            check_normals(|| "sample".to_string(), self.cloud)?;
        }
        let mut arrays = vec![
            ("points", NpyArray::from_rows(&self.cloud.points)),
            ("normals", NpyArray::from_rows(&self.cloud.normals)),
        ];
        if labelled {
            arrays.push(("labels", NpyArray::from_rows(&self.cloud.labels)));
        }
        arrays.extend([
            (
                "has_labels",
                NpyArray {
                    shape: vec![],
                    data: NpyData::U8(vec![u8::from(labelled)]),
                },
            ),
            (
                "category",
                NpyArray::scalar_str(self.category.map_or("unknown", |c| c.benchmark_name())),
            ),
            ("intrinsics", NpyArray::from_matrix(&self.intrinsics)),
            ("camera_pose", NpyArray::from_matrix(&self.camera_pose)),
        ]);
        Ok(arrays)
    }
}

/// The arrays of a sample's free labels (names outside the 18), written after the sample's
/// own: `free_label_names` (`<U`, `[K]`, in file order) and `free_labels` (`<f4`, `[N, K]`,
/// column `k` is label `free_label_names[k]`). None at all when there are no free labels, so
/// a sample without them has exactly the arrays and bytes it had before.
pub fn free_label_arrays(free: &FreeLabels) -> Result<Vec<(&'static str, NpyArray)>, EncodeError> {
    if free.is_empty() {
        return Ok(Vec::new());
    }
    let n = free.columns.first().map_or(0, Vec::len);
    Ok(vec![
        (
            "free_label_names",
            NpyArray::new(
                "free_label_names",
                &[free.names.len()],
                NpyData::Str(free.names.clone()),
            )?,
        ),
        (
            "free_labels",
            NpyArray::new(
                "free_labels",
                &[n, free.names.len()],
                NpyData::F32(free.rows()),
            )?,
        ),
    ])
}

/// Reads a sample's cloud back from its archive: `points`, `normals` and, when the sample
/// has them, `labels` (an unlabelled sample, `has_labels = 0`, gives none). The message of
/// an error says which array is missing or malformed.
pub fn read_cloud_npz(path: &Path) -> Result<PointCloud, String> {
    let mut archive = NpzReader::open(path)?;
    let mut read = |name: &str, width: usize| archive.f32_rows(name, width);
    let points = read("points", 3)?.ok_or("no array `points`")?;
    let normals = read("normals", 3)?.ok_or("no array `normals`")?;
    let labels = read("labels", 18)?.unwrap_or_default();
    let rows3 = |v: &[f32]| {
        v.chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect::<Vec<_>>()
    };
    let cloud = PointCloud {
        points: rows3(&points),
        normals: rows3(&normals),
        labels: labels
            .chunks_exact(18)
            .map(|c| c.try_into().unwrap_or([0.0; 18]))
            .collect(),
    };
    if cloud.normals.len() != cloud.points.len()
        || !(cloud.labels.is_empty() || cloud.labels.len() == cloud.points.len())
    {
        return Err("points, normals and labels differ in length".into());
    }
    Ok(cloud)
}

/// An archive opened for reading float arrays by name.
pub struct NpzReader(npyz::npz::NpzArchive<std::io::BufReader<std::fs::File>>);

impl NpzReader {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<NpzReader, String> {
        npyz::npz::NpzArchive::open(path)
            .map(NpzReader)
            .map_err(|e| e.to_string())
    }

    /// The float array `name` as a flat list of `width`-wide rows, `None` when absent.
    pub fn f32_rows(&mut self, name: &str, width: usize) -> Result<Option<Vec<f32>>, String> {
        let Some(array) = self.0.by_name(name).map_err(|e| e.to_string())? else {
            return Ok(None);
        };
        let values: Vec<f32> = array.into_vec().map_err(|e| format!("`{name}`: {e}"))?;
        if !values.len().is_multiple_of(width) {
            return Err(format!("`{name}` is not a [N, {width}] array"));
        }
        Ok(Some(values))
    }
}

/// Encodes one sample's archive.
pub fn encode_sample_npz(sample: &NpzSample) -> Result<Vec<u8>, EncodeError> {
    encode_array_npz(&sample.to_arrays()?)
}

/// Writes one sample's archive atomically.
pub fn write_sample_npz(path: &Path, sample: &NpzSample) -> Result<(), DatasetIoError> {
    write_encoded(path, || encode_sample_npz(sample))
}

/// Encodes named arrays as an archive, in the order given. Names must be distinct and
/// non-empty; `np.load` exposes each under its name.
pub fn encode_array_npz(arrays: &[(&str, NpyArray)]) -> Result<Vec<u8>, EncodeError> {
    let mut seen = HashSet::new();
    for (name, array) in arrays {
        if name.is_empty() || !seen.insert(*name) {
            return Err(EncodeError::ArrayName {
                name: name.to_string(),
            });
        }
        // Without ZIP64 an entry holds under 4 GiB (header included: keep a margin).
        let bytes = array.data.byte_len();
        if bytes > u64::from(u32::MAX) - 65536 {
            return Err(EncodeError::TooLarge {
                what: format!("array `{name}`"),
                bytes,
            });
        }
    }
    let mut npz = NpzWriter::new(Cursor::new(Vec::new()));
    // Fixed metadata: zip's default stamps entries with the current time.
    let options = FileOptions::default()
        .compression_method(npyz::zip::CompressionMethod::Stored)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, array) in arrays {
        write_entry(&mut npz, name, array, options).map_err(|source| EncodeError::Npy {
            name: name.to_string(),
            source,
        })?;
    }
    let cursor = npz.zip_writer().finish().map_err(|e| EncodeError::Npy {
        name: "(archive)".to_string(),
        source: e.into(),
    })?;
    Ok(cursor.into_inner())
}

/// Writes named arrays as an archive atomically (see [`encode_array_npz`]).
pub fn write_array_npz(path: &Path, arrays: &[(&str, NpyArray)]) -> Result<(), DatasetIoError> {
    write_encoded(path, || encode_array_npz(arrays))
}

/// Encodes a 1-D float32 array as a bare `.npy` file (what `np.load` of a `.npy` returns):
/// the class weights OpenAD's loss loads.
pub fn encode_f32_npy(values: &[f32]) -> Result<Vec<u8>, EncodeError> {
    let npy_error = |source| EncodeError::Npy {
        name: "(npy)".to_string(),
        source,
    };
    let mut out = Vec::new();
    let mut w = npyz::WriteOptions::<f32>::new()
        .dtype(DType::Plain(
            "<f4".parse::<TypeStr>().expect("valid type string"),
        ))
        .shape(&[values.len() as u64])
        .writer(&mut out)
        .begin_nd()
        .map_err(npy_error)?;
    w.extend(values.iter().copied()).map_err(npy_error)?;
    w.finish().map_err(npy_error)?;
    Ok(out)
}

fn write_entry<W: Write + std::io::Seek>(
    npz: &mut NpzWriter<W>,
    name: &str,
    array: &NpyArray,
    options: FileOptions,
) -> std::io::Result<()> {
    let shape: Vec<u64> = array.shape.iter().map(|&d| d as u64).collect();
    // Explicit little-endian descriptors, so the bytes do not depend on the host.
    fn dtype(descr: &str) -> DType {
        DType::Plain(descr.parse::<TypeStr>().expect("valid type string"))
    }
    macro_rules! numbers {
        ($t:ty, $descr:expr, $values:expr) => {{
            let mut w = npz
                .array::<$t>(name, options)?
                .dtype(dtype($descr))
                .shape(&shape)
                .begin_nd()?;
            w.extend($values.iter().copied())?;
            w.finish()
        }};
    }
    match &array.data {
        NpyData::F32(v) => numbers!(f32, "<f4", v),
        NpyData::F64(v) => numbers!(f64, "<f8", v),
        NpyData::I32(v) => numbers!(i32, "<i4", v),
        NpyData::I64(v) => numbers!(i64, "<i8", v),
        NpyData::U8(v) => numbers!(u8, "|u1", v),
        NpyData::Bool(v) => numbers!(bool, "|b1", v),
        NpyData::Str(v) => {
            let mut w = npz
                .array::<str>(name, options)?
                .dtype(dtype(&format!("<U{}", str_width(v))))
                .shape(&shape)
                .begin_nd()?;
            for s in v {
                w.push(s)?;
            }
            w.finish()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mismatched_shape_is_refused() {
        let err = NpyArray::new("depth", &[2, 3], NpyData::F32(vec![0.0; 5])).unwrap_err();
        assert!(err.to_string().contains("`depth`"), "{err}");
    }

    #[test]
    fn duplicate_names_are_refused() {
        let a = NpyArray::scalar_str("x");
        let err = encode_array_npz(&[("a", a.clone()), ("a", a)]).unwrap_err();
        assert!(matches!(err, EncodeError::ArrayName { .. }));
    }

    #[test]
    fn archive_entries_carry_fixed_timestamps() {
        let bytes = encode_array_npz(&[("m", NpyArray::from_matrix(&[[1.0f32, 2.0]]))]).unwrap();
        // Local file header: signature, then version (2), flags (2), method (2), time, date.
        assert_eq!(&bytes[..4], b"PK\x03\x04");
        assert_eq!(&bytes[8..10], &[0, 0], "stored, not deflated");
        assert_eq!(&bytes[10..12], &[0, 0], "00:00:00");
        assert_eq!(&bytes[12..14], &0x21u16.to_le_bytes(), "1980-01-01");
    }
}
