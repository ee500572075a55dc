//! 3D AffordanceNet dataset pickles, written byte by byte and read back (no Python needed). Our
//! own writer on purpose: no maintained Rust crate writes NumPy arrays into Python pickles;
//! the reader, [`read_pkl_cloud`], stands on [`super::unpickle`] (why: see there).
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
//!
//! # Reading
//!
//! [`read_pkl_cloud`] reads one labelled cloud of such a file, ours or one that Python wrote
//! (the benchmark's own files, a lab's conversions): the same list of dicts, with the
//! variations Python and NumPy produce. Protocols 2 to 5; arrays of NumPy 1
//! (`numpy.core.multiarray._reconstruct`) or NumPy 2 (`numpy._core.multiarray._reconstruct`,
//! and protocol 5's `_frombuffer` over an in-band buffer); float32 or float64 coordinates
//! `[N, 3]`, C or Fortran order; label arrays `[N, 1]` or `[N]` of any number type; label
//! keys as the benchmark spells them or as graspbed does. The entry is chosen by `shape_id`,
//! and in a partial-view file (`"partial": {view_id: cloud}`) the view by its id. The
//! benchmark's `rotate_{split}_data.pkl` has no points (`"rotate": {"z" | "so3": {i: 3x3}}`,
//! applied by its loader to the full-shape file's entry of the same index) and is refused
//! with that explanation.

use std::path::Path;

use super::{DatasetIoError, EncodeError, check_cloud, write_encoded};
use crate::asset::AssetError;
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
/// the dtypes. Sharing them keeps files small and makes every array share one dtype object,
/// as `pickle.dumps` of a list of arrays would not, but which NumPy treats alike. The slots
/// are numbered in the order they were added: a file that holds only float32 arrays (every
/// 3D AffordanceNet file) never uses `Int64`, so its bytes are what they were before integer
/// arrays existed.
#[derive(Clone, Copy)]
enum Memo {
    Reconstruct = 0,
    Ndarray = 1,
    Dtype = 2,
    Float32 = 3,
    Int64 = 4,
}

/// The element types a pickled array can have: float32 for points and scores, int64 for
/// class indices (NumPy's default integer, what `np.argmax` returns).
#[derive(Clone, Copy)]
enum Dtype {
    Float32,
    Int64,
}

impl Dtype {
    /// NumPy's type code and the memo slot of the pickled dtype.
    fn code_and_slot(self) -> (&'static str, Memo) {
        match self {
            Dtype::Float32 => ("f4", Memo::Float32),
            Dtype::Int64 => ("i8", Memo::Int64),
        }
    }
}

/// A minimal pickle writer for the object shapes of the dataset formats (3D AffordanceNet's
/// here, LASO's and OpenAD's in `crate::data::dataset::format`). The memo holds only the
/// [`Memo`] entries; strings and containers are written inline, so output depends on the
/// input alone.
pub(crate) struct Pickler {
    out: Vec<u8>,
    memoized: [bool; 5],
}

impl Pickler {
    pub(crate) fn new() -> Self {
        Pickler {
            out: vec![op::PROTO, 3],
            memoized: [false; 5],
        }
    }

    pub(crate) fn finish(mut self) -> Vec<u8> {
        self.out.push(op::STOP);
        self.out
    }

    pub(crate) fn list<T>(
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

    /// A dict with one entry per item; `item` writes its key, then its value.
    pub(crate) fn dict<T>(
        &mut self,
        items: &[T],
        mut item: impl FnMut(&mut Self, &T) -> Result<(), EncodeError>,
    ) -> Result<(), EncodeError> {
        self.out.push(op::EMPTY_DICT);
        if !items.is_empty() {
            self.out.push(op::MARK);
            for i in items {
                item(self, i)?;
            }
            self.out.push(op::SETITEMS);
        }
        Ok(())
    }

    /// Opens a dict; its key/value pairs follow until [`Pickler::end_dict`]. Every dict we
    /// write is non-empty, so MARK ... SETITEMS is always well formed.
    pub(crate) fn begin_dict(&mut self) {
        self.out.push(op::EMPTY_DICT);
        self.out.push(op::MARK);
    }

    pub(crate) fn end_dict(&mut self) {
        self.out.push(op::SETITEMS);
    }

    pub(crate) fn str(&mut self, s: &str) {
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

    /// `numpy.dtype('<f4')` or `('<i8')`, pickled as NumPy does: `dtype('f4', False, True)`
    /// then `__setstate__((3, '<', None, None, None, -1, -1, 0))`.
    fn dtype(&mut self, dtype: Dtype) {
        let (code, slot) = dtype.code_and_slot();
        self.memoized(slot, |p| {
            p.global(Memo::Dtype, "numpy", "dtype");
            p.str(code);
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

    /// A C-order float32 `ndarray` of `shape` from its values in C order.
    pub(crate) fn f32_array(
        &mut self,
        what: impl FnOnce() -> String,
        shape: &[usize],
        values: impl Iterator<Item = f32>,
    ) -> Result<(), EncodeError> {
        let mut raw = Vec::with_capacity(shape.iter().product::<usize>() * 4);
        for v in values {
            raw.extend_from_slice(&v.to_le_bytes());
        }
        self.array(what, shape, Dtype::Float32, &raw)
    }

    /// A C-order int64 `ndarray` of `shape` from its values in C order.
    pub(crate) fn i64_array(
        &mut self,
        what: impl FnOnce() -> String,
        shape: &[usize],
        values: impl Iterator<Item = i64>,
    ) -> Result<(), EncodeError> {
        let mut raw = Vec::with_capacity(shape.iter().product::<usize>() * 8);
        for v in values {
            raw.extend_from_slice(&v.to_le_bytes());
        }
        self.array(what, shape, Dtype::Int64, &raw)
    }

    /// An `ndarray` of `shape` and `dtype` from its little-endian bytes in C order.
    fn array(
        &mut self,
        what: impl FnOnce() -> String,
        shape: &[usize],
        dtype: Dtype,
        raw: &[u8],
    ) -> Result<(), EncodeError> {
        if raw.len() > u32::MAX as usize {
            return Err(EncodeError::TooLarge {
                what: what(),
                bytes: raw.len() as u64,
            });
        }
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
        for &d in shape {
            self.int(d as u32);
        }
        self.out.push(op::TUPLE);
        self.dtype(dtype);
        self.out.push(op::NEWFALSE);
        self.bytes(raw);
        self.out.extend_from_slice(&[op::TUPLE, op::BUILD]);
        Ok(())
    }

    /// Opens a record dict and writes `shape_id`, `semantic class` and `affordance`; the
    /// caller writes the cloud entry and closes the dict.
    pub(crate) fn record_head(&mut self, shape_id: &str, category: Category) {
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
            &[n, 3],
            cloud.points.iter().flatten().copied(),
        )?;
        self.str("label");
        self.begin_dict();
        for (channel, key) in BENCHMARK_LABEL_KEYS.iter().enumerate() {
            self.str(key);
            self.f32_array(
                || format!("shape `{shape_id}` label `{key}`"),
                &[n, 1],
                cloud.labels.iter().map(|row| row[channel]),
            )?;
        }
        self.end_dict();
        self.end_dict();
        Ok(())
    }
}

/// One labelled cloud read from a 3D AffordanceNet pickle: a shape's `full_shape`, or one
/// view of its `partial` dict.
#[derive(Clone, Debug)]
pub struct PickledCloud {
    /// The entry's `shape_id`.
    pub shape_id: String,
    /// The view read, for a partial-view file.
    pub view_id: Option<String>,
    /// The entry's `semantic class`.
    pub category: Category,
    /// `coordinate`, as stored (the benchmark normalises clouds when it loads them).
    pub points: Vec<[f32; 3]>,
    /// The arrays of the `label` dict, one score per point each, in channel order.
    pub labels: Vec<(Affordance, Vec<f32>)>,
}

/// How many ids an error message lists.
const LISTED_IDS: usize = 5;

fn listing<'s>(ids: impl ExactSizeIterator<Item = &'s str>) -> String {
    let n = ids.len();
    let shown: Vec<String> = ids.take(LISTED_IDS).map(|s| format!("`{s}`")).collect();
    let more = if n > LISTED_IDS { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}

/// Reads one labelled cloud of a 3D AffordanceNet pickle (`full_shape_*_data.pkl`,
/// `partial_*_data.pkl`, or any pickle of that layout, see the module docs): the entry whose
/// `shape_id` is `shape_id` (which may be left out when the file holds one entry) and, in a
/// partial-view file, its view `view` (which may be left out when the entry has one view).
/// Pickles of protocols 2 to 5 written by NumPy 1 or 2 are read, with `float32` or `float64`
/// coordinates and `[N, 1]` or `[N]` label arrays. Label names are the benchmark's
/// (`displaY` included) or graspbed's; an unknown one is an error, and a label the entry
/// has no array for is simply absent. `rotate_*_data.pkl` holds rotation matrices, not
/// points, and is refused with a pointer to the full-shape file. Every error names the file
/// and the entry or field.
pub fn read_pkl_cloud(
    path: &Path,
    shape_id: Option<&str>,
    view: Option<&str>,
) -> Result<PickledCloud, AssetError> {
    use super::unpickle::{UnpickleError, unpickle};
    let bytes = std::fs::read(path).map_err(|e| AssetError::io(path, e))?;
    let pickle = unpickle(&bytes).map_err(|e| match e {
        UnpickleError::UnsupportedOpcode { .. } | UnpickleError::UnsupportedGlobal { .. } => {
            AssetError::unsupported(path, e.to_string())
        }
        _ => AssetError::parse(path, e.to_string()),
    })?;
    let root = pickle.root();
    let invalid = |element: String, message: String| AssetError::invalid(path, element, message);
    let entries = root.items().ok_or_else(|| {
        invalid(
            "the pickle".into(),
            format!(
                "a {}, not the list of shape dicts of a 3D AffordanceNet file",
                root.kind()
            ),
        )
    })?;
    let ids = entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            e.get("shape_id")
                .and_then(|s| s.as_str())
                .ok_or_else(|| invalid(format!("entry {i}"), "no text `shape_id`".into()))
        })
        .collect::<Result<Vec<&str>, AssetError>>()?;
    let index = match shape_id {
        Some(want) => ids.iter().position(|id| *id == want).ok_or_else(|| {
            invalid(
                "--shape-id".into(),
                format!(
                    "no entry has shape_id `{want}`; the file's {} entries include {}",
                    ids.len(),
                    listing(ids.iter().copied())
                ),
            )
        })?,
        None if ids.len() == 1 => 0,
        None => {
            return Err(invalid(
                "--shape-id".into(),
                format!(
                    "the file holds {} entries: choose one with --shape-id (for example {})",
                    ids.len(),
                    listing(ids.iter().copied())
                ),
            ));
        }
    };
    let entry = entries[index];
    let id = ids[index];
    let at = |field: &str| format!("entry `{id}` field `{field}`");
    let class = entry
        .get("semantic class")
        .and_then(|c| c.as_str())
        .ok_or_else(|| invalid(at("semantic class"), "missing or not text".into()))?;
    let category = Category::parse(class).ok_or_else(|| {
        invalid(
            at("semantic class"),
            format!(
                "`{class}` is not a 3D AffordanceNet class (one of: {})",
                Category::ALL.map(Category::benchmark_name).join(", ")
            ),
        )
    })?;
    if let Some(listed) = entry.get("affordance") {
        let names = listed
            .items()
            .ok_or_else(|| invalid(at("affordance"), format!("a {}, not a list", listed.kind())))?;
        for name in names {
            let text = name.as_str().ok_or_else(|| {
                invalid(
                    at("affordance"),
                    format!("holds a {}, not a label name", name.kind()),
                )
            })?;
            text.parse::<Affordance>()
                .map_err(|e| invalid(at("affordance"), e.to_string()))?;
        }
    }
    let (cloud, view_id, element) = if let Some(full) = entry.get("full_shape") {
        if let Some(v) = view {
            return Err(invalid(
                "--view".into(),
                format!("entry `{id}` is a full shape (`full_shape`), it has no view `{v}`"),
            ));
        }
        (full, None, at("full_shape"))
    } else if let Some(partial) = entry.get("partial") {
        let views = partial
            .entries()
            .ok_or_else(|| invalid(at("partial"), format!("a {}, not a dict", partial.kind())))?;
        let names = views
            .iter()
            .map(|(k, _)| {
                k.as_str()
                    .ok_or_else(|| invalid(at("partial"), "a view id that is not text".into()))
            })
            .collect::<Result<Vec<&str>, AssetError>>()?;
        let k = match view {
            Some(want) => names.iter().position(|n| *n == want).ok_or_else(|| {
                invalid(
                    "--view".into(),
                    format!(
                        "entry `{id}` has no view `{want}`; its {} views include {}",
                        names.len(),
                        listing(names.iter().copied())
                    ),
                )
            })?,
            None if names.len() == 1 => 0,
            None => {
                return Err(invalid(
                    "--view".into(),
                    format!(
                        "entry `{id}` has {} partial views: choose one with --view (for \
                         example {})",
                        names.len(),
                        listing(names.iter().copied())
                    ),
                ));
            }
        };
        (
            views[k].1,
            Some(names[k].to_string()),
            format!("entry `{id}` view `{}`", names[k]),
        )
    } else if entry.get("rotate").is_some() {
        return Err(AssetError::unsupported(
            path,
            format!(
                "entry `{id}` holds rotation matrices (`rotate`), not points: a \
                 rotate_*_data.pkl file pairs with full_shape_*_data.pkl, whose entry of the \
                 same shape_id has the labelled points"
            ),
        ));
    } else {
        return Err(invalid(
            format!("entry `{id}`"),
            "no `full_shape` or `partial` cloud".into(),
        ));
    };
    let field = |name: &str| format!("{element} `{name}`");
    let coordinate = cloud
        .get("coordinate")
        .ok_or_else(|| invalid(field("coordinate"), "missing".into()))?
        .to_f32_array()
        .map_err(|m| invalid(field("coordinate"), m))?;
    let n = match coordinate.shape[..] {
        [n, 3] if n > 0 => n,
        _ => {
            return Err(invalid(
                field("coordinate"),
                format!("shape {:?}, not [N, 3] with N > 0", coordinate.shape),
            ));
        }
    };
    if coordinate.values.iter().any(|v| !v.is_finite()) {
        return Err(invalid(field("coordinate"), "holds NaN or infinity".into()));
    }
    let points = coordinate
        .values
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let label = cloud
        .get("label")
        .ok_or_else(|| invalid(field("label"), "missing".into()))?;
    let label_entries = label
        .entries()
        .ok_or_else(|| invalid(field("label"), format!("a {}, not a dict", label.kind())))?;
    let mut labels: Vec<(Affordance, Vec<f32>)> = Vec::new();
    for (key, value) in label_entries {
        let name = key
            .as_str()
            .ok_or_else(|| invalid(field("label"), format!("a {} key", key.kind())))?;
        let what = format!("{element} label `{name}`");
        let affordance: Affordance = name
            .parse()
            .map_err(|e| invalid(what.clone(), format!("{e}")))?;
        let scores = value.to_f32_array().map_err(|m| invalid(what.clone(), m))?;
        if !matches!(scores.shape[..], [m] | [m, 1] if m == n) {
            return Err(invalid(
                what,
                format!(
                    "shape {:?}, not [{n}, 1] or [{n}] (one score per point)",
                    scores.shape
                ),
            ));
        }
        if scores.values.iter().any(|v| !v.is_finite()) {
            return Err(invalid(what, "holds NaN or infinity".into()));
        }
        if labels.iter().any(|(a, _)| *a == affordance) {
            return Err(invalid(what, format!("a second array for `{affordance}`")));
        }
        labels.push((affordance, scores.values));
    }
    labels.sort_by_key(|(a, _)| a.channel());
    Ok(PickledCloud {
        shape_id: id.to_string(),
        view_id,
        category,
        points,
        labels,
    })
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

    fn fixture(name: &str) -> std::path::PathBuf {
        // cargo runs unit tests from the package root; nothing here is compiled into the binary.
        Path::new("tests/fixtures/pkl").join(name)
    }

    /// What tests/python/make_affordancenet_pkl.py writes for synthetic entry `k`, point `i`.
    fn synthetic_point(k: usize, i: usize) -> [f32; 3] {
        let i = i as f32;
        [0.5 * i + k as f32, -0.25 * i, 0.125 * i * i]
    }

    #[test]
    fn numpy_pickles_of_every_protocol_and_both_numpy_spellings_read_alike() {
        for file in [
            "p2_numpy1_f4_column.pkl",
            "p3_numpy1_f8_flat.pkl",
            "p4_numpy2_f4_column.pkl",
            "p4_numpy2_f8_flat_fortran.pkl",
            "p5_numpy1_f4_flat_fortran_nonzero.pkl",
            "p5_numpy2_f8_column.pkl",
        ] {
            let path = fixture(file);
            for (k, id, class) in [
                (0, "synthetic_0", Category::Mug),
                (1, "synthetic_1", Category::TrashCan),
            ] {
                let c = read_pkl_cloud(&path, Some(id), None).unwrap_or_else(|e| panic!("{e}"));
                assert_eq!((c.shape_id.as_str(), c.category), (id, class), "{file}");
                let want: Vec<[f32; 3]> = (0..4).map(|i| synthetic_point(k, i)).collect();
                assert_eq!(c.points, want, "{file}");
                let get = |a: Affordance| {
                    c.labels
                        .iter()
                        .find(|(l, _)| *l == a)
                        .map(|(_, v)| v.clone())
                };
                assert_eq!(
                    get(Affordance::Grasp),
                    Some(vec![0.0, 1.0, 0.0, 1.0]),
                    "{file}"
                );
                assert_eq!(get(Affordance::Contain), Some(vec![0.0, 0.25, 0.5, 0.75]));
                // The benchmark's `displaY` key.
                assert_eq!(get(Affordance::Display), Some(vec![1.0, 0.0, 0.0, 0.0]));
                // `--labels nonzero` wrote only the three labels that score.
                let n = if file.contains("nonzero") { 3 } else { 18 };
                assert_eq!(c.labels.len(), n, "{file}");
                assert!(
                    c.labels.windows(2).all(|w| w[0].0 < w[1].0),
                    "channel order"
                );
            }
        }
    }

    #[test]
    fn entries_and_views_are_chosen_by_id() {
        let full = fixture("p4_numpy2_f4_column.pkl");
        let e = read_pkl_cloud(&full, None, None).unwrap_err().to_string();
        assert!(
            e.contains("p4_numpy2_f4_column.pkl") && e.contains("2 entries"),
            "{e}"
        );
        let e = read_pkl_cloud(&full, Some("synthetic_0"), Some("0")).unwrap_err();
        assert!(e.to_string().contains("full shape"), "{e}");
        let partial = fixture("partial_p4_numpy2.pkl");
        let e = read_pkl_cloud(&partial, Some("synthetic_1"), None).unwrap_err();
        assert!(e.to_string().contains("2 partial views"), "{e}");
        let v = read_pkl_cloud(&partial, Some("synthetic_1"), Some("1")).unwrap();
        assert_eq!(v.view_id.as_deref(), Some("1"));
        let want: Vec<[f32; 3]> = (1..4).map(|i| synthetic_point(1, i)).collect();
        assert_eq!(v.points, want);
    }

    #[test]
    fn our_own_pickles_read_back() {
        let cloud = PointCloud {
            points: vec![[0.1, 0.2, 0.3], [-1.0, 2.5, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 2],
            labels: vec![[0.0; 18], {
                let mut r = [0.0; 18];
                r[Affordance::Stab.channel()] = 0.75;
                r
            }],
        };
        let bytes = encode_full_shape_pkl(&[ShapeRecord {
            shape_id: "s1",
            category: Category::StorageFurniture,
            cloud: &cloud,
        }])
        .unwrap();
        let dir = std::env::temp_dir().join(format!("graspbed-pkl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("own.pkl");
        std::fs::write(&path, &bytes).unwrap();
        let back = read_pkl_cloud(&path, None, None).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(back.category, Category::StorageFurniture);
        assert_eq!(back.points, cloud.points);
        assert_eq!(back.labels.len(), 18);
        assert_eq!(back.labels[Affordance::Stab.channel()].1, vec![0.0, 0.75]);
    }
}
