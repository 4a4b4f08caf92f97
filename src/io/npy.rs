//! NumPy `.npy` files, versions 1.0, 2.0 and 3.0.
//!
//! Format (NEP 1 / numpy's `numpy/lib/format.py` documentation): the magic `\x93NUMPY`, a
//! major and minor version byte, the header length (u16 little-endian in 1.0, u32 in 2.0 and
//! 3.0), then an ASCII/latin-1 (1.0, 2.0) or UTF-8 (3.0) Python dict literal
//! `{'descr': '<f4', 'fortran_order': False, 'shape': (100, 8), }` padded with spaces and a
//! final `\n` so the data starts on a 64-byte boundary, then the raw elements.
//!
//! Reading accepts any byte order (`<`, `>`, `|`, `=`) and converts the data to native order;
//! writing always produces little-endian, C-order, version 1.0 (2.0 only when the header needs
//! more than 65535 bytes), which every numpy since 1.0 reads.

use std::fmt;
use std::io::{self, Write};
use std::path::Path;

/// Why an `.npy`/`.npz` file could not be read or written. Displays as one line:
/// `file: what was wrong` (or just `what was wrong` when no file is involved).
#[derive(Debug, Clone, PartialEq)]
pub struct NpyError {
    /// The file (and, inside an `.npz`, the member) the error is about, when known.
    pub file: Option<String>,
    pub kind: NpyErrorKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum NpyErrorKind {
    /// The operating system refused a read or write (the message includes its reason).
    Io(String),
    /// Not a well-formed `.npy` (or ZIP) file: bad magic, malformed header, corrupt archive.
    Format(String),
    /// Well-formed, but something luch does not read (a dtype, Fortran order, deflate, ZIP64).
    Unsupported(String),
    /// The data ends before the header says it should.
    Truncated {
        what: String,
        expected: u64,
        found: u64,
    },
    /// The array is valid but not what the caller asked for.
    Mismatch { expected: String, found: String },
    /// The caller passed inconsistent arguments to a writer (shape vs data length, bad name).
    Input(String),
}

impl NpyError {
    pub fn new(kind: NpyErrorKind) -> Self {
        Self { file: None, kind }
    }

    /// Attach a file name, keeping an inner one (an npz member) as `outer[inner]`.
    pub fn in_file(mut self, file: &str) -> Self {
        self.file = Some(match self.file.take() {
            Some(inner) => format!("{file}[{inner}]"),
            None => file.to_string(),
        });
        self
    }

    pub(crate) fn io(file: &str, action: &str, e: &io::Error) -> Self {
        Self::new(NpyErrorKind::Io(format!("cannot {action}: {e}"))).in_file(file)
    }

    pub(crate) fn format(msg: impl Into<String>) -> Self {
        Self::new(NpyErrorKind::Format(msg.into()))
    }

    pub(crate) fn unsupported(msg: impl Into<String>) -> Self {
        Self::new(NpyErrorKind::Unsupported(msg.into()))
    }

    pub(crate) fn input(msg: impl Into<String>) -> Self {
        Self::new(NpyErrorKind::Input(msg.into()))
    }
}

impl fmt::Display for NpyErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(m) | Self::Format(m) | Self::Unsupported(m) | Self::Input(m) => f.write_str(m),
            Self::Truncated {
                what,
                expected,
                found,
            } => write!(
                f,
                "truncated: {what} needs {expected} bytes of data, found {found}"
            ),
            Self::Mismatch { expected, found } => write!(f, "expected {expected}, found {found}"),
        }
    }
}

impl fmt::Display for NpyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(file) => write!(f, "{file}: {}", self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for NpyError {}

impl From<NpyError> for crate::Error {
    fn from(e: NpyError) -> Self {
        crate::Error::new(e.to_string())
    }
}

/// The element kind of a dtype (numpy's `dtype.kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Float,
    Unsigned,
    Signed,
    Bool,
}

/// A simple (non-structured) dtype, byte order aside: the data of an [`NpyArray`] is always
/// native-endian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dtype {
    pub kind: Kind,
    /// Bytes per element.
    pub size: usize,
}

/// An array read from an `.npy` file (or an `.npz` member).
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The dtype string exactly as the file wrote it (e.g. `>f4`), for messages.
    pub descr: String,
    pub dtype: Dtype,
    pub fortran_order: bool,
    pub shape: Vec<usize>,
    /// The elements, converted to native byte order, in the file's order (C unless
    /// `fortran_order`).
    pub data: Vec<u8>,
}

impl NpyArray {
    /// Number of elements (the product of the shape; 1 for a 0-d array).
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The elements as `T`, or `None` when the dtype is not `T`'s.
    pub fn to_vec<T: NpyElement>(&self) -> Option<Vec<T>> {
        if self.dtype != T::DTYPE {
            return None;
        }
        Some(
            self.data
                .chunks_exact(T::DTYPE.size)
                .map(T::from_ne)
                .collect(),
        )
    }
}

mod sealed {
    pub trait Sealed {}
}

/// An element type luch reads and writes: numbers whose npy dtype is `<kind><size>`.
pub trait NpyElement: Copy + sealed::Sealed {
    const DTYPE: Dtype;
    /// The little-endian dtype string written to headers (`<f4`, `|u1`).
    const DESCR: &'static str;
    /// Append the little-endian bytes of `self`.
    fn put_le(self, out: &mut Vec<u8>);
    /// Decode from native-endian bytes (`bytes.len() == DTYPE.size`).
    fn from_ne(bytes: &[u8]) -> Self;
    /// Decode from bytes in the given order.
    fn from_order(bytes: &[u8], big_endian: bool) -> Self;
}

macro_rules! npy_element {
    ($($t:ty => $kind:ident, $descr:literal;)*) => {$(
        impl sealed::Sealed for $t {}
        impl NpyElement for $t {
            const DTYPE: Dtype = Dtype { kind: Kind::$kind, size: std::mem::size_of::<$t>() };
            const DESCR: &'static str = $descr;
            #[inline]
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            #[inline]
            fn from_ne(bytes: &[u8]) -> Self {
                <$t>::from_ne_bytes(bytes.try_into().expect("element size"))
            }
            #[inline]
            fn from_order(bytes: &[u8], big_endian: bool) -> Self {
                let b = bytes.try_into().expect("element size");
                if big_endian { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) }
            }
        }
    )*};
}

npy_element! {
    f32 => Float, "<f4";
    f64 => Float, "<f8";
    u8 => Unsigned, "|u1";
    u16 => Unsigned, "<u2";
    u32 => Unsigned, "<u4";
    u64 => Unsigned, "<u8";
    i8 => Signed, "|i1";
    i16 => Signed, "<i2";
    i32 => Signed, "<i4";
    i64 => Signed, "<i8";
}

/// A parsed header: where the data starts and what it is.
#[derive(Debug)]
pub(crate) struct Header {
    pub descr: String,
    pub dtype: Dtype,
    pub big_endian: bool,
    pub fortran_order: bool,
    pub shape: Vec<usize>,
    /// Byte offset of the first element.
    pub data_start: usize,
    /// Bytes of data the shape and dtype call for.
    pub data_len: usize,
}

impl Header {
    /// `<f8 shape (100, 8)` (plus `in Fortran order` when it is), for messages.
    pub fn describe(&self) -> String {
        let order = if self.fortran_order {
            " in Fortran order"
        } else {
            ""
        };
        format!("{} shape {}{order}", self.descr, shape_str(&self.shape))
    }
}

/// A shape as Python prints a tuple: `()`, `(7,)`, `(100, 8)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [] => "()".into(),
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
            format!("({})", parts.join(", "))
        }
    }
}

const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// Parse the header of an in-memory `.npy` and check the data length (but do not copy it).
pub(crate) fn parse_header(bytes: &[u8]) -> Result<Header, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(NpyError::format(
            "not a NumPy .npy file (missing the \\x93NUMPY magic)",
        ));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (len_bytes, utf8) = match (major, minor) {
        (1, 0) => (2, false),
        (2, 0) => (4, false),
        (3, 0) => (4, true),
        _ => {
            return Err(NpyError::unsupported(format!(
                "unsupported .npy format version {major}.{minor} (luch reads 1.0, 2.0, 3.0)"
            )))
        }
    };
    let start = 8 + len_bytes;
    if bytes.len() < start {
        return Err(NpyError::format("header length field is cut off"));
    }
    let hlen = if len_bytes == 2 {
        u16::from_le_bytes([bytes[8], bytes[9]]) as usize
    } else {
        u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize
    };
    let data_start = start
        .checked_add(hlen)
        .ok_or_else(|| NpyError::format("header length overflows"))?;
    if bytes.len() < data_start {
        return Err(NpyError::format(format!(
            "header declares {hlen} bytes but the file has only {} after the length field",
            bytes.len() - start
        )));
    }
    let raw = &bytes[start..data_start];
    let text: String = if utf8 {
        std::str::from_utf8(raw)
            .map_err(|_| NpyError::format("version 3.0 header is not valid UTF-8"))?
            .to_string()
    } else {
        // latin-1: every byte is the code point of the same value.
        raw.iter().map(|&b| b as char).collect()
    };
    let dict = HeaderDict::parse(&text).map_err(|m| NpyError::format(format!("header: {m}")))?;
    let (dtype, big_endian) = parse_descr(&dict.descr)?;
    let count = dict
        .shape
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n));
    let data_len = count
        .and_then(|c| c.checked_mul(dtype.size))
        .ok_or_else(|| {
            NpyError::format(format!("shape {} is too large", shape_str(&dict.shape)))
        })?;
    let header = Header {
        descr: dict.descr,
        dtype,
        big_endian,
        fortran_order: dict.fortran_order,
        shape: dict.shape,
        data_start,
        data_len,
    };
    let found = bytes.len() - data_start;
    if found < data_len {
        return Err(NpyError::new(NpyErrorKind::Truncated {
            what: header.describe(),
            expected: data_len as u64,
            found: found as u64,
        }));
    }
    if found > data_len {
        return Err(NpyError::format(format!(
            "{} trailing bytes after the data of {}",
            found - data_len,
            header.describe()
        )));
    }
    Ok(header)
}

/// Read an in-memory `.npy` file (any supported dtype and byte order; data made native-endian).
pub fn read_npy(bytes: &[u8]) -> Result<NpyArray, NpyError> {
    let h = parse_header(bytes)?;
    let mut data = bytes[h.data_start..h.data_start + h.data_len].to_vec();
    if h.big_endian != cfg!(target_endian = "big") && h.dtype.size > 1 {
        for e in data.chunks_exact_mut(h.dtype.size) {
            e.reverse();
        }
    }
    Ok(NpyArray {
        descr: h.descr,
        dtype: h.dtype,
        fortran_order: h.fortran_order,
        shape: h.shape,
        data,
    })
}

/// Read a float32 matrix of `cols` columns (C order, either byte order), returning the data
/// row-major and the number of rows. Anything else (another dtype, another shape, Fortran
/// order, truncation) is refused with a one-line error naming the file, e.g.
/// `rays.npy: expected float32 array of shape (N, 8), found <f8 shape (100, 8)`.
pub fn read_f32_matrix(path: &Path, cols: usize) -> Result<(Vec<f32>, usize), NpyError> {
    let name = path.display().to_string();
    let bytes = super::input::read_input(path, super::input::MAX_ARRAY_BYTES)
        .map_err(|e| NpyError::io(&name, "read", &e))?;
    let h = parse_header(&bytes).map_err(|e| e.in_file(&name))?;
    let ok = h.dtype == f32::DTYPE && !h.fortran_order && h.shape.len() == 2 && h.shape[1] == cols;
    if !ok {
        return Err(NpyError::new(NpyErrorKind::Mismatch {
            expected: format!("float32 array of shape (N, {cols})"),
            found: h.describe(),
        })
        .in_file(&name));
    }
    let data = bytes[h.data_start..h.data_start + h.data_len]
        .chunks_exact(4)
        .map(|b| f32::from_order(b, h.big_endian))
        .collect();
    Ok((data, h.shape[0]))
}

/// Split a dtype string into (dtype, big-endian). Structured and non-numeric dtypes are refused.
fn parse_descr(descr: &str) -> Result<(Dtype, bool), NpyError> {
    let bad = || {
        NpyError::unsupported(format!(
            "unsupported dtype '{descr}' (luch reads numeric dtypes: f2 f4 f8, u1-u8, i1-i8, b1)"
        ))
    };
    let mut chars = descr.chars();
    let order = chars.next().ok_or_else(bad)?;
    let kind = chars.next().ok_or_else(bad)?;
    let size: usize = chars.as_str().parse().map_err(|_| bad())?;
    let kind = match (kind, size) {
        ('f', 2 | 4 | 8) => Kind::Float,
        ('u', 1 | 2 | 4 | 8) => Kind::Unsigned,
        ('i', 1 | 2 | 4 | 8) => Kind::Signed,
        ('b', 1) => Kind::Bool,
        _ => return Err(bad()),
    };
    let big_endian = match order {
        '<' => false,
        '>' => true,
        '=' => cfg!(target_endian = "big"),
        // "not applicable": only meaningful for one-byte elements.
        '|' if size == 1 => false,
        _ => return Err(bad()),
    };
    Ok((Dtype { kind, size }, big_endian))
}

/// The three keys of an npy header.
struct HeaderDict {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// The Python literals an npy header can contain.
#[derive(Debug)]
enum PyVal {
    Str(String),
    Bool(bool),
    Int(u64),
    Tuple(Vec<PyVal>),
    List(Vec<PyVal>),
    Other(String),
}

impl fmt::Display for PyVal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let seq = |f: &mut fmt::Formatter<'_>, items: &[PyVal], open, close| {
            write!(f, "{open}")?;
            for (i, x) in items.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{x}")?;
            }
            write!(f, "{close}")
        };
        match self {
            Self::Str(s) => write!(f, "'{s}'"),
            Self::Bool(b) => write!(f, "{}", if *b { "True" } else { "False" }),
            Self::Int(n) => write!(f, "{n}"),
            Self::Tuple(items) => seq(f, items, '(', ')'),
            Self::List(items) => seq(f, items, '[', ']'),
            Self::Other(w) => f.write_str(w),
        }
    }
}

impl HeaderDict {
    fn parse(text: &str) -> Result<Self, String> {
        let mut p = Lit {
            s: text.as_bytes(),
            i: 0,
            depth: 0,
        };
        p.ws();
        p.expect(b'{')?;
        let (mut descr, mut fortran, mut shape) = (None, None, None);
        loop {
            p.ws();
            if p.eat(b'}') {
                break;
            }
            let key = match p.value()? {
                PyVal::Str(k) => k,
                v => return Err(format!("dict key {v} is not a string")),
            };
            p.ws();
            p.expect(b':')?;
            p.ws();
            let v = p.value()?;
            match (key.as_str(), v) {
                ("descr", PyVal::Str(s)) => descr = Some(s),
                ("descr", PyVal::List(_)) => {
                    return Err("structured dtypes (a list 'descr') are not supported".into())
                }
                ("fortran_order", PyVal::Bool(b)) => fortran = Some(b),
                ("shape", PyVal::Tuple(items)) => {
                    let dims = items
                        .into_iter()
                        .map(|d| match d {
                            PyVal::Int(n) => {
                                usize::try_from(n).map_err(|_| format!("dimension {n} too large"))
                            }
                            d => Err(format!("shape entry {d} is not an integer")),
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    shape = Some(dims);
                }
                (k @ ("descr" | "fortran_order" | "shape"), v) => {
                    return Err(format!("'{k}' has an unexpected value {v}"))
                }
                (k, _) => return Err(format!("unexpected key '{k}'")),
            }
            p.ws();
            if !p.eat(b',') {
                p.ws();
                p.expect(b'}')?;
                break;
            }
        }
        p.ws();
        if p.i != p.s.len() {
            return Err("unexpected text after the dict".into());
        }
        Ok(Self {
            descr: descr.ok_or("missing key 'descr'")?,
            fortran_order: fortran.ok_or("missing key 'fortran_order'")?,
            shape: shape.ok_or("missing key 'shape'")?,
        })
    }
}

/// How deeply tuples and lists may nest in a header value. numpy's own headers nest at most
/// two levels (a structured dtype's list of tuples); the parser recurses per level, so an
/// unbounded depth would let a hostile header overflow the stack.
const MAX_NESTING: usize = 32;

/// A cursor over a Python literal.
struct Lit<'a> {
    s: &'a [u8],
    i: usize,
    /// Tuples and lists open at the cursor.
    depth: usize,
}

impl Lit<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "expected '{}' at byte {}, found {}",
                c as char,
                self.i,
                match self.peek() {
                    Some(f) => format!("'{}'", f as char),
                    None => "the end".into(),
                }
            ))
        }
    }

    fn value(&mut self) -> Result<PyVal, String> {
        match self.peek() {
            Some(q @ (b'\'' | b'"')) => {
                self.i += 1;
                let start = self.i;
                while self.peek().is_some_and(|c| c != q) {
                    if self.peek() == Some(b'\\') {
                        return Err("escapes in header strings are not supported".into());
                    }
                    self.i += 1;
                }
                let s = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                self.expect(q)?;
                Ok(PyVal::Str(s))
            }
            Some(open @ (b'(' | b'[')) => {
                if self.depth >= MAX_NESTING {
                    return Err(format!(
                        "values nested more than {MAX_NESTING} deep at byte {}",
                        self.i
                    ));
                }
                self.depth += 1;
                self.i += 1;
                let close = if open == b'(' { b')' } else { b']' };
                let mut items = Vec::new();
                loop {
                    self.ws();
                    if self.eat(close) {
                        break;
                    }
                    items.push(self.value()?);
                    self.ws();
                    if !self.eat(b',') {
                        self.ws();
                        self.expect(close)?;
                        break;
                    }
                }
                self.depth -= 1;
                Ok(if open == b'(' {
                    PyVal::Tuple(items)
                } else {
                    PyVal::List(items)
                })
            }
            Some(b'0'..=b'9') => {
                let start = self.i;
                while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                    self.i += 1;
                }
                let digits = std::str::from_utf8(&self.s[start..self.i]).expect("ascii");
                // Python 2 numpy wrote longs as `3L`.
                self.eat(b'L');
                digits
                    .parse()
                    .map(PyVal::Int)
                    .map_err(|_| format!("integer {digits} too large"))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.i;
                while self.peek().is_some_and(|c| c.is_ascii_alphanumeric()) {
                    self.i += 1;
                }
                let word = std::str::from_utf8(&self.s[start..self.i]).expect("ascii");
                Ok(match word {
                    "True" => PyVal::Bool(true),
                    "False" => PyVal::Bool(false),
                    w => PyVal::Other(w.to_string()),
                })
            }
            Some(c) => Err(format!("unexpected '{}' at byte {}", c as char, self.i)),
            None => Err("header ends inside a value".into()),
        }
    }
}

/// The complete header (magic through the padding `\n`) for a little-endian C-order array.
pub(crate) fn encode_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': {}, }}",
        shape_str(shape)
    );
    // Pad so magic + version + length + dict + '\n' is a multiple of 64 (numpy's alignment).
    let total = |prefix: usize| (prefix + dict.len() + 1).div_ceil(64) * 64;
    let (version, prefix) = if total(10) - 10 <= u16::MAX as usize {
        (1u8, 10)
    } else {
        (2u8, 12)
    };
    let hlen = total(prefix) - prefix;
    let mut out = Vec::with_capacity(prefix + hlen);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[version, 0]);
    if version == 1 {
        out.extend_from_slice(&(hlen as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&(hlen as u32).to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    out.resize(prefix + hlen - 1, b' ');
    out.push(b'\n');
    out
}

/// Check that `shape` describes `len` elements.
pub(crate) fn check_shape(shape: &[usize], len: usize) -> Result<(), NpyError> {
    let count = shape.iter().try_fold(1usize, |a, &n| a.checked_mul(n));
    if count != Some(len) {
        return Err(NpyError::input(format!(
            "shape {} does not hold {len} elements",
            shape_str(shape)
        )));
    }
    Ok(())
}

/// Feed the little-endian bytes of `data` to `sink` in blocks of at most 64 KiB.
pub(crate) fn le_chunks<T: NpyElement>(
    data: &[T],
    sink: &mut dyn FnMut(&[u8]) -> io::Result<()>,
) -> io::Result<()> {
    let per_block = (1 << 16) / T::DTYPE.size;
    let mut buf = Vec::with_capacity(1 << 16);
    for block in data.chunks(per_block) {
        buf.clear();
        for &x in block {
            x.put_le(&mut buf);
        }
        sink(&buf)?;
    }
    Ok(())
}

/// Write `data` with `shape` as a little-endian C-order `.npy` to `w`.
pub fn write_npy<T: NpyElement, W: Write>(
    w: &mut W,
    shape: &[usize],
    data: &[T],
) -> Result<(), NpyError> {
    check_shape(shape, data.len())?;
    let io_err = |e: io::Error| NpyError::new(NpyErrorKind::Io(format!("cannot write: {e}")));
    w.write_all(&encode_header(T::DESCR, shape))
        .map_err(io_err)?;
    le_chunks(data, &mut |b| w.write_all(b)).map_err(io_err)
}

/// [`write_npy`] for float32 (`<f4`).
pub fn write_npy_f32<W: Write>(w: &mut W, shape: &[usize], data: &[f32]) -> Result<(), NpyError> {
    write_npy(w, shape, data)
}

/// [`write_npy`] for uint32 (`<u4`).
pub fn write_npy_u32<W: Write>(w: &mut W, shape: &[usize], data: &[u32]) -> Result<(), NpyError> {
    write_npy(w, shape, data)
}

/// [`write_npy`] for uint8 (`|u1`).
pub fn write_npy_u8<W: Write>(w: &mut W, shape: &[usize], data: &[u8]) -> Result<(), NpyError> {
    write_npy(w, shape, data)
}

/// Write an `.npy` file at `path` (errors name the file).
pub fn write_npy_file<T: NpyElement>(
    path: &Path,
    shape: &[usize],
    data: &[T],
) -> Result<(), NpyError> {
    let name = path.display().to_string();
    check_shape(shape, data.len()).map_err(|e| e.in_file(&name))?;
    let mut bytes = Vec::new();
    write_npy(&mut bytes, shape, data).map_err(|e| e.in_file(&name))?;
    // Whole or not at all (crate::io::output).
    super::output::write_atomic_io(path, &bytes).map_err(|e| NpyError::io(&name, "write", &e))
}
