//! TOML documents with positions, and a typed access layer for the scene-file schema.
//!
//! Parsing is the `toml` crate's (`toml::de::DeTable`: all of TOML 1.0 — multi-line and literal
//! strings, dotted keys, inline tables, arrays of tables, hexadecimal/octal/binary integers,
//! dates and times — with byte spans on every key and value). This module turns its tree into
//! [`Doc`]: tables in file order with a sorted key index, byte offsets kept and turned into
//! 1-based line:column (columns count characters) only when a message needs one.
//!
//! Errors read `file:line:column: message`; duplicate keys and tables name their key path and
//! where it was first defined; the access layer adds the key path to schema errors:
//! `scene.toml:12:9: shapes[3].radius: expected a positive number, found -1`.
//!
//! Limits: nesting (arrays, inline and header tables, each part of a dotted key) deeper than
//! [`MAX_DEPTH`] levels is an error (the crate itself refuses input nested past its recursion
//! limit, so no input can overflow the stack); integers must fit i64.

use crate::{Error, Result};
use std::cell::{Cell, RefCell};
use std::fmt;
use toml::de::{DeTable, DeValue};

/// A 1-based line and column (in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

#[derive(Clone, Debug)]
pub enum Value {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    /// A TOML date, time or date-time, as written (the schema has no use for one: messages show
    /// it as found).
    Datetime(String),
    Array(Vec<Item>),
    Table(Table),
}

/// A value and the byte offset where it starts.
#[derive(Clone, Debug)]
pub struct Item {
    pub value: Value,
    pub offset: usize,
    /// The source text of a number, boolean or date (for messages: `found 1e400`); empty
    /// otherwise.
    pub raw: String,
}

#[derive(Clone, Debug)]
pub struct Entry {
    pub key: String,
    /// Byte offset of the key (of its last part, for a dotted key).
    pub key_offset: usize,
    pub item: Item,
    /// Set when the access layer reads the key (unknown keys are the unread ones).
    used: Cell<bool>,
}

/// A table: entries in file order, and their indices sorted by key (for lookups in O(log n)).
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub entries: Vec<Entry>,
    by_key: Vec<u32>,
}

impl Table {
    pub fn get(&self, key: &str) -> Option<&Entry> {
        let k = self
            .by_key
            .binary_search_by(|&i| self.entries[i as usize].key.as_str().cmp(key))
            .ok()?;
        Some(&self.entries[self.by_key[k] as usize])
    }
}

/// The source text's name and line starts: turns byte offsets into line:column.
#[derive(Clone, Debug)]
pub struct Source {
    pub name: String,
    text: String,
    line_starts: Vec<usize>,
}

impl Source {
    fn new(name: &str, text: &str) -> Self {
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self {
            name: name.to_string(),
            text: text.to_string(),
            line_starts,
        }
    }

    /// Line and column (in characters, a leading byte-order mark not counted) of byte `offset`.
    pub fn pos(&self, offset: usize) -> Pos {
        let offset = offset.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= offset) - 1;
        let start = self.line_starts[line];
        // A span may end inside a character only if the crate's were; stay on a boundary.
        let mut end = offset;
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        let mut col = self.text[start..end].chars().count();
        if line == 0 && self.text.starts_with('\u{feff}') && end > 0 {
            col -= 1;
        }
        Pos {
            line: line as u32 + 1,
            col: col as u32 + 1,
        }
    }

    fn err(&self, offset: usize, msg: impl fmt::Display) -> Error {
        Error::new(format!("{}:{}: {msg}", self.name, self.pos(offset)))
    }
}

/// A parsed document: its source (for messages) and root table.
#[derive(Clone, Debug)]
pub struct Doc {
    pub src: Source,
    pub root: Table,
}

/// Nesting limit: arrays, inline tables, header tables and dotted-key parts each add a level.
pub const MAX_DEPTH: usize = 64;

/// Unknown keys listed in one error (a generated file may have thousands: the rest are counted).
pub const MAX_REPORTED: usize = 20;

/// Parse `text`; `name` (usually the file path) prefixes every error.
pub fn parse(name: &str, text: &str) -> Result<Doc> {
    let src = Source::new(name, text);
    let de = match DeTable::parse(text) {
        Ok(t) => t,
        Err(e) => return Err(syntax_error(&src, &e)),
    };
    let root = convert_table(&src, de.get_ref(), 0)?;
    Ok(Doc { src, root })
}

fn convert_table(src: &Source, t: &DeTable, depth: usize) -> Result<Table> {
    let mut entries = Vec::with_capacity(t.len());
    for (k, v) in t.iter() {
        entries.push(Entry {
            key: k.get_ref().to_string(),
            key_offset: k.span().start,
            item: convert_value(src, v.get_ref(), v.span(), depth + 1)?,
            used: Cell::new(false),
        });
    }
    // The crate's map iterates in key order (checked: a feature of the crate could change
    // that), which gives the key index; file order is key position order.
    let n = entries.len() as u32;
    let mut by_key: Vec<u32> = (0..n).collect();
    if !entries.is_sorted_by(|a, b| a.key < b.key) {
        by_key.sort_unstable_by(|&a, &b| entries[a as usize].key.cmp(&entries[b as usize].key));
    }
    let mut file_order: Vec<u32> = (0..n).collect();
    file_order.sort_unstable_by_key(|&i| entries[i as usize].key_offset);
    // rank[i] = where entry i lands in file order.
    let mut rank = vec![0u32; entries.len()];
    for (r, &i) in file_order.iter().enumerate() {
        rank[i as usize] = r as u32;
    }
    for k in &mut by_key {
        *k = rank[*k as usize];
    }
    let mut slots: Vec<Option<Entry>> = entries.into_iter().map(Some).collect();
    let entries = file_order
        .iter()
        .map(|&i| slots[i as usize].take().expect("each entry moves once"))
        .collect();
    Ok(Table { entries, by_key })
}

fn convert_value(
    src: &Source,
    v: &DeValue,
    span: std::ops::Range<usize>,
    depth: usize,
) -> Result<Item> {
    let offset = span.start;
    let raw = || src.text.get(span.clone()).unwrap_or_default().to_string();
    let deep = || -> Result<()> {
        if depth > MAX_DEPTH {
            return Err(src.err(
                offset,
                format!("nested deeper than {MAX_DEPTH} levels{DEPTH_NOTE}"),
            ));
        }
        Ok(())
    };
    let container = |value| Item {
        value,
        offset,
        raw: String::new(),
    };
    match v {
        DeValue::String(s) => Ok(Item {
            value: Value::Str(s.to_string()),
            offset,
            raw: String::new(),
        }),
        DeValue::Integer(i) => {
            let raw = raw();
            let value = i64::from_str_radix(i.as_str(), i.radix()).map_err(|e| {
                use std::num::IntErrorKind::{NegOverflow, PosOverflow};
                let msg = if matches!(e.kind(), PosOverflow | NegOverflow) {
                    format!("integer {raw} is out of range (64-bit)")
                } else {
                    // The crate lets a bare `0x` through with no digits.
                    format!("invalid integer {raw}")
                };
                src.err(offset, msg)
            })?;
            Ok(Item {
                value: Value::Int(value),
                offset,
                raw,
            })
        }
        DeValue::Float(x) => {
            let raw = raw();
            let value = x
                .as_str()
                .parse::<f64>()
                .map_err(|_| src.err(offset, format!("invalid number {raw}")))?;
            Ok(Item {
                value: Value::Float(value),
                offset,
                raw,
            })
        }
        DeValue::Boolean(b) => Ok(Item {
            value: Value::Bool(*b),
            offset,
            raw: raw(),
        }),
        DeValue::Datetime(d) => Ok(Item {
            value: Value::Datetime(d.to_string()),
            offset,
            raw: raw(),
        }),
        DeValue::Array(a) => {
            deep()?;
            let items = a
                .iter()
                .map(|x| convert_value(src, x.get_ref(), x.span(), depth + 1))
                .collect::<Result<_>>()?;
            Ok(container(Value::Array(items)))
        }
        DeValue::Table(t) => {
            deep()?;
            Ok(container(Value::Table(convert_table(src, t, depth)?)))
        }
    }
}

/// `file:line:col: message` for a parse error; duplicate keys and tables get their key path
/// and first definition ([`duplicate`]).
fn syntax_error(src: &Source, e: &toml::de::Error) -> Error {
    let span = e.span().unwrap_or(0..0);
    let msg = e.message();
    if msg == "duplicate key" || msg.starts_with("cannot extend value of type") {
        if let Some(m) = duplicate(src, span.clone()) {
            return src.err(span.start, m);
        }
    }
    // The crate's wording where ours said more.
    if msg.starts_with("cannot recurse further") {
        return src.err(
            span.start,
            format!("nested deeper than {MAX_DEPTH} levels{DEPTH_NOTE}"),
        );
    }
    if msg.starts_with("string values must be quoted") {
        let raw = src.text.get(span.clone()).unwrap_or_default();
        return src.err(
            span.start,
            if raw.trim().is_empty() {
                "expected a value (string, number, boolean, date, array or inline table)"
                    .to_string()
            } else {
                format!("invalid value {raw} (strings must be quoted: \"{raw}\")")
            },
        );
    }
    src.err(span.start, msg)
}

const DEPTH_NOTE: &str = " (arrays, tables and dotted-key parts each count)";

/// What a key redefines: found by parsing the text again with that key renamed to a fresh
/// name, then reading the renamed key's table (its path) and the original key there (its first
/// definition). None when that does not work out (the caller keeps the crate's message).
fn duplicate(src: &Source, key: std::ops::Range<usize>) -> Option<String> {
    let text = &src.text;
    let raw = text.get(key.clone())?;
    let mut fresh = String::from("luch-renamed-key");
    while text.contains(&fresh) {
        fresh.push('_');
    }
    let renamed = format!("{}\"{fresh}\"{}", &text[..key.start], &text[key.end..]);
    // The key's own name, unquoted as TOML reads it.
    let probe = format!("{raw} = 0");
    let name = DeTable::parse(&probe)
        .ok()?
        .get_ref()
        .keys()
        .next()?
        .get_ref()
        .to_string();
    let (de, _) = DeTable::parse_recoverable(&renamed);
    let mut path = String::new();
    let parent = find_key(de.get_ref(), &fresh, &mut path, 0)?;
    let (first_key, first) = parent.get_key_value(name.as_str())?;
    // Spans are into `renamed`; those before the renamed key are the same in `text`, and the
    // first definition comes before it.
    if first.span().start >= key.start || first_key.span().start >= key.start {
        return None;
    }
    let path = join(&path, &name);
    let first_pos = src.pos(first.span().start);
    let first_key_pos = src.pos(first_key.span().start);

    // Where the key stands: a header (`[a.b]`, `[[a]]`) or a `key = value` line; the last
    // part of its key or a prefix (followed by `.`).
    let line_start = text[..key.start].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..key.start];
    let lead = before.trim_start();
    let header = lead.starts_with('[') && !before.contains(['=', '{']);
    let array = lead.starts_with("[[");
    let prefix = text[key.end..].trim_start().starts_with('.');
    // How the first definition was made: by a header (its span starts a line), an inline
    // table (`{`), or dotted keys (its span is its key).
    let first_text = &text[first.span().start..];
    let first_line = text[..first.span().start].rfind('\n').map_or(0, |i| i + 1);
    let first_header =
        first_text.starts_with('[') && text[first_line..first.span().start].trim().is_empty();
    let first_inline = first_text.starts_with('{');
    let first_is_table = first.get_ref().is_table();
    let first_is_aot = first_header && first_text.starts_with("[[");

    Some(match (header, prefix) {
        (false, false) => format!("{path}: duplicate key (first defined at {first_key_pos})"),
        _ if first_inline => {
            format!("{path}: cannot add to an inline table (defined at {first_pos})")
        }
        (false, true) => {
            format!("{path}: already defined at {first_pos}, cannot add dotted keys to it")
        }
        (true, true) if first_is_table || first_is_aot => return None,
        (true, true) => format!("{path}: is a value (defined at {first_pos}), not a table"),
        (true, false) if first_is_table && !first_header => {
            format!("{path}: table already defined by dotted keys at {first_pos}")
        }
        (true, false) if first_is_table && !array => {
            format!("{path}: table defined twice (first at {first_pos})")
        }
        (true, false) => {
            let what = if array {
                "an array of tables"
            } else {
                "a table"
            };
            format!("{path}: cannot be {what}: already defined at {first_pos}")
        }
    })
}

/// The table holding `key`, its display path appended to `path` (an array of tables steps
/// into the element that holds it). Depth is bounded by the crate's recursion limit.
fn find_key<'t, 'i>(
    t: &'t DeTable<'i>,
    key: &str,
    path: &mut String,
    depth: usize,
) -> Option<&'t DeTable<'i>> {
    if t.contains_key(key) {
        return Some(t);
    }
    if depth > 2 * MAX_DEPTH {
        return None;
    }
    let len = path.len();
    let base = path.clone();
    for (k, v) in t.iter() {
        *path = join(&base, k.get_ref());
        match v.get_ref() {
            DeValue::Table(tt) => {
                if let Some(found) = find_key(tt, key, path, depth + 1) {
                    return Some(found);
                }
            }
            DeValue::Array(a) => {
                let at = path.len();
                for (i, x) in a.iter().enumerate() {
                    if let DeValue::Table(tt) = x.get_ref() {
                        path.truncate(at);
                        path.push_str(&format!("[{i}]"));
                        if let Some(found) = find_key(tt, key, path, depth + 1) {
                            return Some(found);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    path.truncate(len);
    None
}

/// Display form of a key in a path: bare keys as they are, others quoted.
pub fn key_display(key: &str) -> String {
    if !key.is_empty() && key.chars().all(is_bare) {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// `path.key` (or `key` at the root).
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key_display(key)
    } else {
        format!("{path}.{}", key_display(key))
    }
}

fn is_bare(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

// ---------------------------------------------------------------------------------------------
// Typed access.

impl Doc {
    /// The root table, for schema reads.
    pub fn root(&self) -> Tbl<'_> {
        Tbl {
            src: &self.src,
            table: &self.root,
            offset: 0,
            path: String::new(),
            allowed: RefCell::new(Vec::new()),
        }
    }
}

/// A table being read by the schema: knows its file, position and key path, marks the keys it
/// reads, and reports unknown ones with the list of keys it expects.
pub struct Tbl<'a> {
    src: &'a Source,
    table: &'a Table,
    offset: usize,
    path: String,
    allowed: RefCell<Vec<String>>,
}

/// A value being read by the schema, with its file, position and key path.
#[derive(Clone)]
pub struct Val<'a> {
    src: &'a Source,
    item: &'a Item,
    path: String,
}

fn located(src: &Source, offset: usize, path: &str, msg: impl fmt::Display) -> Error {
    if path.is_empty() {
        src.err(offset, msg)
    } else {
        src.err(offset, format!("{path}: {msg}"))
    }
}

impl<'a> Tbl<'a> {
    pub fn pos(&self) -> Pos {
        self.src.pos(self.offset)
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// An error at the table (its header, or `{`).
    pub fn fail(&self, msg: impl fmt::Display) -> Error {
        located(self.src, self.offset, &self.path, msg)
    }

    /// One error for all of `unknown` (at most [`MAX_REPORTED`] lines, then their count) (in file order, one line each), if any.
    fn unknown<'e>(&self, unknown: impl Iterator<Item = &'e Entry>) -> Result<()> {
        let allowed = self.allowed.borrow();
        let list = if allowed.is_empty() {
            "this table takes no keys".to_string()
        } else {
            format!("expected one of: {}", allowed.join(", "))
        };
        let unknown: Vec<&Entry> = unknown.collect();
        let count = unknown.len();
        let mut lines: Vec<String> = unknown
            .iter()
            .take(MAX_REPORTED)
            .map(|e| {
                located(
                    self.src,
                    e.key_offset,
                    &self.path,
                    format!("unknown key '{}' ({list})", key_display(&e.key)),
                )
                .0
            })
            .collect();
        if count > MAX_REPORTED {
            lines.push(format!("… and {} more unknown keys", count - MAX_REPORTED));
        }
        if lines.is_empty() {
            Ok(())
        } else {
            Err(Error::new(lines.join("\n")))
        }
    }

    /// Declare the keys this table may hold (in the order shown in messages); keys not among
    /// them are an error at their positions (all of them, one line each).
    pub fn keys(&self, allowed: &[&str]) -> Result<()> {
        *self.allowed.borrow_mut() = allowed.iter().map(|s| s.to_string()).collect();
        self.unknown(
            self.table
                .entries
                .iter()
                .filter(|e| !allowed.contains(&e.key.as_str())),
        )
    }

    pub fn has(&self, key: &str) -> bool {
        self.table.get(key).is_some()
    }

    /// The value of `key`, if present (marks it read).
    pub fn get(&self, key: &str) -> Option<Val<'a>> {
        let e = self.table.get(key)?;
        e.used.set(true);
        Some(Val {
            src: self.src,
            item: &e.item,
            path: join(&self.path, key),
        })
    }

    /// The value of `key`, or an error at the table: `missing key 'radius'`.
    pub fn req(&self, key: &str) -> Result<Val<'a>> {
        self.get(key)
            .ok_or_else(|| self.fail(format!("missing key '{}'", key_display(key))))
    }

    /// Every entry as (key, value), in file order (marks them read).
    pub fn entries(&self) -> Vec<(&'a str, Val<'a>)> {
        self.table
            .entries
            .iter()
            .map(|e| {
                e.used.set(true);
                (
                    e.key.as_str(),
                    Val {
                        src: self.src,
                        item: &e.item,
                        path: join(&self.path, &e.key),
                    },
                )
            })
            .collect()
    }

    /// Error on the keys that were never read (schema code calls this last).
    pub fn finish(&self) -> Result<()> {
        self.unknown(self.table.entries.iter().filter(|e| !e.used.get()))
    }
}

impl<'a> Val<'a> {
    /// Element `i` of this array value, `item`, named `path[i]` in messages.
    fn element(&self, i: usize, item: &'a Item) -> Val<'a> {
        Val {
            src: self.src,
            item,
            path: format!("{}[{i}]", self.path),
        }
    }

    pub fn pos(&self) -> Pos {
        self.src.pos(self.item.offset)
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    pub fn value(&self) -> &'a Value {
        &self.item.value
    }

    /// An error at this value: `file:l:c: path: msg`.
    pub fn fail(&self, msg: impl fmt::Display) -> Error {
        located(self.src, self.item.offset, &self.path, msg)
    }

    /// `expected {what}, found {this value}`.
    pub fn expected(&self, what: impl fmt::Display) -> Error {
        self.fail(format!("expected {what}, found {}", self.found()))
    }

    /// A short description of the value for messages.
    pub fn found(&self) -> String {
        match &self.item.value {
            Value::Str(s) => {
                let mut t: String = s.chars().take(40).collect();
                if t.len() < s.len() {
                    t.push('…');
                }
                format!("{t:?}")
            }
            Value::Int(_) | Value::Float(_) | Value::Bool(_) | Value::Datetime(_) => {
                self.item.raw.clone()
            }
            Value::Array(items) if items.is_empty() => "an empty array".into(),
            Value::Array(items) => format!("an array of {} values", items.len()),
            Value::Table(_) => "a table".into(),
        }
    }

    pub fn str(&self) -> Result<&'a str> {
        match &self.item.value {
            Value::Str(s) => Ok(s),
            _ => Err(self.expected("a string")),
        }
    }

    pub fn bool(&self) -> Result<bool> {
        match self.item.value {
            Value::Bool(b) => Ok(b),
            _ => Err(self.expected("true or false")),
        }
    }

    pub fn int(&self) -> Result<i64> {
        match self.item.value {
            Value::Int(i) => Ok(i),
            _ => Err(self.expected("an integer")),
        }
    }

    /// Any number (integers widen), possibly infinite or NaN.
    pub fn number(&self) -> Result<f64> {
        match self.item.value {
            Value::Int(i) => Ok(i as f64),
            Value::Float(x) => Ok(x),
            _ => Err(self.expected("a number")),
        }
    }

    /// A finite number.
    pub fn finite(&self) -> Result<f64> {
        let x = self.number()?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.expected("a finite number"))
        }
    }

    /// A finite number that also fits f32 (`1e39` does not).
    pub fn finite_f32(&self) -> Result<f32> {
        let x = self.finite()?;
        if (x as f32).is_finite() {
            Ok(x as f32)
        } else {
            Err(self.expected("a finite number within the f32 range (|x| < 3.4e38)"))
        }
    }

    /// A finite number with `ok(x)` true, else `expected {what}`.
    pub fn finite_where(&self, what: &str, ok: impl Fn(f64) -> bool) -> Result<f64> {
        let x = self.number()?;
        if x.is_finite() && (x as f32).is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.expected(what))
        }
    }

    pub fn positive(&self) -> Result<f64> {
        self.finite_where("a positive number", |x| x > 0.0)
    }

    pub fn non_negative(&self) -> Result<f64> {
        self.finite_where("a non-negative number", |x| x >= 0.0)
    }

    pub fn array(&self) -> Result<Vec<Val<'a>>> {
        match &self.item.value {
            Value::Array(items) => Ok(items
                .iter()
                .enumerate()
                .map(|(i, item)| self.element(i, item))
                .collect()),
            _ => Err(self.expected("an array")),
        }
    }

    pub fn is_table(&self) -> bool {
        matches!(self.item.value, Value::Table(_))
    }

    pub fn is_array(&self) -> bool {
        matches!(self.item.value, Value::Array(_))
    }

    pub fn is_number(&self) -> bool {
        matches!(self.item.value, Value::Int(_) | Value::Float(_))
    }

    pub fn table(&self) -> Result<Tbl<'a>> {
        match &self.item.value {
            Value::Table(t) => Ok(Tbl {
                src: self.src,
                table: t,
                offset: self.item.offset,
                path: self.path.clone(),
                allowed: RefCell::new(Vec::new()),
            }),
            _ => Err(self.expected("a table")),
        }
    }

    /// Exactly `N` finite numbers.
    pub fn numbers<const N: usize>(&self, what: &str) -> Result<[f64; N]> {
        let items = match &self.item.value {
            Value::Array(items) if items.len() == N => items,
            _ => return Err(self.expected(what)),
        };
        let mut out = [0.0; N];
        for (i, (o, item)) in out.iter_mut().zip(items).enumerate() {
            let v = self.element(i, item);
            *o = v.finite()?;
        }
        Ok(out)
    }

    /// A point or vector: `[x, y, z]`, finite.
    pub fn vec3(&self) -> Result<[f64; 3]> {
        self.numbers::<3>("3 numbers [x, y, z]")
    }

    /// A non-zero direction `[x, y, z]` (not normalised).
    pub fn direction(&self) -> Result<[f64; 3]> {
        let v = self.vec3()?;
        if v.iter().all(|&x| x == 0.0) {
            return Err(self.expected("a non-zero direction"));
        }
        Ok(v)
    }

    /// A linear RGB colour: `[r, g, b]` or one number (grey), finite and non-negative; with
    /// `at_most_one`, each component also ≤ 1 (a reflectance).
    pub fn color(&self, at_most_one: bool) -> Result<[f32; 3]> {
        let what = if at_most_one {
            "a colour [r, g, b] (or one number) with components in [0, 1]"
        } else {
            "a colour [r, g, b] (or one number) with finite non-negative components"
        };
        let ok = |x: f64| x >= 0.0 && (!at_most_one || x <= 1.0);
        if self.is_number() {
            let x = self.finite_where(what, ok)?;
            return Ok([x as f32; 3]);
        }
        let items = match &self.item.value {
            Value::Array(items) if items.len() == 3 => items,
            _ => return Err(self.expected(what)),
        };
        let mut out = [0.0f32; 3];
        for (i, (o, item)) in out.iter_mut().zip(items).enumerate() {
            let v = self.element(i, item);
            *o = v.finite_where(what, ok)? as f32;
        }
        Ok(out)
    }
}
