//! A strict reader of Python pickles (protocols 2 to 5) holding plain data and NumPy arrays:
//! what 3D AffordanceNet's `*_data.pkl` files and other dataset pickles are made of.
//!
//! Use [`unpickle`] on a file's bytes, then walk the result from [`Pickle::root`] with
//! [`Value`]'s accessors (`get`, `items`, `as_str`, [`Value::to_f32_array`]).
//!
//! # Why our own reader
//!
//! No maintained crate keeps what a NumPy array is made of. `serde-pickle` (1.2) turns every
//! global it does not know into an anonymous placeholder: with `keep_restore_state` the
//! arguments of `numpy.dtype('f4', False, True)` are replaced by its `__setstate__` state, so
//! the type code (`f4` or `f8`, `i4`) is lost, and the global's name is gone for an error
//! message. candle's `candle_core::pickle` keeps reduce and build objects, but candle is an
//! optional dependency (the `learned` feature) and reading a dataset must not depend on it.
//! So this module implements the opcodes that CPython's pickler emits for these objects,
//! and nothing else: any other opcode or global is an error naming it and its byte offset,
//! never a guess and never a panic.
//!
//! # What is read
//!
//! - `None`, `bool`, `int` (up to 64 bits), `float`, `str`, `bytes` / `bytearray`, `tuple`,
//!   `list`, `dict`; Python 2's `str` (`BINSTRING`) is read as bytes and accepted where text
//!   is expected when it is UTF-8.
//! - NumPy arrays as NumPy pickles them: `numpy.core.multiarray._reconstruct` (NumPy < 2) or
//!   `numpy._core.multiarray._reconstruct` (NumPy >= 2) of `numpy.ndarray`, then `BUILD` with
//!   the state `(version, shape, dtype, is_fortran, raw_bytes)`; with protocol 5,
//!   `numpy[._]core.numeric._frombuffer(buffer, dtype, shape, order)` over an in-band
//!   `BYTEARRAY8`. Protocol 2 writes the raw bytes as `_codecs.encode(latin1_text,
//!   'latin1')`, which is decoded. Dtypes are `numpy.dtype('f4', False, True)` plus a `BUILD`
//!   whose state carries the byte order; bool, signed and unsigned integers and 32- and
//!   64-bit floats of either byte order are read.
//! - Memo references keep Python's sharing: an object stored once and referenced again
//!   (the one `float32` dtype of every array, a list shared by all records) is one object,
//!   and `BUILD` or `APPENDS` on it is seen through every reference.
//!
//! Nothing is allocated from a length the file claims: strings and bytes borrow the input,
//! and a length past the end of the input is reported as a truncated file.

use std::borrow::Cow;
use std::collections::HashMap;

/// Why a pickle could not be read; `offset` is the byte offset of the opcode at fault.
#[derive(Debug, thiserror::Error)]
pub enum UnpickleError {
    /// The input ends before the pickle does.
    #[error("truncated: the pickle ends at byte {len} inside {what} (opcode at byte {offset})")]
    Truncated {
        /// The opcode being read.
        offset: usize,
        /// What was being read.
        what: String,
        /// The input's length.
        len: usize,
    },
    /// An opcode this reader does not implement.
    #[error("byte {offset}: opcode {name} (0x{code:02x}) is not supported: {why}")]
    UnsupportedOpcode {
        /// Where.
        offset: usize,
        /// The opcode byte.
        code: u8,
        /// Its name in CPython's `pickletools` (`unknown` when it is not an opcode).
        name: &'static str,
        /// What it is for and what to do instead.
        why: &'static str,
    },
    /// A global (a class or function) outside the NumPy array machinery.
    #[error(
        "byte {offset}: global `{module}.{name}` is not supported (only plain Python data and \
         NumPy arrays are read, not other objects)"
    )]
    UnsupportedGlobal {
        /// Where.
        offset: usize,
        /// The module.
        module: String,
        /// The name.
        name: String,
    },
    /// The opcodes are known but do not make sense together (wrong argument types, an
    /// unknown memo key, a stack underflow, an inconsistent array).
    #[error("byte {offset}: {opcode}: {message}")]
    Malformed {
        /// Where.
        offset: usize,
        /// The opcode's name.
        opcode: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// The index of an object in a [`Pickle`].
type Id = usize;

/// The callables a pickle may name (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Callable {
    Reconstruct,
    Ndarray,
    Dtype,
    FromBuffer,
    CodecsEncode,
    Bytes,
}

/// A NumPy dtype of a plain number type.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dtype {
    /// NumPy's kind character: `f`, `i`, `u` or `b`.
    kind: u8,
    /// Bytes per element.
    size: usize,
    big_endian: bool,
}

/// An n-dimensional NumPy array: its shape, element type, memory order and raw bytes (the
/// id of a bytes object).
#[derive(Clone, Debug)]
struct Array {
    shape: Vec<usize>,
    dtype: Dtype,
    fortran: bool,
    data: Id,
}

#[derive(Clone, Debug)]
enum Obj<'a> {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Cow<'a, str>),
    Bytes(Cow<'a, [u8]>),
    Tuple(Vec<Id>),
    List(Vec<Id>),
    Dict(Vec<(Id, Id)>),
    Global(Callable),
    Dtype(Dtype),
    /// `_reconstruct(ndarray, (0,), b'b')`, waiting for its `BUILD`.
    EmptyArray,
    Array(Array),
}

impl Obj<'_> {
    /// The Python type, for messages.
    fn kind(&self) -> &'static str {
        match self {
            Obj::None => "None",
            Obj::Bool(_) => "bool",
            Obj::Int(_) => "int",
            Obj::Float(_) => "float",
            Obj::Str(_) => "str",
            Obj::Bytes(_) => "bytes",
            Obj::Tuple(_) => "tuple",
            Obj::List(_) => "list",
            Obj::Dict(_) => "dict",
            Obj::Global(_) => "a class or function",
            Obj::Dtype(_) => "numpy.dtype",
            Obj::EmptyArray | Obj::Array(_) => "numpy.ndarray",
        }
    }
}

/// An unpickled object graph; [`Pickle::root`] is what `pickle.load` would return.
#[derive(Debug)]
pub struct Pickle<'a> {
    objects: Vec<Obj<'a>>,
    root: Id,
}

impl<'a> Pickle<'a> {
    /// The unpickled object.
    pub fn root(&self) -> Value<'_, 'a> {
        Value {
            pickle: self,
            id: self.root,
        }
    }
}

/// One object of a [`Pickle`], to read it by its Python type.
#[derive(Clone, Copy)]
pub struct Value<'p, 'a> {
    pickle: &'p Pickle<'a>,
    id: Id,
}

/// A NumPy array converted to `f32`, in C (row-major) order.
#[derive(Clone, Debug, PartialEq)]
pub struct F32Array {
    /// The array's shape.
    pub shape: Vec<usize>,
    /// Its values, row-major.
    pub values: Vec<f32>,
}

impl<'p, 'a> Value<'p, 'a> {
    fn obj(&self) -> &'p Obj<'a> {
        &self.pickle.objects[self.id]
    }

    fn at(&self, id: Id) -> Value<'p, 'a> {
        Value {
            pickle: self.pickle,
            id,
        }
    }

    /// The Python type's name (`dict`, `str`, `numpy.ndarray`, ...), for messages.
    pub fn kind(&self) -> &'static str {
        self.obj().kind()
    }

    /// The text of a `str` (or of a UTF-8 Python 2 `str`).
    pub fn as_str(&self) -> Option<&'p str> {
        match self.obj() {
            Obj::Str(s) => Some(s),
            Obj::Bytes(b) => std::str::from_utf8(b).ok(),
            _ => None,
        }
    }

    /// The value of a Python `int`, `float` or `bool` as a float.
    pub fn as_f64(&self) -> Option<f64> {
        match *self.obj() {
            Obj::Int(n) => Some(n as f64),
            Obj::Float(x) => Some(x),
            Obj::Bool(b) => Some(b as u8 as f64),
            _ => None,
        }
    }

    /// The items of a `list` or `tuple`.
    pub fn items(&self) -> Option<Vec<Value<'p, 'a>>> {
        match self.obj() {
            Obj::List(v) | Obj::Tuple(v) => Some(v.iter().map(|&id| self.at(id)).collect()),
            _ => None,
        }
    }

    /// The `(key, value)` pairs of a `dict`, in insertion order (a key given twice keeps
    /// its last value, as in Python).
    pub fn entries(&self) -> Option<Vec<(Value<'p, 'a>, Value<'p, 'a>)>> {
        let Obj::Dict(pairs) = self.obj() else {
            return None;
        };
        let mut out: Vec<(Value, Value)> = Vec::with_capacity(pairs.len());
        for &(k, v) in pairs {
            let (k, v) = (self.at(k), self.at(v));
            match out
                .iter_mut()
                .find(|(old, _)| k.as_str().is_some() && old.as_str() == k.as_str())
            {
                Some(slot) => slot.1 = v,
                None => out.push((k, v)),
            }
        }
        Some(out)
    }

    /// The value of a `dict` under the text key `key` (`None` when this is not a dict or
    /// the key is absent).
    pub fn get(&self, key: &str) -> Option<Value<'p, 'a>> {
        let Obj::Dict(pairs) = self.obj() else {
            return None;
        };
        pairs
            .iter()
            .rev()
            .find(|&&(k, _)| self.at(k).as_str() == Some(key))
            .map(|&(_, v)| self.at(v))
    }

    /// Whether this is a NumPy array.
    pub fn is_array(&self) -> bool {
        matches!(self.obj(), Obj::Array(_))
    }

    /// A NumPy array's values as `f32`, in C order (Fortran-ordered arrays are reordered).
    /// Errors name what is wrong: not an array, an element type that is not a number, raw
    /// bytes that do not fill the shape.
    pub fn to_f32_array(&self) -> Result<F32Array, String> {
        let array = match self.obj() {
            Obj::Array(a) => a,
            Obj::EmptyArray => return Err("a numpy.ndarray that was never built".into()),
            other => return Err(format!("{} where a numpy array was expected", other.kind())),
        };
        let Obj::Bytes(raw) = &self.pickle.objects[array.data] else {
            return Err("the array's data is not raw bytes".into());
        };
        let count = element_count(&array.shape)
            .ok_or_else(|| format!("array shape {:?} overflows", array.shape))?;
        let d = array.dtype;
        if count.checked_mul(d.size) != Some(raw.len()) {
            return Err(format!(
                "array shape {:?} of {}-byte elements needs {} bytes, the pickle holds {}",
                array.shape,
                d.size,
                count.saturating_mul(d.size),
                raw.len()
            ));
        }
        let convert = |b: &[u8]| -> f32 {
            let mut bytes = [0u8; 8];
            bytes[..b.len()].copy_from_slice(b);
            if d.big_endian {
                bytes[..b.len()].reverse();
            }
            let le = u64::from_le_bytes(bytes);
            match (d.kind, d.size) {
                (b'f', 4) => f32::from_bits(le as u32),
                (b'f', 8) => f64::from_bits(le) as f32,
                (b'b', _) | (b'u', _) => le as f32,
                // Sign-extend from `size` bytes.
                (b'i', n) => {
                    let shift = 64 - 8 * n as u32;
                    (((le << shift) as i64) >> shift) as f32
                }
                _ => f32::NAN,
            }
        };
        let stored: Vec<f32> = raw.chunks_exact(d.size).map(convert).collect();
        let values = if array.fortran && array.shape.len() > 1 {
            // Fortran order is C order of the reversed shape: visit in C order and look
            // each element up at its Fortran offset.
            let shape = &array.shape;
            let mut index = vec![0usize; shape.len()];
            let mut out = Vec::with_capacity(count);
            for _ in 0..count {
                let mut offset = 0;
                let mut stride = 1;
                for (i, n) in index.iter().zip(shape) {
                    offset += i * stride;
                    stride *= n;
                }
                out.push(stored[offset]);
                for k in (0..shape.len()).rev() {
                    index[k] += 1;
                    if index[k] < shape[k] {
                        break;
                    }
                    index[k] = 0;
                }
            }
            out
        } else {
            stored
        };
        Ok(F32Array {
            shape: array.shape.clone(),
            values,
        })
    }
}

fn element_count(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |a, &n| a.checked_mul(n))
}

/// Pickle opcodes (names as in CPython's `pickletools`).
mod op {
    pub const MARK: u8 = b'(';
    pub const STOP: u8 = b'.';
    pub const POP: u8 = b'0';
    pub const POP_MARK: u8 = b'1';
    pub const DUP: u8 = b'2';
    pub const BININT: u8 = b'J';
    pub const BININT1: u8 = b'K';
    pub const BININT2: u8 = b'M';
    pub const NONE: u8 = b'N';
    pub const REDUCE: u8 = b'R';
    pub const BINSTRING: u8 = b'T';
    pub const SHORT_BINSTRING: u8 = b'U';
    pub const BINUNICODE: u8 = b'X';
    pub const APPEND: u8 = b'a';
    pub const BUILD: u8 = b'b';
    pub const GLOBAL: u8 = b'c';
    pub const DICT: u8 = b'd';
    pub const EMPTY_DICT: u8 = b'}';
    pub const APPENDS: u8 = b'e';
    pub const BINGET: u8 = b'h';
    pub const LONG_BINGET: u8 = b'j';
    pub const LIST: u8 = b'l';
    pub const EMPTY_LIST: u8 = b']';
    pub const BINPUT: u8 = b'q';
    pub const LONG_BINPUT: u8 = b'r';
    pub const SETITEM: u8 = b's';
    pub const TUPLE: u8 = b't';
    pub const EMPTY_TUPLE: u8 = b')';
    pub const SETITEMS: u8 = b'u';
    pub const BINFLOAT: u8 = b'G';
    pub const PROTO: u8 = 0x80;
    pub const TUPLE1: u8 = 0x85;
    pub const TUPLE2: u8 = 0x86;
    pub const TUPLE3: u8 = 0x87;
    pub const NEWTRUE: u8 = 0x88;
    pub const NEWFALSE: u8 = 0x89;
    pub const LONG1: u8 = 0x8a;
    pub const LONG4: u8 = 0x8b;
    pub const BINBYTES: u8 = b'B';
    pub const SHORT_BINBYTES: u8 = b'C';
    pub const SHORT_BINUNICODE: u8 = 0x8c;
    pub const BINUNICODE8: u8 = 0x8d;
    pub const BINBYTES8: u8 = 0x8e;
    pub const STACK_GLOBAL: u8 = 0x93;
    pub const MEMOIZE: u8 = 0x94;
    pub const FRAME: u8 = 0x95;
    pub const BYTEARRAY8: u8 = 0x96;
}

/// The `pickletools` name of an opcode byte, and why an unsupported one is refused (empty
/// for the opcodes this reader executes).
fn describe(code: u8) -> (&'static str, &'static str) {
    const TEXT: &str = "a protocol 0/1 text opcode; save the file with protocol 2 or later";
    const OBJECT: &str = "it builds an instance of a Python class, which only Python can do";
    match code {
        b'F' => ("FLOAT", TEXT),
        b'I' => ("INT", TEXT),
        b'L' => ("LONG", TEXT),
        b'S' => ("STRING", TEXT),
        b'V' => ("UNICODE", TEXT),
        b'p' => ("PUT", TEXT),
        b'g' => ("GET", TEXT),
        b'P' | b'Q' => ("PERSID", "persistent ids refer to objects outside the file"),
        b'i' => ("INST", OBJECT),
        b'o' => ("OBJ", OBJECT),
        0x81 => ("NEWOBJ", OBJECT),
        0x92 => ("NEWOBJ_EX", OBJECT),
        0x82..=0x84 => (
            "EXT",
            "extension codes refer to a registry outside the file",
        ),
        0x8f => (
            "EMPTY_SET",
            "sets are not part of the data this reader takes",
        ),
        0x90 => (
            "ADDITEMS",
            "sets are not part of the data this reader takes",
        ),
        0x91 => (
            "FROZENSET",
            "sets are not part of the data this reader takes",
        ),
        0x97 | 0x98 => (
            if code == 0x97 {
                "NEXT_BUFFER"
            } else {
                "READONLY_BUFFER"
            },
            "an out-of-band buffer is not in the file; pickle.dump without buffer_callback",
        ),
        op::MARK => ("MARK", ""),
        op::STOP => ("STOP", ""),
        op::POP => ("POP", ""),
        op::POP_MARK => ("POP_MARK", ""),
        op::DUP => ("DUP", ""),
        op::BININT => ("BININT", ""),
        op::BININT1 => ("BININT1", ""),
        op::BININT2 => ("BININT2", ""),
        op::NONE => ("NONE", ""),
        op::REDUCE => ("REDUCE", ""),
        op::BINSTRING => ("BINSTRING", ""),
        op::SHORT_BINSTRING => ("SHORT_BINSTRING", ""),
        op::BINUNICODE => ("BINUNICODE", ""),
        op::APPEND => ("APPEND", ""),
        op::BUILD => ("BUILD", ""),
        op::GLOBAL => ("GLOBAL", ""),
        op::DICT => ("DICT", ""),
        op::EMPTY_DICT => ("EMPTY_DICT", ""),
        op::APPENDS => ("APPENDS", ""),
        op::BINGET => ("BINGET", ""),
        op::LONG_BINGET => ("LONG_BINGET", ""),
        op::LIST => ("LIST", ""),
        op::EMPTY_LIST => ("EMPTY_LIST", ""),
        op::BINPUT => ("BINPUT", ""),
        op::LONG_BINPUT => ("LONG_BINPUT", ""),
        op::SETITEM => ("SETITEM", ""),
        op::TUPLE => ("TUPLE", ""),
        op::EMPTY_TUPLE => ("EMPTY_TUPLE", ""),
        op::SETITEMS => ("SETITEMS", ""),
        op::BINFLOAT => ("BINFLOAT", ""),
        op::PROTO => ("PROTO", ""),
        op::TUPLE1 => ("TUPLE1", ""),
        op::TUPLE2 => ("TUPLE2", ""),
        op::TUPLE3 => ("TUPLE3", ""),
        op::NEWTRUE => ("NEWTRUE", ""),
        op::NEWFALSE => ("NEWFALSE", ""),
        op::LONG1 => ("LONG1", ""),
        op::LONG4 => ("LONG4", ""),
        op::BINBYTES => ("BINBYTES", ""),
        op::SHORT_BINBYTES => ("SHORT_BINBYTES", ""),
        op::SHORT_BINUNICODE => ("SHORT_BINUNICODE", ""),
        op::BINUNICODE8 => ("BINUNICODE8", ""),
        op::BINBYTES8 => ("BINBYTES8", ""),
        op::STACK_GLOBAL => ("STACK_GLOBAL", ""),
        op::MEMOIZE => ("MEMOIZE", ""),
        op::FRAME => ("FRAME", ""),
        op::BYTEARRAY8 => ("BYTEARRAY8", ""),
        _ => ("unknown", "not a pickle opcode (is this a pickle?)"),
    }
}

/// Reads a pickle (protocols 2 to 5; see the module docs for what it may contain).
pub fn unpickle(input: &[u8]) -> Result<Pickle<'_>, UnpickleError> {
    Machine {
        input,
        pos: 0,
        start: 0,
        opcode: "",
        objects: Vec::new(),
        stack: Vec::new(),
        marks: Vec::new(),
        memo: HashMap::new(),
    }
    .run()
}

/// The unpickling machine: CPython's, restricted to data.
struct Machine<'a> {
    input: &'a [u8],
    pos: usize,
    /// Offset and name of the opcode being executed, for errors.
    start: usize,
    opcode: &'static str,
    objects: Vec<Obj<'a>>,
    stack: Vec<Id>,
    /// Stack heights at each MARK.
    marks: Vec<usize>,
    memo: HashMap<u64, Id>,
}

impl<'a> Machine<'a> {
    fn run(mut self) -> Result<Pickle<'a>, UnpickleError> {
        loop {
            self.start = self.pos;
            let code = self.bytes(1, "an opcode")?[0];
            self.opcode = describe(code).0;
            match code {
                op::PROTO => {
                    let v = self.bytes(1, "the protocol number")?[0];
                    if v > 5 {
                        return Err(self.malformed(format!(
                            "protocol {v} is newer than 5, the highest this reader knows"
                        )));
                    }
                }
                op::FRAME => {
                    let n = self.uint(8, "the frame length")?;
                    // Frames only group opcodes; their length is checked, not needed.
                    if n > (self.input.len() - self.pos) as u64 {
                        return Err(self.truncated(format!("a frame of {n} bytes")));
                    }
                }
                op::STOP => {
                    let root = self.pop()?;
                    return Ok(Pickle {
                        objects: self.objects,
                        root,
                    });
                }
                op::MARK => self.marks.push(self.stack.len()),
                op::POP => {
                    if self.marks.last() == Some(&self.stack.len()) {
                        self.marks.pop();
                    } else {
                        self.pop()?;
                    }
                }
                op::POP_MARK => {
                    self.pop_mark()?;
                }
                op::DUP => {
                    let top = self.top()?;
                    self.stack.push(top);
                }
                op::BINPUT | op::LONG_BINPUT | op::MEMOIZE => {
                    let key = match code {
                        op::BINPUT => self.uint(1, "a memo key")?,
                        op::LONG_BINPUT => self.uint(4, "a memo key")?,
                        _ => self.memo.len() as u64,
                    };
                    let top = self.top()?;
                    self.memo.insert(key, top);
                }
                op::BINGET | op::LONG_BINGET => {
                    let key = self.uint(if code == op::BINGET { 1 } else { 4 }, "a memo key")?;
                    let id = *self
                        .memo
                        .get(&key)
                        .ok_or_else(|| self.malformed(format!("memo key {key} was never put")))?;
                    self.stack.push(id);
                }
                op::NONE => self.push(Obj::None),
                op::NEWTRUE => self.push(Obj::Bool(true)),
                op::NEWFALSE => self.push(Obj::Bool(false)),
                op::BININT => {
                    let b = self.bytes(4, "an int")?;
                    let v = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                    self.push(Obj::Int(v as i64));
                }
                op::BININT1 => {
                    let v = self.uint(1, "an int")?;
                    self.push(Obj::Int(v as i64));
                }
                op::BININT2 => {
                    let v = self.uint(2, "an int")?;
                    self.push(Obj::Int(v as i64));
                }
                op::LONG1 | op::LONG4 => {
                    let n = self.uint(if code == op::LONG1 { 1 } else { 4 }, "a length")?;
                    let b = self.bytes_u64(n, "a long int")?;
                    if b.len() > 8 {
                        return Err(self.malformed(format!(
                            "an integer of {} bytes is beyond 64 bits",
                            b.len()
                        )));
                    }
                    // Two's complement, little-endian, sign-extended.
                    let fill = if b.last().is_some_and(|&x| x & 0x80 != 0) {
                        0xff
                    } else {
                        0
                    };
                    let mut full = [fill; 8];
                    full[..b.len()].copy_from_slice(b);
                    self.push(Obj::Int(i64::from_le_bytes(full)));
                }
                op::BINFLOAT => {
                    let b = self.bytes(8, "a float")?;
                    let v = f64::from_be_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                    self.push(Obj::Float(v));
                }
                op::SHORT_BINUNICODE | op::BINUNICODE | op::BINUNICODE8 => {
                    let width = match code {
                        op::SHORT_BINUNICODE => 1,
                        op::BINUNICODE => 4,
                        _ => 8,
                    };
                    let n = self.uint(width, "a string length")?;
                    let b = self.bytes_u64(n, "a string")?;
                    let s = std::str::from_utf8(b)
                        .map_err(|e| self.malformed(format!("the string is not UTF-8: {e}")))?;
                    self.push(Obj::Str(Cow::Borrowed(s)));
                }
                op::SHORT_BINBYTES
                | op::BINBYTES
                | op::BINBYTES8
                | op::BYTEARRAY8
                | op::SHORT_BINSTRING
                | op::BINSTRING => {
                    let width = match code {
                        op::SHORT_BINBYTES | op::SHORT_BINSTRING => 1,
                        op::BINBYTES | op::BINSTRING => 4,
                        _ => 8,
                    };
                    let n = self.uint(width, "a bytes length")?;
                    let b = self.bytes_u64(n, "bytes")?;
                    self.push(Obj::Bytes(Cow::Borrowed(b)));
                }
                op::EMPTY_TUPLE => self.push(Obj::Tuple(Vec::new())),
                op::TUPLE1 | op::TUPLE2 | op::TUPLE3 => {
                    let n = (code - op::TUPLE1 + 1) as usize;
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push(Obj::Tuple(items));
                }
                op::TUPLE => {
                    let items = self.pop_mark()?;
                    self.push(Obj::Tuple(items));
                }
                op::EMPTY_LIST => self.push(Obj::List(Vec::new())),
                op::LIST => {
                    let items = self.pop_mark()?;
                    self.push(Obj::List(items));
                }
                op::APPEND | op::APPENDS => {
                    let items = if code == op::APPEND {
                        vec![self.pop()?]
                    } else {
                        self.pop_mark()?
                    };
                    let target = self.top()?;
                    match &mut self.objects[target] {
                        Obj::List(list) => list.extend(items),
                        other => {
                            let kind = other.kind();
                            return Err(self.malformed(format!("appending to a {kind}")));
                        }
                    }
                }
                op::EMPTY_DICT => self.push(Obj::Dict(Vec::new())),
                op::DICT | op::SETITEM | op::SETITEMS => {
                    let items = match code {
                        op::SETITEM => {
                            let v = self.pop()?;
                            let k = self.pop()?;
                            vec![k, v]
                        }
                        _ => self.pop_mark()?,
                    };
                    if items.len() % 2 != 0 {
                        return Err(self.malformed("a key without a value".into()));
                    }
                    let pairs = items.chunks_exact(2).map(|kv| (kv[0], kv[1]));
                    if code == op::DICT {
                        let dict = Obj::Dict(pairs.collect());
                        self.push(dict);
                    } else {
                        let target = self.top()?;
                        match &mut self.objects[target] {
                            Obj::Dict(dict) => dict.extend(pairs),
                            other => {
                                let kind = other.kind();
                                return Err(self.malformed(format!("setting items of a {kind}")));
                            }
                        }
                    }
                }
                op::GLOBAL => {
                    let module = self.line("a module name")?;
                    let name = self.line("a global name")?;
                    self.global(module, name)?;
                }
                op::STACK_GLOBAL => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    let text = |m: &Self, id: Id| match &m.objects[id] {
                        Obj::Str(s) => Ok(s.to_string()),
                        other => Err(m.malformed(format!("a {} as a global's name", other.kind()))),
                    };
                    let (module, name) = (text(&self, module)?, text(&self, name)?);
                    self.global(&module, &name)?;
                }
                op::REDUCE => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let made = self.reduce(callable, args)?;
                    self.push(made);
                }
                op::BUILD => {
                    let state = self.pop()?;
                    let target = self.top()?;
                    self.build(target, state)?;
                }
                other => {
                    let (name, why) = describe(other);
                    return Err(UnpickleError::UnsupportedOpcode {
                        offset: self.start,
                        code: other,
                        name,
                        why,
                    });
                }
            }
        }
    }

    fn truncated(&self, what: String) -> UnpickleError {
        UnpickleError::Truncated {
            offset: self.start,
            what,
            len: self.input.len(),
        }
    }

    fn malformed(&self, message: String) -> UnpickleError {
        UnpickleError::Malformed {
            offset: self.start,
            opcode: self.opcode,
            message,
        }
    }

    /// The next `n` bytes of the input.
    fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8], UnpickleError> {
        let input = self.input;
        match self.pos.checked_add(n) {
            Some(end) if end <= input.len() => {
                self.pos = end;
                Ok(&input[end - n..end])
            }
            _ => Err(self.truncated(format!("{what} of {n} bytes"))),
        }
    }

    /// The next `n` bytes for a length the file claims: checked against what is left
    /// before anything is taken, so an absurd length is a truncation, not an allocation.
    fn bytes_u64(&mut self, n: u64, what: &str) -> Result<&'a [u8], UnpickleError> {
        match usize::try_from(n) {
            Ok(n) => self.bytes(n, what),
            Err(_) => Err(self.truncated(format!("{what} of {n} bytes"))),
        }
    }

    /// A little-endian unsigned integer of `width` bytes.
    fn uint(&mut self, width: usize, what: &str) -> Result<u64, UnpickleError> {
        let b = self.bytes(width, what)?;
        let mut full = [0u8; 8];
        full[..width].copy_from_slice(b);
        Ok(u64::from_le_bytes(full))
    }

    /// A newline-terminated line (GLOBAL's module and name).
    fn line(&mut self, what: &str) -> Result<&'a str, UnpickleError> {
        let rest = &self.input[self.pos..];
        let Some(n) = rest.iter().position(|&b| b == b'\n') else {
            return Err(self.truncated(what.to_string()));
        };
        let text = std::str::from_utf8(&rest[..n])
            .map_err(|_| self.malformed(format!("{what} that is not UTF-8")))?;
        self.pos += n + 1;
        Ok(text)
    }

    fn push(&mut self, obj: Obj<'a>) {
        self.objects.push(obj);
        self.stack.push(self.objects.len() - 1);
    }

    fn floor(&self) -> usize {
        self.marks.last().copied().unwrap_or(0)
    }

    fn pop(&mut self) -> Result<Id, UnpickleError> {
        if self.stack.len() > self.floor() {
            Ok(self.stack.pop().unwrap_or_default())
        } else {
            Err(self.malformed("the stack is empty".into()))
        }
    }

    fn top(&self) -> Result<Id, UnpickleError> {
        if self.stack.len() > self.floor() {
            Ok(self.stack[self.stack.len() - 1])
        } else {
            Err(self.malformed("the stack is empty".into()))
        }
    }

    /// Everything above the last MARK, which is removed.
    fn pop_mark(&mut self) -> Result<Vec<Id>, UnpickleError> {
        let mark = self
            .marks
            .pop()
            .ok_or_else(|| self.malformed("no MARK to pop to".into()))?;
        Ok(self.stack.split_off(mark))
    }

    fn global(&mut self, module: &str, name: &str) -> Result<(), UnpickleError> {
        let callable = match (module, name) {
            ("numpy.core.multiarray" | "numpy._core.multiarray", "_reconstruct") => {
                Callable::Reconstruct
            }
            ("numpy", "ndarray") => Callable::Ndarray,
            ("numpy", "dtype") => Callable::Dtype,
            ("numpy.core.numeric" | "numpy._core.numeric", "_frombuffer") => Callable::FromBuffer,
            ("_codecs", "encode") => Callable::CodecsEncode,
            ("__builtin__" | "builtins", "bytes") => Callable::Bytes,
            _ => {
                return Err(UnpickleError::UnsupportedGlobal {
                    offset: self.start,
                    module: module.to_string(),
                    name: name.to_string(),
                });
            }
        };
        self.push(Obj::Global(callable));
        Ok(())
    }

    fn tuple(&self, id: Id, what: &str) -> Result<Vec<Id>, UnpickleError> {
        match &self.objects[id] {
            Obj::Tuple(items) => Ok(items.clone()),
            other => Err(self.malformed(format!("{what}: a {} instead of a tuple", other.kind()))),
        }
    }

    fn text(&self, id: Id, what: &str) -> Result<&str, UnpickleError> {
        match &self.objects[id] {
            Obj::Str(s) => Ok(s),
            Obj::Bytes(b) => std::str::from_utf8(b)
                .map_err(|_| self.malformed(format!("{what}: bytes that are not text"))),
            other => Err(self.malformed(format!("{what}: a {} instead of text", other.kind()))),
        }
    }

    /// A shape tuple of non-negative ints.
    fn shape(&self, id: Id) -> Result<Vec<usize>, UnpickleError> {
        self.tuple(id, "the array shape")?
            .into_iter()
            .map(|d| match self.objects[d] {
                Obj::Int(n) if n >= 0 => Ok(n as usize),
                ref other => Err(self.malformed(format!(
                    "the array shape holds {} instead of a size",
                    match other {
                        Obj::Int(n) => n.to_string(),
                        o => o.kind().to_string(),
                    }
                ))),
            })
            .collect()
    }

    fn dtype(&self, id: Id) -> Result<Dtype, UnpickleError> {
        match self.objects[id] {
            Obj::Dtype(d) => Ok(d),
            ref other => Err(self.malformed(format!(
                "the array's dtype is a {} instead of a numpy.dtype",
                other.kind()
            ))),
        }
    }

    fn bytes_obj(&self, id: Id, what: &str) -> Result<Id, UnpickleError> {
        match &self.objects[id] {
            Obj::Bytes(_) => Ok(id),
            Obj::List(_) => Err(self.malformed(format!(
                "{what}: a list of Python objects (an object array, dtype=object), not raw numbers"
            ))),
            other => Err(self.malformed(format!("{what}: a {} instead of bytes", other.kind()))),
        }
    }

    fn reduce(&mut self, callable: Id, args: Id) -> Result<Obj<'a>, UnpickleError> {
        let args = self.tuple(args, "the arguments")?;
        let Obj::Global(f) = self.objects[callable] else {
            let kind = self.objects[callable].kind();
            return Err(self.malformed(format!("calling a {kind}")));
        };
        let want = |m: &Self, n: usize, form: &str| {
            if args.len() == n {
                Ok(())
            } else {
                Err(m.malformed(format!(
                    "{form} takes {n} arguments, the pickle gives {}",
                    args.len()
                )))
            }
        };
        match f {
            Callable::Reconstruct => {
                want(self, 3, "_reconstruct(ndarray, shape, typecode)")?;
                if !matches!(self.objects[args[0]], Obj::Global(Callable::Ndarray)) {
                    return Err(
                        self.malformed("_reconstruct of something other than numpy.ndarray".into())
                    );
                }
                Ok(Obj::EmptyArray)
            }
            Callable::Dtype => {
                if args.is_empty() {
                    return Err(self.malformed("numpy.dtype() without a type".into()));
                }
                let code = self.text(args[0], "the dtype")?;
                let mut chars = code.chars();
                let kind = chars.next().unwrap_or(' ');
                let size: usize = chars.as_str().parse().unwrap_or(0);
                let supported = match kind {
                    'f' => matches!(size, 4 | 8),
                    'i' | 'u' => matches!(size, 1 | 2 | 4 | 8),
                    'b' => size == 1,
                    _ => false,
                };
                if !supported {
                    return Err(self.malformed(format!(
                        "dtype `{code}` is not supported (bool, integers, float32, float64)"
                    )));
                }
                Ok(Obj::Dtype(Dtype {
                    kind: kind as u8,
                    size,
                    big_endian: false,
                }))
            }
            Callable::FromBuffer => {
                want(self, 4, "_frombuffer(buffer, dtype, shape, order)")?;
                let data = self.bytes_obj(args[0], "the array's buffer")?;
                let dtype = self.dtype(args[1])?;
                let shape = self.shape(args[2])?;
                let order = self.text(args[3], "the array's order")?;
                let fortran = match order {
                    "C" => false,
                    "F" => true,
                    other => {
                        return Err(self.malformed(format!("array order `{other}` (C or F)")));
                    }
                };
                Ok(Obj::Array(Array {
                    shape,
                    dtype,
                    fortran,
                    data,
                }))
            }
            Callable::CodecsEncode => {
                want(self, 2, "_codecs.encode(text, encoding)")?;
                let encoding = self.text(args[1], "the encoding")?;
                if !matches!(encoding, "latin1" | "latin-1" | "iso-8859-1") {
                    return Err(self.malformed(format!(
                        "_codecs.encode to `{encoding}` (only latin1, as pickle writes bytes)"
                    )));
                }
                let text = self.text(args[0], "the encoded text")?;
                let bytes = text
                    .chars()
                    .map(|c| u8::try_from(c as u32))
                    .collect::<Result<Vec<u8>, _>>()
                    .map_err(|_| {
                        self.malformed("latin1 text with a character past U+00FF".into())
                    })?;
                Ok(Obj::Bytes(Cow::Owned(bytes)))
            }
            Callable::Bytes => {
                want(self, 0, "bytes()")?;
                Ok(Obj::Bytes(Cow::Borrowed(&[])))
            }
            Callable::Ndarray => Err(self.malformed(
                "numpy.ndarray called directly (arrays are pickled through _reconstruct)".into(),
            )),
        }
    }

    fn build(&mut self, target: Id, state: Id) -> Result<(), UnpickleError> {
        match self.objects[target] {
            Obj::EmptyArray => {
                let mut s = self.tuple(state, "the array state")?;
                // (version, shape, dtype, is_fortran, data); NumPy also reads it without
                // the version.
                if s.len() == 5 {
                    s.remove(0);
                }
                if s.len() != 4 {
                    return Err(self.malformed(format!(
                        "the array state has {} items, not (version, shape, dtype, fortran, data)",
                        s.len()
                    )));
                }
                let shape = self.shape(s[0])?;
                let dtype = self.dtype(s[1])?;
                let fortran = match self.objects[s[2]] {
                    Obj::Bool(b) => b,
                    Obj::Int(n) => n != 0,
                    ref other => {
                        return Err(self
                            .malformed(format!("the array's Fortran flag is a {}", other.kind())));
                    }
                };
                let data = self.bytes_obj(s[3], "the array's data")?;
                self.objects[target] = Obj::Array(Array {
                    shape,
                    dtype,
                    fortran,
                    data,
                });
                Ok(())
            }
            Obj::Dtype(d) => {
                // (version, byte order, subarray, names, fields, elsize, alignment, flags
                // [, metadata]).
                let s = self.tuple(state, "the dtype state")?;
                if s.len() < 5 {
                    return Err(self.malformed(format!(
                        "the dtype state has {} items, fewer than NumPy writes",
                        s.len()
                    )));
                }
                let order = self.text(s[1], "the dtype's byte order")?;
                let big_endian = match order {
                    "<" | "|" | "=" => false,
                    ">" => true,
                    other => return Err(self.malformed(format!("byte order `{other}`"))),
                };
                if s[2..5]
                    .iter()
                    .any(|&x| !matches!(self.objects[x], Obj::None))
                {
                    return Err(self.malformed(
                        "a structured or sub-array dtype (only plain numbers are read)".into(),
                    ));
                }
                self.objects[target] = Obj::Dtype(Dtype { big_endian, ..d });
                Ok(())
            }
            ref other => Err(self.malformed(format!(
                "setting the state of a {} (only numpy arrays and dtypes are built)",
                other.kind()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps([1, a, d, a, d], protocol=2)` with `a = 'a'`, `d = {'k': b'\x00'}`, as
    /// CPython writes it.
    const SMALL: &[u8] = b"\x80\x02]q\x00(K\x01X\x01\x00\x00\x00aq\x01}q\x02X\x01\x00\x00\x00kq\x03c_codecs\nencode\nq\x04X\x01\x00\x00\x00\x00q\x05X\x06\x00\x00\x00latin1q\x06\x86q\x07Rq\x08sh\x01h\x02e.";

    #[test]
    fn plain_data_and_shared_references() {
        let p = unpickle(SMALL).unwrap();
        let items = p.root().items().unwrap();
        assert_eq!(items.len(), 5);
        assert!(matches!(items[0].obj(), Obj::Int(1)));
        assert_eq!(items[1].as_str(), Some("a"));
        let d = items[2].get("k").unwrap();
        assert!(matches!(d.obj(), Obj::Bytes(b) if b.as_ref() == [0u8]));
        // `h\x01` and `h\x02`: the same objects again, by reference.
        assert_eq!(items[3].id, items[1].id);
        assert_eq!(items[4].id, items[2].id);
    }

    #[test]
    fn python_2_strings_read_as_text_when_utf8() {
        // `pickle.dumps('abc', protocol=2)` under Python 2: SHORT_BINSTRING.
        let p = unpickle(b"\x80\x02U\x03abcq\x00.").unwrap();
        assert_eq!(p.root().as_str(), Some("abc"));
        assert_eq!(p.root().kind(), "bytes");
    }

    #[test]
    fn every_truncation_is_an_error_never_a_panic() {
        for n in 0..SMALL.len() {
            let e = unpickle(&SMALL[..n]).unwrap_err();
            assert!(e.to_string().contains("truncated"), "{n}: {e}");
        }
    }

    #[test]
    fn every_corrupted_byte_is_an_answer_never_a_panic() {
        let array = std::fs::read(
            // cargo runs unit tests from the package root.
            "tests/fixtures/pkl/p2_numpy1_f4_column.pkl",
        )
        .unwrap();
        for input in [SMALL, &array[..]] {
            for i in 0..input.len() {
                for b in [
                    0x00,
                    0x01,
                    0x7f,
                    0x80,
                    0xff,
                    b'(',
                    b'R',
                    b'b',
                    input[i] ^ 0x20,
                ] {
                    let mut bad = input.to_vec();
                    bad[i] = b;
                    if let Ok(p) = unpickle(&bad) {
                        // Walk what came out, arrays included.
                        let mut todo = vec![p.root()];
                        let mut seen = 0;
                        while let Some(v) = todo.pop()
                            && seen < 10_000
                        {
                            seen += 1;
                            let _ = (v.as_str(), v.as_f64(), v.to_f32_array());
                            todo.extend(v.items().unwrap_or_default());
                            for (k, x) in v.entries().unwrap_or_default() {
                                todo.extend([k, x]);
                            }
                        }
                    }
                }
            }
        }
        let e = unpickle(b"\x80\x04\x8c\x01\xff.").unwrap_err();
        assert!(e.to_string().contains("SHORT_BINUNICODE") && e.to_string().contains("UTF-8"));
    }

    #[test]
    fn absurd_lengths_allocate_nothing() {
        // BINBYTES8 claiming 2^62 bytes, BINUNICODE claiming 4 GiB.
        for bad in [
            &b"\x80\x04\x8e\x00\x00\x00\x00\x00\x00\x00\x40."[..],
            &b"\x80\x04X\xff\xff\xff\xff."[..],
            &b"\x80\x04\x95\xff\xff\xff\xff\xff\xff\xff\xff."[..],
        ] {
            let e = unpickle(bad).unwrap_err();
            assert!(matches!(e, UnpickleError::Truncated { .. }), "{e}");
        }
    }

    #[test]
    fn objects_and_unknown_globals_are_refused_by_name() {
        let e = unpickle(b"\x80\x02cos\nsystem\n.").unwrap_err();
        assert!(e.to_string().contains("`os.system`"), "{e}");
        let e = unpickle(b"\x80\x02)\x81.").unwrap_err();
        assert!(e.to_string().contains("NEWOBJ"), "{e}");
        let e = unpickle(b"\x80\x02I1\n.").unwrap_err();
        assert!(
            e.to_string().contains("INT") && e.to_string().contains("protocol"),
            "{e}"
        );
        let e = unpickle(b"\x80\x02e.").unwrap_err();
        assert!(e.to_string().contains("MARK"), "{e}");
        let e = unpickle(b"\x80\x02h\x07.").unwrap_err();
        assert!(e.to_string().contains("memo key 7"), "{e}");
    }
}
