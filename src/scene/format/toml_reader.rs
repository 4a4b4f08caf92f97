//! A strict TOML subset with positions, and a typed access layer for the scene-file schema.
//!
//! The subset (TOML 1.0 rules unless said otherwise; see docs/scene-format.md):
//! - comments `# …`, blank lines, LF or CRLF line ends;
//! - `[table]`, `[a.b]`, `[[array of tables]]`, bare (`A-Za-z0-9_-`) and quoted keys, dotted
//!   keys (`a.b = 1`);
//! - basic strings `"…"` with the escapes `\b \t \n \f \r \" \\ \uXXXX \UXXXXXXXX`, literal
//!   strings `'…'`;
//! - decimal integers (`_` between digits), floats (fraction and/or exponent, `inf`, `nan`, with
//!   an optional sign), booleans;
//! - arrays (any types, multi-line, trailing comma, comments inside), inline tables (one line,
//!   no trailing comma, closed to later additions).
//!
//! Not supported, each a clear error: multi-line strings, dates and times, hexadecimal, octal
//! and binary integers. Duplicate keys and tables defined twice are errors, as in TOML.
//!
//! Every value and every key keeps its 1-based line and column (columns count characters).
//! Errors read `file:line:column: message`; the access layer adds the key path:
//! `scene.toml:12:9: shapes[3].radius: expected a positive number, found -1`.

use crate::{Error, Result};
use std::cell::{Cell, RefCell};
use std::fmt;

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
    /// `headers`: built by `[[name]]` headers (may be appended to), not an array literal.
    Array {
        items: Vec<Item>,
        headers: bool,
    },
    Table(Table),
}

/// A value and where it starts.
#[derive(Clone, Debug)]
pub struct Item {
    pub value: Value,
    pub pos: Pos,
    /// The source text of a number or boolean (for messages: `found 1e400`); empty otherwise.
    pub raw: String,
}

/// How a table came to be: decides whether a later header or dotted key may add to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Root,
    /// Created as a prefix of a header (`[a.b]` creates `a`): a later `[a]` may define it.
    Implicit,
    /// Defined by its own `[header]` (or as an element of `[[header]]`).
    Header,
    /// Created by a dotted key (`a.b = 1` creates `a`).
    Dotted,
    /// `{ … }`: complete as written.
    Inline,
}

#[derive(Clone, Debug)]
pub struct Entry {
    pub key: String,
    pub key_pos: Pos,
    pub item: Item,
    /// Set when the access layer reads the key (unknown keys are the unread ones).
    used: Cell<bool>,
}

/// A table: entries in file order.
#[derive(Clone, Debug)]
pub struct Table {
    pub entries: Vec<Entry>,
    kind: Kind,
}

impl Table {
    fn new(kind: Kind) -> Self {
        Self {
            entries: Vec::new(),
            kind,
        }
    }

    pub fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn index(&self, key: &str) -> Option<usize> {
        self.entries.iter().position(|e| e.key == key)
    }
}

/// A parsed document: its name (for messages) and root table.
#[derive(Clone, Debug)]
pub struct Doc {
    pub name: String,
    pub root: Table,
}

/// Nesting limit of arrays and inline tables (deeper input is an error, not a stack overflow).
const MAX_DEPTH: u32 = 64;

/// Parse `text`; `name` (usually the file path) prefixes every error.
pub fn parse(name: &str, text: &str) -> Result<Doc> {
    let mut p = Parser {
        name,
        chars: text.chars().collect(),
        i: 0,
        line: 1,
        col: 1,
    };
    if p.peek() == Some('\u{feff}') {
        p.i += 1;
    }
    let root = p.document()?;
    Ok(Doc {
        name: name.to_string(),
        root,
    })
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

struct Parser<'s> {
    name: &'s str,
    chars: Vec<char>,
    i: usize,
    line: u32,
    col: u32,
}

/// One step from a table to a child table: the entry index (an array of tables steps into its
/// last element).
type Steps = Vec<usize>;

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.i).copied()
    }

    fn peek_at(&self, k: usize) -> Option<char> {
        self.chars.get(self.i + k).copied()
    }

    fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            col: self.col,
        }
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.i += 1;
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn err(&self, pos: Pos, msg: impl fmt::Display) -> Error {
        Error::new(format!("{}:{pos}: {msg}", self.name))
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the file".into(),
            Some('\n') | Some('\r') => "the end of the line".into(),
            Some(c) => format!("{c:?}"),
        }
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(' ' | '\t')) {
            self.bump();
        }
    }

    /// A comment (if any) then a newline or the end of the file.
    fn end_of_line(&mut self, after: &str) -> Result<()> {
        self.skip_ws();
        if self.peek() == Some('#') {
            self.comment()?;
        }
        match self.peek() {
            None => Ok(()),
            Some('\n' | '\r') => self.newline(),
            _ => Err(self.err(
                self.pos(),
                format!("expected a newline after {after}, found {}", self.found()),
            )),
        }
    }

    fn newline(&mut self) -> Result<()> {
        let pos = self.pos();
        match self.bump() {
            Some('\n') => Ok(()),
            Some('\r') if self.peek() == Some('\n') => {
                self.bump();
                Ok(())
            }
            _ => Err(self.err(pos, "a carriage return must be followed by a line feed")),
        }
    }

    fn comment(&mut self) -> Result<()> {
        while let Some(c) = self.peek() {
            if c == '\n' || c == '\r' {
                break;
            }
            if is_control(c) {
                return Err(self.err(self.pos(), format!("control character {c:?} in a comment")));
            }
            self.bump();
        }
        Ok(())
    }

    /// Whitespace, newlines and comments (inside arrays).
    fn skip_ws_nl(&mut self) -> Result<()> {
        loop {
            match self.peek() {
                Some(' ' | '\t') => {
                    self.bump();
                }
                Some('\n' | '\r') => self.newline()?,
                Some('#') => self.comment()?,
                _ => return Ok(()),
            }
        }
    }

    fn document(&mut self) -> Result<Table> {
        let mut root = Table::new(Kind::Root);
        let mut cur: Steps = Vec::new();
        let mut cur_path = String::new();
        loop {
            self.skip_ws();
            match self.peek() {
                None => return Ok(root),
                Some('#') => {
                    self.comment()?;
                    if self.peek().is_some() {
                        self.newline()?;
                    }
                }
                Some('\n' | '\r') => self.newline()?,
                Some('[') => {
                    (cur, cur_path) = self.header(&mut root)?;
                }
                Some(_) => {
                    let table = table_at(&mut root, &cur);
                    self.key_value(table, &cur_path, 0)?;
                    self.end_of_line("a value")?;
                }
            }
        }
    }

    /// A dotted key: its parts with their positions.
    fn key_path(&mut self) -> Result<Vec<(String, Pos)>> {
        let mut parts = Vec::new();
        loop {
            self.skip_ws();
            let pos = self.pos();
            let key = match self.peek() {
                Some('"') => self.basic_string(pos)?,
                Some('\'') => self.literal_string(pos)?,
                Some(c) if is_bare(c) => {
                    let mut s = String::new();
                    while let Some(c) = self.peek().filter(|&c| is_bare(c)) {
                        s.push(c);
                        self.bump();
                    }
                    s
                }
                _ => {
                    return Err(self.err(
                        pos,
                        format!(
                            "expected a key (letters, digits, '_', '-', or a quoted string), \
                             found {}",
                            self.found()
                        ),
                    ))
                }
            };
            parts.push((key, pos));
            self.skip_ws();
            if self.peek() == Some('.') {
                self.bump();
            } else {
                return Ok(parts);
            }
        }
    }

    /// `[a.b]` or `[[a.b]]`: returns the steps to the table it opens and its display path.
    fn header(&mut self, root: &mut Table) -> Result<(Steps, String)> {
        let pos = self.pos();
        self.bump();
        let array = self.peek() == Some('[');
        if array {
            self.bump();
        }
        let parts = self.key_path()?;
        for _ in 0..1 + usize::from(array) {
            if self.peek() != Some(']') {
                let want = if array { "']]'" } else { "']'" };
                return Err(self.err(
                    self.pos(),
                    format!(
                        "expected {want} to close the table header, found {}",
                        self.found()
                    ),
                ));
            }
            self.bump();
        }
        self.end_of_line("a table header")?;

        let mut steps = Vec::new();
        let mut path = String::new();
        let mut t = root;
        let (last, prefix) = parts.split_last().expect("a key path has a part");
        for (key, kpos) in prefix {
            let idx = match t.index(key) {
                Some(i) => i,
                None => {
                    t.entries.push(Entry {
                        key: key.clone(),
                        key_pos: *kpos,
                        item: Item {
                            value: Value::Table(Table::new(Kind::Implicit)),
                            pos,
                            raw: String::new(),
                        },
                        used: Cell::new(false),
                    });
                    t.entries.len() - 1
                }
            };
            path = join(&path, key);
            steps.push(idx);
            t = self.descend(t, idx, &mut path, *kpos)?;
        }
        let (key, kpos) = last;
        path = join(&path, key);
        match t.index(key) {
            None => {
                let table = Item {
                    value: Value::Table(Table::new(Kind::Header)),
                    pos,
                    raw: String::new(),
                };
                let item = if array {
                    path.push_str("[0]");
                    Item {
                        value: Value::Array {
                            items: vec![table],
                            headers: true,
                        },
                        pos,
                        raw: String::new(),
                    }
                } else {
                    table
                };
                t.entries.push(Entry {
                    key: key.clone(),
                    key_pos: *kpos,
                    item,
                    used: Cell::new(false),
                });
                steps.push(t.entries.len() - 1);
            }
            Some(idx) => {
                let e = &mut t.entries[idx];
                let first = e.item.pos;
                match (&mut e.item.value, array) {
                    (Value::Table(tt), false) if tt.kind == Kind::Implicit => {
                        tt.kind = Kind::Header;
                        e.item.pos = pos;
                    }
                    (Value::Array { items, headers }, true) if *headers => {
                        path.push_str(&format!("[{}]", items.len()));
                        items.push(Item {
                            value: Value::Table(Table::new(Kind::Header)),
                            pos,
                            raw: String::new(),
                        });
                    }
                    (Value::Table(tt), _) if tt.kind == Kind::Dotted => {
                        return Err(self.err(
                            *kpos,
                            format!("{path}: table already defined by dotted keys at {first}"),
                        ))
                    }
                    (Value::Table(_), false) => {
                        return Err(self.err(
                            *kpos,
                            format!("{path}: table defined twice (first at {first})"),
                        ))
                    }
                    _ => {
                        let what = if array {
                            "an array of tables"
                        } else {
                            "a table"
                        };
                        return Err(self.err(
                            *kpos,
                            format!("{path}: cannot be {what}: already defined at {first}"),
                        ));
                    }
                }
                steps.push(idx);
            }
        }
        Ok((steps, path))
    }

    /// Step into entry `idx` of `t` as a header prefix.
    fn descend<'t>(
        &self,
        t: &'t mut Table,
        idx: usize,
        path: &mut String,
        kpos: Pos,
    ) -> Result<&'t mut Table> {
        let e = &mut t.entries[idx];
        let first = e.item.pos;
        match &mut e.item.value {
            Value::Table(tt) if tt.kind != Kind::Inline => Ok(tt),
            Value::Array {
                items,
                headers: true,
            } => {
                path.push_str(&format!("[{}]", items.len() - 1));
                match &mut items
                    .last_mut()
                    .expect("arrays of tables are never empty")
                    .value
                {
                    Value::Table(tt) => Ok(tt),
                    _ => unreachable!("arrays of tables hold tables"),
                }
            }
            Value::Table(_) => Err(self.err(
                kpos,
                format!("{path}: cannot add to an inline table (defined at {first})"),
            )),
            _ => Err(self.err(
                kpos,
                format!("{path}: is a value (defined at {first}), not a table"),
            )),
        }
    }

    /// `key = value` into `t` (dotted keys create tables).
    fn key_value(&mut self, t: &mut Table, table_path: &str, depth: u32) -> Result<()> {
        let parts = self.key_path()?;
        if self.peek() != Some('=') {
            return Err(self.err(
                self.pos(),
                format!("expected '=' after the key, found {}", self.found()),
            ));
        }
        self.bump();
        self.skip_ws();
        let value = self.value(depth)?;
        let mut path = table_path.to_string();
        let mut t = t;
        let (last, prefix) = parts.split_last().expect("a key path has a part");
        for (key, kpos) in prefix {
            path = join(&path, key);
            let idx = match t.index(key) {
                Some(i) => i,
                None => {
                    t.entries.push(Entry {
                        key: key.clone(),
                        key_pos: *kpos,
                        item: Item {
                            value: Value::Table(Table::new(Kind::Dotted)),
                            pos: *kpos,
                            raw: String::new(),
                        },
                        used: Cell::new(false),
                    });
                    t.entries.len() - 1
                }
            };
            let e = &mut t.entries[idx];
            let first = e.item.pos;
            t = match &mut e.item.value {
                Value::Table(tt) if tt.kind == Kind::Dotted => tt,
                _ => {
                    return Err(self.err(
                        *kpos,
                        format!("{path}: already defined at {first}, cannot add dotted keys to it"),
                    ))
                }
            };
        }
        let (key, kpos) = last;
        path = join(&path, key);
        if let Some(e) = t.get(key) {
            return Err(self.err(
                *kpos,
                format!("{path}: duplicate key (first defined at {})", e.key_pos),
            ));
        }
        t.entries.push(Entry {
            key: key.clone(),
            key_pos: *kpos,
            item: value,
            used: Cell::new(false),
        });
        Ok(())
    }

    fn value(&mut self, depth: u32) -> Result<Item> {
        let pos = self.pos();
        if depth >= MAX_DEPTH {
            return Err(self.err(pos, format!("nested deeper than {MAX_DEPTH} levels")));
        }
        let scalar = |value| Item {
            value,
            pos,
            raw: String::new(),
        };
        match self.peek() {
            Some('"') => Ok(scalar(Value::Str(self.basic_string(pos)?))),
            Some('\'') => Ok(scalar(Value::Str(self.literal_string(pos)?))),
            Some('[') => self.array(pos, depth),
            Some('{') => self.inline_table(pos, depth),
            Some(c) if c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '_' | '.') => {
                let mut raw = String::new();
                while let Some(c) = self.peek().filter(|&c| {
                    c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '_' | '.' | ':')
                }) {
                    raw.push(c);
                    self.bump();
                }
                let value = match raw.as_str() {
                    "true" => Value::Bool(true),
                    "false" => Value::Bool(false),
                    _ => number(&raw).map_err(|m| self.err(pos, m))?,
                };
                Ok(Item { value, pos, raw })
            }
            _ => Err(self.err(
                pos,
                format!(
                    "expected a value (string, number, boolean, array or inline table), found {}",
                    self.found()
                ),
            )),
        }
    }

    fn array(&mut self, pos: Pos, depth: u32) -> Result<Item> {
        self.bump();
        let mut items = Vec::new();
        loop {
            self.skip_ws_nl()?;
            if self.peek() == Some(']') {
                break;
            }
            items.push(self.value(depth + 1)?);
            self.skip_ws_nl()?;
            match self.peek() {
                Some(',') => {
                    self.bump();
                }
                Some(']') => break,
                _ => {
                    return Err(self.err(
                        self.pos(),
                        format!(
                            "expected ',' or ']' in the array opened at {pos}, found {}",
                            self.found()
                        ),
                    ))
                }
            }
        }
        self.bump();
        Ok(Item {
            value: Value::Array {
                items,
                headers: false,
            },
            pos,
            raw: String::new(),
        })
    }

    fn inline_table(&mut self, pos: Pos, depth: u32) -> Result<Item> {
        self.bump();
        let mut t = Table::new(Kind::Inline);
        self.skip_ws();
        if self.peek() == Some('}') {
            self.bump();
        } else {
            loop {
                if matches!(self.peek(), Some('\n' | '\r')) {
                    return Err(self.err(
                        self.pos(),
                        format!("an inline table (opened at {pos}) must be on one line"),
                    ));
                }
                self.key_value(&mut t, "", depth + 1)?;
                self.skip_ws();
                match self.peek() {
                    Some(',') => {
                        self.bump();
                        self.skip_ws();
                        if self.peek() == Some('}') {
                            return Err(self.err(
                                self.pos(),
                                "a trailing comma is not allowed in an inline table",
                            ));
                        }
                    }
                    Some('}') => {
                        self.bump();
                        break;
                    }
                    Some('\n' | '\r') => {
                        return Err(self.err(
                            self.pos(),
                            format!("an inline table (opened at {pos}) must be on one line"),
                        ))
                    }
                    _ => {
                        return Err(self.err(
                            self.pos(),
                            format!(
                            "expected ',' or '}}' in the inline table opened at {pos}, found {}",
                            self.found()
                        ),
                        ))
                    }
                }
            }
        }
        Ok(Item {
            value: Value::Table(t),
            pos,
            raw: String::new(),
        })
    }

    fn basic_string(&mut self, pos: Pos) -> Result<String> {
        if self.peek_at(1) == Some('"') && self.peek_at(2) == Some('"') {
            return Err(self.err(pos, "multi-line strings (\"\"\") are not supported"));
        }
        self.bump();
        let mut s = String::new();
        loop {
            let cpos = self.pos();
            match self.bump() {
                None | Some('\n') | Some('\r') => {
                    return Err(self.err(pos, "unterminated string (strings end on their line)"))
                }
                Some('"') => return Ok(s),
                Some('\\') => {
                    let c = match self.bump() {
                        Some('b') => '\u{8}',
                        Some('t') => '\t',
                        Some('n') => '\n',
                        Some('f') => '\u{c}',
                        Some('r') => '\r',
                        Some('"') => '"',
                        Some('\\') => '\\',
                        Some(u @ ('u' | 'U')) => {
                            let n = if u == 'u' { 4 } else { 8 };
                            let mut code = 0u32;
                            for _ in 0..n {
                                let d =
                                    self.peek().and_then(|c| c.to_digit(16)).ok_or_else(|| {
                                        self.err(
                                            cpos,
                                            format!("\\{u} needs {n} hexadecimal digits"),
                                        )
                                    })?;
                                self.bump();
                                code = code * 16 + d;
                            }
                            char::from_u32(code).ok_or_else(|| {
                                self.err(
                                    cpos,
                                    format!("\\{u}{code:X} is not a Unicode scalar value"),
                                )
                            })?
                        }
                        other => {
                            let what =
                                other.map_or("the end of the file".into(), |c| format!("{c:?}"));
                            return Err(self.err(
                                cpos,
                                format!(
                                    "invalid escape \\{} (expected one of \\b \\t \\n \\f \\r \\\" \\\\ \\uXXXX \\UXXXXXXXX)",
                                    what.trim_matches('\'')
                                ),
                            ));
                        }
                    };
                    s.push(c);
                }
                Some(c) if is_control(c) => {
                    return Err(self.err(cpos, format!("control character {c:?} in a string")))
                }
                Some(c) => s.push(c),
            }
        }
    }

    fn literal_string(&mut self, pos: Pos) -> Result<String> {
        if self.peek_at(1) == Some('\'') && self.peek_at(2) == Some('\'') {
            return Err(self.err(pos, "multi-line strings (''') are not supported"));
        }
        self.bump();
        let mut s = String::new();
        loop {
            let cpos = self.pos();
            match self.bump() {
                None | Some('\n') | Some('\r') => {
                    return Err(self.err(pos, "unterminated string (strings end on their line)"))
                }
                Some('\'') => return Ok(s),
                Some(c) if is_control(c) => {
                    return Err(self.err(cpos, format!("control character {c:?} in a string")))
                }
                Some(c) => s.push(c),
            }
        }
    }
}

/// TOML forbids control characters other than tab in strings and comments.
fn is_control(c: char) -> bool {
    (c < ' ' && c != '\t') || c == '\u{7f}'
}

/// The table `steps` lead to from `root`.
fn table_at<'t>(root: &'t mut Table, steps: &[usize]) -> &'t mut Table {
    let mut t = root;
    for &i in steps {
        t = match &mut t.entries[i].item.value {
            Value::Table(tt) => tt,
            Value::Array { items, .. } => match &mut items.last_mut().expect("non-empty").value {
                Value::Table(tt) => tt,
                _ => unreachable!("arrays of tables hold tables"),
            },
            _ => unreachable!("steps lead through tables"),
        };
    }
    t
}

/// Digits with single underscores between them; returns the digits.
fn digits(s: &str) -> Option<String> {
    let b = s.as_bytes();
    if b.is_empty() || !b[0].is_ascii_digit() || !b[b.len() - 1].is_ascii_digit() {
        return None;
    }
    let mut out = String::with_capacity(s.len());
    for (k, &c) in b.iter().enumerate() {
        match c {
            b'0'..=b'9' => out.push(c as char),
            b'_' if b[k + 1].is_ascii_digit() && b[k - 1].is_ascii_digit() => {}
            _ => return None,
        }
    }
    Some(out)
}

/// A number token (or a clear error for what looks like a date or another unsupported form).
fn number(raw: &str) -> std::result::Result<Value, String> {
    let b = raw.as_bytes();
    let looks_like_date =
        raw.contains(':') || (b.len() > 4 && b[..4].iter().all(u8::is_ascii_digit) && b[4] == b'-');
    if looks_like_date {
        return Err(format!("dates and times are not supported (found {raw})"));
    }
    let (sign, body) = match b.first() {
        Some(b'+') => ("", &raw[1..]),
        Some(b'-') => ("-", &raw[1..]),
        _ => ("", raw),
    };
    match body {
        "inf" => {
            return Ok(Value::Float(if sign == "-" {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }))
        }
        "nan" => return Ok(Value::Float(f64::NAN)),
        _ => {}
    }
    let bad = || {
        if raw
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            && raw.starts_with(|c: char| c.is_ascii_alphabetic())
        {
            format!("invalid value {raw} (strings must be quoted: \"{raw}\")")
        } else {
            format!("invalid number {raw}")
        }
    };
    if body.starts_with("0x") || body.starts_with("0o") || body.starts_with("0b") {
        return Err(format!(
            "hexadecimal, octal and binary integers are not supported (found {raw})"
        ));
    }
    // Split mantissa and exponent, then integer and fraction parts.
    let (mant, exp) = match body.find(['e', 'E']) {
        Some(k) => (&body[..k], Some(&body[k + 1..])),
        None => (body, None),
    };
    let (int, frac) = match mant.find('.') {
        Some(k) => (&mant[..k], Some(&mant[k + 1..])),
        None => (mant, None),
    };
    let int = digits(int).ok_or_else(bad)?;
    if int.len() > 1 && int.starts_with('0') {
        return Err(format!("leading zeros are not allowed (found {raw})"));
    }
    let frac = match frac {
        Some(f) => Some(digits(f).ok_or_else(bad)?),
        None => None,
    };
    let exp = match exp {
        Some(e) => {
            let (es, ed) = match e.as_bytes().first() {
                Some(b'+') => ("", &e[1..]),
                Some(b'-') => ("-", &e[1..]),
                _ => ("", e),
            };
            Some(format!("{es}{}", digits(ed).ok_or_else(bad)?))
        }
        None => None,
    };
    if frac.is_none() && exp.is_none() {
        return format!("{sign}{int}")
            .parse::<i64>()
            .map(Value::Int)
            .map_err(|_| format!("integer {raw} is out of range (64-bit)"));
    }
    let mut s = format!("{sign}{int}");
    if let Some(f) = frac {
        s.push('.');
        s.push_str(&f);
    }
    if let Some(e) = exp {
        s.push('e');
        s.push_str(&e);
    }
    s.parse::<f64>().map(Value::Float).map_err(|_| bad())
}

// ---------------------------------------------------------------------------------------------
// Typed access.

impl Doc {
    /// The root table, for schema reads.
    pub fn root(&self) -> Tbl<'_> {
        Tbl {
            file: &self.name,
            table: &self.root,
            pos: Pos { line: 1, col: 1 },
            path: String::new(),
            allowed: RefCell::new(Vec::new()),
        }
    }
}

/// A table being read by the schema: knows its file, position and key path, marks the keys it
/// reads, and reports unknown ones with the list of keys it expects.
pub struct Tbl<'a> {
    file: &'a str,
    table: &'a Table,
    pos: Pos,
    path: String,
    allowed: RefCell<Vec<String>>,
}

/// A value being read by the schema, with its file, position and key path.
#[derive(Clone)]
pub struct Val<'a> {
    file: &'a str,
    item: &'a Item,
    path: String,
}

fn located(file: &str, pos: Pos, path: &str, msg: impl fmt::Display) -> Error {
    if path.is_empty() {
        Error::new(format!("{file}:{pos}: {msg}"))
    } else {
        Error::new(format!("{file}:{pos}: {path}: {msg}"))
    }
}

impl<'a> Tbl<'a> {
    pub fn pos(&self) -> Pos {
        self.pos
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// An error at the table (its header, or `{`).
    pub fn fail(&self, msg: impl fmt::Display) -> Error {
        located(self.file, self.pos, &self.path, msg)
    }

    fn unknown(&self, e: &Entry) -> Error {
        let allowed = self.allowed.borrow();
        let list = if allowed.is_empty() {
            "this table takes no keys".to_string()
        } else {
            format!("expected one of: {}", allowed.join(", "))
        };
        located(
            self.file,
            e.key_pos,
            &self.path,
            format!("unknown key '{}' ({list})", key_display(&e.key)),
        )
    }

    /// Declare the keys this table may hold (in the order shown in messages); the first key not
    /// among them is an error at its position.
    pub fn keys(&self, allowed: &[&str]) -> Result<()> {
        *self.allowed.borrow_mut() = allowed.iter().map(|s| s.to_string()).collect();
        match self
            .table
            .entries
            .iter()
            .find(|e| !allowed.contains(&e.key.as_str()))
        {
            Some(e) => Err(self.unknown(e)),
            None => Ok(()),
        }
    }

    pub fn has(&self, key: &str) -> bool {
        self.table.get(key).is_some()
    }

    /// The value of `key`, if present (marks it read).
    pub fn get(&self, key: &str) -> Option<Val<'a>> {
        let e = self.table.get(key)?;
        e.used.set(true);
        Some(Val {
            file: self.file,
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
                        file: self.file,
                        item: &e.item,
                        path: join(&self.path, &e.key),
                    },
                )
            })
            .collect()
    }

    /// Error on the first key that was never read (schema code calls this last).
    pub fn finish(&self) -> Result<()> {
        match self.table.entries.iter().find(|e| !e.used.get()) {
            Some(e) => Err(self.unknown(e)),
            None => Ok(()),
        }
    }
}

impl<'a> Val<'a> {
    pub fn pos(&self) -> Pos {
        self.item.pos
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    pub fn value(&self) -> &'a Value {
        &self.item.value
    }

    /// An error at this value: `file:l:c: path: msg`.
    pub fn fail(&self, msg: impl fmt::Display) -> Error {
        located(self.file, self.item.pos, &self.path, msg)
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
            Value::Int(_) | Value::Float(_) | Value::Bool(_) => self.item.raw.clone(),
            Value::Array { items, .. } if items.is_empty() => "an empty array".into(),
            Value::Array { items, .. } => format!("an array of {} values", items.len()),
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
            Value::Array { items, .. } => Ok(items
                .iter()
                .enumerate()
                .map(|(i, item)| Val {
                    file: self.file,
                    item,
                    path: format!("{}[{i}]", self.path),
                })
                .collect()),
            _ => Err(self.expected("an array")),
        }
    }

    pub fn is_table(&self) -> bool {
        matches!(self.item.value, Value::Table(_))
    }

    pub fn is_array(&self) -> bool {
        matches!(self.item.value, Value::Array { .. })
    }

    pub fn is_number(&self) -> bool {
        matches!(self.item.value, Value::Int(_) | Value::Float(_))
    }

    pub fn table(&self) -> Result<Tbl<'a>> {
        match &self.item.value {
            Value::Table(t) => Ok(Tbl {
                file: self.file,
                table: t,
                pos: self.item.pos,
                path: self.path.clone(),
                allowed: RefCell::new(Vec::new()),
            }),
            _ => Err(self.expected("a table")),
        }
    }

    /// Exactly `N` finite numbers.
    pub fn numbers<const N: usize>(&self, what: &str) -> Result<[f64; N]> {
        let items = match &self.item.value {
            Value::Array { items, .. } if items.len() == N => items,
            _ => return Err(self.expected(what)),
        };
        let mut out = [0.0; N];
        for (i, (o, item)) in out.iter_mut().zip(items).enumerate() {
            let v = Val {
                file: self.file,
                item,
                path: format!("{}[{i}]", self.path),
            };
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
            Value::Array { items, .. } if items.len() == 3 => items,
            _ => return Err(self.expected(what)),
        };
        let mut out = [0.0f32; 3];
        for (i, (o, item)) in out.iter_mut().zip(items).enumerate() {
            let v = Val {
                file: self.file,
                item,
                path: format!("{}[{i}]", self.path),
            };
            *o = v.finite_where(what, ok)? as f32;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse("t.toml", text).unwrap_err().0
    }

    #[test]
    fn values_keep_positions_and_types() {
        let d = parse(
            "t.toml",
            "a = 1_000 # c\n[t]\n  b = 'lit'\n  c.d = [1, 2.5e-1,\n   -inf, ]\n[[arr]]\nx = { y = true }\n[[arr]]\n",
        )
        .unwrap();
        let r = d.root();
        let a = r.get("a").unwrap();
        assert_eq!((a.int().unwrap(), a.pos()), (1000, Pos { line: 1, col: 5 }));
        let t = r.get("t").unwrap().table().unwrap();
        assert_eq!(t.pos(), Pos { line: 2, col: 1 });
        assert_eq!(t.get("b").unwrap().str().unwrap(), "lit");
        let c = t.get("c").unwrap().table().unwrap();
        let d_ = c.get("d").unwrap().array().unwrap();
        assert_eq!(d_[1].number().unwrap(), 0.25);
        assert_eq!(d_[2].number().unwrap(), f64::NEG_INFINITY);
        assert_eq!(d_[2].pos(), Pos { line: 5, col: 4 });
        assert_eq!(d_[2].path(), "t.c.d[2]");
        let arr = r.get("arr").unwrap().array().unwrap();
        assert_eq!(arr.len(), 2);
        assert_eq!(arr[1].pos(), Pos { line: 8, col: 1 });
        let x = arr[0].table().unwrap().get("x").unwrap().table().unwrap();
        assert!(x.get("y").unwrap().bool().unwrap());
    }

    #[test]
    fn syntax_errors_are_located() {
        assert!(err("a = 1\na = 2\n")
            .starts_with("t.toml:2:1: a: duplicate key (first defined at 1:1)"));
        assert!(err("[t]\n[t]\n").starts_with("t.toml:2:2: t: table defined twice"));
        assert!(err("a = \"\"\"x\"\"\"\n").starts_with("t.toml:1:5: multi-line strings"));
        assert!(err("d = 1979-05-27\n").starts_with("t.toml:1:5: dates and times"));
        assert!(err("x = red\n").contains("strings must be quoted"));
        assert!(err("x = 01\n").contains("leading zeros"));
        assert!(err("x = 1__0\n").contains("invalid number"));
        assert!(err("x = {a = 1,}\n").contains("trailing comma"));
        assert!(err("x = {a = 1\n}\n").contains("must be on one line"));
        assert!(err("x = [1 2]\n").starts_with("t.toml:1:8: expected ',' or ']'"));
        assert!(err("x = 1 y\n").starts_with("t.toml:1:7: expected a newline"));
        assert!(err("x = \"a\\q\"\n").starts_with("t.toml:1:7: invalid escape"));
        assert!(err("x = 'abc\n").starts_with("t.toml:1:5: unterminated string"));
        assert!(err("x = {a = 1}\n[x.b]\n").contains("cannot add to an inline table"));
        assert!(err(
            "x = [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]\n"
        )
        .contains("nested deeper"));
        assert!(err("[a]\nb.c = 1\n[a.b]\n").contains("already defined by dotted keys"));
        assert!(err("x = 99999999999999999999\n").contains("out of range"));
    }
}
