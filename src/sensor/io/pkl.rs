//! 3D AffordanceNet dataset pickles, written byte by byte (no Python needed). Our own writer on
//! purpose: no maintained Rust crate writes NumPy arrays into Python pickles.
//!
//! # The format
//!
//! `full_shape_{train,val,test}_data.pkl` and `partial_{train,val,test}_data.pkl` each hold one
//! pickled Python `list` of `dict`s, one per shape, with the keys in this order:
//!
//! | key | value |
//! |---|---|
//! | `"shape_id"` | `str` |
//! | `"semantic class"` | `str`, the capitalised class (`"Mug"`, `"TrashCan"`) |
//! | `"affordance"` | `list` of the 18 label keys in channel order ([`BENCHMARK_LABEL_KEYS`]) |
//! | `"full_shape"` | `{"coordinate": ndarray, "label": {key: ndarray}}` (full-shape file) |
//! | `"partial"` | `{view_id: {"coordinate": ndarray, "label": {key: ndarray}}}` (partial file) |
//!
//! `coordinate` is a float32 `[N, 3]` array; `label` maps each of the 18 keys to a float32
//! `[N, 1]` column of soft scores in [0, 1]. Every record lists all 18 keys, in the same order.
//!
//! This is what the benchmark's loader (`AffordNetDataset` in `dataset/AffordanceNet.py` of
//! Gorilla-Lab-SCUT/AffordanceNet) needs: it opens `full_shape_%s_data.pkl` or
//! `partial_%s_data.pkl`, takes the label order from the **first** record's `"affordance"`
//! list, and for every sample stacks `label[key].astype(float32).reshape(-1, 1)` for each key
//! of that list onto `coordinate`. So the list order *is* the channel order of the targets,
//! and every key must be present in every `label` dict. Its configs spell the labels
//! `grasp, contain, lift, openable, layable, sittable, support, wrap_grasp, pourable, move,
//! displaY, pushable, pull, listen, wear, press, cut, stab` (note `displaY`), which is what
//! we write. Its evaluation (`utils/eval.py`) allocates `[batch, 2048, 18]` tensors, so clouds
//! meant for its `test.py` must have exactly 2048 points (training accepts any fixed N).
//!
//! Arrays are pickled exactly as NumPy pickles them, so they unpickle into ordinary owned,
//! writable `numpy.ndarray`s: `numpy.core.multiarray._reconstruct(numpy.ndarray, (0,), b'b')`
//! followed by `__setstate__((1, shape, dtype, False, raw_bytes))`, where the dtype is
//! `numpy.dtype('f4', False, True)` with state `(3, '<', None, None, None, -1, -1, 0)` and the
//! raw bytes are little-endian, C order. We name `numpy.core.multiarray` rather than
//! `numpy._core.multiarray` (what NumPy 2 writes) because NumPy 1.x has no `numpy._core`
//! before 1.26, while NumPy 2 keeps `numpy.core.multiarray._reconstruct` importable without
//! a warning precisely so that old pickles load. Protocol 3 (Python 3.0+) gives us raw
//! `BINBYTES`, where protocol 2 would need `_codecs.encode` of a latin-1 string.

use std::path::Path;

use super::{DatasetIoError, EncodeError, check_cloud, write_encoded};
use crate::asset::label::{Affordance, Category};
use crate::sensor::PointCloud;

/// The 18 label keys exactly as 3D AffordanceNet spells them, in channel order
/// (`Affordance::ALL[i]` is `BENCHMARK_LABEL_KEYS[i]`). Only `display` differs from
/// [`Affordance::name`]: the benchmark writes `displaY`.
pub const BENCHMARK_LABEL_KEYS: [&str; 18] = [
    "grasp",
    "contain",
    "lift",
    "openable",
    "layable",
    "sittable",
    "support",
    "wrap_grasp",
    "pourable",
    "move",
    "displaY",
    "pushable",
    "pull",
    "listen",
    "wear",
    "press",
    "cut",
    "stab",
];

/// The key 3D AffordanceNet uses for a label in its pickles and configs (`displaY` for
/// [`Affordance::Display`], otherwise the canonical name).
pub fn benchmark_label_key(affordance: Affordance) -> &'static str {
    BENCHMARK_LABEL_KEYS[affordance.channel()]
}

/// One full shape for `full_shape_{split}_data.pkl`.
#[derive(Clone, Copy, Debug)]
pub struct ShapeRecord<'a> {
    /// The shape's id (written as a Python `str`).
    pub shape_id: &'a str,
    /// Its class, written as [`Category::benchmark_name`].
    pub category: Category,
    /// Its points with labels for all 18 channels (normals are not part of this format).
    pub cloud: &'a PointCloud,
}

/// One shape's partial views for `partial_{split}_data.pkl`.
#[derive(Clone, Debug)]
pub struct PartialRecord<'a> {
    /// The shape's id (written as a Python `str`).
    pub shape_id: &'a str,
    /// Its class, written as [`Category::benchmark_name`].
    pub category: Category,
    /// `(view_id, cloud)` per view, written in this order; view ids must be distinct.
    pub views: Vec<(String, &'a PointCloud)>,
}

/// Encodes `full_shape_{split}_data.pkl`. An empty slice gives a valid pickle of an empty
/// list, but note the benchmark's loader reads the label order from the first record, so it
/// cannot load an empty split.
pub fn encode_full_shape_pkl(records: &[ShapeRecord]) -> Result<Vec<u8>, EncodeError> {
    for r in records {
        check_cloud(|| format!("shape `{}`", r.shape_id), r.cloud, false)?;
    }
    let mut p = Pickler::new();
    p.list(records, |p, r| {
        p.record_head(r.shape_id, r.category);
        p.str("full_shape");
        p.labelled_cloud(r.shape_id, r.cloud)?;
        p.end_dict();
        Ok(())
    })?;
    Ok(p.finish())
}

/// Encodes `partial_{split}_data.pkl` (see [`encode_full_shape_pkl`] on empty input).
pub fn encode_partial_pkl(records: &[PartialRecord]) -> Result<Vec<u8>, EncodeError> {
    for r in records {
        for (i, (view_id, cloud)) in r.views.iter().enumerate() {
            check_cloud(
                || format!("shape `{}` view `{view_id}`", r.shape_id),
                cloud,
                false,
            )?;
            if r.views[..i].iter().any(|(other, _)| other == view_id) {
                return Err(EncodeError::DuplicateView {
                    shape_id: r.shape_id.to_string(),
                    view_id: view_id.clone(),
                });
            }
        }
    }
    let mut p = Pickler::new();
    p.list(records, |p, r| {
        p.record_head(r.shape_id, r.category);
        p.str("partial");
        p.begin_dict();
        for (view_id, cloud) in &r.views {
            p.str(view_id);
            p.labelled_cloud(r.shape_id, cloud)?;
        }
        p.end_dict();
        p.end_dict();
        Ok(())
    })?;
    Ok(p.finish())
}

/// Writes `full_shape_{split}_data.pkl` atomically.
pub fn write_full_shape_pkl(path: &Path, records: &[ShapeRecord]) -> Result<(), DatasetIoError> {
    write_encoded(path, || encode_full_shape_pkl(records))
}

/// Writes `partial_{split}_data.pkl` atomically.
pub fn write_partial_pkl(path: &Path, records: &[PartialRecord]) -> Result<(), DatasetIoError> {
    write_encoded(path, || encode_partial_pkl(records))
}

/// Pickle opcodes of protocols 0-3 that we emit (names as in CPython's `pickletools`).
mod op {
    pub const PROTO: u8 = 0x80;
    pub const STOP: u8 = b'.';
    pub const MARK: u8 = b'(';
    pub const EMPTY_LIST: u8 = b']';
    pub const APPENDS: u8 = b'e';
    pub const EMPTY_DICT: u8 = b'}';
    pub const SETITEMS: u8 = b'u';
    pub const BINUNICODE: u8 = b'X';
    pub const SHORT_BINBYTES: u8 = b'C';
    pub const BINBYTES: u8 = b'B';
    pub const BININT: u8 = b'J';
    pub const BININT1: u8 = b'K';
    pub const NONE: u8 = b'N';
    pub const NEWTRUE: u8 = 0x88;
    pub const NEWFALSE: u8 = 0x89;
    pub const TUPLE: u8 = b't';
    pub const TUPLE1: u8 = 0x85;
    pub const TUPLE3: u8 = 0x87;
    pub const GLOBAL: u8 = b'c';
    pub const REDUCE: u8 = b'R';
    pub const BUILD: u8 = b'b';
    pub const BINPUT: u8 = b'q';
    pub const BINGET: u8 = b'h';
}

/// Objects that are pickled once and then referenced from the memo: the NumPy callables and
/// the float32 dtype. Sharing them keeps files small and makes every array share one dtype
/// object, as `pickle.dumps` of a list of arrays would not, but which NumPy treats alike.
#[derive(Clone, Copy)]
enum Memo {
    Reconstruct = 0,
    Ndarray = 1,
    Dtype = 2,
    Float32 = 3,
}

/// A minimal pickle writer for the object shapes of this format. The memo holds only the
/// [`Memo`] entries; strings and containers are written inline, so output depends on the
/// input alone.
struct Pickler {
    out: Vec<u8>,
    memoized: [bool; 4],
}

impl Pickler {
    fn new() -> Self {
        Pickler {
            out: vec![op::PROTO, 3],
            memoized: [false; 4],
        }
    }

    fn finish(mut self) -> Vec<u8> {
        self.out.push(op::STOP);
        self.out
    }

    fn list<T>(
        &mut self,
        items: &[T],
        mut item: impl FnMut(&mut Self, &T) -> Result<(), EncodeError>,
    ) -> Result<(), EncodeError> {
        self.out.push(op::EMPTY_LIST);
        if !items.is_empty() {
            self.out.push(op::MARK);
            for i in items {
                item(self, i)?;
            }
            self.out.push(op::APPENDS);
        }
        Ok(())
    }

    /// Opens a dict; its key/value pairs follow until [`Pickler::end_dict`]. Every dict we
    /// write is non-empty, so MARK ... SETITEMS is always well formed.
    fn begin_dict(&mut self) {
        self.out.push(op::EMPTY_DICT);
        self.out.push(op::MARK);
    }

    fn end_dict(&mut self) {
        self.out.push(op::SETITEMS);
    }

    fn str(&mut self, s: &str) {
        self.out.push(op::BINUNICODE);
        // Strings here are ids and label names, far below u32::MAX bytes.
        self.out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        self.out.extend_from_slice(s.as_bytes());
    }

    fn int(&mut self, v: u32) {
        if v < 256 {
            self.out.extend_from_slice(&[op::BININT1, v as u8]);
        } else {
            self.out.push(op::BININT);
            self.out.extend_from_slice(&(v as i32).to_le_bytes());
        }
    }

    fn bytes(&mut self, b: &[u8]) {
        if b.len() < 256 {
            self.out
                .extend_from_slice(&[op::SHORT_BINBYTES, b.len() as u8]);
        } else {
            self.out.push(op::BINBYTES);
            self.out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        }
        self.out.extend_from_slice(b);
    }

    /// Pushes a memoized object, pickling it (via `build`) the first time only.
    fn memoized(&mut self, slot: Memo, build: impl FnOnce(&mut Self)) {
        let index = slot as u8;
        if self.memoized[index as usize] {
            self.out.extend_from_slice(&[op::BINGET, index]);
        } else {
            build(self);
            self.out.extend_from_slice(&[op::BINPUT, index]);
            self.memoized[index as usize] = true;
        }
    }

    fn global(&mut self, slot: Memo, module: &str, name: &str) {
        self.memoized(slot, |p| {
            p.out.push(op::GLOBAL);
            p.out.extend_from_slice(module.as_bytes());
            p.out.push(b'\n');
            p.out.extend_from_slice(name.as_bytes());
            p.out.push(b'\n');
        });
    }

    /// `numpy.dtype('<f4')`, pickled as NumPy does: `dtype('f4', False, True)` then
    /// `__setstate__((3, '<', None, None, None, -1, -1, 0))`.
    fn float32_dtype(&mut self) {
        self.memoized(Memo::Float32, |p| {
            p.global(Memo::Dtype, "numpy", "dtype");
            p.str("f4");
            p.out
                .extend_from_slice(&[op::NEWFALSE, op::NEWTRUE, op::TUPLE3, op::REDUCE]);
            p.out.push(op::MARK);
            p.int(3);
            p.str("<");
            p.out.extend_from_slice(&[op::NONE, op::NONE, op::NONE]);
            p.out.push(op::BININT);
            p.out.extend_from_slice(&(-1i32).to_le_bytes());
            p.out.push(op::BININT);
            p.out.extend_from_slice(&(-1i32).to_le_bytes());
            p.int(0);
            p.out.extend_from_slice(&[op::TUPLE, op::BUILD]);
        });
    }

    /// A C-order float32 `ndarray` of shape `[rows, cols]` from its values in row order.
    fn f32_array(
        &mut self,
        what: impl FnOnce() -> String,
        rows: usize,
        cols: usize,
        values: impl Iterator<Item = f32>,
    ) -> Result<(), EncodeError> {
        let len = rows * cols * 4;
        if len > u32::MAX as usize {
            return Err(EncodeError::TooLarge {
                what: what(),
                bytes: len as u64,
            });
        }
        let mut raw = Vec::with_capacity(len);
        for v in values {
            raw.extend_from_slice(&v.to_le_bytes());
        }
        debug_assert_eq!(raw.len(), len);
        // _reconstruct(ndarray, (0,), b'b') makes an empty array to fill with __setstate__.
        self.global(Memo::Reconstruct, "numpy.core.multiarray", "_reconstruct");
        self.global(Memo::Ndarray, "numpy", "ndarray");
        self.int(0);
        self.out.push(op::TUPLE1);
        self.bytes(b"b");
        self.out.extend_from_slice(&[op::TUPLE3, op::REDUCE]);
        // __setstate__((version 1, shape, dtype, is_fortran False, data)).
        self.out.push(op::MARK);
        self.int(1);
        self.out.push(op::MARK);
        // Dimensions fit: the byte count above is at most u32::MAX.
        self.int(rows as u32);
        self.int(cols as u32);
        self.out.push(op::TUPLE);
        self.float32_dtype();
        self.out.push(op::NEWFALSE);
        self.bytes(&raw);
        self.out.extend_from_slice(&[op::TUPLE, op::BUILD]);
        Ok(())
    }

    /// Opens a record dict and writes `shape_id`, `semantic class` and `affordance`; the
    /// caller writes the cloud entry and closes the dict.
    fn record_head(&mut self, shape_id: &str, category: Category) {
        self.begin_dict();
        self.str("shape_id");
        self.str(shape_id);
        self.str("semantic class");
        self.str(category.benchmark_name());
        self.str("affordance");
        self.out.push(op::EMPTY_LIST);
        self.out.push(op::MARK);
        for key in BENCHMARK_LABEL_KEYS {
            self.str(key);
        }
        self.out.push(op::APPENDS);
    }

    /// `{"coordinate": [N,3] float32, "label": {key: [N,1] float32 for all 18 keys}}`.
    fn labelled_cloud(&mut self, shape_id: &str, cloud: &PointCloud) -> Result<(), EncodeError> {
        let n = cloud.points.len();
        self.begin_dict();
        self.str("coordinate");
        self.f32_array(
            || format!("shape `{shape_id}` coordinates"),
            n,
            3,
            cloud.points.iter().flatten().copied(),
        )?;
        self.str("label");
        self.begin_dict();
        for (channel, key) in BENCHMARK_LABEL_KEYS.iter().enumerate() {
            self.str(key);
            self.f32_array(
                || format!("shape `{shape_id}` label `{key}`"),
                n,
                1,
                cloud.labels.iter().map(|row| row[channel]),
            )?;
        }
        self.end_dict();
        self.end_dict();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_keys_follow_channel_order() {
        for a in Affordance::ALL {
            let key = benchmark_label_key(a);
            assert_eq!(Affordance::parse(key), Some(a));
            if a != Affordance::Display {
                assert_eq!(key, a.name());
            }
        }
        assert_eq!(benchmark_label_key(Affordance::Display), "displaY");
    }

    #[test]
    fn empty_split_is_an_empty_list() {
        assert_eq!(
            encode_full_shape_pkl(&[]).unwrap(),
            vec![op::PROTO, 3, op::EMPTY_LIST, op::STOP]
        );
    }

    #[test]
    fn unlabelled_cloud_is_refused() {
        let cloud = PointCloud {
            points: vec![[0.0; 3]; 2],
            normals: vec![[0.0, 0.0, 1.0]; 2],
            labels: vec![],
        };
        let err = encode_full_shape_pkl(&[ShapeRecord {
            shape_id: "s1",
            category: Category::Mug,
            cloud: &cloud,
        }])
        .unwrap_err();
        assert!(err.to_string().contains("shape `s1`"), "{err}");
        assert!(err.to_string().contains("0 label rows"), "{err}");
    }
}
